"""DSMC (deltamix.dsmc) against exact limits, conservation laws, the Maxwellian theory where it is
exact, and the paper's DSMC numbers (Brito, Soto & Garzó, Sec. IV A). Tolerances come from the
runs' own error bars (deltamix.engines.statistics); long runs are marked ``validation``."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import stats

from cli_helpers import interrupt_when_running
from deltamix import dsmc, theory
from deltamix._core import Dsmc
from deltamix.system import System


def case_one(mass_ratio, diameter_ratio, alpha, phi=0.0, dim=2):
    """The paper's Case I: m1/m2, σ1/σ2 (species 2: unit mass and diameter), x1 = ½, Δ_ij = 1."""
    return System([mass_ratio, 1.0], [diameter_ratio, 1.0], [0.5, 0.5], dim=dim, phi=phi, alpha=alpha, delta=1.0)


def engine(system, particles, seed=1, temperatures=None, sample_interval=1.0):
    core = system.core_arguments()
    temperatures = [1.0] * system.species if temperatures is None else list(temperatures)
    return Dsmc(core["dim"], core["masses"], core["diameters"], core["fractions"], core["phi"], core["alpha"],
                core["delta"], core["chi"], particles, seed, temperatures, sample_interval)


def within(value, expected, error, sigmas=4.0):
    return abs(value - expected) <= sigmas * error


# -- conservation, reproducibility, input ------------------------------------------------------


@pytest.mark.parametrize("dim", [2, 3])
def test_total_momentum_is_zero_initially_and_conserved_to_round_off(dim):
    system = System([1.0, 5.0, 0.3], [1.0, 2.0, 0.7], [0.3, 0.3, 0.4], dim=dim, phi=0.05, alpha=0.5, delta=0.8)
    run = engine(system, 6000, temperatures=[1.0, 2.0, 0.5])
    velocities, species = run.velocities()
    masses = system.masses[species]
    scale = float(np.sum(masses * np.linalg.norm(velocities, axis=1)))
    assert np.all(np.abs(run.total_momentum()) < 1e-13 * scale)
    run.advance(600_000)
    velocities, species = run.velocities()
    scale = max(scale, float(np.sum(masses * np.linalg.norm(velocities, axis=1))))
    # Momentum is exchanged exactly up to rounding: a random walk of ulps of m|v|.
    assert np.all(np.abs(run.total_momentum()) < 1e-11 * scale)
    assert np.allclose(run.total_momentum(), np.sum(masses[:, None] * velocities, axis=0), rtol=0, atol=1e-12 * scale)


def test_memory_is_at_most_64_bytes_per_particle():
    assert engine(case_one(0.5, 2.0, 0.9, dim=3), 10).bytes_per_particle <= 64
    assert engine(case_one(0.5, 2.0, 0.9, dim=2), 10).bytes_per_particle <= 64


def test_a_seed_gives_the_same_run_and_another_seed_another():
    system = case_one(0.5, 2.0, 0.7)
    first = dsmc.run(system, 2000, 20, seed=5)
    second = dsmc.run(system, 2000, 20, seed=5, progress=True)
    third = dsmc.run(system, 2000, 20, seed=6)
    for name in ("time", "partial_temperatures", "kurtosis", "collisions"):
        assert np.array_equal(getattr(first.series, name), getattr(second.series, name))
    assert not np.array_equal(first.series.partial_temperatures, third.series.partial_temperatures)
    assert first.collisions == 20_000 and first.extra["speed_histograms"] == second.extra["speed_histograms"]


def test_result_carries_provenance_and_round_trips_through_json():
    system = case_one(2.0, 2.0, 0.8)
    result = dsmc.run(system, 1000, 10, seed=3)
    data = json.loads(result.to_json(include_series=True))
    assert data["method"] == "dsmc" and data["seed"] == 3 and data["version"]
    assert data["parameters"]["particles"] == 1000 and data["collisions"] == 5000
    for key in ("T_star", "T_star_err", "gamma", "gamma_err", "T_ratio", "T_ratio_err", "kurtosis", "kurtosis_err"):
        assert key in data
    again = type(result).from_dict(data)
    assert np.array_equal(again.series.partial_temperatures, result.series.partial_temperatures)
    assert dsmc.velocity_distribution(again, 1).counts.sum() == dsmc.velocity_distribution(result, 1).counts.sum()
    # Cumulative collision counts per pair, upper triangle, ending at the total.
    last = result.series.collisions[-1]
    assert last[1, 0] == 0 and last.sum() <= result.collisions
    assert np.all(np.diff(result.series.collisions.reshape(len(result.series), -1), axis=0) >= 0)


