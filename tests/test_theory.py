"""The Maxwellian Enskog theory (eq. 3.3) against its exact limits and against the collision
rule itself (Monte Carlo quadrature of eq. 2.8 with the rule of crates/core)."""

import math

import numpy as np
import pytest

from deltamix import System, _core, theory
from deltamix.paper.cases import case_one, case_three, case_two
from deltamix.theory import maxwellian


def eq_3_4_T_star(alpha, chi_free_delta_count):
    """Mechanically equivalent species: ζ* ∝ 1 − α² − 2Δ*² − √(2π) α Δ* = 0 for Δ*, and with all
    Δ_ij = 1 the Δ of eq. 3.8 is sqrt(number of pairs i ≤ j), so T* = 1/(pairs · Δ*²)."""
    root = (-math.sqrt(2 * math.pi) * alpha + math.sqrt(2 * math.pi * alpha**2 + 8 * (1 - alpha**2))) / 4
    return 1.0 / (chi_free_delta_count * root**2)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("species", [1, 2, 3])
@pytest.mark.parametrize("alpha", [0.3, 0.7, 0.99])
def test_mechanically_equivalent_species_follow_eq_3_4(dim, species, alpha):
    system = System([1.3] * species, [0.7] * species, [1.0 / species] * species, dim=dim, phi=0.2, alpha=alpha, delta=1.0)
    state = theory.steady_state(system)
    np.testing.assert_allclose(state.gamma, 1.0, rtol=0, atol=1e-12)
    pairs = species * (species + 1) // 2
    assert state.T_star == pytest.approx(eq_3_4_T_star(alpha, pairs), rel=1e-12)
    assert state.converged and state.residual < 1e-10


