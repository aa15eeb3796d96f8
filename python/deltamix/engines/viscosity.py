"""The shear viscosity of MD's unsheared homogeneous state by Einstein–Helfand
(docs/md.md § Shear viscosity): the correlator's ``Σ ΔG²`` of the Helfand moments turned into
``η(τ)`` and its plateau ``η_EH``.

The Rust core (``deltamix_core::md::viscosity``) integrates the Helfand moments
``G_ab(t) = V ∫ P_ab dt`` of the traceless pressure tensor exactly (kinetic sums between events,
the impulsive collisional part ``r_12,a Δp_1,b`` at each collision) and correlates them on a
multiple-tau correlator, keeping cumulative snapshots. Per lag ``τ`` and channel ``c``

    η_c(τ) = ⟨[G_c(t+τ) − G_c(t)]²⟩ / (2 V T τ),

``T = Σ x_i T_i`` the mixture temperature over the same window; the channels are combined with
the weights of the whole traceless tensor (2D: ``xy``, ``(xx−yy)/2`` weighted 1, 1; 3D: ``xy, xz,
yz`` 2 each and the three half-differences 4/3 each, over 10).

**The slope, not the ratio.** ``η(τ) = ∫₀^τ (1 − s/τ) C(s) ds / (VT)`` (``C`` the stress
autocorrelation) approaches ``η`` only as ``η(1 − τ_η/τ)``: with the stress relaxation time
``τ_η ≈ 1.25`` mean free times of a dilute gas, still 12 % low at ten mean free times. The slope
``d⟨ΔG²⟩/dτ / (2VT) = ∫₀^τ C(s) ds / (VT)`` converges as fast as ``C`` decays, so ``η_EH`` is
the least-squares slope of the combined ``⟨ΔG²⟩`` over the lags in ``[τ*, FIT_SPAN·τ*]``,
``τ*`` the first lag of at least ``PLATEAU_MEAN_FREE_TIMES`` mean free times (an exponential
``C`` with ``τ_η = 1.25`` mean free times leaves ``e^{-6}`` beyond it).

**Window and errors.** Only pairs of samples whose later end lies in the steady window count:
the snapshot at or after the window's start is subtracted. The Helfand moment is one collective
quantity per channel, so the error comes from time: the window is cut at the snapshots into
``HELFAND_BLOCKS`` (fewer if the blocks would be shorter than ``BLOCK_LAGS`` times the longest fitted lag; fewer than
``MIN_BLOCKS``: no error) blocks of about equal length, the slope is fitted in each, and the
error is their scatter over ``sqrt(blocks)``. Blocks many ``τ*`` long are independent up to
their edges (the increments are correlated over the stress relaxation time only).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

import numpy as np

from .._files import atomic_open

__all__ = ["HelfandMeasurement", "PLATEAU_MEAN_FREE_TIMES", "FIT_SPAN", "HELFAND_BLOCKS", "MIN_BLOCKS", "BLOCK_LAGS",
           "channel_weights", "check_viscosity_request"]

#: The slope of ⟨ΔG²⟩ is fitted from the first lag of at least this many mean free times ...
PLATEAU_MEAN_FREE_TIMES = 8.0
#: ... up to this many times that lag.
FIT_SPAN = 2.0
#: Time blocks for the error at most.
HELFAND_BLOCKS = 16
#: Fewest blocks that give an error.
MIN_BLOCKS = 4
#: A block is at least this many of the longest fitted lag long.
BLOCK_LAGS = 4.0


def channel_weights(dim: int) -> np.ndarray:
    """The weights of the core's channels in the estimate from the whole traceless tensor,
    normalised to 1 (module docstring)."""
    if dim == 2:
        return np.array([0.5, 0.5])
    return np.array([2.0, 2.0, 2.0, 4 / 3, 4 / 3, 4 / 3]) / 10.0


def check_viscosity_request(system, helfand, name: str = "helfand") -> None:
    """ValueError (naming the option ``name``) before the run when ``helfand`` (a path, or True) is
    asked for the homogeneous cooling state (every Δ_ij = 0, some α_ij < 1): its stresses relax at
    a drifting T, so no viscosity of a stationary state exists to measure."""
    if helfand not in (None, False) and system.delta_scale == 0 and bool((system.alpha < 1).any()):
        raise ValueError(f"{name}: the homogeneous cooling state (every Δ_ij = 0) has no stationary state whose "
                         "viscosity Einstein-Helfand could measure (T drifts); give some Δ_ij > 0, or leave the option out")


def _aligned(lag_samples: np.ndarray, origins: np.ndarray, msd: np.ndarray, onto: np.ndarray):
    """Origins and sums of a snapshot on the lags ``onto`` (lags it does not have yet: 0)."""
    index = {int(l): k for k, l in enumerate(lag_samples)}
    o = np.zeros(len(onto))
    m = np.zeros((len(onto), msd.shape[1] if msd.ndim == 2 else 0))
    for k, l in enumerate(onto):
        j = index.get(int(l))
        if j is not None:
            o[k] = origins[j]
            m[k] = msd[j]
    return o, m


@dataclass(frozen=True)
class HelfandMeasurement:
    """The Helfand MSD over the steady window: ``lag_time`` (L,), ``origins`` (L,), ``msd``
    (L, channels) ``⟨ΔG²⟩``; ``eta_channels`` (L, channels) and ``eta_of_lag`` (L,) the ratio
    ``⟨ΔG²⟩/(2VTτ)`` per channel and combined; ``msd_combined`` (L,) the combined ``⟨ΔG²⟩`` and
    ``msd_blocks`` (L, B) the same per time block; ``volume``, ``temperature``,
    ``mean_free_time``, ``window_time``."""

    dim: int
    lag_time: np.ndarray
    origins: np.ndarray
    msd: np.ndarray
    eta_channels: np.ndarray
    eta_of_lag: np.ndarray
    msd_combined: np.ndarray
    msd_blocks: np.ndarray
    volume: float
    temperature: float
    mean_free_time: float
    window_time: float

    @classmethod
    def from_core(cls, raw: dict, *, from_sample: int, volume: float, temperature: float,
                  mean_free_time: float) -> "HelfandMeasurement":
        """From the binding's ``viscosity()`` dict; ``from_sample``: the steady window's first
        series sample (pairs ending before the first snapshot at or after it are dropped)."""
        dim = int(raw["dim"])
        channels = 2 if dim == 2 else 6
        lags = np.asarray(raw["lag_samples"], dtype=np.int64)
        started = int(raw["started_at_sample"])
        # (correlator samples, origins, msd, series samples then), the measurement's start first.
        states = [(0, np.zeros(len(lags)), np.zeros((len(lags), channels)), started)]
        for snap in raw["snapshots"]:
            o, m = _aligned(np.asarray(snap["lag_samples"]), np.asarray(snap["origins"], dtype=float),
                            np.asarray(snap["msd"], dtype=float).reshape(-1, channels), lags)
            states.append((int(snap["samples"]), o, m, started + int(snap["engine_samples"])))
        final = (int(raw["engine_samples"]) // int(raw["every"]), np.asarray(raw["origins"], dtype=float),
                 np.asarray(raw["msd"], dtype=float).reshape(len(lags), channels))
        # The base: the measurement's start, or (when the steady window starts later) the first
        # snapshot at or after the window's start.
        base = 0
        if from_sample > started:
            later = [k for k in range(1, len(states)) if states[k][3] >= from_sample]
            base = later[0] if later else len(states)
        chain = [states[k][:3] for k in range(base, len(states))]
        if not chain or chain[-1][0] != final[0]:
            chain.append(final)
        interval = float(raw["interval"])
        lag_time = lags * interval
        weights = channel_weights(dim)
        with np.errstate(invalid="ignore", divide="ignore"):
            scale = 2.0 * volume * temperature * np.where(lag_time > 0, lag_time, np.nan)

        def between(a, b):
            origins = b[1] - a[1]
            with np.errstate(invalid="ignore", divide="ignore"):
                msd = (b[2] - a[2]) / np.where(origins > 0, origins, np.nan)[:, None]
            return origins, msd, msd @ weights

        if len(chain) < 2:
            nan = np.full(len(lags), np.nan)
            return cls(dim, lag_time, np.zeros(len(lags)), np.full((len(lags), channels), np.nan),
                       np.full((len(lags), channels), np.nan), nan, nan, np.zeros((len(lags), 0)), volume, temperature,
                       mean_free_time, 0.0)
        first, last = chain[0], chain[-1]
        window_time = (last[0] - first[0]) * interval
        origins, msd, combined = between(first, last)
        with np.errstate(invalid="ignore"):
            eta_channels, eta_of_lag = msd / scale[:, None], combined / scale
        # Time blocks cut at the states, about equal in correlator samples, each long enough.
        blocks = HELFAND_BLOCKS
        k = _plateau_index(lag_time, origins, mean_free_time)
        if k is not None:
            blocks = min(blocks, int(window_time // (BLOCK_LAGS * FIT_SPAN * lag_time[k])))
        msd_blocks = np.zeros((len(lags), 0))
        if blocks >= MIN_BLOCKS:
            samples = np.array([state[0] for state in chain])
            cuts = sorted({int(np.argmin(np.abs(samples - t))) for t in np.linspace(first[0], last[0], blocks + 1)})
            if len(cuts) - 1 >= MIN_BLOCKS:
                msd_blocks = np.stack([between(chain[a], chain[b])[2] for a, b in zip(cuts[:-1], cuts[1:])], axis=1)
        return cls(dim, lag_time, origins, msd, eta_channels, eta_of_lag, combined, msd_blocks, volume, temperature,
                   mean_free_time, window_time)

    def fit_window(self) -> Optional[np.ndarray]:
        """The lags of the slope as a boolean mask; None when the window is too short (it must
        hold ``BLOCK_LAGS`` times the longest of them, and there must be 3 of them)."""
        k = _plateau_index(self.lag_time, self.origins, self.mean_free_time)
        if k is None:
            return None
        longest = FIT_SPAN * self.lag_time[k]
        mask = (self.lag_time >= self.lag_time[k]) & (self.lag_time <= longest) & (self.origins > 0)
        if self.window_time < BLOCK_LAGS * longest or mask.sum() < 3:
            return None
        return mask

    def _slope(self, msd: np.ndarray, mask: np.ndarray) -> float:
        if not np.all(np.isfinite(msd[mask])):
            return float("nan")
        return float(np.polyfit(self.lag_time[mask], msd[mask], 1)[0] / (2.0 * self.volume * self.temperature))

    def coefficient(self) -> tuple:
        """``(η_EH, error, τ*)`` (τ* the slope's first lag): NaN where the window is too short
        (the error NaN with fewer than :data:`MIN_BLOCKS` blocks)."""
        mask = self.fit_window()
        if mask is None:
            return float("nan"), float("nan"), float("nan")
        eta = self._slope(self.msd_combined, mask)
        blocks = np.array([self._slope(self.msd_blocks[:, b], mask) for b in range(self.msd_blocks.shape[1])])
        blocks = blocks[np.isfinite(blocks)]
        err = float(np.std(blocks, ddof=1) / np.sqrt(len(blocks))) if len(blocks) >= MIN_BLOCKS else float("nan")
        return eta, err, float(self.lag_time[mask][0])

    def table(self):
        """pandas DataFrame: ``lag_time``, ``origins``, ``msd_<channel>`` (⟨ΔG²⟩), ``eta_<channel>``
        and ``eta`` (combined) the ratio ``⟨ΔG²⟩/(2VTτ)``, which approaches η from below as
        ``1 − τ_η/τ`` (η_EH is the slope), ``eta_err`` its error from the time blocks (NaN with
        fewer than MIN_BLOCKS)."""
        import pandas as pd

        names = ["xy", "xx_yy"] if self.dim == 2 else ["xy", "xz", "yz", "xx_yy", "yy_zz", "zz_xx"]
        columns = {"lag_time": self.lag_time, "origins": self.origins}
        columns.update({f"msd_{n}": self.msd[:, c] for c, n in enumerate(names)})
        columns.update({f"eta_{n}": self.eta_channels[:, c] for c, n in enumerate(names)})
        columns["eta"] = self.eta_of_lag
        b = self.msd_blocks.shape[1]
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = self.msd_blocks / (2.0 * self.volume * self.temperature * self.lag_time[:, None])
            columns["eta_err"] = np.std(ratio, axis=1, ddof=1) / np.sqrt(b) if b >= MIN_BLOCKS else np.full(len(self.lag_time), np.nan)
        keep = self.lag_time > 0
        return pd.DataFrame({k: np.asarray(v)[keep] for k, v in columns.items()})

    def write(self, path: Union[str, Path]) -> None:
        """Writes :meth:`table` as CSV, atomically."""
        with atomic_open(Path(path), "w", newline="") as handle:
            self.table().to_csv(handle, index=False, float_format="%.10g")


def _plateau_index(lag_time, origins, mean_free_time) -> Optional[int]:
    """The first lag of at least PLATEAU_MEAN_FREE_TIMES mean free times that has origins."""
    if not (mean_free_time > 0 and np.isfinite(mean_free_time)):
        return None
    for k, t in enumerate(lag_time):
        if t >= PLATEAU_MEAN_FREE_TIMES * mean_free_time and origins[k] > 0:
            return k
    return None


class HelfandViscosity:
    """What ``md.Simulation`` gains for the Einstein–Helfand measurement (mixed in; it needs the
    simulation's ``_engine``, ``system``, ``box_length``, ``particles``)."""

    def enable_viscosity(self, *, every: Optional[int] = None, points: Optional[int] = None,
                         factor: Optional[int] = None) -> None:
        """Switches the Einstein–Helfand measurement on from now (module docstring): the Helfand
        moments fed to a multiple-tau correlator every ``every`` engine samples (``points`` values
        per level, decimation ``factor``; defaults in the core). ValueError naming the field for
        bad values, and for a simulation with no stationary state (the homogeneous cooling state)."""
        for name, value, low in (("every", every, 1), ("points", points, 2), ("factor", factor, 2)):
            if value is not None and (isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low):
                raise ValueError(f"{name}: must be an integer >= {low}, got {value!r}")
        check_viscosity_request(self.system, True, "viscosity")
        if self.config().get("sample_every_collisions") is not None:
            raise ValueError("viscosity: the correlator needs samples at a fixed time interval; this simulation samples "
                             "every sample_every_collisions collisions")
        self._engine.enable_viscosity(every=every, points=points, factor=factor)

    def helfand(self, result) -> Optional[HelfandMeasurement]:
        """The measurement over ``result``'s steady window (None when it is off or the run has no
        steady state)."""
        raw = self._engine.viscosity()
        if raw is None or result.no_steady_state is not None or result.homogeneous_cooling:
            return None
        series = result.series
        start = int(result.start)
        if len(series) - start < 2:
            return None
        total = series.partial_temperatures[start + 1:] @ self.system.fractions
        dt = np.diff(series.time[start:])
        temperature = float(np.sum(total * dt) / np.sum(dt))
        collisions = float(np.sum(series.collisions[-1]) - np.sum(series.collisions[start]))
        duration = float(series.time[-1] - series.time[start])
        mean_free_time = self.particles * duration / (2.0 * collisions) if collisions > 0 else float("nan")
        return HelfandMeasurement.from_core(raw, from_sample=start, volume=self.box_length ** self.dim,
                                            temperature=temperature, mean_free_time=mean_free_time)

    def viscosity_results(self, result) -> dict:
        """The JSON keys (empty when the measurement is off): ``eta_helfand``, ``eta_helfand_err``
        (time blocks), ``eta_helfand_star`` (η/η⁰, theory.viscosity.reference_viscosity at the
        window's T) and ``helfand`` (plateau lag, mean free time, T, blocks); None where the
        window is too short."""
        if self._engine.viscosity() is None:
            return {}
        from ..theory.viscosity import reference_viscosity

        measurement = self.helfand(result)
        if measurement is None:
            return {"eta_helfand": None, "eta_helfand_err": None, "eta_helfand_star": None, "eta_helfand_star_err": None}
        eta, err, lag = measurement.coefficient()
        reference = reference_viscosity(self.system, measurement.temperature)

        def shown(x):
            return float(x) if np.isfinite(x) else None

        return {
            "eta_helfand": shown(eta), "eta_helfand_err": shown(err), "eta_helfand_star": shown(eta / reference),
            "eta_helfand_star_err": shown(err / reference),
            "helfand": {"plateau_lag": shown(lag), "mean_free_time": shown(measurement.mean_free_time),
                        "temperature": shown(measurement.temperature), "blocks": int(measurement.msd_blocks.shape[1]),
                        "window_time": shown(measurement.window_time)},
        }
