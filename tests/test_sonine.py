"""The first Sonine approximation (deltamix.theory.sonine) against exact limits, the known inelastic
hard-sphere results, and a Monte Carlo quadrature of the collision rule of crates/core with
Sonine-corrected distributions."""

import json
import math
import subprocess
import sys
import warnings

import numpy as np
import pytest
from scipy import integrate

from deltamix import System, _core, theory
from deltamix.paper.cases import case_one, case_three, case_two
from deltamix.theory import sonine

from sonine_helpers import check_sweep, random_systems
from test_theory import random_system


def solid_angle(d):
    return 2 * math.pi ** (d / 2) / math.gamma(d / 2)


# --- the distribution ---------------------------------------------------------------------------

@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("a2", [-0.3, 0.05, 0.4])
def test_a2_is_the_kurtosis_and_keeps_norm_and_temperature(dim, a2):
    # φ(c) = φ_M(c)[1 + a2 S2(θc²)]; radial moments ∫ c^{d−1+k} φ dc by quadrature, θ = 1.7.
    theta = 1.7
    shell = solid_angle(dim)

    def moment(k):
        integrand = lambda c: shell * c ** (dim - 1 + k) * (theta / math.pi) ** (dim / 2) * math.exp(-theta * c * c) * (
            1 + a2 * float(sonine.sonine_polynomial(dim, theta * c * c)))
        return integrate.quad(integrand, 0, np.inf, epsabs=0, epsrel=1e-13)[0]

    norm, second, fourth = moment(0), moment(2), moment(4)
    assert norm == pytest.approx(1.0, abs=1e-12)
    assert second == pytest.approx(dim / (2 * theta), rel=1e-12)  # the Maxwellian ⟨c²⟩: T_i unchanged
    assert dim * fourth / ((dim + 2) * second**2) - 1 == pytest.approx(a2, abs=1e-12)


def test_kurtosis_range_is_where_the_distribution_is_positive_in_the_thermal_range():
    for dim in (2, 3):
        low, high = sonine.kurtosis_range(dim)
        x = np.linspace(0.0, (dim + 2) / 2, 20001)
        for a2, positive in ((low * 0.999, True), (high * 0.999, True), (low * 1.001, False), (high * 1.001, False)):
            assert bool(np.all(1 + a2 * sonine.sonine_polynomial(dim, x) >= 0)) == positive


# --- the closed forms -------------------------------------------------------------------------

def test_with_zero_kurtosis_the_second_moment_is_eq_3_3():
    rng = np.random.default_rng(11)
    for _ in range(60):
        system = random_system(rng)
        gamma = rng.uniform(0.2, 5.0, system.species)
        gamma /= np.sum(system.fractions * gamma)
        T_star = 10 ** rng.uniform(-2, 2)
        zeta, _ = sonine.moment_rates(system, gamma, T_star, np.zeros(system.species))
        expected = theory.cooling_rates(system, gamma, T_star)
        np.testing.assert_allclose(zeta, expected, rtol=1e-12, atol=1e-13 * np.max(np.abs(expected)))


def pair_integral(dim, p, q, kick, inject, order, which):
    """Φ[c^order](p, q) of docs/sonine.md with the injection kick e = 2μΔ* held fixed: the
    Maxwellian part (which = 0) or its Sonine parts (1: species i, 2: species j), dimensional."""
    w = p + q
    values = sonine.pair_moments(dim, p / w, kick, inject / math.sqrt(w))
    index = (0 if order == 2 else 3) + which
    return w ** (1.5 if order == 2 else 2.5) * values[index]


