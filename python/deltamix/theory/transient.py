"""The time-dependent homogeneous relaxation of the partial temperatures, ``dT_i/dt = −ζ_i T_i``
with ``ζ_i = ν ζ*_i`` in the Maxwellian approximation (eq. 3.3), so that theory transients can
be laid over simulated ones. Time is in the system's unit (length/velocity), with the collision
frequency ``ν = n σ̄^{d−1} v_th`` and ``n = 1`` in the Boltzmann limit φ = 0."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from ..system import System
from .maxwellian import cooling_rates_at

__all__ = ["Transient", "transient", "collision_frequency", "rates_of_change"]


@dataclass
class Transient:
    """Theory transient: ``time`` (n,) in the system's time unit and ``partial_temperatures``
    T_i(t) (n, s) in the system's units of m v² (same as the initial temperatures given)."""

    time: np.ndarray
    partial_temperatures: np.ndarray
    system: System

    @property
    def temperature(self) -> np.ndarray:
        return self.partial_temperatures @ self.system.fractions

    @property
    def T_star(self) -> Optional[np.ndarray]:
        scale = self.system.delta_scale
        return None if scale == 0 else self.temperature / (0.5 * self.system.mean_mass * scale**2)


def collision_frequency(system: System, temperature: float) -> float:
    """``ν = n σ̄^{d−1} v_th``, ``v_th = sqrt(2T/m̄)``; ``n = 1`` in the Boltzmann limit φ = 0."""
    density = system.number_density if system.phi > 0 else 1.0
    return density * system.mean_diameter ** (system.dim - 1) * math.sqrt(2.0 * temperature / system.mean_mass)


def rates_of_change(system: System, partial_temperatures: Sequence[float]) -> np.ndarray:
    """``dT_i/dt = −ζ_i T_i`` with ``ζ_i = ν ζ*_i`` (Maxwellians at the T_i), shape (s,)."""
    temperatures = np.asarray(partial_temperatures, dtype=float)
    total = float(np.sum(system.fractions * temperatures))
    v_th = math.sqrt(2.0 * total / system.mean_mass)
    rates = cooling_rates_at(system, temperatures / total, system.delta / v_th)
    return -collision_frequency(system, total) * rates * temperatures


def transient(system: System, initial_temperatures: Sequence[float], times: Sequence[float]) -> Transient:
    """Integrates the homogeneous relaxation ``dT_i/dt = −ζ_i T_i`` (Maxwellian approximation).

    ``initial_temperatures``: T_i(0) (s,), in the system's units (``m v²``, the unit in which
    Δ_ij is a velocity). ``times``: increasing output times (n,) from 0, in the system's time
    unit (length/velocity) with the collision frequency ``ν = n σ̄^{d−1} v_th`` (``n = 1`` when φ = 0).
    """
    temperatures = np.asarray(initial_temperatures, dtype=float)
    if temperatures.shape != (system.species,) or np.any(temperatures <= 0):
        raise ValueError(f"initial_temperatures: must be {system.species} positive values")
    times = np.asarray(times, dtype=float)
    from scipy import integrate  # the one solver here; `import deltamix.theory` stays light

    def rhs(_, log_t):
        current = np.exp(log_t)
        return rates_of_change(system, current) / current

    solution = integrate.solve_ivp(
        rhs, (0.0, float(times[-1])), np.log(temperatures), t_eval=times, method="LSODA", rtol=1e-10, atol=1e-12
    )
    if not solution.success:
        raise RuntimeError(f"transient integration failed: {solution.message}")
    return Transient(times, np.exp(solution.y.T), system)