@pytest.mark.parametrize("arguments, field", [
    (dict(particles=1), "particles"),
    (dict(particles=2.5), "particles"),
    (dict(collisions_per_particle=0), "collisions_per_particle"),
    (dict(collisions_per_particle=float("nan")), "collisions_per_particle"),
    (dict(seed=-1), "seed"),
    (dict(sample_interval=-1.0), "sample_interval"),
    (dict(initial_temperatures=[1.0]), "initial_temperatures"),
    (dict(initial_temperatures=[1.0, -2.0]), "initial_temperatures"),
    (dict(histogram_from=2.0), "histogram_from"),
])
def test_bad_input_is_refused_naming_the_field(arguments, field):
    parameters = dict(particles=100, collisions_per_particle=1.0)
    parameters.update(arguments)
    with pytest.raises(ValueError, match=f"^{field}: "):
        dsmc.run(case_one(0.5, 2.0, 0.9), **parameters)


def test_a_species_left_without_particles_is_refused():
    system = System([1.0, 1.0], [1.0, 1.0], [0.99, 0.01], alpha=0.9, delta=1.0)
    with pytest.raises(ValueError, match="^particles: "):
        dsmc.run(system, 20, 1.0)


def test_defaults_start_at_the_theory_steady_state_or_at_t_star_one():
    system = case_one(0.5, 2.0, 0.7)
    state = theory.steady_state(system)
    unit = 0.5 * system.mean_mass * system.delta_scale**2
    assert np.allclose(dsmc.default_initial_temperatures(system), state.temperatures * unit)
    cooling = System([1.0, 2.0], [1.0, 1.0], [0.5, 0.5], alpha=0.8, delta=0.0)
    assert np.array_equal(dsmc.default_initial_temperatures(cooling), [1.0, 1.0])


# -- the collision process: time scale and rates ------------------------------------------------


@pytest.mark.parametrize("system", [
    case_one(0.5, 2.0, 0.7),
    case_one(10.0, 1.0, 0.5, phi=0.1),
    case_one(0.5, 2.0, 0.6, phi=0.05, dim=3),
], ids=["2d-boltzmann", "2d-enskog", "3d-enskog"])
def test_initial_slopes_of_the_transient_are_those_of_the_theory(system):
    """From Maxwellians at unequal T_i, dT_i/dt at t = 0 is exactly −ζ_i T_i of eq. 3.3 (the
    distributions are Maxwellian then): this pins the time unit and the collision frequency."""
    steady = theory.steady_state(system).temperatures * 0.5 * system.mean_mass * system.delta_scale**2
    start = steady * np.array([2.5, 0.4])
    frequency = dsmc.mean_collision_frequency(system, start)
    # 0.2 collisions per particle, sampled 40 times: a quadratic fit per run gives the slope
    # (about 2.5% noise per run, from the randomness of the collisions; 10 runs).
    interval = 0.005 / frequency
    slopes = []
    for seed in range(10):
        result = dsmc.run(system, 400_000, 0.2, seed=seed, sample_interval=interval, initial_temperatures=start)
        t, temperatures = result.series.time, result.series.partial_temperatures
        fits = [np.polyfit(t, temperatures[:, i], 2) for i in range(system.species)]
        measured = np.array([fit[1] for fit in fits])
        # Theory at the run's own initial temperatures (the sample at t = 0).
        slopes.append(measured / theory.rates_of_change(system, temperatures[0]))
    ratio = np.mean(slopes, axis=0)
    error = np.std(slopes, axis=0, ddof=1) / math.sqrt(len(slopes))
    assert np.all(error < 0.015), error
    assert np.all(np.abs(ratio - 1.0) < 4.0 * error), (ratio, error)


