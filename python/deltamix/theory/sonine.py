"""First Sonine approximation of the homogeneous Enskog equation of a Δ-model mixture.

Beyond the paper (issue 6): each species' scaled distribution carries its kurtosis,

    φ_i(c) = φ_M,i(c) [1 + a2_i S2(θ_i c²)],   S2(x) = x²/2 − (d+2)x/2 + d(d+2)/8,

with ``φ_M,i = (θ_i/π)^{d/2} exp(−θ_i c²)``, ``θ_i = m_i/(m̄ γ_i)``, ``c = v/v_th``. S2 is the
Laguerre polynomial L_2^{(d/2−1)}, orthogonal to 1 and c² under φ_M,i, so φ_i keeps the norm
and the temperature T_i, and ``a2_i = d⟨c⁴⟩/((d+2)⟨c²⟩²) − 1`` is exactly the kurtosis κ_i of
DESIGN §1. The collision integrals are kept linear in the a2_i (the a2_i a2_j product dropped).

Two moments per species of the collision operator (eqs. 2.14, a1), dimensionless:

    ζ*_i = −(2θ_i/d)          Σ_j ∫dc c² J*_ij[φ_i, φ_j]    (cooling rate, eq. 2.16)
    ξ*_i = −(4θ_i²/(d(d+2)))  Σ_j ∫dc c⁴ J*_ij[φ_i, φ_j]    (fourth-moment rate)

(ξ*_i is the collisional decay rate of ⟨c⁴⟩_i in units of its Maxwellian value d(d+2)/(4θ_i²)).
For a pair (i, j), with p_i = 1/θ_i, w = p_i + p_j, r = p_i/w, b = μ_ji(1+α_ij),
ε = 2μ_ji Δ*_ij/√w and K_ij = x_j χ_ij (σ_ij/σ̄)^{d−1}, C_d = π^{(d−1)/2}/Γ(d/2):

    ζ*_ij = −(2/(d p_i))        K_ij C_d w^{3/2} [M2 + a2_i S2i + a2_j S2j]
    ξ*_ij = −(4/(d(d+2) p_i²))  K_ij C_d w^{5/2} [M4 + a2_i S4i + a2_j S4j]

    M2  = b(b − 2r) + ε² + √π ε (b − r)
    M4  = b(b − 2r)[2b² − 4br + (d+2)r + r²] + ε²[6b² − 12br + (d+2)r + 3r²] + ε⁴
          + √π ε (b − r)[3b² − 6br + (d+2)r + 2ε²]
    S2i = r²[b(3b + 2r − 8) − ε²]/8,      S2j = (1−r)²[b(3b + 2r) − ε²]/8
    S4i = (r²/8){b[30b³ − (96 + 24r)b² + (96 + 12d + (78 + 3d)r − 9r²)b
                   − (32 + 16d + (80 + 16d)r − (28 + 2d)r² + 6r³)]
                 + 8√π ε (b − 1)(3b² − 6b + d + 2) + ε²[18b² + 12br − 48b + 32 + 4d − (26 + d)r + 9r²] − ε⁴}
    S4j = ((1−r)²/8){b[30b³ − 24r b² + 3(d + 2)r b − 9r² b + 2(d + 2)r² − 6r³] + 24√π ε b³
                     + ε²[18b² + 12br − (d + 2)r + 9r²] − ε⁴}

(derivation and checks: docs/sonine.md, docs/sonine_derivation.py). With every a2 = 0 the first
line is eq. 3.3 term by term.

Steady state: ``ζ*_i = 0`` and ``ξ*_i = 0`` for every species — 2s equations for T*, the s − 1
free γ_i (Σ x_i γ_i = 1) and the s values a2_i. The equations are linear in the a2_i, so for
given (γ, T*) the a2_i follow from an s×s linear solve and s nonlinear equations remain, solved
by a damped Newton iteration from the Maxwellian steady state (batched over many mixtures).

The second Sonine approximation (``order=2``, ``approximation="sonine2"``; docs/sonine.md §8)
adds ``a3_i S3(θ_i c²)`` to every species (S3 = L_3^{(d/2−1)}, which leaves ⟨c⁴⟩ and so the
kurtosis a2 unchanged) and the sixth-moment rates ``η*_i`` to the equations (3s of them), still
linear in (a2, a3); its pair polynomials are generated into :mod:`deltamix.theory._sonine_pairs` by
docs/sonine_derivation.py.
"""

from __future__ import annotations

import math
import numbers
import warnings
from dataclasses import dataclass
from typing import List, Sequence

import numpy as np