@pytest.mark.parametrize("dim", [2, 3])
def test_sonine_parts_are_second_temperature_derivatives_of_the_maxwellian_part(dim):
    # φ_M S2(c²/p) = (p²/2) ∂²φ_M/∂p² with p = 1/θ: every Sonine part is a derivative of the
    # Maxwellian part (docs/sonine.md). A 5-point stencil checks the transcribed polynomials.
    rng = np.random.default_rng(dim)
    for _ in range(20):
        p, q = rng.uniform(0.2, 4.0, 2)
        kick, inject = rng.uniform(0.05, 1.9), rng.uniform(0.0, 3.0)
        for order in (2, 4):
            for which, variable in ((1, "p"), (2, "q")):
                h = 1e-3 * (p if variable == "p" else q)

                def f(shift):
                    return pair_integral(dim, p + shift if variable == "p" else p, q + shift if variable == "q" else q,
                                         kick, inject, order, 0)

                second = (-f(2 * h) + 16 * f(h) - 30 * f(0) + 16 * f(-h) - f(-2 * h)) / (12 * h * h)
                value = (p if variable == "p" else q) ** 2 / 2 * second
                exact = pair_integral(dim, p, q, kick, inject, order, which)
                scale = max(abs(f(0)), abs(exact))
                assert value == pytest.approx(exact, abs=2e-7 * scale), (order, which)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("alpha", [0.2, 0.5, 0.8, 0.95])
def test_one_component_without_injection_cools_as_one_plus_3a2_over_16(dim, alpha):
    system = System([1.0], [1.0], [1.0], dim=dim, phi=0.25, alpha=alpha, delta=0.0)
    chi = system.chi[0, 0]
    haff = math.sqrt(2) * math.pi ** ((dim - 1) / 2) / (dim * math.gamma(dim / 2)) * chi * (1 - alpha**2)
    for a2 in (-0.2, 0.0, 0.1, 0.3):
        zeta, _ = sonine.moment_rates_at(system, [1.0], np.zeros((1, 1)), [a2])
        assert zeta[0] == pytest.approx(haff * (1 + 3 * a2 / 16), rel=1e-13)


@pytest.mark.parametrize("dim", [2, 3])
def test_one_component_homogeneous_cooling_state_is_van_noije_ernst(dim):
    # HCS: (ζ/2)∂_c·(cφ) = J. Its c⁴ moment gives ξ* = 2ζ*(1 + a2); linear in a2:
    # a2 = (ξ0 − 2ζ0)/(2ζ0 + 2Z − X), which must be 16(1−α)(1−2α²)/(9+24d−α(41−8d)+30α²(1−α)).
    for alpha in np.linspace(0.1, 0.99, 12):
        system = System([1.0], [1.0], [1.0], dim=dim, alpha=float(alpha), delta=0.0)
        z0, Z, x0, X = sonine.moment_coefficients_at(system, [1.0], np.zeros((1, 1)))
        a2 = (x0[0] - 2 * z0[0]) / (2 * z0[0] + 2 * Z[0, 0] - X[0, 0])
        expected = 16 * (1 - alpha) * (1 - 2 * alpha**2) / (9 + 24 * dim - alpha * (41 - 8 * dim) + 30 * alpha**2 * (1 - alpha))
        assert a2 == pytest.approx(expected, rel=1e-12, abs=1e-15)


def test_elastic_mixture_without_injection_conserves_energy_and_is_at_equilibrium():
    rng = np.random.default_rng(5)
    for _ in range(20):
        system = random_system(rng).replace(alpha=1.0, delta=0.0)
        s = system.species
        # Equal temperatures and Maxwellians: the equilibrium state, every moment rate vanishes.
        zeta, xi = sonine.moment_rates_at(system, np.ones(s), np.zeros((s, s)), np.zeros(s))
        np.testing.assert_allclose(zeta, 0.0, atol=1e-13)
        np.testing.assert_allclose(xi, 0.0, atol=1e-13)
        # Any temperatures and kurtoses: the total energy Σ x_i T_i ζ_i is conserved.
        gamma = rng.uniform(0.2, 5.0, s)
        gamma /= np.sum(system.fractions * gamma)
        zeta, _ = sonine.moment_rates_at(system, gamma, np.zeros((s, s)), rng.uniform(-0.4, 0.4, s))
        assert np.sum(system.fractions * gamma * zeta) == pytest.approx(0.0, abs=1e-13 * np.max(np.abs(gamma * zeta)))