def test_collisions_per_pair_follow_the_enskog_frequencies_at_equilibrium():
    """Elastic, Δ = 0, started at equipartition: the distributions stay Maxwellian, and each pair
    type collides at N_i n_j χ_ij σ_ij^{d−1} B_1 ⟨|g_ij|⟩ (halved for i = j)."""
    system = System([1.0, 4.0], [1.0, 1.5], [0.4, 0.6], dim=3, phi=0.1, alpha=1.0, delta=0.0)
    particles = 50_000
    result = dsmc.run(system, particles, 10, seed=2, initial_temperatures=[1.3, 1.3])
    counts = result.series.collisions[-1]
    elapsed = result.series.time[-1]
    n = system.number_density
    # ⟨|g_ij|⟩ of Maxwellians at the measured (time-averaged) partial temperatures.
    spread = result.series.partial_temperatures.mean(axis=0) / system.masses
    mean_speed = np.sqrt(2 * (spread[:, None] + spread[None, :])) * math.gamma(2) / math.gamma(1.5)
    species = np.array(result.extra["species_counts"])
    rate = species[:, None] * n * (species[None, :] / particles) * system.chi * system.sigma**2 * math.pi * mean_speed
    for i, j in [(0, 0), (0, 1), (1, 1)]:
        expected = rate[i, j] * elapsed / (2 if i == j else 1)
        # Poisson error (the finite-N departures from a Maxwellian change ⟨|g|⟩ by ~1/N).
        error = math.sqrt(expected) + expected * 10.0 / particles
        assert within(counts[i, j], expected, error), (i, j, counts[i, j], expected, error)


# -- exact limits --------------------------------------------------------------------------------


def _equipartition_check(dim, particles, collisions_per_particle):
    system = System([10.0, 1.0], [1.0, 1.0], [0.5, 0.5], dim=dim, alpha=1.0, delta=0.0)
    result = dsmc.run(system, particles, collisions_per_particle, seed=4, initial_temperatures=[2.0, 0.5])
    averages = result.averages()
    assert averages["T_star"] is None  # Δ = 0: no T*
    assert within(averages["T_ratio"], 1.0, averages["T_ratio_err"]), averages
    for value, error in zip(averages["kurtosis"], averages["kurtosis_err"]):
        assert within(value, 0.0, error), averages
    return averages


@pytest.mark.parametrize("dim", [2, 3])
def test_elastic_mixture_reaches_equipartition_and_maxwellians(dim):
    averages = _equipartition_check(dim, 20_000, 200)
    assert averages["T_ratio_err"] < 0.01


@pytest.mark.validation
@pytest.mark.parametrize("dim", [2, 3])
def test_elastic_mixture_reaches_equipartition_and_maxwellians_precisely(dim):
    averages = _equipartition_check(dim, 200_000, 1000)
    assert averages["T_ratio_err"] < 1e-3 and max(averages["kurtosis_err"]) < 1e-3


def test_equilibrium_speeds_are_maxwellian_bin_by_bin():
    """χ² of the elastic equilibrium's speed histograms against the exact Maxwellian bin
    probabilities, from samples far enough apart (five mean free times) to be independent."""
    system = System([3.0, 1.0], [1.0, 1.0], [0.5, 0.5], dim=2, alpha=1.0, delta=0.0)
    temperatures = [1.0, 1.0]
    interval = 5.0 / dsmc.mean_collision_frequency(system, temperatures)
    result = dsmc.run(system, 40_000, 60, seed=9, initial_temperatures=temperatures, sample_interval=interval,
                      histogram_from=0.0)
    for species in range(2):
        distribution = dsmc.velocity_distribution(result, species)
        expected, observed = distribution.maxwellian_counts, distribution.counts
        assert observed.sum() + distribution.overflow == distribution.samples * distribution.particles
        used = expected > 50
        chi2 = float(np.sum((observed[used] - expected[used]) ** 2 / expected[used]))
        dof = int(used.sum())
        assert stats.chi2.sf(chi2, dof) > 1e-4, (species, chi2, dof)
        # The normalisation: a Maxwellian's density is π^{−d/2} e^{−c²}.
        center = distribution.centers[used][5]
        assert math.isclose(distribution.maxwellian[used][5], math.exp(-center**2) / math.pi, rel_tol=1e-2)


