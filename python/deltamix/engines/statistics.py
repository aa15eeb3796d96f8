"""Statistics of simulation time series: where the transient ends, and error bars that account
for time correlation. One implementation, used by DSMC and MD alike.

The steady-state average of a series ``A_t`` sampled at equal intervals is the plain mean over
``t ≥ t0``; its standard error is ``sqrt(g · var(A) / N)`` with ``g = 1 + 2 Σ_k ρ_k`` the
statistical inefficiency (the integrated autocorrelation time in units of the sampling
interval). ``t0`` is chosen automatically as the start that maximises the number of effectively
independent samples ``(N − t0)/g(t0)`` (Chodera, J. Chem. Theory Comput. 12, 1799 (2016)).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

__all__ = [
    "statistical_inefficiency",
    "detect_steady_state",
    "steady_state_average",
    "SteadyStateEstimate",
]


def statistical_inefficiency(series: np.ndarray, *, minimum_samples: int = 3) -> float:
    """``g = 1 + 2 Σ_{k≥1} (1 − k/N) ρ_k``, summed until the autocorrelation ``ρ_k`` first drops
    to zero or below (the initial positive sequence); ``g ≥ 1``.

    ``series`` is 1-D, equally spaced. Returns 1.0 for constant or very short series.
    """
    values = np.asarray(series, dtype=float)
    n = values.size
    if n < minimum_samples:
        return 1.0
    fluctuation = values - values.mean()
    variance = float(np.dot(fluctuation, fluctuation)) / n
    if variance <= 0.0:
        return 1.0
    # Autocorrelation by FFT, O(N log N).
    size = 1 << int(np.ceil(np.log2(2 * n)))
    spectrum = np.fft.rfft(fluctuation, size)
    autocovariance = np.fft.irfft(spectrum * np.conj(spectrum), size)[:n] / np.arange(n, 0, -1)
    rho = autocovariance[1:] / variance
    lags = np.arange(1, n)
    nonpositive = np.nonzero(rho <= 0.0)[0]
    stop = nonpositive[0] if nonpositive.size else n - 1
    g = 1.0 + 2.0 * float(np.sum((1.0 - lags[:stop] / n) * rho[:stop]))
    return max(g, 1.0)


def detect_steady_state(series: np.ndarray, *, candidates: int = 60) -> int:
    """Index ``t0`` where the transient ends: the start maximising ``(N − t0)/g(t0)``.

    Only the first half of the series is searched, so at least half of it is always averaged.
    """
    values = np.asarray(series, dtype=float)
    n = values.size
    if n < 8:
        return 0
    starts = np.unique(np.linspace(0, n // 2, min(candidates, n // 2 + 1)).astype(int))
    best_start, best_effective = 0, -1.0
    for start in starts:
        effective = (n - start) / statistical_inefficiency(values[start:])
        if effective > best_effective:
            best_start, best_effective = int(start), effective
    return best_start


@dataclass(frozen=True)
class SteadyStateEstimate:
    """A steady-state average.

    ``mean`` and ``error`` (one standard error, time correlation included) of the samples
    ``series[start:]``; ``inefficiency`` is g, ``effective_samples`` = (N − start)/g.
    """

    mean: float
    error: float
    start: int
    inefficiency: float
    effective_samples: float


def steady_state_average(series: np.ndarray, start: Optional[int] = None) -> SteadyStateEstimate:
    """Mean and correlated standard error of ``series[start:]``; ``start`` is detected when not given."""
    values = np.asarray(series, dtype=float)
    if values.size == 0:
        return SteadyStateEstimate(float("nan"), float("nan"), 0, float("nan"), 0.0)
    if start is None:
        start = detect_steady_state(values)
    tail = values[start:]
    g = statistical_inefficiency(tail)
    n = tail.size
    error = float(np.sqrt(g * tail.var(ddof=1) / n)) if n > 1 else float("nan")
    return SteadyStateEstimate(float(tail.mean()), error, int(start), g, n / g)