# --- Monte Carlo quadrature of the collision rule -------------------------------------------------

def isotropic(rng, n, d, radial_squared):
    direction = rng.normal(size=(n, d))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    return direction * np.sqrt(radial_squared)[:, None]


def monte_carlo_coefficients(system, gamma, T_star, samples, rng):
    """Estimates (with standard errors) of z0, Z, x0, X of sonine.moment_coefficients from the
    definitions: ζ*_i = −(2θ_i/d) Σ_j K_ij Φ_ij[c²], ξ*_i = −(4θ_i²/(d(d+2))) Σ_j K_ij Φ_ij[c⁴],
    Φ_ij[h] = ⟨Ω_d Θ(ŝ·g)(ŝ·g)(h(c1') − h(c1))⟩ over φ_i φ_j, K_ij = x_j χ_ij (σ_ij/σ̄)^{d−1}, with
    c1' from the compiled collision rule and ŝ uniform.

    The Sonine parts ⟨F S2(θc²)⟩_M are sampled exactly: with x = θc² ~ Gamma(d/2),
    ⟨F x^k⟩_M ∝ ⟨F⟩ over x ~ Gamma(d/2 + k), so ⟨F S2⟩_M = d(d+2)/8 [⟨F⟩_2 − 2⟨F⟩_1 + ⟨F⟩_0];
    the three radii are coupled (x_1 = x_0 + E, x_2 = x_1 + E', E, E' ~ Exp(1)) and share the
    direction, partner and ŝ, so that the second difference has a small variance."""
    d, s = system.dim, system.species
    theta = system.masses / (system.mean_mass * np.asarray(gamma))
    delta_star = system.delta / system.delta_scale / math.sqrt(T_star)
    weights = system.fractions[None, :] * system.chi * (system.sigma / system.mean_diameter) ** (d - 1)
    second_difference = d * (d + 2) / 8.0
    shape = (s, s)
    estimate = {key: np.zeros(shape) for key in ("z_M", "z_i", "z_j", "x_M", "x_i", "x_j")}
    variance = {key: np.zeros(shape) for key in estimate}
    for i in range(s):
        for j in range(s):
            x0 = rng.gamma(d / 2, size=samples)
            x1 = x0 + rng.exponential(size=samples)
            x2 = x1 + rng.exponential(size=samples)
            direction = rng.normal(size=(samples, d))
            direction /= np.linalg.norm(direction, axis=1, keepdims=True)
            y0 = rng.gamma(d / 2, size=samples)
            y1 = y0 + rng.exponential(size=samples)
            y2 = y1 + rng.exponential(size=samples)
            partner_direction = rng.normal(size=(samples, d))
            partner_direction /= np.linalg.norm(partner_direction, axis=1, keepdims=True)
            s_hat = rng.normal(size=(samples, d))
            s_hat /= np.linalg.norm(s_hat, axis=1, keepdims=True)

            def integrands(c1, c2):
                normal_g = np.sum(s_hat * (c1 - c2), axis=1)
                after, _ = _core.collide(float(system.masses[i]), float(system.masses[j]), float(system.alpha[i, j]),
                                         float(delta_star[i, j]), c1, c2, s_hat)
                flux = solid_angle(d) * np.where(normal_g > 0, normal_g, 0.0)
                before_sq, after_sq = np.sum(c1**2, axis=1), np.sum(after**2, axis=1)
                return flux * (after_sq - before_sq), flux * (after_sq**2 - before_sq**2)

            c1 = [direction * np.sqrt(x / theta[i])[:, None] for x in (x0, x1, x2)]
            c2 = [partner_direction * np.sqrt(y / theta[j])[:, None] for y in (y0, y1, y2)]
            base = integrands(c1[0], c2[0])
            own = [integrands(c1[k], c2[0]) for k in (1, 2)]
            partner = [integrands(c1[0], c2[k]) for k in (1, 2)]
            for m, (prefix, factor) in enumerate((("z", -(2.0 / d) * theta[i]),
                                                  ("x", -(4.0 / (d * (d + 2))) * theta[i] ** 2))):
                factor *= weights[i, j]
                samples_of = {
                    "M": base[m],
                    "i": second_difference * (own[1][m] - 2 * own[0][m] + base[m]),
                    "j": second_difference * (partner[1][m] - 2 * partner[0][m] + base[m]),
                }
                for part, values in samples_of.items():
                    estimate[f"{prefix}_{part}"][i, j] = factor * values.mean()
                    variance[f"{prefix}_{part}"][i, j] = factor**2 * values.var() / samples

    def assemble(prefix, table):
        vector = table[f"{prefix}_M"].sum(axis=1)
        matrix = table[f"{prefix}_j"].copy()
        matrix[np.diag_indices(s)] += table[f"{prefix}_i"].sum(axis=1)
        return vector, matrix

    z0, Z = assemble("z", estimate)
    x0, X = assemble("x", estimate)
    z0_var, Z_var = assemble("z", variance)
    x0_var, X_var = assemble("x", variance)
    errors = [np.sqrt(v) for v in (z0_var, Z_var, x0_var, X_var)]
    return (z0, Z, x0, X), errors