# -- against the theory and the paper --------------------------------------------------------------


@pytest.mark.validation
@pytest.mark.parametrize("system", [case_one(0.5, 2.0, 0.98), case_one(4.0, 1.0, 0.98, dim=3)],
                         ids=["case-one-2d", "mass-ratio-4-3d"])
def test_quasi_elastic_steady_state_agrees_with_the_theory_within_half_a_percent(system):
    result = dsmc.run(system, 100_000, 1000, seed=1)
    averages = result.averages()
    state = theory.steady_state(system)
    for name in ("T_star", "T_ratio"):
        assert averages[f"{name}_err"] < 0.001 * averages[name]
        assert abs(averages[name] / getattr(state, name) - 1) < 0.005, (name, averages[name], getattr(state, name))


PAPER_KURTOSIS = [
    # (m1/m2, σ1/σ2, α): (κ1, κ2), Sec. IV A
    ((0.5, 2.0, 0.9), (-0.046, -0.034)),
    ((0.5, 2.0, 0.4), (-0.13, -0.087)),
    ((10.0, 1.0, 0.7), (-0.039, -0.12)),
]


@pytest.mark.validation
@pytest.mark.parametrize("parameters, kurtosis", PAPER_KURTOSIS, ids=["m0.5-a0.9", "m0.5-a0.4", "m10-a0.7"])
def test_kurtoses_are_those_the_paper_measured(parameters, kurtosis):
    result = dsmc.run(case_one(*parameters), 100_000, 1000, seed=2)
    averages = result.averages()
    for value, error, paper in zip(averages["kurtosis"], averages["kurtosis_err"], kurtosis):
        # The paper quotes two digits: ±0.01, which our error bars must resolve.
        assert error < 0.002
        assert abs(value - paper) < 0.01, (value, error, paper)


@pytest.mark.validation
@pytest.mark.parametrize("mass_ratio", [0.5, 2.0])
def test_scaled_temperature_at_alpha_0_4_is_within_5_percent_of_the_theory(mass_ratio):
    """Fig. 1 (σ1 = 2σ2): theory and DSMC differ by less than 4–5% in (1−α)²T* at α = 0.4,
    the Maxwellian approximation's error (the kurtoses are ≈ −0.1)."""
    system = case_one(mass_ratio, 2.0, 0.4)
    averages = dsmc.run(system, 100_000, 1000, seed=3).averages()
    scaled, error = 0.36 * averages["T_star"], 0.36 * averages["T_star_err"]
    predicted = theory.steady_state(system).scaled_temperature
    assert error < 0.002 * scaled
    assert abs(scaled / predicted - 1) < 0.05, (scaled, predicted)


# -- command line ---------------------------------------------------------------------------------


def _cli(*arguments):
    return subprocess.run([sys.executable, "-m", "deltamix.cli", *arguments], capture_output=True, text=True)


def test_cli_prints_the_averages_as_json(tmp_path):
    path = tmp_path / "case.toml"
    case_one(0.5, 2.0, 0.8).save(path)
    done = _cli("dsmc", str(path), "--particles", "4000", "--collisions-per-particle", "20", "--seed", "2", "--json")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    for key in ("T_star", "gamma", "T_ratio", "kurtosis", "collisions", "wall_seconds"):
        assert key in data and f"{key}_err" in data or key in ("collisions", "wall_seconds")
    assert data["collisions"] == 40_000 and len(data["gamma"]) == 2 and data["seed"] == 2
    table = _cli("dsmc", str(path), "--particles", "4000", "--collisions-per-particle", "20", "--seed", "2")
    assert table.returncode == 0 and "T*" in table.stdout and "kurtosis" in table.stdout


@pytest.mark.parametrize("arguments", [
    ["--particles", "1", "--collisions-per-particle", "5"],
    ["--particles", "100", "--collisions-per-particle", "0"],
    ["--particles", "100", "--collisions-per-particle", "5", "--seed", "-3"],
    ["--particles", "100"],
])
def test_cli_refuses_bad_input_with_one_line_and_status_2(tmp_path, arguments):
    path = tmp_path / "case.toml"
    case_one(0.5, 2.0, 0.8).save(path)
    done = _cli("dsmc", str(path), *arguments)
    assert done.returncode == 2 and done.stdout == ""
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr


def test_cli_refuses_a_lopsided_mixture_for_too_few_particles(tmp_path):
    path = tmp_path / "case.toml"
    System([1.0, 1.0], [1.0, 1.0], [0.99, 0.01], alpha=0.9, delta=1.0).save(path)
    done = _cli("dsmc", str(path), "--particles", "10", "--collisions-per-particle", "5")
    assert done.returncode == 2 and done.stdout == "" and "particles" in done.stderr


def test_cli_reports_what_was_done_when_interrupted(tmp_path):
    path = tmp_path / "case.toml"
    case_one(0.5, 2.0, 0.8).save(path)
    returncode, out, err = interrupt_when_running(
        [sys.executable, "-m", "deltamix.cli", "dsmc", str(path), "--particles", "100000",
         "--collisions-per-particle", "100000", "--json"], "dsmc")
    assert returncode == 130, err
    data = json.loads(out)
    assert data["interrupted"] is True and 0 < data["collisions"] < 5_000_000_000
    assert "interrupted after" in err


def test_a_cooling_gas_on_a_fixed_time_interval_stops_with_the_reason_and_by_default_reports_the_hcs(tmp_path):
    # Δ = 0, α = 0.1: Haff cooling, the time per collision grows geometrically with the collisions,
    # so samples at a fixed time interval would pile up without bound (memory until the kernel
    # kills the run). Asked for a fixed interval, the run stops once more than 100 samples per
    # collision per particle are held.
    system = System([1.0], [1.0], [1.0], dim=2, phi=0.0, alpha=0.1, delta=0.0)
    with pytest.raises(RuntimeError, match="time per collision grew without bound"):
        dsmc.run(system, 200, 20_000, seed=3, sample_interval=0.05)
    # By default the samples follow the collisions: the homogeneous cooling state, reported to
    # the precision floor (T/T(0) = 1e-24, ~110 collisions per particle at ζ* ≈ 0.5), exit 0.
    result = dsmc.run(system, 200, 20_000, seed=3)
    assert result.status == "homogeneous_cooling" and "stopped_early" in result.extra
    assert abs(len(result.series) - result.collisions / 50) <= 2  # one sample every N/4 collisions
    # A driven gas run as long never trips the guard (the default interval gives ~2 samples per
    # collision per particle in the steady state).
    driven = System([1.0], [1.0], [1.0], dim=2, phi=0.0, alpha=0.1, delta=1.0)
    result = dsmc.run(driven, 200, 2_000, seed=3)
    assert result.collisions == 200_000
    path = tmp_path / "cooling.toml"
    system.save(path)
    completed = _cli("dsmc", str(path), "--particles", "200", "--collisions-per-particle", "20000", "--json")
    assert completed.returncode == 0 and completed.stderr == ""
    data = json.loads(completed.stdout)
    assert data["status"] == "homogeneous_cooling" and data["T_star"] is None and "stopped_early" in data


# -- Simulation: continuing, checkpoints, resume ---------------------------------------------------


def _comparable(result):
    data = result.to_dict(include_series=True)
    for key in ("wall_seconds", "host", "checkpoint_file"):
        data.pop(key, None)
    return json.dumps(data, sort_keys=True)


def ternary(dim):
    return System([1.0, 5.0, 0.3], [1.0, 2.0, 0.7], [0.3, 0.3, 0.4], dim=dim, phi=0.05, alpha=0.5, delta=0.8)


def test_a_simulation_run_in_pieces_gives_the_result_of_dsmc_run():
    system = case_one(0.5, 2.0, 0.7, dim=3)
    full = dsmc.run(system, 1500, 16, seed=4)
    simulation = dsmc.Simulation(system, 1500, seed=4, collisions_per_particle=16)
    assert simulation.run(collisions=3001) == 3001 and simulation.stop == "collisions"
    simulation.run(time=0.25 * full.extra["time"])
    assert simulation.stop == "time" and 3001 < simulation.collisions < full.collisions
    simulation.run()
    assert simulation.collisions == full.collisions and simulation.stop == "collisions"
    assert simulation.run() == 0
    assert _comparable(simulation.result()) == _comparable(full)


