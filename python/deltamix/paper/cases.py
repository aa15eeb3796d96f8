"""The paper's three cases (Brito, Soto & Garzó), as systems of the seed paper's figures.

Case I (Figs. 1–3): species differ in mass and size, ``Δ_11 = Δ_22 = Δ_12``.
Case II (Figs. 4–5): mechanically equivalent, ``Δ_11 = Δ_22``, ``Δ_12 = λ Δ_11``.
Case III (Figs. 6–9): mechanically equivalent, ``Δ_22 = λ Δ_11``, ``Δ_12 = (Δ_11 + Δ_22)/2``.

All cases: common α, equimolar (x_1 = ½), d = 2, Δ_11 = 1 (the unit of velocity; T* does not
depend on it).
"""

from __future__ import annotations

from ..system import System

__all__ = ["case_one", "case_two", "case_three"]


def case_one(mass_ratio: float, diameter_ratio: float, alpha: float, phi: float = 0.0) -> System:
    """Case I: ``m_1/m_2``, ``σ_1/σ_2`` (species 2 has unit mass and diameter), all Δ_ij = 1."""
    return System([mass_ratio, 1.0], [diameter_ratio, 1.0], [0.5, 0.5], dim=2, phi=phi, alpha=alpha, delta=1.0)


def case_two(lam: float, alpha: float, phi: float = 0.0) -> System:
    """Case II: ``Δ_11 = Δ_22 = 1``, ``Δ_12 = λ``."""
    return System([1.0, 1.0], [1.0, 1.0], [0.5, 0.5], dim=2, phi=phi, alpha=alpha, delta=[[1.0, lam], [lam, 1.0]])


def case_three(lam: float, alpha: float, phi: float = 0.0) -> System:
    """Case III: ``Δ_11 = 1``, ``Δ_22 = λ``, ``Δ_12 = (1 + λ)/2``."""
    cross = 0.5 * (1.0 + lam)
    return System([1.0, 1.0], [1.0, 1.0], [0.5, 0.5], dim=2, phi=phi, alpha=alpha, delta=[[1.0, cross], [cross, lam]])