def term_sizes(system, gamma, T_star):
    """The size of the terms that make up z0, Z, x0, X: every pair polynomial of
    sonine.pair_moments split into its powers of ε (the dissipative part ε⁰ and the injection
    parts ε¹…ε⁴), summed in absolute value with the absolute prefactors. Shapes as the
    coefficients."""
    d, s = system.dim, system.species
    p = system.mean_mass * np.asarray(gamma) / system.masses
    w = p[:, None] + p[None, :]
    r = p[:, None] / w
    mu = system.masses[None, :] / (system.masses[:, None] + system.masses[None, :])
    kick = mu * (1 + system.alpha)
    eps = 2 * mu * system.delta / system.delta_scale / math.sqrt(T_star) / np.sqrt(w)
    nodes = np.arange(5.0)  # a quartic in ε is fixed by 5 values: recover its coefficients
    values = np.array([sonine.pair_moments(d, r, kick, node * np.ones_like(eps)) for node in nodes])  # (5, 6, s, s)
    coefficients = np.linalg.solve(np.vander(nodes, 5, increasing=True), values.reshape(5, -1)).reshape(values.shape)
    parts = np.sum(np.abs(coefficients * eps[None, None] ** np.arange(5)[:, None, None, None]), axis=0)  # (6, s, s)
    weights = system.fractions[None, :] * system.chi * (system.sigma / system.mean_diameter) ** (d - 1)
    prefactor = math.pi ** ((d - 1) / 2) / math.gamma(d / 2) * weights
    second = (2.0 / d) * prefactor * w**1.5 / p[:, None]
    fourth = 4.0 / (d * (d + 2)) * prefactor * w**2.5 / p[:, None] ** 2
    sizes = []
    for factor, (m, own, partner) in ((second, parts[0:3]), (fourth, parts[3:6])):
        vector = np.sum(factor * m, axis=1)
        matrix = factor * partner
        matrix[np.diag_indices(s)] += np.sum(factor * own, axis=1)
        sizes += [vector, matrix]
    return sizes