def test_a_simulation_shows_its_state_as_read_only_arrays():
    system = ternary(2)
    simulation = dsmc.Simulation(system, 1000, seed=2)
    assert simulation.time == 0.0 and simulation.collisions == 0
    simulation.run(collisions=500)
    velocities, species = simulation.velocities, simulation.species
    assert velocities.shape == (1000, 2) and species.shape == (1000,)
    assert list(np.bincount(species)) == list(simulation.species_counts) == [300, 300, 400]
    for array in (velocities, species):
        with pytest.raises(ValueError):
            array[0] = 1
    momentum = np.sum(system.masses[species][:, None] * velocities, axis=0)
    assert np.all(np.abs(momentum) < 1e-11 * np.sum(system.masses[species] * np.linalg.norm(velocities, axis=1)))
    assert simulation.collisions == 500 and simulation.time > 0
    with pytest.raises(ValueError, match="^collisions: "):
        simulation.run()  # no plan: say how far


def test_the_defaults_are_the_engines():
    from deltamix import _core

    assert dsmc.DEFAULTS == _core.dsmc_defaults()
    assert set(dsmc.DEFAULTS) == {"histogram_bins", "histogram_max_speed", "histogram_from_collisions",
                                  "sample_interval_mean_free_times", "histogram_from", "shear_rate",
                                  "max_strain_between_rebases"}
    result = dsmc.run(case_one(0.5, 2.0, 0.9), 200, 4, seed=1)
    histograms = result.extra["speed_histograms"]
    assert len(histograms["edges"]) == dsmc.DEFAULTS["histogram_bins"] + 1
    assert histograms["edges"][-1] == dsmc.DEFAULTS["histogram_max_speed"]
    assert result.parameters["histogram_from"] == dsmc.DEFAULTS["histogram_from"]


@pytest.mark.parametrize("system", [case_one(0.5, 2.0, 0.7, dim=2), ternary(3)], ids=["binary d=2", "ternary d=3"])
def test_a_run_resumed_from_a_checkpoint_is_bit_identical_to_the_run_never_stopped(tmp_path, system):
    path = tmp_path / "run.ckpt"
    full = dsmc.run(system, 1200, 20, seed=8)
    simulation = dsmc.Simulation(system, 1200, seed=8, collisions_per_particle=20)
    simulation.run(collisions=4567)
    simulation.save_checkpoint(path)
    restored = dsmc.Simulation.load_checkpoint(path)
    assert restored.same_state(simulation) and restored.plan == simulation.plan
    assert restored.time == simulation.time and restored.collisions == 4567
    assert np.array_equal(restored.velocities, simulation.velocities)
    assert np.array_equal(restored.series().partial_temperatures, simulation.series().partial_temperatures)
    # Resumed for the rest: (12000 - 4567) collisions, C = 2 * 7433 / 1200 more per particle.
    resumed = dsmc.run(None, None, 2 * (full.collisions - 4567) / 1200, resume=path, checkpoint=path)
    assert resumed.collisions == full.collisions and not resumed.interrupted
    assert _comparable(resumed) == _comparable(full)
    final = dsmc.Simulation.load_checkpoint(path)
    assert final.collisions == full.collisions and _comparable(final.result()) == _comparable(full)


def test_a_damaged_or_mismatched_checkpoint_is_refused(tmp_path):
    system = case_one(0.5, 2.0, 0.8)
    path = tmp_path / "run.ckpt"
    dsmc.run(system, 300, 4, seed=1, checkpoint=path)
    data = path.read_bytes()
    for bad in (data[:-1], data[:40], b"", data[:100] + bytes([data[100] ^ 1]) + data[101:], b"not a checkpoint"):
        (tmp_path / "bad.ckpt").write_bytes(bad)
        with pytest.raises(dsmc.CheckpointError, match="^checkpoint: "):
            dsmc.Simulation.load_checkpoint(tmp_path / "bad.ckpt")
    with pytest.raises(dsmc.CheckpointError, match="cannot read"):
        dsmc.Simulation.load_checkpoint(tmp_path / "missing.ckpt")
    with pytest.raises(ValueError, match="^resume: "):
        dsmc.run(case_one(0.5, 2.0, 0.9), 300, 8, resume=path)
    with pytest.raises(ValueError, match="^particles: "):
        dsmc.run(system, 301, 8, resume=path)
    # Written atomically: no temporary file is left beside it.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.ckpt", "run.ckpt"]


