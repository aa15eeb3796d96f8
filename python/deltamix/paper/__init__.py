"""The seed paper (Brito, Soto & Garzó): its three cases (:mod:`~deltamix.paper.cases`), its
figures (:mod:`~deltamix.paper.figures`), the numbers it quotes (:mod:`~deltamix.paper.quoted`),
the reproduction of all of them (:mod:`~deltamix.paper.reproduce`) and its report
(:mod:`~deltamix.paper.report`)."""