from ..system import System
from . import _sonine_pairs, maxwellian
from .state import NoSteadyStateError, SteadyState

__all__ = [
    "SonineValidityWarning",
    "kurtosis_range",
    "sonine_polynomial",
    "pair_moments",
    "moment_rates",
    "moment_rates_at",
    "moment_coefficients",
    "moment_coefficients_at",
    "second_order_coefficients",
    "second_order_coefficients_at",
    "second_order_rates",
    "second_order_rates_at",
    "sonine_distribution_factor",
    "steady_state",
    "steady_states",
    "APPROXIMATION_NAMES",
    "RESIDUAL_TOLERANCE",
]

#: Largest |ζ*_i| or |ξ*_i| accepted as a steady state (the Maxwellian theory's bar).
RESIDUAL_TOLERANCE = maxwellian.RESIDUAL_TOLERANCE

_ROOT_PI = math.sqrt(math.pi)


class SonineValidityWarning(UserWarning):
    """A Sonine steady state whose kurtoses make φ_i negative inside the thermal range."""


def kurtosis_range(dim: int):
    """``(−8/(d(d+2)), 4/(d+2))``: the a2 for which ``1 + a2 S2(x) ≥ 0`` on the thermal range
    ``0 ≤ x = θc² ≤ (d+2)/2`` (S2 runs from d(d+2)/8 at x = 0 down to its minimum −(d+2)/4 at
    x = (d+2)/2). Outside it the first Sonine distribution is negative where most particles
    are, and the linear closure cannot be trusted (a2 < 0 always turns φ_i negative far in the
    tail, which is harmless)."""
    return -8.0 / (dim * (dim + 2.0)), 4.0 / (dim + 2.0)


def sonine_polynomial(dim: int, x):
    """``S2(x) = x²/2 − (d+2)x/2 + d(d+2)/8`` (Laguerre L_2^{(d/2−1)})."""
    x = np.asarray(x, dtype=float)
    return 0.5 * x * x - 0.5 * (dim + 2) * x + dim * (dim + 2) / 8.0


def pair_moments(dim: int, r, b, eps):
    """The six dimensionless pair polynomials ``(M2, S2i, S2j, M4, S4i, S4j)`` of the module
    docstring, elementwise over arrays ``r = p_i/(p_i+p_j)`` ∈ (0, 1), ``b = μ_ji(1+α_ij)`` and
    ``ε = 2μ_ji Δ*_ij/sqrt(p_i+p_j)``."""
    d = float(dim)
    r, b, eps = (np.asarray(v, dtype=float) for v in (r, b, eps))
    e2 = eps * eps
    e4 = e2 * e2
    rr = r * r
    sr2 = (1.0 - r) ** 2
    m2 = b * (b - 2.0 * r) + e2 + _ROOT_PI * eps * (b - r)
    s2i = rr * (b * (3.0 * b + 2.0 * r - 8.0) - e2) / 8.0
    s2j = sr2 * (b * (3.0 * b + 2.0 * r) - e2) / 8.0
    m4 = (
        b * (b - 2.0 * r) * (2.0 * b * b - 4.0 * b * r + (d + 2.0) * r + rr)
        + e2 * (6.0 * b * b - 12.0 * b * r + (d + 2.0) * r + 3.0 * rr)
        + e4
        + _ROOT_PI * eps * (b - r) * (3.0 * b * b - 6.0 * b * r + (d + 2.0) * r + 2.0 * e2)
    )
    s4i = rr / 8.0 * (
        b * (30.0 * b**3 - (96.0 + 24.0 * r) * b * b + (96.0 + 12.0 * d + (78.0 + 3.0 * d) * r - 9.0 * rr) * b
             - (32.0 + 16.0 * d + (80.0 + 16.0 * d) * r - (28.0 + 2.0 * d) * rr + 6.0 * rr * r))
        + 8.0 * _ROOT_PI * eps * (b - 1.0) * (3.0 * b * b - 6.0 * b + d + 2.0)
        + e2 * (18.0 * b * b + 12.0 * b * r - 48.0 * b + 32.0 + 4.0 * d - (26.0 + d) * r + 9.0 * rr)
        - e4
    )
    s4j = sr2 / 8.0 * (
        b * (30.0 * b**3 - 24.0 * r * b * b + 3.0 * (d + 2.0) * r * b - 9.0 * rr * b + 2.0 * (d + 2.0) * rr - 6.0 * rr * r)
        + 24.0 * _ROOT_PI * eps * b**3
        + e2 * (18.0 * b * b + 12.0 * b * r - (d + 2.0) * r + 9.0 * rr)
        - e4
    )
    return m2, s2i, s2j, m4, s4i, s4j


