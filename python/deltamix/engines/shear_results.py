"""What a sheared run reports (the contract of issue 21): the pressure tensor, its kinetic and
collisional parts, the shear viscosity ``η = −P_xy/a``, the normal-stress differences and the
reduced shear rate ``a* = a/ν``, from the engine's per-window pressure tensors.

Units: ``pressure_tensor*`` in units of ``n T`` (``n = N/V``, ``T = Σ x_i T_i`` the run's
steady temperature of the peculiar velocities), ``eta`` in the system's units, ``eta_star`` in
units of :func:`~deltamix.theory.viscosity.reference_viscosity` at the run's n and T. Means and
standard errors over the windows of the steady part (``series[start:]``), time correlation
included (:func:`~deltamix.engines.statistics.steady_state_average`).
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from ..system import System
from ..theory.transient import collision_frequency
from ..theory.viscosity import reference_viscosity
from .statistics import steady_state_average

#: Every key a sheared run adds to its JSON (besides ``shear_rate``), all None without a state.
SHEAR_KEYS = ("a_star", "pressure_tensor", "pressure_tensor_err", "pressure_tensor_kinetic", "pressure_tensor_collisional",
              "eta", "eta_err", "eta_star", "normal_stress_1", "normal_stress_2")


def _tensor_average(windows: np.ndarray, start: int) -> tuple:
    """Component-wise means and errors of ``windows[start:]`` (n, d, d)."""
    d = windows.shape[1]
    mean, error = np.empty((d, d)), np.empty((d, d))
    for a in range(d):
        for b in range(d):
            estimate = steady_state_average(windows[:, a, b], start)
            mean[a, b], error[a, b] = estimate.mean, estimate.error
    return mean, error


def shear_fields(system: System, shear_rate: float, stress: dict, partial_temperatures: np.ndarray, start: int,
                 number_density: float, state_exists: bool) -> dict:
    """The JSON fields of a sheared run: ``stress`` the engine's windows (``kinetic``,
    ``collisional`` (n, d, d), system units), ``partial_temperatures`` the windows' T_i (n, s),
    averaged from window ``start``. Without a steady state (``state_exists`` false: e.g. an
    elastic gas under shear, which heats for ever) every field but ``shear_rate`` is None."""
    fields: dict = {"shear_rate": float(shear_rate)}
    kinetic, collisional = np.asarray(stress["kinetic"]), np.asarray(stress["collisional"])
    if not state_exists or len(kinetic) - start < 2:
        fields.update({key: None for key in SHEAR_KEYS})
        return fields
    d = system.dim
    temperature = steady_state_average(partial_temperatures @ system.fractions, start).mean
    scale = number_density * temperature
    total, total_err = _tensor_average(kinetic + collisional, start)
    kinetic_mean, _ = _tensor_average(kinetic, start)
    collisional_mean, _ = _tensor_average(collisional, start)
    pressure = float(np.trace(total)) / d
    eta_windows = -(kinetic + collisional)[:, 0, 1] / shear_rate
    eta = steady_state_average(eta_windows, start)
    normal_1 = steady_state_average((kinetic + collisional)[:, 0, 0] - (kinetic + collisional)[:, 1, 1], start).mean
    normal_2 = (steady_state_average((kinetic + collisional)[:, 1, 1] - (kinetic + collisional)[:, 2, 2], start).mean
                if d == 3 else 0.0)
    fields.update({
        "a_star": float(shear_rate / collision_frequency(system, temperature)),
        "pressure_tensor": (total / scale).tolist(),
        "pressure_tensor_err": (total_err / scale).tolist(),
        "pressure_tensor_kinetic": (kinetic_mean / scale).tolist(),
        "pressure_tensor_collisional": (collisional_mean / scale).tolist(),
        "eta": eta.mean, "eta_err": eta.error,
        "eta_star": float(eta.mean / reference_viscosity(system, temperature)),
        "normal_stress_1": float(normal_1 / pressure), "normal_stress_2": float(normal_2 / pressure),
    })
    return fields


def shear_rate_checked(shear_rate: Optional[float]) -> float:
    """``shear_rate`` as a float, refused in one line unless finite and >= 0 (0: unsheared)."""
    try:
        value = float(shear_rate if shear_rate is not None else 0.0)
    except (TypeError, ValueError):
        raise ValueError(f"shear_rate: must be a finite number >= 0 (0: unsheared), got {shear_rate!r}") from None
    if isinstance(shear_rate, bool) or not (np.isfinite(value) and value >= 0):
        raise ValueError(f"shear_rate: must be a finite number >= 0 (0: unsheared), got {shear_rate!r}")
    return value
