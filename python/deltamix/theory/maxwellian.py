"""Enskog theory of the homogeneous states of a Δ-model mixture (Brito, Soto & Garzó, Sec. III).

Reduced units. Velocities are scaled by ``v_th = sqrt(2T/m̄)``: ``Δ*_ij = Δ_ij / v_th``; the
steady temperature is reported as ``T* = T/(m̄Δ²/2)`` (eq. 3.9) with ``Δ = sqrt(Σ_{i≤j} Δ_ij²)``
(eq. 3.8), so that ``Δ*_ij = (Δ_ij/Δ)/sqrt(T*)``. Cooling rates are dimensionless,
``ζ*_i = ζ_i/ν`` with ``ν = n σ̄^{d−1} v_th``; in the transient, time is in the unit of the
system (length/velocity), with ``n`` the system's number density, and ``n = 1`` in the
Boltzmann limit φ = 0 (where the density only sets the time scale).

Maxwellian approximation (eq. 3.3), for any ``s`` and ``d``::

    ζ*_i = Σ_j x_j χ_ij (σ_ij/σ̄)^{d−1} μ_ji {
             A (1+α_ij) θ_i^{-1/2} (1+θ_ij)^{1/2} [1 − ½ μ_ji (1+α_ij)(1+θ_ij)]
           − B Δ*_ij [2 μ_ji Δ*_ij θ_i^{1/2} (1+θ_ij)^{1/2}/√π − 1 + μ_ji (1+α_ij)(1+θ_ij)] }

with ``A = 4π^{(d−1)/2}/(dΓ(d/2))``, ``B = 4π^{d/2}/(dΓ(d/2))``, ``θ_i = m_i/(m̄γ_i)`` and
``θ_ij = θ_i/θ_j``. The steady state solves ``ζ*_i = 0`` for all i with ``Σ x_i γ_i = 1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence

import numpy as np

from ..system import System, contact_values
from .state import NoSteadyStateError, SteadyState

__all__ = [
    "cooling_rates",
    "cooling_rates_at",
    "steady_state",
    "steady_states",
    "why_no_steady_state",
    "RESIDUAL_TOLERANCE",
]

#: Largest |ζ*_i| accepted as a steady state.
RESIDUAL_TOLERANCE = 1e-10


def _angular_constants(dim: int):
    gamma_half_d = math.gamma(dim / 2.0)
    return (
        4.0 * math.pi ** ((dim - 1) / 2.0) / (dim * gamma_half_d),
        4.0 * math.pi ** (dim / 2.0) / (dim * gamma_half_d),
    )


@dataclass
class _Batch:
    """Parameters of N mixtures with the same ``s`` and ``d``, stacked on a leading axis."""

    dim: int
    masses: np.ndarray  # (N, s)
    fractions: np.ndarray  # (N, s)
    mean_mass: np.ndarray  # (N,)
    weight: np.ndarray  # (N, s, s): x_j χ_ij (σ_ij/σ̄)^{d−1}
    mu_ji: np.ndarray  # (N, s, s): m_j/(m_i+m_j)
    alpha: np.ndarray  # (N, s, s)
    delta_unit: np.ndarray  # (N, s, s): Δ_ij/Δ (zero when Δ = 0)

    @classmethod
    def of(cls, systems: Sequence[System]) -> "_Batch":
        dim = systems[0].dim
        masses = np.array([s.masses for s in systems])
        fractions = np.array([s.fractions for s in systems])
        diameters = np.array([s.diameters for s in systems])
        sigma = 0.5 * (diameters[:, :, None] + diameters[:, None, :])
        mean_diameter = diameters.mean(axis=1)[:, None, None]
        chi = contact_values(dim, np.array([s.phi for s in systems]), fractions, diameters)
        for k, system in enumerate(systems):
            if system.chi_model == "user":
                chi[k] = system.chi
        weight = fractions[:, None, :] * chi * (sigma / mean_diameter) ** (dim - 1)
        mu_ji = masses[:, None, :] / (masses[:, :, None] + masses[:, None, :])
        delta = np.array([s.delta for s in systems])
        scale = np.sqrt(np.sum(np.triu(delta) ** 2, axis=(1, 2)))
        delta_unit = np.where(scale[:, None, None] > 0, delta / np.where(scale > 0, scale, 1.0)[:, None, None], 0.0)
        return cls(dim, masses, fractions, masses.mean(axis=1), weight, mu_ji, np.array([s.alpha for s in systems]), delta_unit)

    def coefficients(self, gamma: np.ndarray):
        """``ζ*_i = a_i − b_i t − c_i t²`` with ``t = 1/sqrt(T*)`` (so ``Δ*_ij = t Δ_ij/Δ``); returns a, b, c (N, s)."""
        A, B = _angular_constants(self.dim)
        theta = self.masses / (self.mean_mass[:, None] * gamma)
        theta_ij = theta[:, :, None] / theta[:, None, :]
        one_plus = 1.0 + theta_ij
        root = np.sqrt(one_plus)
        mu, alpha, w = self.mu_ji, self.alpha, self.weight
        kick = mu * (1.0 + alpha)
        a = np.sum(w * A * kick / np.sqrt(theta)[:, :, None] * root * (1.0 - 0.5 * kick * one_plus), axis=2)
        b = np.sum(w * B * mu * self.delta_unit * (kick * one_plus - 1.0), axis=2)
        c = np.sum(w * B * mu * self.delta_unit**2 * (2.0 * mu / math.sqrt(math.pi)) * np.sqrt(theta)[:, :, None] * root, axis=2)
        return a, b, c

    def rates(self, gamma: np.ndarray, t: np.ndarray) -> np.ndarray:
        a, b, c = self.coefficients(gamma)
        return a - b * t[:, None] - c * (t**2)[:, None]

    def temperature_parameter(self, gamma: np.ndarray) -> np.ndarray:
        """The ``t = 1/sqrt(T*)`` at which the total cooling rate ``Σ x_i γ_i ζ*_i`` vanishes."""
        a, b, c = self.coefficients(gamma)
        weights = self.fractions * gamma
        a0, a1, a2 = (np.sum(weights * q, axis=1) for q in (a, b, c))
        discriminant = np.sqrt(np.maximum(a1 * a1 + 4.0 * a0 * a2, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            # The stable root of a0 − a1 t − a2 t² = 0.
            return 2.0 * a0 / (a1 + discriminant)


def _gamma_from_logs(fractions: np.ndarray, logs: np.ndarray) -> np.ndarray:
    """γ_i ∝ exp(y_i) (y_s = 0), normalised to Σ x_i γ_i = 1."""
    full = np.concatenate([logs, np.zeros(logs.shape[:-1] + (1,))], axis=-1)
    full = full - full.max(axis=-1, keepdims=True)
    raw = np.exp(full)
    return raw / np.sum(fractions * raw, axis=-1, keepdims=True)


def cooling_rates_at(system: System, gamma: Sequence[float], delta_star: np.ndarray) -> np.ndarray:
    """``ζ*_i`` (eq. 3.3) for temperature ratios ``gamma`` (s,) and reduced injection velocities
    ``delta_star`` = ``Δ_ij/v_th`` (s, s). Use this form when every Δ_ij is zero."""
    batch = _Batch.of([system])
    gamma = np.asarray(gamma, dtype=float)[None, :]
    delta_star = np.asarray(delta_star, dtype=float)
    A, B = _angular_constants(system.dim)
    theta = batch.masses / (batch.mean_mass[:, None] * gamma)
    theta_ij = theta[:, :, None] / theta[:, None, :]
    one_plus = 1.0 + theta_ij
    mu, alpha, w = batch.mu_ji, batch.alpha, batch.weight
    kick = mu * (1.0 + alpha)
    elastic = A * kick / np.sqrt(theta)[:, :, None] * np.sqrt(one_plus) * (1.0 - 0.5 * kick * one_plus)
    injection = B * mu * delta_star * (
        2.0 * mu * delta_star / math.sqrt(math.pi) * np.sqrt(theta)[:, :, None] * np.sqrt(one_plus) - 1.0 + kick * one_plus
    )
    return np.sum(w * (elastic - injection), axis=2)[0]


def cooling_rates(system: System, gamma: Sequence[float], T_star: float) -> np.ndarray:
    """Dimensionless partial cooling rates ``ζ*_i`` (eq. 3.3), shape (s,), at temperature ratios
    ``gamma`` (``γ_i = T_i/T``) and reduced temperature ``T_star`` (``T/(m̄Δ²/2)``).

    Positive ζ*_i: species i loses energy. Requires some Δ_ij > 0 (else T* is undefined; use
    :func:`cooling_rates_at`).
    """
    if system.delta_scale == 0.0:
        raise ValueError("T_star: undefined when every Δ_ij is 0; use cooling_rates_at(system, gamma, delta_star=0)")
    if not T_star > 0:
        raise ValueError(f"T_star: must be > 0, got {T_star!r}")
    delta_star = system.delta / system.delta_scale / math.sqrt(T_star)
    return cooling_rates_at(system, gamma, delta_star)


def why_no_steady_state(system: System) -> Optional[str]:
    """The reason a mixture can have no homogeneous steady state, or None if it can."""
    if system.delta_scale == 0.0:
        return ("collisions.delta: every Δ_ij is 0, so no energy is injected and the gas cools forever "
                "(homogeneous cooling state); a steady state needs some Δ_ij > 0")
    if np.all(system.alpha == 1.0):
        return ("collisions.alpha: every α_ij is 1 with some Δ_ij > 0, so energy is injected and never "
                "dissipated and the gas heats forever; a steady state needs some α_ij < 1")
    return None


def _check_has_steady_state(system: System) -> None:
    reason = why_no_steady_state(system)
    if reason is not None:
        raise NoSteadyStateError(reason)


def _differences(rates: np.ndarray) -> np.ndarray:
    """``ζ*_k − ζ*_s`` for k < s."""
    return rates[:, :-1] - rates[:, -1:]


def _newton(batch: _Batch, logs: np.ndarray, iterations: int = 60):
    """Damped Newton on y = log(γ_k/γ_s), k < s, all mixtures of the batch at once.

    T* is eliminated exactly (the total cooling rate vanishes), so the equations left are
    ``ζ*_k − ζ*_s = 0``: the rates that drive ``d ln(γ_k/γ_s)/dt``, which rise with ``y_k`` —
    unlike ``ζ*_k`` alone, which need not change sign along a Newton path.
    Returns (logs, residual) with residual = max_i |ζ*_i| per mixture.
    """
    n, free = logs.shape

    def residuals(y):
        gamma = _gamma_from_logs(batch.fractions, y)
        t = batch.temperature_parameter(gamma)
        return batch.rates(gamma, t), t

    rates, _ = residuals(logs)
    norm = np.max(np.abs(rates), axis=1)
    step_size = 1e-7
    for _ in range(iterations):
        active = norm > 0.1 * RESIDUAL_TOLERANCE
        if not np.any(active):
            break
        jacobian = np.empty((n, free, free))
        for k in range(free):
            shifted = logs.copy()
            shifted[:, k] += step_size
            jacobian[:, :, k] = (_differences(residuals(shifted)[0]) - _differences(rates)) / step_size
        try:
            step = np.linalg.solve(jacobian, -_differences(rates)[:, :, None])[:, :, 0]
        except np.linalg.LinAlgError:
            step = np.zeros_like(logs)
            for row in range(n):
                step[row] = np.linalg.lstsq(jacobian[row], -_differences(rates)[row], rcond=None)[0]
        step = np.where(np.isfinite(step), step, 0.0)
        step = np.clip(step, -2.0, 2.0)
        step[~active] = 0.0
        # Backtracking: accept the largest of 1, 1/2, 1/4, ... that lowers the residual.
        scale = np.ones(n)
        accepted = np.zeros(n, dtype=bool)
        new_logs, new_rates, new_norm = logs.copy(), rates.copy(), norm.copy()
        for _ in range(12):
            trial = logs + scale[:, None] * step
            trial_rates, _ = residuals(trial)
            trial_norm = np.max(np.abs(trial_rates), axis=1)
            better = ~accepted & active & np.isfinite(trial_norm) & (trial_norm < norm)
            new_logs[better], new_rates[better], new_norm[better] = trial[better], trial_rates[better], trial_norm[better]
            accepted |= better
            if np.all(accepted | ~active):
                break
            scale = np.where(accepted, scale, 0.5 * scale)
        stalled = active & ~accepted
        logs, rates, norm = new_logs, new_rates, new_norm
        if np.all(stalled | ~active):
            break
    return logs, norm


def _relax(system: System, batch: _Batch) -> np.ndarray:
    """Fallback start: integrate the scaled transient ``d ln γ_i/dτ = ζ* − ζ*_i`` at the
    instantaneous steady T*, which the physical dynamics drives to the steady ratios."""
    free = system.species - 1

    def rhs(_, y):
        gamma = _gamma_from_logs(batch.fractions, y[None, :])
        t = batch.temperature_parameter(gamma)
        rates = batch.rates(gamma, t)[0]
        total = float(np.sum(batch.fractions[0] * gamma[0] * rates))
        derivative = total - rates
        return derivative[:free] - derivative[free]

    from scipy import integrate  # only on this fallback path: keeps `import deltamix.theory` light

    solution = integrate.solve_ivp(rhs, (0.0, 1e4), np.zeros(free), method="LSODA", rtol=1e-9, atol=1e-12)
    return solution.y[:, -1]


def _solve_one_robust(system: System, batch: _Batch):
    """Per-mixture fallback when the batched Newton did not converge."""
    free = system.species - 1

    def residual(y):
        gamma = _gamma_from_logs(batch.fractions, np.atleast_2d(y))
        return _differences(batch.rates(gamma, batch.temperature_parameter(gamma)))[0]

    from scipy import optimize  # only on this fallback path: keeps `import deltamix.theory` light

    if free == 1:
        # ζ*_1 − ζ*_2 rises with the temperature of species 1: bracket and bisect.
        low, high = -1.0, 1.0
        while residual([low])[0] > 0 and low > -80:
            low *= 2
        while residual([high])[0] < 0 and high < 80:
            high *= 2
        try:
            root = optimize.brentq(lambda y: residual([y])[0], low, high, xtol=1e-15, rtol=4e-16, maxiter=500)
            logs = np.array([[root]])
        except ValueError:
            logs = np.zeros((1, 1))
    else:
        start = _relax(system, batch)
        solution = optimize.root(residual, start, method="hybr", options={"xtol": 1e-14})
        logs = np.atleast_2d(solution.x)
    return _newton(batch, logs, iterations=20)


def _result(system: System, batch: _Batch, logs: np.ndarray, norm: float) -> SteadyState:
    gamma = _gamma_from_logs(batch.fractions, logs)
    t = batch.temperature_parameter(gamma)[0]
    converged = bool(np.isfinite(norm) and norm < RESIDUAL_TOLERANCE and t > 0)
    return SteadyState(system, float(1.0 / t**2), gamma[0], float(norm), converged)


def steady_state(system: System) -> SteadyState:
    """The homogeneous steady state of eq. 3.3: ``ζ*_i = 0`` for every species. Raises
    :class:`NoSteadyStateError` when every Δ_ij is 0 (cooling forever), when every α_ij is 1
    (heating forever), or if no solution with max |ζ*_i| < 1e-10 is found."""
    return steady_states([system])[0]


def steady_states(systems: Sequence[System]) -> List[SteadyState]:
    """Maxwellian steady states of many mixtures, solved together: mixtures with the same ``s``
    and ``d`` share one vectorised Newton iteration. Same errors as :func:`steady_state`; the
    order of the input is kept."""
    systems = list(systems)
    for system in systems:
        _check_has_steady_state(system)
    results: List[Optional[SteadyState]] = [None] * len(systems)
    groups: dict = {}
    for index, system in enumerate(systems):
        groups.setdefault((system.species, system.dim), []).append(index)
    for (species, _), indices in groups.items():
        members = [systems[i] for i in indices]
        batch = _Batch.of(members)
        if species == 1:
            for k, system in enumerate(members):
                sub = _Batch.of([system])
                gamma = np.ones((1, 1))
                t = sub.temperature_parameter(gamma)
                norm = float(np.max(np.abs(sub.rates(gamma, t))))
                results[indices[k]] = SteadyState(system, float(1.0 / t[0] ** 2), gamma[0], norm, norm < RESIDUAL_TOLERANCE)
            continue
        logs, norm = _newton(batch, np.zeros((len(members), species - 1)))
        gamma = _gamma_from_logs(batch.fractions, logs)
        t = batch.temperature_parameter(gamma)
        for k, system in enumerate(members):
            if np.isfinite(norm[k]) and norm[k] < RESIDUAL_TOLERANCE and t[k] > 0:
                result = SteadyState(system, float(1.0 / t[k] ** 2), gamma[k], float(norm[k]), True)
            else:
                sub = _Batch.of([system])
                row_logs, fallback_norm = _solve_one_robust(system, sub)
                result = _result(system, sub, row_logs, fallback_norm[0])
            if not result.converged:
                raise NoSteadyStateError(
                    f"no steady state found for {system.to_json()}: best max|ζ*_i| = {result.residual:.3g} "
                    f"(tolerance {RESIDUAL_TOLERANCE:g})"
                )
            results[indices[k]] = result
    return results  # type: ignore[return-value]
