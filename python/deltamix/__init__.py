"""deltamix: kinetic theory and simulation of granular mixtures under the Δ-model.

Reduced units: masses, lengths and velocities are those of the system description (the unit
of velocity is that in which Δ_ij is given); temperatures are reported as T* = T/(m̄Δ²/2).
See DESIGN.md §1 for every convention.
"""

from ._core import __version__ as _core_version
from .system import System, SystemError

__version__ = "0.1.0"

if _core_version != __version__:  # pragma: no cover - a stale build is a user error worth naming
    raise ImportError(
        f"deltamix {__version__} found a compiled core of version {_core_version}; reinstall with 'pip install .'"
    )

__all__ = ["System", "SystemError", "__version__"]