@pytest.mark.parametrize("seed", range(4))
def test_closed_forms_agree_with_monte_carlo_of_the_collision_rule(seed):
    rng = np.random.default_rng(2000 + seed)
    system = random_system(rng, species=2 + seed % 2, dim=2 + (seed // 2) % 2)
    gamma = rng.uniform(0.3, 3.0, system.species)
    gamma /= np.sum(system.fractions * gamma)  # off the steady state
    T_star = rng.uniform(0.2, 5.0)
    estimates, errors = monte_carlo_coefficients(system, gamma, T_star, 500_000, rng)
    exact = sonine.moment_coefficients(system, gamma, T_star)
    names = ("z0", "Z", "x0", "X")
    for name, estimate, error, value in zip(names, estimates, errors, exact):
        # 4.5 standard errors on each of the 2s(s+1) numbers: a wrong term moves them by far more.
        assert np.all(np.abs(estimate - value) < 4.5 * error), (name, estimate, value, error)
    # Teeth: every Maxwellian error is below 2% of the size of the terms it is made of
    # (dissipative and injection parts of every pair), so a 10% mistake in any term would fail.
    # The Sonine matrices are noisier (a second difference); their errors stay below 4% of the
    # terms of the species' row — the polynomials themselves are pinned to 1e-7 by the
    # derivative identity above, this checks how they are assembled into ζ*_i and ξ*_i.
    for name, error, size in zip(names, errors, term_sizes(system, gamma, T_star)):
        if size.ndim == 1:
            assert np.all(error < 0.02 * size), (name, error / size)
        else:
            assert np.all(error < 0.04 * size.sum(axis=1, keepdims=True)), (name, error / size.sum(axis=1, keepdims=True))


# --- the steady state -----------------------------------------------------------------------------

@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("alpha", [0.3, 0.7, 0.95])
def test_mechanically_equivalent_species_reduce_to_one_component(dim, alpha):
    single = sonine.steady_state(System([1.3], [0.7], [1.0], dim=dim, phi=0.2, alpha=alpha, delta=1.0))
    assert single.residual < 1e-10 and single.kurtosis.shape == (1,)
    for species in (2, 3):
        mixture = System([1.3] * species, [0.7] * species, list(np.full(species, 1.0 / species)), dim=dim, phi=0.2,
                         alpha=alpha, delta=1.0)
        state = sonine.steady_state(mixture)
        np.testing.assert_allclose(state.gamma, 1.0, atol=1e-11)
        np.testing.assert_allclose(state.kurtosis, single.kurtosis[0], rtol=1e-9, atol=1e-12)
        # Same Δ*_ij = Δ/v_th, but Δ of eq. 3.8 is sqrt(pairs) here: T* scales as 1/pairs.
        pairs = species * (species + 1) // 2
        assert state.T_star * pairs == pytest.approx(single.T_star, rel=1e-10)


def test_one_component_steady_state_solves_both_moment_equations_directly():
    # s = 1: ξ* = 0 fixes a2 = −M4/(S4i+S4j) and ζ* = 0 then fixes Δ*; without the pole, the
    # condition is M2 (S4i+S4j) − M4 (S2i+S2j) = 0. Its first root above Δ* = 0 (the branch of
    # the Maxwellian root M2 = 0, eq. 3.4) by bisection, against the mixture solver.
    from scipy import optimize

    for dim in (2, 3):
        for alpha in (0.3, 0.6, 0.9):
            b = 0.5 * (1 + alpha)

            def parts(delta_star):
                eps = delta_star / math.sqrt(2.0)  # ε = 2μΔ*/sqrt(w), μ = 1/2, w = 2
                m2, s2i, s2j, m4, s4i, s4j = sonine.pair_moments(dim, 0.5, b, eps)
                return float(m2 * (s4i + s4j) - m4 * (s2i + s2j)), float(-m4 / (s4i + s4j))

            grid = np.linspace(1e-4, 3.0, 3001)
            values = np.array([parts(x)[0] for x in grid])
            first = int(np.nonzero(np.sign(values[1:]) != np.sign(values[:-1]))[0][0])
            root = optimize.brentq(lambda x: parts(x)[0], grid[first], grid[first + 1], xtol=1e-15)
            state = sonine.steady_state(System([1.0], [1.0], [1.0], dim=dim, alpha=alpha, delta=1.0))
            assert state.T_star == pytest.approx(1.0 / root**2, rel=1e-10)
            assert state.kurtosis[0] == pytest.approx(parts(root)[1], rel=1e-9)


@pytest.mark.parametrize("lam", [0.0, 0.9, 2.0])
@pytest.mark.parametrize("alpha", [0.4, 0.8])
def test_case_two_has_equal_temperatures_and_kurtoses(lam, alpha):
    state = sonine.steady_state(case_two(lam, alpha))
    assert state.T_ratio == pytest.approx(1.0, abs=1e-12)
    assert state.kurtosis[0] == pytest.approx(state.kurtosis[1], abs=1e-12)


@pytest.mark.parametrize("builder", [
    lambda phi: case_one(3.0, 1.0, 0.6, phi),
    lambda phi: case_three(5.0, 0.7, phi),
])
def test_equal_sizes_equimolar_steady_state_does_not_depend_on_phi(builder):
    reference = sonine.steady_state(builder(0.0))
    for phi in (0.1, 0.4):
        state = sonine.steady_state(builder(phi))
        assert state.T_star == pytest.approx(reference.T_star, rel=1e-10)
        np.testing.assert_allclose(state.kurtosis, reference.kurtosis, rtol=1e-9)


@pytest.mark.parametrize("sonine_order", [1, 2])
def test_relabelling_species_permutes_the_results(sonine_order):
    rng = np.random.default_rng(8)
    for dim in (2, 3):
        masses, diameters = rng.uniform(0.3, 5, 3), rng.uniform(0.5, 2, 3)
        fractions = rng.dirichlet(np.ones(3))
        alpha = rng.uniform(0.5, 1.0, (3, 3)); alpha = np.minimum(alpha, alpha.T)
        delta = rng.uniform(0.0, 3.0, (3, 3)); delta = delta + delta.T
        order = [2, 0, 1]
        system = System(masses, diameters, fractions, dim=dim, phi=0.15, alpha=alpha, delta=delta)
        permuted = System(masses[order], diameters[order], fractions[order], dim=dim, phi=0.15,
                          alpha=alpha[np.ix_(order, order)], delta=delta[np.ix_(order, order)])
        a, b = sonine.steady_state(system, order=sonine_order), sonine.steady_state(permuted, order=sonine_order)
        assert a.T_star == pytest.approx(b.T_star, rel=1e-10)
        np.testing.assert_allclose(a.gamma[order], b.gamma, rtol=1e-10)
        np.testing.assert_allclose(a.kurtosis[order], b.kurtosis, rtol=1e-9, atol=1e-12)
        if sonine_order == 2:
            np.testing.assert_allclose(a.a3[order], b.a3, rtol=1e-9, atol=1e-12)


def test_kurtoses_vanish_in_the_elastic_limit():
    # α → 1 with Δ > 0: T* → ∞, Δ* → 0, the collisions become elastic and the Maxwellian exact.
    previous = None
    for alpha in (0.9, 0.99, 0.999):
        state = sonine.steady_state(case_one(2.0, 1.5, alpha))
        size = np.max(np.abs(state.kurtosis))
        if previous is not None:
            assert size < 0.2 * previous
        previous = size
    assert previous < 1e-3


def test_dispatch_through_theory_and_result_fields():
    system = case_one(0.5, 2.0, 0.7)
    state = theory.steady_state(system, approximation="sonine")
    direct = sonine.steady_state(system)
    assert state.approximation == "sonine" and state.converged
    assert state.T_star == direct.T_star and np.all(state.kurtosis == direct.kurtosis)
    assert state.T_ratio == pytest.approx(state.gamma[0] / state.gamma[1])
    np.testing.assert_allclose(state.temperatures, state.gamma * state.T_star)
    assert state.to_dict()["kurtosis"] == [float(k) for k in state.kurtosis]
    zeta, xi = sonine.moment_rates(system, state.gamma, state.T_star, state.kurtosis)
    assert max(np.max(np.abs(zeta)), np.max(np.abs(xi))) == pytest.approx(state.residual, abs=1e-15)
    batch = theory.steady_states([system, case_two(2.0, 0.5)], approximation="sonine")
    assert batch[0].T_star == pytest.approx(direct.T_star, rel=1e-12)
    with pytest.raises(ValueError, match="approximation"):
        theory.steady_state(system, approximation="gaussian")


def test_sonine_closes_part_of_the_gap_the_maxwellian_theory_leaves():
    # Case I, m1/m2 = 1/2, σ1 = 2σ2 (the paper's DSMC kurtoses are negative, larger for the
    # large species, and grow with inelasticity): the Sonine theory predicts exactly that.
    sizes = []
    for alpha in (0.9, 0.7, 0.5, 0.4):
        state = sonine.steady_state(case_one(0.5, 2.0, alpha))
        assert np.all(state.kurtosis < 0) and state.kurtosis[0] < state.kurtosis[1]
        sizes.append(-state.kurtosis[0])
    assert all(a < b for a, b in zip(sizes, sizes[1:]))


def test_no_steady_state_is_said_clearly():
    with pytest.raises(theory.NoSteadyStateError, match="cools forever"):
        sonine.steady_state(System([1.0, 2.0], [1.0, 1.0], [0.5, 0.5], alpha=0.8, delta=0.0))
    with pytest.raises(theory.NoSteadyStateError, match="heats forever"):
        sonine.steady_state(System([1.0, 2.0], [1.0, 1.0], [0.5, 0.5], alpha=1.0, delta=1.0))
    # A trace species heated only by its own (rare) collisions: kicks of ~37 thermal speeds,
    # far outside the reach of a one-polynomial correction to the Gaussian.
    trace = System([0.4947, 0.8137], [0.8175, 2.4125], [0.9986, 0.0014], dim=3, phi=0.04,
                   alpha=[[0.942, 0.5627], [0.5627, 0.5702]], delta=[[0.0, 0.0], [0.0, 2.2403]])
    with pytest.raises(theory.NoSteadyStateError, match="first Sonine approximation has no steady state"):
        sonine.steady_state(trace)
    [result] = sonine.steady_states([trace], strict=False)
    assert isinstance(result, theory.NoSteadyStateError)


def test_robust_over_random_mixtures():
    systems = random_systems(20261214, 300)
    # The branch is lost only for a few strongly non-Gaussian mixtures (docs/sonine.md).
    assert check_sweep(systems, order=1) <= 0.05 * len(systems)


@pytest.mark.validation
def test_robust_over_2000_random_mixtures():
    systems = random_systems(20261213, 2000)
    assert check_sweep(systems, order=1) <= 0.05 * len(systems)


def test_validity_warning_for_kurtoses_outside_the_positive_range():
    systems = random_systems(20261213, 300)
    with pytest.warns(sonine.SonineValidityWarning, match="not reliable"):
        results = sonine.steady_states(systems, strict=False)
    low, high = sonine.kurtosis_range(2)
    assert any(not isinstance(r, Exception) and r.system.dim == 2 and np.any(r.kurtosis > high) for r in results)
    with warnings.catch_warnings():
        warnings.simplefilter("error", sonine.SonineValidityWarning)
        sonine.steady_states([case_one(r, 1.0, a) for r in (0.5, 2.0, 10.0) for a in (0.4, 0.9)])


# --- command line -----------------------------------------------------------------------------------

def test_cli_sonine_json(tmp_path):
    path = tmp_path / "system.toml"
    case_one(10.0, 1.0, 0.7).save(path)
    run = subprocess.run([sys.executable, "-m", "deltamix.cli", "theory", str(path), "--approximation", "sonine", "--json"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    data = json.loads(run.stdout)
    state = sonine.steady_state(case_one(10.0, 1.0, 0.7))
    assert data["approximation"] == "sonine" and data["kurtosis"] == pytest.approx(list(state.kurtosis), rel=1e-12)
    assert data["T_star"] == pytest.approx(state.T_star, rel=1e-12)
    maxwell = subprocess.run([sys.executable, "-m", "deltamix.cli", "theory", str(path), "--json"],
                             capture_output=True, text=True)
    assert "kurtosis" not in json.loads(maxwell.stdout)
    bad = subprocess.run([sys.executable, "-m", "deltamix.cli", "theory", str(path), "--approximation", "gauss"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stdout == "" and len(bad.stderr.strip().splitlines()) == 1
