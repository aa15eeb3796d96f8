"""The second Sonine approximation (deltamix.theory.sonine, order=2: a2 and a3) against exact limits, the
first Sonine approximation it extends, the symmetry of the linearised elastic collision operator,
and a Monte Carlo quadrature of the collision rule of crates/core with Sonine-corrected
distributions."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import integrate, optimize

from deltamix import System, _core, theory
from deltamix.paper.cases import case_one, case_three, case_two
from deltamix.theory import _sonine_pairs, sonine

from sonine_helpers import check_sweep, random_systems, steady_state_residual
from test_sonine import solid_angle
from test_theory import random_system


def s3_polynomial(dim, x):
    return -x**3 / 6 + (dim + 4) * x**2 / 4 - (dim + 2) * (dim + 4) * x / 8 + dim * (dim + 2) * (dim + 4) / 48


# --- the distribution -------------------------------------------------------------------------------

@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("a2, a3", [(-0.1, 0.03), (0.05, -0.2), (0.3, 0.1)])
def test_a3_keeps_norm_temperature_and_kurtosis_and_sets_the_sixth_moment(dim, a2, a3):
    # φ(c) = φ_M(c)[1 + a2 S2(θc²) + a3 S3(θc²)]: S3 is orthogonal to 1, x and x², so only ⟨c⁶⟩
    # moves: d²⟨c⁶⟩/((d+2)(d+4)⟨c²⟩³) = 1 + 3a2 − a3 (radial quadrature, θ = 0.8).
    theta = 0.8
    shell = solid_angle(dim)

    def moment(k):
        integrand = lambda c: shell * c ** (dim - 1 + k) * (theta / math.pi) ** (dim / 2) * math.exp(-theta * c * c) * float(
            sonine.sonine_distribution_factor(dim, theta * c * c, a2, a3))
        return integrate.quad(integrand, 0, np.inf, epsabs=0, epsrel=1e-13)[0]

    norm, second, fourth, sixth = (moment(k) for k in (0, 2, 4, 6))
    assert norm == pytest.approx(1.0, abs=1e-12)
    assert second == pytest.approx(dim / (2 * theta), rel=1e-12)
    assert dim * fourth / ((dim + 2) * second**2) - 1 == pytest.approx(a2, abs=1e-12)
    assert dim**2 * sixth / ((dim + 2) * (dim + 4) * second**3) == pytest.approx(1 + 3 * a2 - a3, abs=1e-12)
    x = np.linspace(0, 10, 7)
    np.testing.assert_allclose(sonine.sonine_distribution_factor(dim, x, 0.0, 1.0) - 1, s3_polynomial(dim, x), atol=1e-12)


# --- the closed forms ---------------------------------------------------------------------------------

def test_generated_polynomials_with_a3_zero_are_the_first_sonine_ones():
    # The derivation generates all 15 pair polynomials independently; the six of the first Sonine
    # approximation must be the hand-transcribed ones of sonine.pair_moments.
    rng = np.random.default_rng(17)
    r, b, eps = rng.uniform(0.02, 0.98, 200), rng.uniform(0.05, 1.95, 200), rng.uniform(0.0, 4.0, 200)
    for dim in (2, 3):
        generated = dict(zip(_sonine_pairs.NAMES, _sonine_pairs.pair_polynomials(float(dim), r, b, eps)))
        transcribed = sonine.pair_moments(dim, r, b, eps)
        for name, old in zip(("M2", "A2i2", "A2j2", "M4", "A2i4", "A2j4"), transcribed):
            scale = np.maximum(np.abs(old), 1e-3 * np.max(np.abs(old)))
            np.testing.assert_allclose(generated[name], old, rtol=0, atol=1e-12 * np.max(np.abs(old)))
            assert np.all(np.abs(generated[name] - old) <= 1e-11 * scale), name


def test_with_a3_zero_the_rates_are_the_first_sonine_rates():
    rng = np.random.default_rng(12)
    for _ in range(40):
        system = random_system(rng)
        s = system.species
        gamma = rng.uniform(0.2, 5.0, s)
        gamma /= np.sum(system.fractions * gamma)
        T_star = 10 ** rng.uniform(-2, 2)
        a2 = rng.uniform(-0.3, 0.3, s)
        zeta, xi, _ = sonine.second_order_rates(system, gamma, T_star, a2, np.zeros(s))
        zeta1, xi1 = sonine.moment_rates(system, gamma, T_star, a2)
        np.testing.assert_allclose(zeta, zeta1, rtol=1e-11, atol=1e-12 * np.max(np.abs(zeta1)))
        np.testing.assert_allclose(xi, xi1, rtol=1e-11, atol=1e-12 * np.max(np.abs(xi1)))
        # and with a2 = a3 = 0, ζ* is eq. 3.3
        zeta0, _, _ = sonine.second_order_rates(system, gamma, T_star, np.zeros(s), np.zeros(s))
        expected = theory.cooling_rates(system, gamma, T_star)
        np.testing.assert_allclose(zeta0, expected, rtol=1e-11, atol=1e-12 * np.max(np.abs(expected)))


def pair_part(dim, p, q, kick, inject, name):
    """C_d-free pair moment Φ[c^n](p, q) with the injection kick e = 2μΔ* fixed (dimensional)."""
    w = p + q
    order = int(name[-1])
    values = dict(zip(_sonine_pairs.NAMES, _sonine_pairs.pair_polynomials(float(dim), p / w, kick, inject / math.sqrt(w))))
    return w ** ((order + 1) / 2) * values[name]


@pytest.mark.parametrize("dim", [2, 3])
def test_sonine_parts_are_temperature_derivatives_of_the_maxwellian_part(dim):
    # φ_M L_n(c²/p) = (−1)^n (p^n/n!) ∂^n_p φ_M (docs/sonine.md §8): the a2 parts are (p²/2)∂²_p and
    # the a3 parts −(p³/6)∂³_p of the Maxwellian part. Central stencils with O(h⁴) error.
    rng = np.random.default_rng(30 + dim)
    for _ in range(12):
        p, q = rng.uniform(0.3, 3.0, 2)
        kick, inject = rng.uniform(0.05, 1.9), rng.uniform(0.0, 3.0)
        for order in (2, 4, 6):
            for side, variable in (("i", p), ("j", q)):
                h = 2e-2 * variable

                def f(k):
                    shift = k * h
                    return pair_part(dim, p + shift if side == "i" else p, q + shift if side == "j" else q, kick, inject,
                                     f"M{order}")

                second = (-f(2) + 16 * f(1) - 30 * f(0) + 16 * f(-1) - f(-2)) / (12 * h * h)
                third = (-f(3) + 8 * f(2) - 13 * f(1) + 13 * f(-1) - 8 * f(-2) + f(-3)) / (8 * h**3)
                for n, value in ((2, variable**2 / 2 * second), (3, -variable**3 / 6 * third)):
                    exact = pair_part(dim, p, q, kick, inject, f"A{n}{side}{order}")
                    scale = max(abs(f(0)), abs(exact))
                    assert value == pytest.approx(exact, abs=2e-6 * scale), (order, side, n)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("alpha", [0.2, 0.6, 0.95])
def test_one_component_without_injection_cools_as_one_plus_3a2_16_plus_a3_64(dim, alpha):
    system = System([1.0], [1.0], [1.0], dim=dim, phi=0.25, alpha=alpha, delta=0.0)
    chi = system.chi[0, 0]
    haff = math.sqrt(2) * math.pi ** ((dim - 1) / 2) / (dim * math.gamma(dim / 2)) * chi * (1 - alpha**2)
    for a2, a3 in ((-0.2, 0.1), (0.0, 0.3), (0.1, -0.25)):
        zeta, _, _ = sonine.second_order_rates_at(system, [1.0], np.zeros((1, 1)), [a2], [a3])
        assert zeta[0] == pytest.approx(haff * (1 + 3 * a2 / 16 + a3 / 64), rel=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_elastic_one_component_linearised_operator_is_symmetric_and_dissipative(dim):
    # α = 1, Δ = 0: the rates are the Sonine moments of the linearised Boltzmann operator L, which
    # is self-adjoint under the Maxwellian weight and negative on everything but 1, c, c².
    # With x = c² (θ = 1): c⁴ = 2S2 + (invariants) and c⁶ = −6S3 + 3(d+4)S2 + (invariants), so
    #   ∫c⁴ L[S2] = 2⟨S2 L S2⟩, ∫c⁴ L[S3] = 2⟨S2 L S3⟩, ∫c⁶ L[S2] = −6⟨S3 L S2⟩ + 3(d+4)⟨S2 L S2⟩,
    #   ∫c⁶ L[S3] = −6⟨S3 L S3⟩ + 3(d+4)⟨S2 L S3⟩,
    # and the Gram matrix ⟨S_n L S_m⟩ must be symmetric and negative definite — a relation between
    # the a3 part of ξ* and the a2 part of η* that no single polynomial can satisfy by accident.
    system = System([1.0], [1.0], [1.0], dim=dim, alpha=1.0, delta=0.0)
    z0, Z, x0, X, y0, Y = sonine.second_order_coefficients_at(system, [1.0], np.zeros((1, 1)))
    np.testing.assert_allclose([z0[0], x0[0], y0[0], Z[0, 0], Z[0, 1]], 0.0, atol=1e-14)
    four = -X[0] * dim * (dim + 2) / 4  # ∫c⁴ J[a·S] per unit a: ξ* = −(4/(d(d+2)))∫c⁴J
    six = -Y[0] * dim * (dim + 2) * (dim + 4) / 8
    g22, g23 = four[0] / 2, four[1] / 2
    g32 = (six[0] - 3 * (dim + 4) * g22) / -6
    g33 = (six[1] - 3 * (dim + 4) * g23) / -6
    assert g32 == pytest.approx(g23, rel=1e-12)
    gram = np.array([[g22, g23], [g32, g33]])
    assert np.all(np.linalg.eigvalsh(0.5 * (gram + gram.T)) < 0)


def test_elastic_mixture_conserves_energy_at_second_order():
    rng = np.random.default_rng(9)
    for _ in range(20):
        system = random_system(rng).replace(alpha=1.0, delta=0.0)
        s = system.species
        # Equal temperatures and Maxwellians: equilibrium. Zero up to rounding of the terms, whose
        # size is that of the coefficient matrices (the sixth-moment ones are the largest).
        z0, Z, x0, X, y0, Y = sonine.second_order_coefficients_at(system, np.ones(s), np.zeros((s, s)))
        for vector, matrix in ((z0, Z), (x0, X), (y0, Y)):
            np.testing.assert_allclose(vector, 0.0, atol=1e-13 * np.max(np.abs(matrix)))
        gamma = rng.uniform(0.2, 5.0, s)
        gamma /= np.sum(system.fractions * gamma)
        zeta, _, _ = sonine.second_order_rates_at(system, gamma, np.zeros((s, s)), rng.uniform(-0.4, 0.4, s),
                                                  rng.uniform(-0.4, 0.4, s))
        assert np.sum(system.fractions * gamma * zeta) == pytest.approx(0.0, abs=1e-13 * np.max(np.abs(gamma * zeta)))


# --- Monte Carlo quadrature of the collision rule -------------------------------------------------------

def monte_carlo_second_order(system, gamma, T_star, samples, rng):
    """Estimates (and standard errors) of z0, Z, x0, X, y0, Y of sonine.second_order_coefficients
    from the definitions, with c1' from the compiled collision rule and σ̂ uniform. The Sonine
    weights are sampled exactly: ⟨F x^k⟩_M ∝ ⟨F⟩ over x ~ Gamma(d/2 + k), so
    ⟨F S2⟩_M = d(d+2)/8 [F2 − 2F1 + F0] and ⟨F S3⟩_M = d(d+2)(d+4)/48 [−F3 + 3F2 − 3F1 + F0],
    with coupled radii x_{k+1} = x_k + Exp(1) sharing direction, partner and σ̂."""
    d, s = system.dim, system.species
    theta = system.masses / (system.mean_mass * np.asarray(gamma))
    delta_star = system.delta / system.delta_scale / math.sqrt(T_star)
    weights = system.fractions[None, :] * system.chi * (system.sigma / system.mean_diameter) ** (d - 1)
    norms = (d / 2, d * (d + 2) / 4, d * (d + 2) * (d + 4) / 8)  # ⟨x^n⟩ under Gamma(d/2), n = 1, 2, 3
    estimates = [np.zeros(s), np.zeros((s, 2 * s)), np.zeros(s), np.zeros((s, 2 * s)), np.zeros(s), np.zeros((s, 2 * s))]
    variances = [np.zeros_like(e) for e in estimates]

    def unit(n):
        v = rng.normal(size=(n, d))
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    for i in range(s):
        for j in range(s):
            radii1 = np.cumsum([rng.gamma(d / 2, size=samples)] + [rng.exponential(size=samples) for _ in range(3)], axis=0)
            radii2 = np.cumsum([rng.gamma(d / 2, size=samples)] + [rng.exponential(size=samples) for _ in range(3)], axis=0)
            direction1, direction2, s_hat = unit(samples), unit(samples), unit(samples)

            def moments(k1, k2):
                c1 = direction1 * np.sqrt(radii1[k1] / theta[i])[:, None]
                c2 = direction2 * np.sqrt(radii2[k2] / theta[j])[:, None]
                normal_g = np.sum(s_hat * (c1 - c2), axis=1)
                after, _ = _core.collide(float(system.masses[i]), float(system.masses[j]), float(system.alpha[i, j]),
                                         float(delta_star[i, j]), c1, c2, s_hat)
                flux = solid_angle(d) * np.where(normal_g > 0, normal_g, 0.0)
                before_sq, after_sq = np.sum(c1**2, axis=1), np.sum(after**2, axis=1)
                return [flux * (after_sq**n - before_sq**n) for n in (1, 2, 3)]

            base = moments(0, 0)
            own = [base] + [moments(k, 0) for k in (1, 2, 3)]
            partner = [base] + [moments(0, k) for k in (1, 2, 3)]
            for m in range(3):
                factor = -weights[i, j] * theta[i] ** (m + 1) / norms[m]  # −K_ij/⟨c^{2m+2}⟩_M,i
                samples_of = {
                    "M": base[m],
                    (2, "i"): d * (d + 2) / 8 * (own[2][m] - 2 * own[1][m] + own[0][m]),
                    (2, "j"): d * (d + 2) / 8 * (partner[2][m] - 2 * partner[1][m] + partner[0][m]),
                    (3, "i"): d * (d + 2) * (d + 4) / 48 * (-own[3][m] + 3 * own[2][m] - 3 * own[1][m] + own[0][m]),
                    (3, "j"): d * (d + 2) * (d + 4) / 48 * (-partner[3][m] + 3 * partner[2][m] - 3 * partner[1][m]
                                                            + partner[0][m]),
                }
                vector, matrix = estimates[2 * m], estimates[2 * m + 1]
                vector_var, matrix_var = variances[2 * m], variances[2 * m + 1]
                vector[i] += factor * samples_of["M"].mean()
                vector_var[i] += factor**2 * samples_of["M"].var() / samples
                for k, n in enumerate((2, 3)):
                    for side, column in (("i", k * s + i), ("j", k * s + j)):
                        values = samples_of[(n, side)]
                        matrix[i, column] += factor * values.mean()
                        matrix_var[i, column] += factor**2 * values.var() / samples
    return estimates, [np.sqrt(v) for v in variances]


@pytest.mark.parametrize("seed", range(4))
def test_second_order_closed_forms_agree_with_monte_carlo_of_the_collision_rule(seed):
    rng = np.random.default_rng(3000 + seed)
    system = random_system(rng, species=2 + seed % 2, dim=2 + (seed // 2) % 2)
    gamma = rng.uniform(0.3, 3.0, system.species)
    gamma /= np.sum(system.fractions * gamma)  # off the steady state
    T_star = rng.uniform(0.2, 5.0)
    estimates, errors = monte_carlo_second_order(system, gamma, T_star, 400_000, rng)
    exact = sonine.second_order_coefficients(system, gamma, T_star)
    names = ("z0", "Z", "x0", "X", "y0", "Y")
    for name, estimate, error, value in zip(names, estimates, errors, exact):
        # 4.5 standard errors on each number (the diagonal of Z etc. sums several pairs' variances).
        assert np.all(np.abs(estimate - value) < 4.5 * error), (name, estimate, value, error)
    # Teeth: each number is the sum of a dissipative part (Δ* = 0) and an injection part that may
    # nearly cancel; the errors must be small against the size of those parts, so that a 10%
    # mistake in a term would fail. The new numbers: y0 below 3% of its size; the a3 columns of X
    # and all of Y below 7% of the row's size (noisier: second and third differences). The a2
    # columns of Z and X are the first-Sonine ones exactly (test above), pinned by
    # test_sonine.py's quadrature; the a3 column of Z is small (1/64 of ζ in one component,
    # pinned analytically above) and only checked for agreement here. A 10% error in an a3 part
    # alone (A3i_n, A3j_n) is below this resolution (mutation-checked: not caught); those parts
    # are pinned by the derivative test above, which catches it for every one of them.
    s = system.species
    dissipative = sonine.second_order_coefficients_at(system, gamma, np.zeros((s, s)))
    size = {name: np.abs(part) + np.abs(value - part) for name, value, part in zip(names, exact, dissipative)}
    error = dict(zip(names, errors))
    assert np.all(error["y0"] < 0.03 * size["y0"]), error["y0"] / size["y0"]
    for name, columns in (("X", slice(s, 2 * s)), ("Y", slice(0, 2 * s))):
        row = size[name].sum(axis=1, keepdims=True)
        assert np.all(error[name][:, columns] < 0.07 * row), (name, error[name][:, columns] / row)


# --- the steady state -----------------------------------------------------------------------------------

@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("alpha", [0.3, 0.7, 0.95])
def test_second_order_mechanically_equivalent_species_reduce_to_one_component(dim, alpha):
    single = sonine.steady_state(System([1.3], [0.7], [1.0], dim=dim, phi=0.2, alpha=alpha, delta=1.0), order=2)
    assert single.residual < 1e-10 and single.a3.shape == (1,) and single.approximation == "sonine2"
    for species in (2, 3):
        mixture = System([1.3] * species, [0.7] * species, list(np.full(species, 1.0 / species)), dim=dim, phi=0.2,
                         alpha=alpha, delta=1.0)
        state = sonine.steady_state(mixture, order=2)
        np.testing.assert_allclose(state.gamma, 1.0, atol=1e-11)
        np.testing.assert_allclose(state.kurtosis, single.kurtosis[0], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(state.a3, single.a3[0], rtol=1e-9, atol=1e-12)
        pairs = species * (species + 1) // 2
        assert state.T_star * pairs == pytest.approx(single.T_star, rel=1e-10)


def test_second_order_one_component_steady_state_solves_the_three_moment_equations_directly():
    # s = 1: ξ* = η* = 0 fix (a2, a3) linearly for each Δ*; ζ* = 0 then fixes Δ*. The root on the
    # branch of the Maxwellian one (eq. 3.4), by bisection near it, against the mixture solver.
    for dim in (2, 3):
        for alpha in (0.3, 0.6, 0.9):
            system = System([1.0], [1.0], [1.0], dim=dim, alpha=alpha, delta=1.0)

            def zeta_at(delta_star):
                z0, Z, x0, X, y0, Y = sonine.second_order_coefficients_at(system, [1.0], np.array([[delta_star]]))
                a = np.linalg.solve(np.vstack([X, Y]), -np.concatenate([x0, y0]))
                return float(z0[0] + Z[0] @ a), a

            maxwell = 1.0 / math.sqrt(theory.steady_state(system).T_star)
            root = optimize.brentq(lambda x: zeta_at(x)[0], 0.7 * maxwell, 1.3 * maxwell, xtol=1e-15)
            state = sonine.steady_state(system, order=2)
            assert state.T_star == pytest.approx(1.0 / root**2, rel=1e-10)
            a = zeta_at(root)[1]
            assert state.kurtosis[0] == pytest.approx(a[0], rel=1e-9) and state.a3[0] == pytest.approx(a[1], rel=1e-9)
            assert steady_state_residual(system, state, order=2) < 1e-10


@pytest.mark.parametrize("lam", [0.0, 0.9, 2.0])
@pytest.mark.parametrize("alpha", [0.4, 0.8])
def test_second_order_case_two_has_equal_temperatures_and_coefficients(lam, alpha):
    state = sonine.steady_state(case_two(lam, alpha), order=2)
    assert state.T_ratio == pytest.approx(1.0, abs=1e-12)
    assert state.kurtosis[0] == pytest.approx(state.kurtosis[1], abs=1e-12)
    assert state.a3[0] == pytest.approx(state.a3[1], abs=1e-12)


def test_second_order_coefficients_vanish_in_the_elastic_limit():
    previous = None
    for alpha in (0.9, 0.99, 0.999):
        state = sonine.steady_state(case_one(2.0, 1.5, alpha), order=2)
        size = max(np.max(np.abs(state.kurtosis)), np.max(np.abs(state.a3)))
        if previous is not None:
            assert size < 0.2 * previous
        previous = size
    assert previous < 1e-3


def test_second_order_dispatch_json_and_cli(tmp_path):
    system = case_one(0.5, 2.0, 0.7)
    state = theory.steady_state(system, approximation="sonine2")
    direct = sonine.steady_state(system, order=2)
    assert state.approximation == "sonine2" and state.converged
    assert state.T_star == direct.T_star and np.all(state.a3 == direct.a3)
    assert steady_state_residual(system, state, order=2) == pytest.approx(state.residual, abs=1e-15)
    data = state.to_dict()
    assert data["kurtosis"] == [float(k) for k in state.kurtosis] and data["a3"] == [float(a) for a in state.a3]
    assert "a3" not in theory.steady_state(system, approximation="sonine").to_dict()  # first Sonine unchanged
    with pytest.raises(ValueError, match="order"):
        sonine.steady_state(system, order=3)
    path = tmp_path / "system.toml"
    system.save(path)
    run = subprocess.run([sys.executable, "-m", "deltamix.cli", "theory", str(path), "--approximation", "sonine2",
                          "--json"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    cli = json.loads(run.stdout)
    assert cli["approximation"] == "sonine2" and cli["T_star"] == pytest.approx(state.T_star, rel=1e-12)
    assert cli["kurtosis"] == pytest.approx(list(state.kurtosis), rel=1e-12)
    assert cli["a3"] == pytest.approx(list(state.a3), rel=1e-12)
    table = subprocess.run([sys.executable, "-m", "deltamix.cli", "theory", str(path), "--approximation", "sonine2"],
                           capture_output=True, text=True)
    assert table.returncode == 0 and "a3_i" in table.stdout and "|η*_i|" in table.stdout


def test_second_order_no_steady_state_is_said_clearly():
    with pytest.raises(theory.NoSteadyStateError, match="cools forever"):
        sonine.steady_state(System([1.0, 2.0], [1.0, 1.0], [0.5, 0.5], alpha=0.8, delta=0.0), order=2)
    with pytest.raises(theory.NoSteadyStateError, match="heats forever"):
        sonine.steady_state(System([1.0, 2.0], [1.0, 1.0], [0.5, 0.5], alpha=1.0, delta=1.0), order=2)
    trace = System([0.4947, 0.8137], [0.8175, 2.4125], [0.9986, 0.0014], dim=3, phi=0.04,
                   alpha=[[0.942, 0.5627], [0.5627, 0.5702]], delta=[[0.0, 0.0], [0.0, 2.2403]])
    with pytest.raises(theory.NoSteadyStateError, match="second Sonine approximation has no steady state"):
        sonine.steady_state(trace, order=2)


def test_second_order_robust_over_random_mixtures():
    systems = random_systems(20261214, 300)
    assert check_sweep(systems, order=2) <= 0.05 * len(systems)


@pytest.mark.validation
def test_second_order_robust_over_2000_random_mixtures():
    systems = random_systems(20261213, 2000)
    assert check_sweep(systems, order=2) <= 0.05 * len(systems)


@pytest.mark.validation
def test_generated_module_is_what_the_derivation_generates():
    # docs/sonine_derivation.py re-derives every polynomial with sympy and exits non-zero if
    # python/deltamix/_sonine_pairs.py differs from what it would write (about 1.5 minutes).
    pytest.importorskip("sympy")
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "docs" / "sonine_derivation.py"
    run = subprocess.run([sys.executable, str(script), "--skip-direct"], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    assert "_sonine_pairs.py is up to date" in run.stdout