@dataclass
class _Pairs:
    """Per-mixture constants of N mixtures with the same s and d, stacked on a leading axis."""

    dim: int
    batch: "maxwellian._Batch"  # masses, fractions, m̄, K_ij, μ_ji, α_ij, Δ_ij/Δ — the Maxwellian theory's own
    prefactor: float  # C_d = π^{(d−1)/2}/Γ(d/2)
    order: int = 1  # 1: first Sonine (a2), 2: second Sonine (a2, a3)

    @classmethod
    def of(cls, systems: Sequence[System], order: int = 1) -> "_Pairs":
        dim = systems[0].dim
        return cls(dim, maxwellian._Batch.of(systems), math.pi ** ((dim - 1) / 2.0) / math.gamma(dim / 2.0), order)

    def _pair_geometry(self, gamma: np.ndarray, delta_star: np.ndarray):
        batch = self.batch
        p = batch.mean_mass[:, None] * gamma / batch.masses  # p_i = 1/θ_i, (N, s)
        p_i, p_j = p[:, :, None], p[:, None, :]
        w = p_i + p_j
        root_w = np.sqrt(w)
        mu = batch.mu_ji
        return p_i, w, root_w, p_i / w, mu * (1.0 + batch.alpha), 2.0 * mu * delta_star / root_w

    def second_order_coefficients(self, gamma: np.ndarray, delta_star: np.ndarray):
        """The rates of the second Sonine approximation as affine functions of
        ``a = (a2_1 … a2_s, a3_1 … a3_s)``: ``ζ* = z0 + Z a``, ``ξ* = x0 + X a``, ``η* = y0 + Y a``.

        Shapes: z0, x0, y0 (N, s); Z, X, Y (N, s, 2s). The pair polynomials are the generated ones
        of :mod:`deltamix.theory._sonine_pairs` (docs/sonine_derivation.py)."""
        batch, d = self.batch, self.dim
        p_i, w, root_w, r, kick, eps = self._pair_geometry(gamma, delta_star)
        values = dict(zip(_sonine_pairs.NAMES, _sonine_pairs.pair_polynomials(float(d), r, kick, eps)))
        s = gamma.shape[1]
        diagonal = np.arange(s)
        base = batch.weight * self.prefactor * root_w
        results = []
        for order, moment_norm in ((2, d / 2.0), (4, d * (d + 2.0) / 4.0), (6, d * (d + 2.0) * (d + 4.0) / 8.0)):
            # −(1/⟨c^n⟩_M,i) Σ_j K_ij Φ_ij[c^n] with ⟨c^n⟩_M,i = moment_norm·p_i^{n/2}, Φ ∝ w^{(n+1)/2}
            factor = -base * w ** (order // 2) / (moment_norm * p_i ** (order // 2))
            vector = np.sum(factor * values[f"M{order}"], axis=2)
            matrix = np.zeros(gamma.shape + (2 * s,))
            for k, n in enumerate((2, 3)):
                block = factor * values[f"A{n}j{order}"]
                block[:, diagonal, diagonal] += np.sum(factor * values[f"A{n}i{order}"], axis=2)
                matrix[:, :, k * s:(k + 1) * s] = block
            results += [vector, matrix]
        return tuple(results)

    def linear_forms(self, gamma: np.ndarray, delta_star: np.ndarray):
        """``(z0, Z, h0, H)``: the cooling rates ``ζ* = z0 + Z a`` and the higher-moment rates
        ``h0 + H a`` whose vanishing fixes the Sonine coefficients ``a`` — a = a2 and H = X (ξ*)
        at order 1; a = (a2, a3) and H = (X; Y) (ξ*, η*) at order 2."""
        if self.order == 1:
            return self.coefficients(gamma, delta_star)
        z0, Z, x0, X, y0, Y = self.second_order_coefficients(gamma, delta_star)
        return z0, Z, np.concatenate([x0, y0], axis=1), np.concatenate([X, Y], axis=1)

    def coefficients(self, gamma: np.ndarray, delta_star: np.ndarray):
        """The rates as affine functions of the a2: ``ζ* = z0 + Z a2`` and ``ξ* = x0 + X a2``.

        ``gamma`` (N, s), ``delta_star`` = Δ_ij/v_th (N, s, s). Returns z0 (N, s), Z (N, s, s),
        x0 (N, s), X (N, s, s); Z[n, i, k] = ∂ζ*_i/∂a2_k.
        """
        batch, d = self.batch, self.dim
        p = batch.mean_mass[:, None] * gamma / batch.masses  # p_i = 1/θ_i, (N, s)
        p_i, p_j = p[:, :, None], p[:, None, :]
        w = p_i + p_j
        root_w = np.sqrt(w)
        r = p_i / w
        mu = batch.mu_ji
        kick = mu * (1.0 + batch.alpha)
        eps = 2.0 * mu * delta_star / root_w
        m2, s2i, s2j, m4, s4i, s4j = pair_moments(d, r, kick, eps)
        second = -(2.0 / d) * batch.weight * self.prefactor * w * root_w / p_i
        fourth = -(4.0 / (d * (d + 2.0))) * batch.weight * self.prefactor * w * w * root_w / (p_i * p_i)
        z0 = np.sum(second * m2, axis=2)
        x0 = np.sum(fourth * m4, axis=2)
        Z = second * s2j
        X = fourth * s4j
        diagonal = np.arange(gamma.shape[1])
        Z[:, diagonal, diagonal] += np.sum(second * s2i, axis=2)
        X[:, diagonal, diagonal] += np.sum(fourth * s4i, axis=2)
        return z0, Z, x0, X

    def delta_star(self, t: np.ndarray) -> np.ndarray:
        """Δ*_ij = t Δ_ij/Δ with t = 1/sqrt(T*), (N, s, s)."""
        return self.batch.delta_unit * t[:, None, None]


def _delta_star_of(system: System, T_star: float) -> np.ndarray:
    if system.delta_scale == 0.0:
        raise ValueError("T_star: undefined when every Δ_ij is 0 (T* = T/(m̄Δ²/2) needs some Δ_ij > 0)")
    if isinstance(T_star, bool) or not isinstance(T_star, numbers.Real) or not (math.isfinite(T_star) and T_star > 0):
        raise ValueError(f"T_star: must be a finite number > 0, got {T_star!r}")
    return system.delta / system.delta_scale / math.sqrt(T_star)


def _vector(name: str, values, s: int, positive: bool = False) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.shape != (s,) or not np.all(np.isfinite(array)) or (positive and np.any(array <= 0)):
        kind = "positive numbers" if positive else "finite numbers"
        raise ValueError(f"{name}: must be {s} {kind}, got {values!r}")
    return array


def moment_coefficients_at(system: System, gamma: Sequence[float], delta_star):
    """``(z0, Z, x0, X)`` with ``ζ*_i = z0_i + Σ_k Z_ik a2_k`` and ``ξ*_i = x0_i + Σ_k X_ik a2_k``
    (z0, x0 shape (s,); Z, X shape (s, s)), at temperature ratios ``gamma`` and reduced injection
    velocities ``delta_star`` = Δ_ij/v_th (s, s). Use this form when every Δ_ij is zero."""
    s = system.species
    gamma = _vector("gamma", gamma, s, positive=True)
    delta_star = np.asarray(delta_star, dtype=float)
    if delta_star.shape != (s, s) or not np.all(np.isfinite(delta_star)) or np.any(delta_star < 0):
        raise ValueError(f"delta_star: must be an {s}×{s} array of finite numbers >= 0")
    pairs = _Pairs.of([system])
    z0, Z, x0, X = pairs.coefficients(gamma[None, :], delta_star[None, :, :])
    return z0[0], Z[0], x0[0], X[0]


def moment_coefficients(system: System, gamma: Sequence[float], T_star: float):
    """:func:`moment_coefficients_at` at reduced temperature ``T_star`` (Δ*_ij = Δ_ij/(Δ sqrt(T*)));
    z0 is eq. 3.3."""
    return moment_coefficients_at(system, gamma, _delta_star_of(system, T_star))


def moment_rates_at(system: System, gamma: Sequence[float], delta_star, a2: Sequence[float]):
    """:func:`moment_rates` at given reduced injection velocities ``delta_star`` = Δ_ij/v_th (s, s)."""
    z0, Z, x0, X = moment_coefficients_at(system, gamma, delta_star)
    a2 = _vector("a2", a2, system.species)
    return z0 + Z @ a2, x0 + X @ a2


def moment_rates(system: System, gamma: Sequence[float], T_star: float, a2: Sequence[float]):
    """The cooling rates ``ζ*_i`` and fourth-moment rates ``ξ*_i`` (each shape (s,), dimensionless,
    in units of ν = n σ̄^{d−1} v_th) of the first Sonine approximation, at temperature ratios
    ``gamma`` (γ_i = T_i/T), reduced temperature ``T_star`` = T/(m̄Δ²/2) and kurtoses ``a2``.

    Positive ζ*_i: species i loses energy; positive ξ*_i: its ⟨c⁴⟩ decays. With ``a2 = 0``,
    ζ*_i is eq. 3.3 (:func:`deltamix.theory.cooling_rates`).
    """
    return moment_rates_at(system, gamma, _delta_star_of(system, T_star), a2)


def second_order_coefficients_at(system: System, gamma: Sequence[float], delta_star):
    """The rates of the second Sonine approximation as affine functions of the Sonine
    coefficients ``a = (a2_1 … a2_s, a3_1 … a3_s)``: returns ``(z0, Z, x0, X, y0, Y)`` with
    ``ζ* = z0 + Z a``, ``ξ* = x0 + X a``, ``η* = y0 + Y a`` (vectors (s,), matrices (s, 2s)), at
    temperature ratios ``gamma`` and reduced injection velocities ``delta_star`` = Δ_ij/v_th."""
    s = system.species
    gamma = _vector("gamma", gamma, s, positive=True)
    delta_star = np.asarray(delta_star, dtype=float)
    if delta_star.shape != (s, s) or not np.all(np.isfinite(delta_star)) or np.any(delta_star < 0):
        raise ValueError(f"delta_star: must be an {s}×{s} array of finite numbers >= 0")
    pairs = _Pairs.of([system], order=2)
    return tuple(v[0] for v in pairs.second_order_coefficients(gamma[None, :], delta_star[None, :, :]))


def second_order_coefficients(system: System, gamma: Sequence[float], T_star: float):
    """:func:`second_order_coefficients_at` at reduced temperature ``T_star``."""
    return second_order_coefficients_at(system, gamma, _delta_star_of(system, T_star))


def second_order_rates_at(system: System, gamma: Sequence[float], delta_star, a2: Sequence[float],
                          a3: Sequence[float]):
    """:func:`second_order_rates` at given reduced injection velocities ``delta_star`` (s, s)."""
    z0, Z, x0, X, y0, Y = second_order_coefficients_at(system, gamma, delta_star)
    a = np.concatenate([_vector("a2", a2, system.species), _vector("a3", a3, system.species)])
    return z0 + Z @ a, x0 + X @ a, y0 + Y @ a


def second_order_rates(system: System, gamma: Sequence[float], T_star: float, a2: Sequence[float],
                       a3: Sequence[float]):
    """The second Sonine approximation's cooling rates ``ζ*_i``, fourth-moment rates ``ξ*_i`` and
    sixth-moment rates ``η*_i`` (each (s,); η*_i = −(8θ_i³/(d(d+2)(d+4))) Σ_j ∫dc c⁶ J*_ij, the
    decay rate of ⟨c⁶⟩_i in units of its Maxwellian value), linear in the Sonine coefficients
    ``a2`` (the kurtoses) and ``a3``. With ``a3 = 0``, ζ*_i and ξ*_i are those of
    :func:`moment_rates`."""
    return second_order_rates_at(system, gamma, _delta_star_of(system, T_star), a2, a3)


def sonine_distribution_factor(dim: int, x, a2, a3=0.0):
    """``1 + a2 S2(x) + a3 S3(x)`` at ``x = θc²``: the ratio φ_i/φ_M,i of the Sonine distribution.
    ``S3(x) = −x³/6 + (d+4)x²/4 − (d+2)(d+4)x/8 + d(d+2)(d+4)/48`` (Laguerre L_3^{(d/2−1)})."""
    x = np.asarray(x, dtype=float)
    s3 = -x**3 / 6.0 + (dim + 4) * x * x / 4.0 - (dim + 2) * (dim + 4) * x / 8.0 + dim * (dim + 2) * (dim + 4) / 48.0
    return 1.0 + a2 * sonine_polynomial(dim, x) + a3 * s3


def _positive_in_thermal_range(dim: int, a2: np.ndarray, a3: np.ndarray) -> bool:
    """Whether every ``1 + a2_i S2 + a3_i S3`` stays ≥ 0 on the thermal range 0 ≤ θc² ≤ (d+2)/2
    (at order 1 this is :func:`kurtosis_range`)."""
    x = np.linspace(0.0, (dim + 2) / 2.0, 201)
    return bool(np.all(sonine_distribution_factor(dim, x[None, :], a2[:, None], a3[:, None]) >= 0.0))


# --- the steady state ------------------------------------------------------------------------


def _take(pairs: _Pairs, rows: np.ndarray) -> _Pairs:
    batch = pairs.batch
    return _Pairs(pairs.dim, maxwellian._Batch(
        batch.dim, batch.masses[rows], batch.fractions[rows], batch.mean_mass[rows], batch.weight[rows],
        batch.mu_ji[rows], batch.alpha[rows], batch.delta_unit[rows],
    ), pairs.prefactor, pairs.order)


def _solve_linear(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Batched ``matrix @ x = rhs`` (N, m, m)·(N, m); rows that are singular or not finite give NaN."""
    out = np.full(rhs.shape, np.nan)
    good = np.all(np.isfinite(matrix), axis=(1, 2)) & np.all(np.isfinite(rhs), axis=1)
    if not np.any(good):
        return out
    try:
        out[good] = np.linalg.solve(matrix[good], rhs[good, :, None])[:, :, 0]
    except np.linalg.LinAlgError:
        for row in np.nonzero(good)[0]:
            try:
                out[row] = np.linalg.solve(matrix[row], rhs[row])
            except np.linalg.LinAlgError:
                pass
    return out


def _evaluate(pairs: _Pairs, unknowns: np.ndarray, coupling: np.ndarray):
    """Unknowns (N, s): y_k = log(γ_k/γ_s) for k < s, then log t (t = 1/sqrt(T*)).

    The Sonine coefficients are eliminated (ξ* = 0, and at order 2 η* = 0, exactly: an s×s or
    2s×2s linear solve); returns the s remaining equations ζ*_i (N, s) and the coefficients (N, s)
    = a2 or (N, 2s) = (a2, a3). In ζ*_i they are scaled by ``coupling`` (N,): 1 is the Sonine
    theory, 0 the Maxwellian one (eq. 3.3), in between the continuation path."""
    free = unknowns.shape[1] - 1
    gamma = maxwellian._gamma_from_logs(pairs.batch.fractions, unknowns[:, :free])
    t = np.exp(unknowns[:, free])
    z0, Z, h0, H = pairs.linear_forms(gamma, pairs.delta_star(t))
    a = _solve_linear(H, -h0)
    zeta = z0 + coupling[:, None] * np.einsum("nik,nk->ni", Z, a)
    return zeta, a


def _norm(zeta: np.ndarray) -> np.ndarray:
    norm = np.max(np.abs(zeta), axis=1)
    return np.where(np.isfinite(norm), norm, np.inf)


def _newton(pairs: _Pairs, unknowns: np.ndarray, coupling: np.ndarray, iterations, tolerance):
    """Damped Newton (finite-difference Jacobian, backtracking on max|ζ*|), all rows at once;
    only rows not yet converged are evaluated. ``iterations`` and ``tolerance`` (stop when
    max|ζ*| is below it) are per row (N,). Returns (unknowns, max|ζ*| per row)."""
    unknowns = unknowns.copy()
    n, size = unknowns.shape
    iterations = np.broadcast_to(iterations, (n,))
    tolerance = np.broadcast_to(tolerance, (n,))
    zeta, _ = _evaluate(pairs, unknowns, coupling)
    norm = _norm(zeta)
    live = np.nonzero(np.isfinite(norm) & (norm > tolerance))[0]
    step_size = 1e-7
    for iteration in range(int(iterations.max(initial=0))):
        live = live[iterations[live] > iteration]
        if live.size == 0:
            break
        sub, u, z, c = _take(pairs, live), unknowns[live], zeta[live], coupling[live]
        jacobian = np.empty((live.size, size, size))
        for k in range(size):
            shifted = u.copy()
            shifted[:, k] += step_size
            jacobian[:, :, k] = (_evaluate(sub, shifted, c)[0] - z) / step_size
        step = _solve_linear(jacobian, -z)
        step = np.clip(np.where(np.isfinite(step), step, 0.0), -1.0, 1.0)
        scale = np.ones(live.size)
        pending = np.any(step != 0.0, axis=1)
        improved = np.zeros(live.size, dtype=bool)
        for _ in range(16):
            if not np.any(pending):
                break
            rows = np.nonzero(pending)[0]
            trial = u[rows] + scale[rows, None] * step[rows]
            trial_zeta, _ = _evaluate(_take(sub, rows), trial, c[rows])
            trial_norm = _norm(trial_zeta)
            better = trial_norm < norm[live[rows]]
            accepted = rows[better]
            unknowns[live[accepted]], zeta[live[accepted]] = trial[better], trial_zeta[better]
            norm[live[accepted]] = trial_norm[better]
            improved[accepted] = True
            pending[accepted] = False
            scale[rows[~better]] *= 0.5
        live = live[improved & (norm[live] > tolerance[live])]
    return unknowns, norm


def _start(systems: Sequence[System]) -> np.ndarray:
    """The Maxwellian steady states (eq. 3.3) as (N, s) unknowns: the continuation's start."""
    states = maxwellian.steady_states(systems)
    gamma = np.array([state.gamma for state in states])
    logs = np.log(gamma[:, :-1]) - np.log(gamma[:, -1:])
    t = np.array([1.0 / math.sqrt(state.T_star) for state in states])
    return np.concatenate([logs, np.log(t)[:, None]], axis=1)


#: Continuation: first coupling step, smallest step before the branch is declared lost.
_FIRST_STEP, _SMALLEST_STEP = 0.5, 1.0 / 1024


def _continue(pairs: _Pairs, start: np.ndarray):
    """Follows the steady state from the Maxwellian one (coupling 0, exact start) to the
    Sonine one (coupling 1), all rows at once with per-row adaptive steps and a secant
    predictor. A row whose step falls below 1/1024 without converging has lost the branch (it
    folds back: the linear Sonine closure has no steady state connected to the Maxwellian one).

    Returns (unknowns, coupling reached, max|ζ*| at the last accepted point), per row."""
    n = start.shape[0]
    unknowns, previous = start.copy(), start.copy()
    reached, previous_reached = np.zeros(n), np.zeros(n)
    step = np.full(n, _FIRST_STEP)
    norm = np.zeros(n)
    live = np.arange(n)
    while live.size:
        target = np.minimum(1.0, reached[live] + step[live])
        span = np.where(reached[live] > previous_reached[live], reached[live] - previous_reached[live], 1.0)
        slope = (unknowns[live] - previous[live]) / span[:, None]
        guess = unknowns[live] + slope * (target - reached[live])[:, None]
        final = target >= 1.0
        solved, solved_norm = _newton(_take(pairs, live), guess, target, iterations=np.where(final, 40, 12),
                                      tolerance=np.where(final, 0.05 * RESIDUAL_TOLERANCE, 1e-9))
        good = solved_norm < np.where(final, RESIDUAL_TOLERANCE, 1e-8)
        rows = live[good]
        previous[rows], previous_reached[rows] = unknowns[rows], reached[rows]
        unknowns[rows], reached[rows], norm[rows] = solved[good], target[good], solved_norm[good]
        step[rows] = np.minimum(2.0 * step[rows], 0.5)
        step[live[~good]] *= 0.5
        live = live[(reached[live] < 1.0) & (step[live] >= _SMALLEST_STEP)]
    return unknowns, reached, norm


#: Per order: the approximation's name in SteadyState/JSON/CLI and its name in messages.
APPROXIMATION_NAMES = {1: "sonine", 2: "sonine2"}
_ORDER_WORDS = {1: "first", 2: "second"}


def _no_sonine_state(system: System, maxwellian_a2: np.ndarray, reached: float, order: int = 1) -> str:
    return (
        f"the {_ORDER_WORDS[order]} Sonine approximation has no steady state connected to the Maxwellian one for this "
        f"mixture (its branch is lost at coupling {reached:.3f} of 1): the Maxwellian steady state implies "
        f"kurtoses a2 = {np.array2string(maxwellian_a2, precision=3)}, too far from a Gaussian for the "
        "linear Sonine closure; use approximation='maxwellian' or DSMC. Mixture: " + system.to_json()
    )


def _check_order(order) -> int:
    if order not in APPROXIMATION_NAMES:
        raise ValueError(f"order: must be 1 (first Sonine, a2) or 2 (second Sonine, a2 and a3), got {order!r}")
    return order


def steady_states(systems: Sequence[System], *, strict: bool = True, order: int = 1) -> List:
    """Sonine steady states of many mixtures, solved together (mixtures with the same s and d
    share one vectorised iteration); the input order is kept.

    ``order=1`` (the default): the first Sonine approximation, ζ*_i = ξ*_i = 0 with a2_i.
    ``order=2``: the second Sonine approximation, ζ*_i = ξ*_i = η*_i = 0 with a2_i and a3_i
    (3s equations; rates linear in (a2, a3), docs/sonine.md §8).

    The steady state is followed continuously from the Maxwellian one (eq. 3.3) by raising the
    coupling of the Sonine coefficients into ζ*_i from 0 to 1, so the root returned is the one
    connected to the paper's theory. Each result is a :class:`~deltamix.theory.SteadyState` with
    ``approximation = "sonine"`` (or ``"sonine2"``), ``kurtosis`` = the a2_i (and ``a3`` the a3_i at
    order 2), ``residual`` = max over i of |ζ*_i|, |ξ*_i| (and |η*_i|), recomputed from
    :func:`moment_rates` (:func:`second_order_rates`) (< 1e-10).

    Raises :class:`~deltamix.theory.NoSteadyStateError` when the mixture has no steady state at
    all (every Δ_ij = 0: cools forever; every α_ij = 1: heats forever), or when the Sonine branch
    is lost before coupling 1 (strongly non-Gaussian mixtures, where the Maxwellian state already
    implies |a2| of order 1). With ``strict=False`` nothing is raised: such entries of the list
    are the NoSteadyStateError instances instead.

    Warns (:class:`SonineValidityWarning`) when a Sonine distribution turns negative in the
    thermal range (order 1: a kurtosis outside :func:`kurtosis_range`).
    """
    order = _check_order(order)
    systems = list(systems)
    results: List = [None] * len(systems)
    outside: List[System] = []
    groups: dict = {}
    for index, system in enumerate(systems):
        reason = maxwellian.why_no_steady_state(system)
        if reason is not None:
            if strict:
                raise NoSteadyStateError(reason)
            results[index] = NoSteadyStateError(reason)
            continue
        groups.setdefault((system.species, system.dim), []).append(index)
    for indices in groups.values():
        members = [systems[i] for i in indices]
        pairs = _Pairs.of(members, order=order)
        start = _start(members)
        unknowns, reached, _ = _continue(pairs, start)
        free = unknowns.shape[1] - 1
        s = free + 1
        gamma = maxwellian._gamma_from_logs(pairs.batch.fractions, unknowns[:, :free])
        t = np.exp(unknowns[:, free])
        _, coefficients = _evaluate(pairs, unknowns, np.ones(len(members)))
        for k, system in enumerate(members):
            T_star = float(1.0 / t[k] ** 2)
            a2 = coefficients[k, :s]
            a3 = coefficients[k, s:] if order == 2 else None
            residual = np.inf
            if reached[k] >= 1.0 and np.all(np.isfinite(coefficients[k])) and np.isfinite(T_star) and T_star > 0:
                if order == 1:
                    rates = moment_rates(system, gamma[k], T_star, a2)
                else:
                    rates = second_order_rates(system, gamma[k], T_star, a2, a3)
                residual = float(max(np.max(np.abs(rate)) for rate in rates))
            if not residual < RESIDUAL_TOLERANCE:
                at_maxwellian = _evaluate(_take(pairs, np.array([k])), start[k:k + 1], np.zeros(1))[1][0]
                error = NoSteadyStateError(
                    _no_sonine_state(system, at_maxwellian[:s], float(reached[k]), order))
                if strict:
                    raise error
                results[indices[k]] = error
                continue
            results[indices[k]] = SteadyState(
                system, T_star, gamma[k].copy(), residual, True, approximation=APPROXIMATION_NAMES[order],
                kurtosis=a2.copy(), a3=None if a3 is None else a3.copy(),
            )
            if order == 1:
                low, high = kurtosis_range(system.dim)
                if np.any(a2 < low) or np.any(a2 > high):
                    outside.append(system)
            elif not _positive_in_thermal_range(system.dim, a2, a3):
                outside.append(system)
    if outside and order == 1:
        low, high = kurtosis_range(outside[0].dim)
        warnings.warn(SonineValidityWarning(
            f"{len(outside)} of {len(systems)} Sonine steady state(s) have a kurtosis outside "
            f"[{low:.3g}, {high:.3g}] (d = {outside[0].dim}), where 1 + a2 S2 turns negative in the thermal range: "
            f"the first Sonine approximation is not reliable there; first such mixture: {outside[0].to_json()}"
        ), stacklevel=2)
    elif outside:
        warnings.warn(SonineValidityWarning(
            f"{len(outside)} of {len(systems)} second-Sonine steady state(s) have a distribution "
            f"1 + a2 S2 + a3 S3 that turns negative in the thermal range 0 ≤ θc² ≤ (d+2)/2: the second Sonine "
            f"approximation is not reliable there; first such mixture: {outside[0].to_json()}"
        ), stacklevel=2)
    return results


def steady_state(system: System, order: int = 1) -> "SteadyState":
    """The Sonine steady state of one mixture: ζ*_i = ξ*_i = 0 (and η*_i = 0 at ``order=2``) for
    every species (see :func:`steady_states` for the result and the errors)."""
    return steady_states([system], order=order)[0]