def test_cli_resume_gives_the_json_of_the_run_never_stopped(tmp_path):
    toml, checkpoint = tmp_path / "case.toml", tmp_path / "run.ckpt"
    system = ternary(2)
    system.save(toml)
    arguments = ["dsmc", str(toml), "--particles", "1000", "--collisions-per-particle", "30", "--seed", "5", "--json"]
    whole = _cli(*arguments)
    assert whole.returncode == 0, whole.stderr
    simulation = dsmc.Simulation(system, 1000, seed=5, collisions_per_particle=30)
    simulation.run(collisions=6001)
    simulation.save_checkpoint(checkpoint)
    rest = ["--collisions-per-particle", repr(2 * (15_000 - 6001) / 1000)]  # the rest, as more per particle
    resumed = _cli(*arguments, *rest, "--resume", str(checkpoint), "--checkpoint", str(checkpoint))
    assert resumed.returncode == 0, resumed.stderr
    first, second = json.loads(whole.stdout), json.loads(resumed.stdout)
    assert second.pop("checkpoint_file") == str(checkpoint)
    for data in (first, second):
        data.pop("wall_seconds")
    assert first == second
    assert dsmc.Simulation.load_checkpoint(checkpoint).collisions == 15_000


def test_cli_ctrl_c_writes_a_checkpoint_that_resumes_to_the_run_never_stopped(tmp_path):
    toml, checkpoint = tmp_path / "case.toml", tmp_path / "run.ckpt"
    case_one(0.5, 2.0, 0.8).save(toml)
    arguments = ["dsmc", str(toml), "--particles", "5000", "--collisions-per-particle", "2000", "--json"]
    returncode, out, err = interrupt_when_running(
        [sys.executable, "-m", "deltamix.cli", *arguments, "--checkpoint", str(checkpoint)], "dsmc")
    assert returncode in (0, 130), err  # (0: the run ended before the Ctrl-C came)
    assert checkpoint.is_file() and (returncode == 0 or str(checkpoint) in err)
    interrupted = json.loads(out)
    assert interrupted["interrupted"] is (returncode == 130)
    whole = _cli(*arguments)
    assert whole.returncode == 0, whole.stderr
    second = interrupted
    if returncode == 130:  # resumed for what the interruption left, per particle, without SYSTEM and N
        rest = 2 * (5_000_000 - interrupted["collisions"]) / 5000
        resumed = _cli("dsmc", "--collisions-per-particle", repr(rest), "--json", "--resume", str(checkpoint))
        assert resumed.returncode == 0, resumed.stderr
        second = json.loads(resumed.stdout)
    first = json.loads(whole.stdout)
    for data in (first, second):
        data.pop("wall_seconds")
        data.pop("checkpoint_file", None)
    assert first == second and first["collisions"] == 5_000_000


def test_a_checkpoint_carries_the_system_seed_and_version_as_json_metadata(tmp_path):
    from deltamix import __version__, _core

    system = ternary(3)
    simulation = dsmc.Simulation(system, 600, seed=12, collisions_per_particle=4)
    simulation.run(collisions=700)
    simulation.save_checkpoint(tmp_path / "run.ckpt")
    engine, text = _core.Dsmc.restore((tmp_path / "run.ckpt").read_bytes())
    metadata = json.loads(text)
    assert System.from_dict(metadata["system"]) == system and metadata["particles"] == 600
    assert metadata["seed"] == 12 and metadata["version"] == __version__
    assert metadata["plan"] == {"collisions": 1200, "collisions_per_particle": 4.0, "histogram_from": 0.5}
    assert metadata["config"]["histogram_from_collisions"] == 600 and not metadata["interrupted"]
    assert engine.collisions == 700 and engine.same_state(simulation._engine)
