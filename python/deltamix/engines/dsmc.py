"""Direct simulation Monte Carlo of the homogeneous Enskog equation of a Δ-model mixture.

The engine is ``deltamix._core.Dsmc`` (Rust, crates/core/src/dsmc.rs); this module sets it up
from a :class:`~deltamix.system.System`, drives it, and returns a
:class:`~deltamix.engines.results.SimulationResult` whose averages and error bars come from
:mod:`deltamix.engines.statistics`.

**What is simulated.** ``N`` particles (``N_i = round(x_i N)`` of species ``i``) of a spatially
homogeneous gas of number density ``n``. A particle of species ``i`` collides with those of
species ``j`` at the Enskog rate ``n_j χ_ij σ_ij^{d−1} ∫dŝ (ŝ·g)Θ(ŝ·g) = n_j χ_ij σ_ij^{d−1} B_1 |g|``
(``B_1 = 2`` for disks, ``π`` for spheres), with ``ŝ`` drawn from the density ``∝ (ŝ·ĝ)Θ(ŝ·ĝ)``
and the Δ-model rule of DESIGN §1 (``deltamix_core::collision``, shared with MD). The scheme is
exact: every pair's candidate rate is a true upper bound of ``|g|`` (the sum of per-species
caps and of the few fast particles' excess speeds), thinned by ``|g|``/bound — no estimated
``g_max``, no time step. ``χ_ij`` are the system's contact values (1 when φ = 0).

**Units.** Velocities and temperatures are in the system's units (Δ_ij as given, ``T_i =
m_i⟨v²⟩_i/d``); time is physical time in the system's unit of length over velocity, with
``n = φ/Σ_i x_i v_d σ_i^d`` the system's number density, and ``n = 1`` in the Boltzmann limit
φ = 0 — the time unit of :func:`deltamix.theory.transient`, whose ``dT_i/dt = −ν ζ*_i T_i``,
``ν = n σ̄^{d−1} v_th``, uses the same ``n``.

**Defaults.** Initial velocities are Maxwellians at the partial temperatures given, with the
common centre-of-mass velocity removed (total momentum zero); by default the theory's steady
partial temperatures (:func:`deltamix.theory.steady_state`, so the transient is short), or, for
a mixture without a steady state, one common temperature ``T = m̄Δ²/2`` (``T* = 1``), or
``T = 1`` when every Δ_ij is zero. Samples are taken every half mean free time of the initial
state (two samples per collision per particle), the speed histograms from half the collisions
on. ``collisions_per_particle`` C means ``round(C N / 2)`` collisions in all (each collision
involves two particles).

**Reproducibility.** A seed gives the same run, bit for bit, on every machine (single thread,
one Xoshiro256++ stream, only correctly rounded arithmetic).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from scipy import special

from .. import __version__, theory
from .._core import Dsmc as _Engine
from ..system import System
from .progress import CollisionProgress
from .results import SimulationResult, TimeSeries

__all__ = [
    "run",
    "VelocityDistribution",
    "velocity_distribution",
    "default_initial_temperatures",
    "mean_collision_frequency",
]

#: Speed histograms: bins of c = |v|/v_th,i on [0, HISTOGRAM_MAX_SPEED).
HISTOGRAM_BINS = 120
HISTOGRAM_MAX_SPEED = 6.0


def default_initial_temperatures(system: System) -> np.ndarray:
    """The default initial ``T_i`` (system units), shape (s,): the theory's steady state if
    the mixture has one, else ``m̄Δ²/2`` for every species (``T* = 1``), or 1 when Δ = 0."""
    unit = 0.5 * system.mean_mass * system.delta_scale**2
    if unit > 0 and theory.why_no_steady_state(system) is None:
        try:
            return np.asarray(theory.steady_state(system).temperatures, dtype=float) * unit
        except theory.NoSteadyStateError:
            pass
    return np.full(system.species, unit if unit > 0 else 1.0)


def mean_collision_frequency(system: System, partial_temperatures: Sequence[float]) -> float:
    """Collisions per particle per unit time of Maxwellians at ``T_i`` (system units):
    ``Σ_i x_i Σ_j n_j χ_ij σ_ij^{d−1} B_1 ⟨|g_ij|⟩`` with
    ``⟨|g_ij|⟩ = √(2(T_i/m_i + T_j/m_j)) Γ((d+1)/2)/Γ(d/2)`` and ``n = 1`` when φ = 0."""
    d = system.dim
    temperatures = np.asarray(partial_temperatures, dtype=float)
    density = system.number_density if system.phi > 0 else 1.0
    b_1 = math.pi ** ((d - 1) / 2) / math.gamma((d + 1) / 2)
    spread = temperatures / system.masses
    mean_speed = np.sqrt(2.0 * (spread[:, None] + spread[None, :])) * math.gamma((d + 1) / 2) / math.gamma(d / 2)
    per_pair = density * system.fractions[None, :] * system.chi * system.sigma ** (d - 1) * b_1 * mean_speed
    return float(system.fractions @ per_pair.sum(axis=1))


def _check_count(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float, np.floating)) or value != int(value):
        raise ValueError(f"{name}: must be an integer >= {minimum}, got {value!r}")
    if int(value) < minimum:
        raise ValueError(f"{name}: must be an integer >= {minimum}, got {int(value)}")
    return int(value)


def _check_positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float, np.floating)) \
            or not math.isfinite(float(value)) or float(value) <= 0:
        raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
    return float(value)


def run(
    system: System,
    particles: int,
    collisions_per_particle: float,
    seed: int = 0,
    sample_interval: Optional[float] = None,
    initial_temperatures: Optional[Sequence[float]] = None,
    progress: bool = False,
    *,
    histogram_from: float = 0.5,
) -> SimulationResult:
    """Runs a DSMC simulation and returns its :class:`~deltamix.engines.results.SimulationResult`.

    Parameters
    ----------
    system : System
    particles : int
        ``N ≥ 2``; every species must get at least one particle (``round(x_i N) ≥ 1``).
    collisions_per_particle : float
        ``C > 0``: the run does ``round(C N/2)`` collisions.
    seed : int
        ``0 ≤ seed < 2⁶⁴``.
    sample_interval : float, optional
        Time between samples (system time unit); default: half the mean free time of the
        initial state, ``1/(2 ω₀)`` with ω₀ = :func:`mean_collision_frequency`.
    initial_temperatures : sequence of s floats, optional
        Initial ``T_i > 0`` (system units); default :func:`default_initial_temperatures`.
    progress : bool
        Draw a progress bar on stderr.
    histogram_from : float
        The speed histograms accumulate the samples taken after this fraction of the
        collisions (``0 ≤ histogram_from ≤ 1``).

    Returns
    -------
    SimulationResult
        ``series``: T_i, κ_i and cumulative collisions per pair at each sample time;
        ``averages()``: steady-state T*, γ_i, T_1/T_2, κ_i with error bars;
        ``extra["speed_histograms"]``: the speed histograms (see :func:`velocity_distribution`),
        ``extra["candidates"]``, ``extra["collision_density"]`` (the n the rates use).
        Ctrl-C stops the run cleanly: the result then holds what was done and has
        ``interrupted = True``.

    Raises
    ------
    ValueError
        For bad input, naming the parameter and its allowed range.
    RuntimeError
        When the collision rate vanishes before the run is done (an undriven gas that
        cooled until its velocities underflowed).
    """
    if not isinstance(system, System):
        raise ValueError(f"system: must be a deltamix.System, got {type(system).__name__}")
    particles = _check_count("particles", particles, 2)
    collisions_per_particle = _check_positive("collisions_per_particle", collisions_per_particle)
    seed = _check_count("seed", seed, 0)
    if seed >= 2**64:
        raise ValueError(f"seed: must be < 2**64, got {seed}")
    if initial_temperatures is None:
        temperatures = default_initial_temperatures(system)
    else:
        temperatures = np.asarray(initial_temperatures, dtype=float)
        if temperatures.shape != (system.species,) or not np.all(np.isfinite(temperatures)) or np.any(temperatures <= 0):
            raise ValueError(f"initial_temperatures: must be {system.species} finite numbers > 0, got {initial_temperatures!r}")
    if sample_interval is None:
        sample_interval = 0.5 / mean_collision_frequency(system, temperatures)
    sample_interval = _check_positive("sample_interval", sample_interval)
    if not (isinstance(histogram_from, (int, float)) and 0.0 <= histogram_from <= 1.0):
        raise ValueError(f"histogram_from: must be in [0, 1], got {histogram_from!r}")

    total = max(1, int(round(collisions_per_particle * particles / 2)))
    core = system.core_arguments()
    engine = _Engine(
        core["dim"], core["masses"], core["diameters"], core["fractions"], core["phi"], core["alpha"],
        core["delta"], core["chi"], particles, seed, [float(t) for t in temperatures], sample_interval,
        HISTOGRAM_BINS, HISTOGRAM_MAX_SPEED, int(math.ceil(histogram_from * total)),
    )

    started = time.perf_counter()
    interrupted = False
    stop = "collisions"
    chunks = []
    bar = CollisionProgress("dsmc", sys.stderr, enabled=True) if progress else None
    step = max(total // 200, 1) if bar else total
    try:
        while engine.collisions < total:
            stop, interrupted = engine.advance(min(total, engine.collisions + step))
            chunks.append(engine.take_samples())
            if bar:
                bar(engine.collisions, total)
            if stop != "collisions":
                break
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar:
            bar(engine.collisions, total, force=True)
            bar.close()
    wall_seconds = time.perf_counter() - started
    if stop == "stalled":
        raise RuntimeError(
            f"the collision rate vanished after {engine.collisions} of {total} collisions "
            "(the gas cooled until its velocities underflowed; an undriven mixture has no steady state)"
        )
    if stop == "oversampled":
        raise RuntimeError(
            f"the time per collision grew without bound after {engine.collisions} of {total} collisions: "
            f"sampling every {sample_interval:g} time units took over 100 samples per collision per particle "
            "(the gas cools with no steady state); give a longer sample_interval, or drive the gas (delta > 0)"
        )

    chunks.append(engine.take_samples())
    series = TimeSeries(
        time=np.concatenate([c[0] for c in chunks]),
        partial_temperatures=np.concatenate([c[1] for c in chunks]),
        kurtosis=np.concatenate([c[2] for c in chunks]),
        collisions=np.concatenate([c[3] for c in chunks]).astype(np.int64),
    )
    edges, counts, overflow, histogram_samples = engine.speed_histograms()
    parameters = {
        "particles": particles,
        "collisions_per_particle": collisions_per_particle,
        "sample_interval": sample_interval,
        "initial_temperatures": [float(t) for t in temperatures],
        "histogram_from": histogram_from,
    }
    extra = {
        "time": engine.time,
        "candidates": int(engine.candidates),
        "collision_density": engine.density,
        "species_counts": [int(c) for c in engine.species_counts],
        "speed_histograms": {
            "edges": edges.tolist(),
            "counts": counts.tolist(),
            "overflow": overflow.tolist(),
            "samples": int(histogram_samples),
        },
    }
    return SimulationResult(
        system=system, method="dsmc", parameters=parameters, seed=seed, version=__version__, series=series,
        collisions=int(engine.collisions), wall_seconds=wall_seconds, interrupted=interrupted, extra=extra,
    )


@dataclass
class VelocityDistribution:
    """The speed distribution of one species, in ``c = |v|/v_th,i``, ``v_th,i = √(2T_i/m_i)``
    (each sample scaled by its own ``T_i``), accumulated over ``samples`` samples.

    ``edges`` (bins+1,), ``counts`` (bins,), ``overflow`` (speeds ≥ the last edge).
    ``density`` is the bin average of the scaled distribution ``φ_i(c)``, normalised as
    ``∫ d^d c φ_i = 1``, so that a Maxwellian is ``π^{−d/2} e^{−c²}``; ``maxwellian`` is the
    bin average of that Maxwellian, exactly (``maxwellian_counts`` the counts it predicts), for
    the tails on a log scale. Counting errors are not given: successive samples share particles.
    """

    species: int
    dim: int
    edges: np.ndarray
    counts: np.ndarray
    overflow: int
    samples: int
    particles: int

    @property
    def centers(self) -> np.ndarray:
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    @property
    def shell_volumes(self) -> np.ndarray:
        """``V_d (c_{k+1}^d − c_k^d)``, V_d the volume of the unit ball."""
        unit_ball = math.pi ** (self.dim / 2) / math.gamma(self.dim / 2 + 1)
        return unit_ball * np.diff(self.edges**self.dim)

    @property
    def density(self) -> np.ndarray:
        return self.counts / (self.samples * self.particles * self.shell_volumes)

    @property
    def maxwellian_probabilities(self) -> np.ndarray:
        """Probability of each bin for a Maxwellian: ``P(d/2, c_{k+1}²) − P(d/2, c_k²)``."""
        return np.diff(special.gammainc(self.dim / 2, self.edges**2))

    @property
    def maxwellian(self) -> np.ndarray:
        return self.maxwellian_probabilities / self.shell_volumes

    @property
    def maxwellian_counts(self) -> np.ndarray:
        return self.maxwellian_probabilities * self.samples * self.particles


def velocity_distribution(result: SimulationResult, species: int) -> VelocityDistribution:
    """The speed distribution of ``species`` (0-based) from a DSMC result (also one read back
    with ``SimulationResult.from_dict``)."""
    histograms = result.extra.get("speed_histograms")
    if histograms is None:
        raise ValueError("result: has no speed histograms (not a DSMC result, or they were stored separately)")
    if not 0 <= species < result.system.species:
        raise ValueError(f"species: must be in 0..{result.system.species - 1}, got {species}")
    return VelocityDistribution(
        species=species,
        dim=result.system.dim,
        edges=np.asarray(histograms["edges"], dtype=float),
        counts=np.asarray(histograms["counts"][species], dtype=float),
        overflow=int(histograms["overflow"][species]),
        samples=int(histograms["samples"]),
        particles=int(result.extra["species_counts"][species]),
    )
