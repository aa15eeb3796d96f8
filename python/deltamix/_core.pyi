"""Type stubs of the compiled core (crates/py). Reduced units as in deltamix.system."""

from typing import Tuple

import numpy as np
import numpy.typing as npt

__version__: str

def collide(
    mass_1: float,
    mass_2: float,
    alpha: float,
    delta: float,
    v1: npt.NDArray[np.float64],
    v2: npt.NDArray[np.float64],
    s_hat: npt.NDArray[np.float64],
    restitute: bool = False,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Δ-model rule (eqs. 1.1–1.2) on n pairs: arrays of shape (n, d), d = 2 or 3; `s_hat` unit
    vectors from particle 1 to particle 2. Returns the post-collisional (v1', v2'), or with
    `restitute=True` the pre-collisional velocities of eqs. 1.6–1.7."""
