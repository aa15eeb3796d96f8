"""The simulation engines and what they return.

* :mod:`~deltamix.engines.dsmc` — direct simulation Monte Carlo of the homogeneous Enskog
  equation (``deltamix.dsmc``);
* :mod:`~deltamix.engines.md` — event-driven molecular dynamics of hard disks and spheres
  (``deltamix.md``);
* :mod:`~deltamix.engines.results` — :class:`SimulationResult` and :class:`TimeSeries`, shared
  by both;
* :mod:`~deltamix.engines.statistics` — steady-state detection and averages with error bars;
* :mod:`~deltamix.engines.shear` — what a sheared run measures (pressure tensor, η, a*);
* :mod:`~deltamix.engines.progress` — the collision-count progress bar.

The engine modules are imported on first use (``from deltamix.engines import dsmc``).
"""

from .results import SimulationResult, TimeSeries

__all__ = ["SimulationResult", "TimeSeries"]
