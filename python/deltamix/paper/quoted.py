"""Numbers quoted in the text of Brito, Soto & Garzó, for comparison with ours.

Each entry says where in the paper it stands and what it measures; the reproduction report
puts our value beside it. Nothing here is used to compute anything.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Optional, Tuple


@dataclass(frozen=True)
class Quoted:
    description: str
    value: Tuple[float, ...]
    where: str
    note: str = ""


#: DSMC kurtosis κ_1, κ_2 (Sec. IV A, Case I; d = 2, φ = 0, x_1 = ½, Δ_ij equal).
KURTOSIS_DSMC: Dict[str, Quoted] = {
    "case_one_m0.5_s2_a0.9": Quoted("DSMC κ1, κ2 at m1/m2 = 1/2, σ1 = 2σ2, α = 0.9", (-0.046, -0.034), "Sec. IV A, Fig. 1 text"),
    "case_one_m0.5_s2_a0.4": Quoted("DSMC κ1, κ2 at m1/m2 = 1/2, σ1 = 2σ2, α = 0.4", (-0.13, -0.087), "Sec. IV A, Fig. 1 text"),
    "case_one_m10_s1_a0.7": Quoted("DSMC κ1, κ2 at m1/m2 = 10, σ1 = σ2, α = 0.7", (-0.039, -0.12), "Sec. IV A, Fig. 2 text"),
}

#: MD kurtosis at the same point as the last DSMC value (φ = 0.0016).
KURTOSIS_MD = Quoted("MD κ1, κ2 at m1/m2 = 10, σ1 = σ2, α = 0.7, φ = 0.0016", (-0.034, -0.12), "Sec. IV A, Fig. 2 text")

#: Theory against DSMC for (1−α)² T* in Fig. 1: deviations below 4–5 % at α = 0.4.
FIG1_DEVIATION = Quoted("largest |DSMC − theory|/theory of (1−α)²T*, Fig. 1, at α = 0.4", (0.04, 0.05), "Sec. IV A")

#: Eq. 3.6 at φ = 0.2, x_1 = ½, σ_1 = σ_2.
CHI_ENSKOG_PHI_0_2 = Quoted("χ_ij of eq. 3.6 at φ = 0.2", (1.43,), "Sec. IV B")

#: Fig. 10: measured approaching-pair contact values against eq. 3.6 (Case III, λ = 5, α = 0.7, φ = 0.2).
CHI_SHIFTS = Quoted("χ11/χ_Enskog − 1 and χ22/χ_Enskog − 1 (MD, approaching pairs)", (0.20, -0.15), "Sec. IV B, Fig. 10")

#: Fig. 5 (Case II, λ = 0): density effect up to 20 % at the most inelastic α.
CASE_TWO_DENSITY = Quoted("largest |MD(φ) − theory|/theory of (1−α)²T*, Fig. 5", (0.20,), "Sec. IV A, Case II")

#: Case III: theory against MD, discrepancy not larger than 7 %.
CASE_THREE_DISCREPANCY = Quoted("largest |MD − theory|/theory, Figs. 8–9", (0.07,), "Sec. IV B")


def kurtosis_key(mass_ratio: float, diameter_ratio: float, alpha: float) -> Optional[str]:
    key = f"case_one_m{mass_ratio:g}_s{diameter_ratio:g}_a{alpha:g}"
    return key if key in KURTOSIS_DSMC else None
