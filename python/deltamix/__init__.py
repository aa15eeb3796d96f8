"""deltamix: kinetic theory and simulation of granular mixtures under the Δ-model.

Reduced units: masses, lengths and velocities are those of the system description (the unit
of velocity is that in which Δ_ij is given); temperatures are reported as T* = T/(m̄Δ²/2).
See DESIGN.md §1 for every convention.

The package in layers, each importing only from those before it:

* :mod:`deltamix.system` — :class:`System`, the mixture;
* :mod:`deltamix.theory` — the Enskog theory (Maxwellian, first and second Sonine, transient);
* :mod:`deltamix.engines` — DSMC and MD (``deltamix.dsmc`` and ``deltamix.md`` are
  :mod:`deltamix.engines.dsmc` and :mod:`deltamix.engines.md`), their results and statistics;
* :mod:`deltamix.sweeps` — run specifications, the results store, executors;
* :mod:`deltamix.paper` — the seed paper's cases, figures, quoted numbers and report;
* :mod:`deltamix.cli` — the ``deltamix`` command (nothing imports it).

``theory``, ``dsmc`` and ``md`` are attributes of the package, loaded on first use, so that
``import deltamix`` stays light.
"""

import importlib

from ._core import __version__ as _core_version
from .system import System, SystemError

__version__ = "0.1.0"

if _core_version != __version__:  # pragma: no cover - a stale build is a user error worth naming
    raise ImportError(
        f"deltamix {__version__} found a compiled core of version {_core_version}; reinstall with 'pip install .'"
    )

__all__ = ["System", "SystemError", "__version__", "theory", "dsmc", "md"]

#: The lazy attributes of the package and the modules they are.
_LAZY = {"theory": "deltamix.theory", "dsmc": "deltamix.engines.dsmc", "md": "deltamix.engines.md"}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = importlib.import_module(module)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