def test_eq_3_4_cooling_rate_with_chi():
    # ζ* = √2 π^{(d−1)/2}/(dΓ(d/2)) χ (1 − α² − 2Δ*² − √(2π) α Δ*) at any Δ*, d.
    for dim in (2, 3):
        system = System([1.0, 1.0], [1.0, 1.0], [0.5, 0.5], dim=dim, phi=0.3, alpha=0.6, delta=1.0)
        chi = system.chi[0, 0]
        for delta_star in (0.0, 0.2, 1.1):
            rates = theory.cooling_rates_at(system, [1.0, 1.0], np.full((2, 2), delta_star))
            expected = (math.sqrt(2) * math.pi ** ((dim - 1) / 2) / (dim * math.gamma(dim / 2)) * chi
                        * (1 - 0.36 - 2 * delta_star**2 - math.sqrt(2 * math.pi) * 0.6 * delta_star))
            np.testing.assert_allclose(rates, expected, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("lam", [0.0, 0.5, 0.9, 2.0, 7.0])
@pytest.mark.parametrize("alpha", [0.4, 0.8])
def test_case_two_has_equal_temperatures(lam, alpha):
    state = theory.steady_state(case_two(lam, alpha))
    assert state.T_ratio == pytest.approx(1.0, abs=1e-12)


def test_case_two_temperature_grows_with_lambda():
    temperatures = [theory.steady_state(case_two(lam, 0.7)).T_star for lam in (0.0, 0.9, 2.0)]
    assert temperatures[0] < temperatures[1] < temperatures[2]


def test_case_three_species_one_is_colder():
    for lam in (2.0, 5.0, 10.0):
        assert theory.steady_state(case_three(lam, 0.7)).T_ratio < 1.0


@pytest.mark.parametrize("system_builder", [
    lambda phi: case_one(3.0, 1.0, 0.6, phi),
    lambda phi: case_three(5.0, 0.7, phi),
    lambda phi: System([1.0, 7.0], [1.0, 1.0], [0.5, 0.5], dim=3, phi=phi, alpha=[[0.5, 0.9], [0.9, 0.8]], delta=[[0.0, 1.0], [1.0, 2.0]]),
])
def test_equal_sizes_equimolar_steady_state_does_not_depend_on_phi(system_builder):
    reference = theory.steady_state(system_builder(0.0))
    for phi in (0.05, 0.2, 0.4):
        state = theory.steady_state(system_builder(phi))
        assert state.T_star == pytest.approx(reference.T_star, rel=1e-11)
        np.testing.assert_allclose(state.gamma, reference.gamma, rtol=1e-11)


def test_unequal_sizes_do_depend_on_phi():
    assert theory.steady_state(case_one(2.0, 2.0, 0.7, 0.3)).T_ratio != pytest.approx(
        theory.steady_state(case_one(2.0, 2.0, 0.7, 0.0)).T_ratio, rel=1e-4)


def test_relabelling_species_permutes_the_results():
    rng = np.random.default_rng(7)
    for dim in (2, 3):
        masses, diameters = rng.uniform(0.3, 5, 3), rng.uniform(0.5, 2, 3)
        fractions = rng.dirichlet(np.ones(3))
        alpha = rng.uniform(0.4, 1.0, (3, 3)); alpha = np.minimum(alpha, alpha.T)
        delta = rng.uniform(0.0, 3.0, (3, 3)); delta = delta + delta.T
        system = System(masses, diameters, fractions, dim=dim, phi=0.15, alpha=alpha, delta=delta)
        order = [2, 0, 1]
        permuted = System(masses[order], diameters[order], fractions[order], dim=dim, phi=0.15,
                          alpha=alpha[np.ix_(order, order)], delta=delta[np.ix_(order, order)])
        a, b = theory.steady_state(system), theory.steady_state(permuted)
        assert a.T_star == pytest.approx(b.T_star, rel=1e-11)
        np.testing.assert_allclose(a.gamma[order], b.gamma, rtol=1e-11)


def test_heavier_species_is_hotter_in_case_one():
    ratios = [theory.steady_state(case_one(r, 1.0, 0.7)).T_ratio for r in (1.0, 2.0, 5.0, 10.0)]
    assert ratios[0] == pytest.approx(1.0, abs=1e-12)
    assert all(a < b for a, b in zip(ratios, ratios[1:]))


def test_no_steady_state_is_said_clearly():
    with pytest.raises(theory.NoSteadyStateError, match="cools forever"):
        theory.steady_state(System([1.0, 2.0], [1.0, 1.0], [0.5, 0.5], alpha=0.8, delta=0.0))
    with pytest.raises(theory.NoSteadyStateError, match="heats forever"):
        theory.steady_state(System([1.0, 2.0], [1.0, 1.0], [0.5, 0.5], alpha=1.0, delta=1.0))


def random_system(rng, *, species=None, dim=None):
    """A random valid mixture of the issue's robustness sweep."""
    species = species or int(rng.integers(2, 4))
    dim = dim or int(rng.integers(2, 4))
    masses = 10 ** rng.uniform(-1, 1, species)
    diameters = rng.uniform(0.5, 3.0, species)
    fractions = rng.dirichlet(np.ones(species))
    fractions[-1] = 1.0 - fractions[:-1].sum()
    alpha = rng.uniform(0.3, 1.0, (species, species)); alpha = np.triu(alpha) + np.triu(alpha, 1).T
    delta = rng.uniform(0.0, 5.0, (species, species))
    delta[rng.random((species, species)) < 0.2] = 0.0
    delta = np.triu(delta) + np.triu(delta, 1).T
    if not np.any(delta > 0):
        delta[0, 0] = rng.uniform(0.1, 5.0)
    return System(masses, diameters, fractions, dim=dim, phi=rng.uniform(0.0, 0.4), alpha=alpha, delta=delta)


def test_robust_over_2000_random_mixtures():
    rng = np.random.default_rng(20261213)
    systems = [random_system(rng) for _ in range(2000)]
    states = theory.steady_states(systems)
    for system, state in zip(systems, states):
        rates = theory.cooling_rates(system, state.gamma, state.T_star)
        assert np.max(np.abs(rates)) < 1e-10, system
        assert state.converged and np.sum(system.fractions * state.gamma) == pytest.approx(1.0, abs=1e-13)
        assert np.all(state.gamma > 0) and state.T_star > 0


def test_batch_equals_one_at_a_time():
    rng = np.random.default_rng(3)
    systems = [random_system(rng) for _ in range(20)]
    for system, state in zip(systems, theory.steady_states(systems)):
        single = theory.steady_state(system)
        assert single.T_star == pytest.approx(state.T_star, rel=1e-9)


# --- the closed form against the collision rule ------------------------------------------------

def monte_carlo_cooling_rates(system, gamma, T_star, samples, rng):
    """ζ*_i = −(2/d) θ_i Σ_j x_j χ_ij (σ_ij/σ̄)^{d−1} E[∫dŝ Θ(ŝ·g)(ŝ·g)(c1'² − c1²)] (eqs. 2.16, a1),
    c1 ~ φ_M,i, c2 ~ φ_M,j, ŝ uniform on the unit sphere, c1' from the compiled collision rule.
    Returns the estimates and their standard errors."""
    d, s = system.dim, system.species
    theta = system.masses / (system.mean_mass * np.asarray(gamma))
    delta_star = system.delta / system.delta_scale / math.sqrt(T_star)
    solid_angle = 2 * math.pi ** (d / 2) / math.gamma(d / 2)
    estimates, errors = np.zeros(s), np.zeros(s)
    for i in range(s):
        variance = 0.0
        for j in range(s):
            c1 = rng.normal(0.0, math.sqrt(0.5 / theta[i]), (samples, d))
            c2 = rng.normal(0.0, math.sqrt(0.5 / theta[j]), (samples, d))
            s_hat = rng.normal(size=(samples, d))
            s_hat /= np.linalg.norm(s_hat, axis=1, keepdims=True)
            normal_g = np.sum(s_hat * (c1 - c2), axis=1)
            after, _ = _core.collide(float(system.masses[i]), float(system.masses[j]), float(system.alpha[i, j]),
                                     float(delta_star[i, j]), c1, c2, s_hat)
            integrand = solid_angle * np.where(normal_g > 0, normal_g, 0.0) * (np.sum(after**2, 1) - np.sum(c1**2, 1))
            prefactor = -(2.0 / d) * theta[i] * system.fractions[j] * system.chi[i, j] * (
                system.sigma[i, j] / system.mean_diameter) ** (d - 1)
            estimates[i] += prefactor * integrand.mean()
            variance += prefactor**2 * integrand.var() / samples
        errors[i] = math.sqrt(variance)
    return estimates, errors


@pytest.mark.parametrize("seed", range(6))
def test_closed_form_agrees_with_monte_carlo_of_the_collision_rule(seed):
    rng = np.random.default_rng(1000 + seed)
    system = random_system(rng, species=2 + seed % 2, dim=2 + (seed // 2) % 2)
    gamma = rng.uniform(0.3, 3.0, system.species)
    gamma /= np.sum(system.fractions * gamma)  # off the steady state
    T_star = rng.uniform(0.2, 5.0)
    estimate, error = monte_carlo_cooling_rates(system, gamma, T_star, 400_000, rng)
    exact = theory.cooling_rates(system, gamma, T_star)
    # Four standard errors: a wrong term in eq. 3.3 shifts ζ* by far more than this.
    assert np.all(np.abs(estimate - exact) < 4 * error), (estimate, exact, error)
    # The check has teeth: its error is below 2% of the size of each species' dissipative and
    # injection terms, so a 10% mistake in any one of them would fail it.
    a, b, c = maxwellian._Batch.of([system]).coefficients(gamma[None, :])
    t = 1.0 / math.sqrt(T_star)
    assert np.all(error < 0.02 * (np.abs(a) + np.abs(b * t) + np.abs(c * t * t))[0])


# --- the transient ------------------------------------------------------------------------------

def test_transient_relaxes_to_the_steady_state():
    system = case_one(0.5, 2.0, 0.7, 0.1)
    steady = theory.steady_state(system)
    unit = 0.5 * system.mean_mass * system.delta_scale**2
    result = theory.transient(system, [0.2 * unit, 5.0 * unit], np.linspace(0.0, 400.0, 41))
    np.testing.assert_allclose(result.partial_temperatures[-1] / unit, steady.temperatures, rtol=1e-6)
    assert result.T_star[0] == pytest.approx(0.5 * (0.2 + 5.0))


def test_transient_slope_is_minus_zeta_times_temperature():
    system = case_three(5.0, 0.6, 0.2)
    initial = np.array([3.0, 0.5])
    times = np.linspace(0.0, 1e-4, 5)
    result = theory.transient(system, initial, times)
    slope = (result.partial_temperatures[1] - result.partial_temperatures[0]) / times[1]
    total = np.sum(system.fractions * initial)
    nu = system.number_density * system.mean_diameter * math.sqrt(2 * total / system.mean_mass)
    zeta = nu * theory.cooling_rates(system, initial / total, total / (0.5 * system.mean_mass * system.delta_scale**2))
    np.testing.assert_allclose(slope, -zeta * initial, rtol=1e-3)


def test_transient_without_injection_is_haff_cooling():
    # One species, Δ = 0: dT/dt = −ν ζ* T with ν ∝ sqrt(T) gives Haff's law T(t) = T0/(1 + t/t0)².
    system = System([1.0], [1.0], [1.0], dim=2, phi=0.1, alpha=0.8, delta=0.0)
    zeta_star = theory.cooling_rates_at(system, [1.0], np.zeros((1, 1)))[0]
    nu0 = system.number_density * math.sqrt(2.0)
    times = np.linspace(0.0, 50.0, 11)
    result = theory.transient(system, [1.0], times)
    np.testing.assert_allclose(result.partial_temperatures[:, 0], 1.0 / (1.0 + 0.5 * nu0 * zeta_star * times) ** 2, rtol=1e-7)


@pytest.mark.parametrize("species", [2, 3])
def test_fallback_solver_finds_the_same_steady_state(species):
    # The bracketing (binary) and relaxation + hybr (s ≥ 3) fallback, used when the batched
    # Newton stalls, must land on the same solution on its own.
    rng = np.random.default_rng(11 + species)
    for _ in range(5):
        system = random_system(rng, species=species)
        batch = maxwellian._Batch.of([system])
        logs, norm = maxwellian._solve_one_robust(system, batch)
        fallback = maxwellian._result(system, batch, logs, norm[0])
        newton = theory.steady_state(system)
        assert fallback.converged
        assert fallback.T_star == pytest.approx(newton.T_star, rel=1e-9)
        np.testing.assert_allclose(fallback.gamma, newton.gamma, rtol=1e-9)
