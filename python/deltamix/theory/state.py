"""The result of the steady-state theories: :class:`SteadyState`, and the error raised when a
mixture has none. Shared by the Maxwellian and the Sonine approximations; imports no solver."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..system import System

__all__ = ["NoSteadyStateError", "SteadyState", "APPROXIMATIONS"]

#: ``"maxwellian"``: eq. 3.3, the paper's theory. ``"sonine"``: the first Sonine approximation,
#: which also predicts the kurtoses; ``"sonine2"``: the second Sonine approximation (a2 and a3)
#: (:mod:`deltamix.theory.sonine`, docs/sonine.md).
APPROXIMATIONS = ("maxwellian", "sonine", "sonine2")


class NoSteadyStateError(ValueError):
    """The mixture has no homogeneous steady state (it cools or heats forever), or none was found."""



@dataclass
class SteadyState:
    """A homogeneous steady state of the Enskog theory.

    ``T_star`` = T/(m̄Δ²/2); ``gamma`` γ_i = T_i/T (Σ x_i γ_i = 1); ``temperatures`` T_i/(m̄Δ²/2)
    = γ_i T*; ``T_ratio`` T_1/T_2 (s = 2, else None); ``temperature_ratios`` T_i/T_j (s, s);
    ``chi`` the χ_ij used; ``residual`` ``max_i |ζ*_i|`` at the solution; ``kurtosis`` the predicted
    κ_i (Sonine approximations only, else None); ``a3`` the third Sonine coefficients a3_i
    (second Sonine approximation only, else None).
    """

    system: System
    T_star: float
    gamma: np.ndarray
    residual: float
    converged: bool
    approximation: str = "maxwellian"
    kurtosis: Optional[np.ndarray] = None
    extra: dict = field(default_factory=dict)
    a3: Optional[np.ndarray] = None

    @property
    def temperatures(self) -> np.ndarray:
        return self.gamma * self.T_star

    @property
    def temperature_ratios(self) -> np.ndarray:
        return self.gamma[:, None] / self.gamma[None, :]

    @property
    def T_ratio(self) -> Optional[float]:
        return float(self.gamma[0] / self.gamma[1]) if self.system.species == 2 else None

    @property
    def scaled_temperature(self) -> Optional[float]:
        """``(1−α)² T*`` when α is common to all pairs (the paper's figures), else None."""
        alpha = self.system.alpha
        if np.all(alpha == alpha.flat[0]):
            return float((1.0 - alpha.flat[0]) ** 2 * self.T_star)
        return None

    def to_dict(self) -> dict:
        data = {
            "method": "theory",
            "approximation": self.approximation,
            "T_star": float(self.T_star),
            "scaled_T": self.scaled_temperature,
            "gamma": [float(g) for g in self.gamma],
            "T_ratio": self.T_ratio,
            "temperatures": [float(t) for t in self.temperatures],
            "chi": [[float(c) for c in row] for row in self.system.chi],
            "converged": bool(self.converged),
            "residual": float(self.residual),
            "system": self.system.to_dict(),
        }
        if self.kurtosis is not None:
            data["kurtosis"] = [float(k) for k in self.kurtosis]
        if self.a3 is not None:
            data["a3"] = [float(a) for a in self.a3]
        data.update(self.extra)
        return data
