"""The steady uniform shear flow of the dilute Δ-model mixture at the Grad level
(:func:`uniform_shear_flow`, docs/transport.md §10): T(a), the partial temperatures, the pressure
tensor, η(a) = −P_xy/a and the normal-stress differences at a shear rate ``a`` (u_x = a y).

In the frame moving with the flow the gas is homogeneous; the second moments of the Boltzmann
equation are exact,

    a (δ_αx P_i,yβ + δ_βx P_i,yα) = Λ_i,αβ        (steady state),

and the collisional moments Λ_i are taken with a Grad distribution per species,
``f_i = n_i φ_M,i [1 + m_i Π_i:VV/(2 n_i T_i²)]`` (Π_i = P_i − n_i T_i I), linear in Π:
``Λ_i = −n_i T_i ζ_i I − Σ_j ν_ij Π_j`` with ζ_i the Maxwellian cooling rates (eq. 3.3) and ν_ij
from the viscosity's collision integrals (:mod:`~deltamix.theory._viscosity_pairs`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..system import System
from . import _viscosity_pairs, maxwellian
from .diffusion import _angular_constant
from .state import NoSteadyStateError
from .transient import collision_frequency, rates_of_change

__all__ = ["UniformShearFlow", "uniform_shear_flow", "relaxation_matrix", "RESIDUAL_TOLERANCE"]

#: The largest energy-balance residual, the magnitude of (2aΠ_i,xy + d n_i T_i ζ_i)/(n_i T_i ν), of a solution.
RESIDUAL_TOLERANCE = 1e-10


def relaxation_matrix(system: System, temperatures) -> np.ndarray:
    """ν_ij (s, s; 1/time): the traceless collisional moment of species i is −Σ_j ν_ij Π_j for
    Grad distributions at ``temperatures`` (dilute, n = 1 at φ = 0; docs/transport.md §10.1)."""
    d = system.dim
    temperatures = np.asarray(temperatures, dtype=float)
    density = system.number_density if system.phi > 0 else 1.0
    masses = system.masses
    n = density * system.fractions
    p = temperatures / masses
    w = p[:, None] + p[None, :]
    mu_ji = masses[None, :] / (masses[:, None] + masses[None, :])
    l_self, l_cross = _viscosity_pairs.collision_integrals(float(d), p[:, None] / w, mu_ji * (1.0 + system.alpha),
                                                           2.0 * mu_ji * system.delta / np.sqrt(w))
    n_d = (d - 1) * (d + 2) / 2.0
    pair = system.chi * system.sigma ** (d - 1) * masses[:, None] / n_d * _angular_constant(d) * w**2.5
    grad = masses / (2.0 * temperatures**2)  # m_j/(2 T_j²)
    matrix = -(n[:, None] * pair * l_cross) * grad[None, :]
    matrix[np.diag_indices_from(matrix)] -= np.sum(n[None, :] * pair * l_self, axis=1) * grad
    return matrix


@dataclass(frozen=True)
class UniformShearFlow:
    """The steady uniform shear flow at shear rate ``shear_rate`` (1/time), Grad level, dilute.

    ``temperature`` T(a) = Σ x_i T_i and ``temperatures`` the T_i(a); ``pressure_tensor`` (d, d) the
    mixture's P (x the flow, y the gradient direction; mass/(length^{d−2} time²)... the system's
    units of n T); ``partial_pressure_tensors`` (s, d, d); ``eta`` = −P_xy/a; ``normal_stress_1`` =
    (P_xx − P_yy)/p and ``normal_stress_2`` = (P_yy − P_zz)/p (d = 3; 0 in 2D), p = nT;
    ``a_star`` = a/ν(T(a)) with ν = :func:`~deltamix.theory.transient.collision_frequency`;
    ``steady_temperature`` the unsheared steady T (a = 0)."""

    system: System
    shear_rate: float
    a_star: float
    temperature: float
    temperatures: np.ndarray
    steady_temperature: float
    pressure_tensor: np.ndarray
    partial_pressure_tensors: np.ndarray
    eta: float
    normal_stress_1: float
    normal_stress_2: float

    def to_dict(self) -> dict:
        return {
            "shear_rate": float(self.shear_rate),
            "a_star": float(self.a_star),
            "T_shear": float(self.temperature),
            "temperatures_shear": [float(t) for t in self.temperatures],
            "T_ratio_shear": float(self.temperature / self.steady_temperature),
            "pressure_tensor": [[float(v) for v in row] for row in self.pressure_tensor],
            "eta_shear": float(self.eta),
            "normal_stress_1": float(self.normal_stress_1),
            "normal_stress_2": float(self.normal_stress_2),
            "shear_level": "grad",
        }


def _stresses(system: System, temperatures: np.ndarray, shear_rate: float):
    """Π_yy and Π_xy (s,) of the Grad solution at given T_i, and the energy balance residual."""
    density = system.number_density if system.phi > 0 else 1.0
    n = density * system.fractions
    pressure = n * temperatures
    heating = -n * rates_of_change(system, temperatures)  # n_i T_i ζ_i
    nu = relaxation_matrix(system, temperatures)
    pi_yy = -np.linalg.solve(nu, heating)
    pi_xy = -shear_rate * np.linalg.solve(nu, pressure + pi_yy)
    # in units of the collision frequency, so that one tolerance fits every temperature
    frequency = collision_frequency(system, float(np.sum(system.fractions * temperatures)))
    residual = (2.0 * shear_rate * pi_xy + system.dim * heating) / (pressure * frequency)
    return pi_yy, pi_xy, residual


def uniform_shear_flow(system: System, shear_rate: float, steps: int = 24) -> UniformShearFlow:
    """The steady uniform shear flow at ``shear_rate`` a > 0 of a dilute (φ = 0) Δ-model mixture,
    Grad level (docs/transport.md §10): the T_i solve the energy balances
    ``2 a Π_i,xy = −d n_i T_i ζ_i`` with ``ν Π_yy = −nTζ``, ``ν Π_xy = −a (nT + Π_yy)``, followed
    by continuation from the unsheared steady state in ``steps`` steps of a. Raises ValueError for
    a bad ``shear_rate`` or φ > 0 (the Enskog USF is not implemented) and
    :class:`NoSteadyStateError` when the mixture has no unsheared steady state (then a sheared
    one is either absent or, for Δ = 0, exists only at one a* fixed by α) or the solution is lost."""
    if not (isinstance(shear_rate, (int, float)) and math.isfinite(shear_rate) and shear_rate > 0):
        raise ValueError(f"shear_rate: must be a positive finite number, got {shear_rate!r}")
    if system.phi > 0:
        raise ValueError("phi: the uniform-shear-flow rheology is implemented for the dilute gas only (phi = 0)")
    from scipy import optimize  # as in transient: `import deltamix.theory` stays light

    state = maxwellian.steady_state(system)  # NoSteadyStateError for Δ = 0 or every α = 1
    steady = state.T_star * system.mean_mass * system.delta_scale**2 / 2.0
    log_t = np.log(state.gamma * steady)
    for rate in shear_rate * (np.arange(1, steps + 1) / steps) ** 2:
        # the solver's trial steps may overflow exp and the moments: a lost solution is refused below
        with np.errstate(over="ignore", invalid="ignore", divide="ignore", under="ignore"):
            solution = optimize.root(lambda x: _stresses(system, np.exp(x), rate)[2], log_t, method="hybr", tol=1e-14)
        if not np.all(np.isfinite(solution.x)) or not np.all(np.isfinite(solution.fun)) \
                or np.max(np.abs(solution.fun)) > RESIDUAL_TOLERANCE:
            raise NoSteadyStateError(f"shear_rate: the Grad uniform shear flow was lost at a = {rate:g} "
                                     f"({solution.message})")
        log_t = solution.x
    temperatures = np.exp(log_t)
    pi_yy, pi_xy, _ = _stresses(system, temperatures, shear_rate)
    d = system.dim
    density = system.number_density if system.phi > 0 else 1.0
    n = density * system.fractions
    partial = np.zeros((system.species, d, d))
    for axis in range(d):
        partial[:, axis, axis] = n * temperatures + pi_yy
    partial[:, 0, 0] = n * temperatures - (d - 1) * pi_yy
    partial[:, 0, 1] = partial[:, 1, 0] = pi_xy
    total = partial.sum(axis=0)
    temperature = float(np.sum(system.fractions * temperatures))
    pressure = density * temperature
    for array in (temperatures, total, partial):
        array.setflags(write=False)
    return UniformShearFlow(system, float(shear_rate), float(shear_rate / collision_frequency(system, temperature)),
                            temperature, temperatures, float(steady), total, partial, float(-total[0, 1] / shear_rate),
                            float((total[0, 0] - total[1, 1]) / pressure),
                            float((total[1, 1] - total[2, 2]) / pressure) if d == 3 else 0.0)
