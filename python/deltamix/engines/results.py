"""The result of a simulation: what was run, the time series it measured, and the steady-state
averages with their error bars. One class for DSMC and MD.

Reduced units: time in the unit of the run's system (lengths/velocities as given); the
temperatures in ``T_star`` are ``T/(m̄Δ²/2)`` (eq. 3.9), and ``temperatures`` are ``T_i/(m̄Δ²/2)``.
"""

from __future__ import annotations

import copy
import json
import math
import platform
from dataclasses import dataclass, field
from typing import Any, Dict, Optional

import numpy as np

from ..system import System
from . import shear as _shear
from .statistics import (SteadyStateEstimate, TemperatureTrend, detect_steady_state, haff_fit,
                         steady_state_average, temperature_trend)

#: Relative spread (max − min over mean) of T(t) within which a run conserves its temperature
#: (elastic, Δ = 0: only rounding moves it, ~10⁻¹³; any inelastic or driven run moves it by far
#: more), so that the transient is sought in the partial temperatures instead.
CONSERVED_TEMPERATURE_SPREAD = 1e-9

__all__ = ["SimulationResult", "TimeSeries"]

#: Series that are running totals, not samples of a state: never averaged.
_CUMULATIVE_SERIES = frozenset({_shear.COLLISIONAL_ENERGY_SERIES})


@dataclass
class TimeSeries:
    """Samples taken at a fixed time interval.

    ``time`` shape (n,); ``partial_temperatures`` ``T_i`` shape (n, s) in the system's units of
    ``m v²``; ``kurtosis`` ``κ_i`` shape (n, s); ``collisions`` cumulative collision counts per
    species pair, shape (n, s, s) (upper triangle used, i ≤ j); ``extra`` any further series
    (e.g. MD's ``compressibility_factor``), each of shape (n, ...).
    """

    time: np.ndarray
    partial_temperatures: np.ndarray
    kurtosis: np.ndarray
    collisions: np.ndarray
    extra: Dict[str, np.ndarray] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.time)

    def to_dict(self) -> dict:
        data = {
            "time": self.time.tolist(),
            "partial_temperatures": self.partial_temperatures.tolist(),
            "kurtosis": self.kurtosis.tolist(),
            "collisions": self.collisions.tolist(),
        }
        data.update({key: np.asarray(value).tolist() for key, value in self.extra.items()})
        return data

    @classmethod
    def from_dict(cls, data: dict) -> "TimeSeries":
        known = {"time", "partial_temperatures", "kurtosis", "collisions"}
        return cls(
            time=np.asarray(data["time"], dtype=float),
            partial_temperatures=np.asarray(data["partial_temperatures"], dtype=float),
            kurtosis=np.asarray(data["kurtosis"], dtype=float),
            collisions=np.asarray(data["collisions"], dtype=np.int64),
            extra={k: np.asarray(v) for k, v in data.items() if k not in known},
        )


def _estimate_dict(estimate: SteadyStateEstimate) -> dict:
    return {"mean": estimate.mean, "error": estimate.error}


@dataclass
class SimulationResult:
    """A finished (or interrupted) simulation.

    Attributes: ``system``, ``method`` ("dsmc" or "md"), ``parameters`` (particles, collisions
    per particle, sampling interval, ...), ``seed``, ``version`` (of deltamix), ``series``
    (:class:`TimeSeries`), ``collisions`` (total done), ``wall_seconds``, ``interrupted`` and
    ``extra`` (method-specific scalars such as MD's ``chi_measured``).

    Steady-state averages are taken over ``series[start:]`` with ``start`` detected on the
    total temperature (on the partial temperatures where the total is conserved: elastic,
    Δ = 0; see :mod:`deltamix.engines.statistics`) unless given; every average carries a
    standard error that accounts for time correlation. They are read-only attributes, as for
    the theory's :class:`~deltamix.theory.SteadyState`: ``T_star``, ``T_star_err``, ``gamma``,
    ``gamma_err``, ``kurtosis``, ``kurtosis_err``, ``temperatures`` (T_i/(m̄Δ²/2)),
    ``temperatures_err``, ``T_ratio``, ``T_ratio_err`` (per-species values as read-only numpy
    arrays; None where undefined: T* without any Δ_ij, T_1/T_2 unless s = 2), and the average of
    every scalar extra series by its name (MD: ``compressibility_factor``, ...). ``averages()``
    gives them all as one dict of plain numbers and lists, the keys of :meth:`to_json`.

    A run reports only a state that exists. ``status`` ("steady", "heating" or "cooling") is
    judged from the trend of T(t) (:func:`~deltamix.engines.statistics.temperature_trend`):
    a gas that heats, or cools while driven (some Δ_ij > 0), has no averages (every one None;
    ``no_steady_state`` says why, and the command line exits 1). Without any Δ_ij (and with
    some α_ij < 1) the gas is in the homogeneous cooling state, a valid answer of any length:
    ``status`` is "homogeneous_cooling", T* is None and ``haff`` holds the fit of Haff's law
    ``T = T0/(1 + t/t0)²`` and the cooling rate per collision ζ* with errors
    (:func:`~deltamix.engines.statistics.haff_fit`); γ_i, T_1/T_2 and κ_i, steady in that state,
    are averaged as usual, from a start detected on γ_1 (T itself never settles).
    """

    system: System
    method: str
    parameters: Dict[str, Any]
    seed: int
    version: str
    series: TimeSeries
    collisions: int
    wall_seconds: float
    interrupted: bool = False
    extra: Dict[str, Any] = field(default_factory=dict)
    start: Optional[int] = None

    def __post_init__(self):
        if self.start is None:
            if not len(self.series):
                self.start = 0
            elif self.homogeneous_cooling:  # T never settles; the ratios γ_i do
                self.start = detect_steady_state(self.series.partial_temperatures[:, 0] / self.total_temperature_series())
            else:
                self.start = self._transient_end()

    # -- the state: steady, heating, or cooling ---------------------------------------------

    @property
    def trend(self) -> TemperatureTrend:
        """The trend of T(t) over the second half of the run (see :mod:`.statistics`)."""
        key = (id(self.series), len(self.series))
        cached = self.__dict__.get("_cached_trend")
        if cached is None or cached[0] != key:
            cached = (key, temperature_trend(self.series.time, self.total_temperature_series(),
                                              driven=self.system.delta_scale > 0 or self.shear_rate is not None))
            self.__dict__["_cached_trend"] = cached
        return cached[1]

    @property
    def status(self) -> str:
        """The state of the run: "homogeneous_cooling" for a mixture without any Δ_ij and with
        some α_ij < 1 (it has no other state: it cools for ever), "heating" for an elastic gas under
        shear (it heats for ever), else "steady", "heating" or "cooling", the trend of T(t)
        (:attr:`trend`)."""
        if self.homogeneous_cooling:
            return "homogeneous_cooling"
        if self.shear_rate is not None and np.all(self.system.alpha == 1.0):
            return "heating"  # the shear's viscous heating is never dissipated (:attr:`no_steady_state`)
        return self.trend.status

    @property
    def homogeneous_cooling(self) -> bool:
        """True for a mixture without any Δ_ij and with some α_ij < 1: the homogeneous cooling
        state, reported by :attr:`haff` (Haff's law and the cooling rate) instead of T*."""
        return self.system.delta_scale == 0.0 and bool(np.any(self.system.alpha < 1.0)) and self.shear_rate is None

    @property
    def shear_rate(self) -> Optional[float]:
        """The shear rate ``a`` of a sheared run (uniform shear flow, :mod:`.shear`), else None.
        A sheared gas is driven by its viscous heating: it has a steady state even without Δ."""
        return _shear.sheared(self.extra)

    @property
    def no_steady_state(self) -> Optional[str]:
        """Why the run reports no state (a gas heating, or cooling while driven), or None."""
        trend = self.trend
        if self.shear_rate is not None and np.all(self.system.alpha == 1.0):
            return (f"the temperature grows without bound: every α_ij is 1, so the viscous heating of the shear "
                    f"(a = {self.shear_rate:g}) is never dissipated, and no steady state exists (T changed "
                    f"×{trend.change:.3g} over the second half of the run)")
        if self.homogeneous_cooling or trend.status == "steady":
            return None
        where = (f"T changed ×{trend.change:.3g} between t = {trend.window[0]:.4g} and {trend.window[1]:.4g} "
                 f"(d ln T/dt = {trend.slope:.3g} ± {trend.error:.2g})")
        if trend.status == "heating" and np.all(self.system.alpha == 1.0):
            return (f"the temperature grows without bound: {where}; every α_ij is 1, so the energy injected by Δ is "
                    "never dissipated, and no steady state exists")
        if trend.status == "heating":  # some α_ij < 1 dissipates what Δ injects: the theory has a steady state
            return (f"the temperature is still rising: {where}; the run has not reached its steady state: run longer, "
                    "with more particles, or start nearer it")
        return (f"the temperature is still falling with some Δ_ij > 0: {where}; the run has not reached its steady "
                "state: run longer, or start nearer it")

    @property
    def haff(self) -> Optional[dict]:
        """Haff's law fitted to a homogeneous cooling run (``T0``, ``t0``, ``zeta_per_collision``,
        each with ``_err``, and ``samples``), else None."""
        if not self.homogeneous_cooling:
            return None
        collisions = self.series.collisions
        upper = np.triu(np.ones(collisions.shape[1:], dtype=bool))
        per_particle = 2.0 * collisions[:, upper].sum(axis=1) / float(self.parameters["particles"])
        return haff_fit(self.series.time, self.total_temperature_series(), per_particle)

    # -- series derived from the partial temperatures ---------------------------------------

    def _transient_end(self) -> int:
        """Where the transient ends: detected on ``T(t)``; but where ``T(t)`` is conserved (an
        elastic, undriven gas: constant to the rounding of its sums, whose pattern says nothing
        of the state), on the partial ``T_i(t)``, the latest of their starts."""
        total = self.total_temperature_series()
        if np.ptp(total) <= CONSERVED_TEMPERATURE_SPREAD * abs(float(np.mean(total))):
            partial = self.series.partial_temperatures
            return max(detect_steady_state(partial[:, i]) for i in range(partial.shape[1]))
        return detect_steady_state(total)

    def total_temperature_series(self) -> np.ndarray:
        """``T(t) = Σ x_i T_i(t)``."""
        return self.series.partial_temperatures @ self.system.fractions

    def _average(self, values: np.ndarray) -> SteadyStateEstimate:
        return steady_state_average(values, self.start)

    @property
    def temperature_unit(self) -> Optional[float]:
        """``m̄Δ²/2``, or None when every Δ_ij is zero (then there is no T*)."""
        scale = self.system.delta_scale
        return 0.5 * self.system.mean_mass * scale**2 if scale > 0 else None

    @property
    def averaged_from_time(self) -> float:
        """Time at which the averaged part of the run starts (the detected end of the transient)."""
        return float(self.series.time[self.start]) if len(self.series) else float("nan")

    def averages(self) -> dict:
        """Steady-state averages and errors of T*, γ_i, T_1/T_2, κ_i and the extra series."""
        return copy.deepcopy(self._averages())

    def _averages(self) -> dict:
        """The averages, computed once per ``start`` and series."""
        key = (self.start, id(self.series), len(self.series))
        cached = self.__dict__.get("_cached_averages")
        if cached is None or cached[0] != key:
            cached = (key, self._compute_averages())
            self.__dict__["_cached_averages"] = cached
        return cached[1]

    def _average_attribute(self, name: str):
        value = self._averages()[name]
        if isinstance(value, list):
            array = np.array(value, dtype=float)
            array.setflags(write=False)
            return array
        return value

    T_star = property(lambda self: self._average_attribute("T_star"), doc="T/(m̄Δ²/2) averaged (None if every Δ_ij = 0).")
    T_star_err = property(lambda self: self._average_attribute("T_star_err"), doc="Standard error of T_star.")
    gamma = property(lambda self: self._average_attribute("gamma"), doc="γ_i = T_i/T averaged, (s,).")
    gamma_err = property(lambda self: self._average_attribute("gamma_err"), doc="Standard errors of gamma, (s,).")
    kurtosis = property(lambda self: self._average_attribute("kurtosis"), doc="κ_i averaged, (s,).")
    kurtosis_err = property(lambda self: self._average_attribute("kurtosis_err"), doc="Standard errors of kurtosis, (s,).")
    temperatures = property(lambda self: self._average_attribute("temperatures"),
                            doc="T_i/(m̄Δ²/2) averaged, (s,) (None if every Δ_ij = 0).")
    temperatures_err = property(lambda self: self._average_attribute("temperatures_err"),
                                doc="Standard errors of temperatures, (s,).")
    T_ratio = property(lambda self: self._average_attribute("T_ratio"), doc="T_1/T_2 averaged (s = 2, else None).")
    T_ratio_err = property(lambda self: self._average_attribute("T_ratio_err"), doc="Standard error of T_ratio.")

    def __getattr__(self, name: str):
        # The averages of the extra series (e.g. MD's compressibility_factor) by name; only
        # called when ordinary lookup fails, and never for private names (copy, pickle).
        series = self.__dict__.get("series")
        if name.startswith("_") or series is None:
            raise AttributeError(name)
        base = name[:-4] if name.endswith("_err") else name
        values = series.extra.get(base)
        if values is None or np.asarray(values).ndim != 1:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        return self._average_attribute(name)

    def _compute_averages(self) -> dict:
        T_i = self.series.partial_temperatures
        total = self.total_temperature_series()
        unit = self.temperature_unit
        s = self.system.species
        out: dict = {}
        if self.no_steady_state is not None:  # no state to average: every key, None
            for name in ("T_star", "temperatures", "gamma", "T_ratio", "kurtosis"):
                out[name] = out[f"{name}_err"] = None
            for name, values in self.series.extra.items():
                if np.asarray(values).ndim == 1 and name not in _CUMULATIVE_SERIES:
                    out[name] = out[f"{name}_err"] = None
            if self.shear_rate is not None:
                out.update(_shear.no_shear_fields())
            return out
        if unit is None:
            out["T_star"] = out["T_star_err"] = None
            out["temperatures"] = out["temperatures_err"] = None
        else:
            estimate = self._average(total / unit)
            out["T_star"], out["T_star_err"] = estimate.mean, estimate.error
            per_species = [self._average(T_i[:, i] / unit) for i in range(s)]
            out["temperatures"] = [e.mean for e in per_species]
            out["temperatures_err"] = [e.error for e in per_species]
        gammas = [self._average(T_i[:, i] / total) for i in range(s)]
        out["gamma"] = [e.mean for e in gammas]
        out["gamma_err"] = [e.error for e in gammas]
        if s == 2:
            ratio = self._average(T_i[:, 0] / T_i[:, 1])
            out["T_ratio"], out["T_ratio_err"] = ratio.mean, ratio.error
        else:
            out["T_ratio"] = out["T_ratio_err"] = None
        kurtosis = [self._average(self.series.kurtosis[:, i]) for i in range(s)]
        out["kurtosis"] = [e.mean for e in kurtosis]
        out["kurtosis_err"] = [e.error for e in kurtosis]
        for name, values in self.series.extra.items():
            values = np.asarray(values, dtype=float)
            if values.ndim == 1 and name not in _CUMULATIVE_SERIES:
                estimate = self._average(values)
                out[name], out[f"{name}_err"] = estimate.mean, estimate.error
        if self.shear_rate is not None and _shear.KINETIC_PRESSURE_SERIES in self.series.extra:
            temperature = self._average(total).mean
            # a steady part of fewer than two samples (a run too short to sample) has no stress to report
            enough = len(self.series) - self.start >= 2 and math.isfinite(temperature) and temperature > 0
            out.update(self._shear_averages(temperature) if enough else _shear.no_shear_fields())
        return out

    def _shear_averages(self, temperature: float) -> dict:
        """The sheared run's fields (:func:`.shear.shear_fields`) over the steady part, from the
        series an engine records under the names of :mod:`.shear` (``collision_density`` in
        ``extra``: the n of the pressure tensor's units)."""
        extra = self.series.extra
        return _shear.shear_fields(
            self.system, self.shear_rate, self.series.time, temperature, extra[_shear.KINETIC_PRESSURE_SERIES],
            extra.get(_shear.COLLISIONAL_ENERGY_SERIES), self.start, float(self.extra["collision_density"]),
            int(self.parameters["particles"]), extra.get(_shear.COLLISIONAL_PRESSURE_SERIES))

    def to_dict(self, *, include_series: bool = False) -> dict:
        data = {
            "method": self.method,
            "version": self.version,
            "seed": self.seed,
            "parameters": dict(self.parameters),
            "system": self.system.to_dict(),
            "collisions": int(self.collisions),
            "wall_seconds": float(self.wall_seconds),
            "interrupted": bool(self.interrupted),
            "samples": len(self.series),
            "averaged_from_sample": int(self.start),
            "averaged_from_time": self.averaged_from_time,
            "host": platform.node(),
            "status": self.status,
            "trend": {"dlnT_dt": self.trend.slope, "dlnT_dt_err": self.trend.error, "change": self.trend.change,
                      "window": list(self.trend.window)},
        }
        if self.no_steady_state is not None:
            data["no_steady_state"] = self.no_steady_state
        if self.homogeneous_cooling:
            data["haff"] = self.haff
        data.update(self.averages())
        data.update(self.extra)
        if include_series:
            data["series"] = self.series.to_dict()
        return data

    def to_json(self, *, include_series: bool = False, **kwargs) -> str:
        """One JSON object: the averages of DESIGN §3 (``T_star``, ``gamma``, ``T_ratio``,
        ``kurtosis``, each with ``_err``), provenance, and optionally the whole time series."""
        return json.dumps(_finite_or_null(self.to_dict(include_series=include_series)), **kwargs)

    @classmethod
    def from_dict(cls, data: dict) -> "SimulationResult":
        known = {
            "method", "version", "seed", "parameters", "system", "collisions", "wall_seconds", "interrupted",
            "samples", "averaged_from_sample", "averaged_from_time", "host", "series",
            "status", "trend", "no_steady_state", "haff",
        }
        averages = set(cls._average_keys(data))
        return cls(
            system=System.from_dict(data["system"]),
            method=data["method"],
            parameters=data["parameters"],
            seed=data["seed"],
            version=data["version"],
            series=TimeSeries.from_dict(data["series"]),
            collisions=data["collisions"],
            wall_seconds=data["wall_seconds"],
            interrupted=data.get("interrupted", False),
            extra={k: v for k, v in data.items() if k not in known and k not in averages},
            start=data.get("averaged_from_sample"),
        )

    @staticmethod
    def _average_keys(data: dict):
        base = ["T_star", "temperatures", "gamma", "T_ratio", "kurtosis"]
        series_names = [k for k in data.get("series", {}) if k not in
                        ("time", "partial_temperatures", "kurtosis", "collisions") and k not in _CUMULATIVE_SERIES]
        for name in base + series_names:
            yield name
            yield f"{name}_err"
        if data.get("shear_rate"):
            yield from _shear.SHEAR_FIELDS


def _finite_or_null(value):
    """JSON has no NaN: non-finite numbers become null."""
    if isinstance(value, dict):
        return {k: _finite_or_null(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_null(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value
