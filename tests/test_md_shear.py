"""MD under uniform shear (Lees–Edwards boundaries, issue 21): the contract's API, CLI and JSON,
bit-exact resume, GSD box tilt, the elastic gas that heats for ever, and (validation) T(a) and
η(a) against the theory. The core's exactness (against a brute-force sliding-brick reference),
conservation and no-overlap tests are in crates/core/tests/md_shear.rs."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from deltamix import System
from deltamix.engines import md
from deltamix.engines.shear import SHEAR_FIELDS as SHEAR_KEYS
from deltamix.theory.shear_flow import uniform_shear_flow
from deltamix.theory.viscosity import shear_viscosity


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "deltamix.cli", *map(str, args)], capture_output=True, text=True)


def _comparable(result):
    data = result.to_dict(include_series=True)
    for key in ("wall_seconds", "host", "checkpoint_file"):
        data.pop(key, None)
    data["parameters"].pop("setup_seconds", None)
    return json.dumps(data, sort_keys=True)


def delta_disks(phi=0.1):
    return System([1.0, 2.0], [1.0, 1.2], [0.5, 0.5], dim=2, phi=phi, alpha=0.9, delta=0.5)


def test_sheared_json_has_the_contract_fields_and_unsheared_json_has_none():
    system = delta_disks()
    sheared = json.loads(md.run(system, 400, 60, seed=1, shear_rate=0.05).to_json())
    assert sheared["status"] == "steady"
    for key in ("shear_rate", *SHEAR_KEYS):
        assert key in sheared
    assert sheared["shear_rate"] == 0.05
    assert np.shape(sheared["pressure_tensor"]) == (2, 2) and sheared["normal_stress_2"] == 0.0
    tensor, kinetic, collisional = (np.array(sheared[k]) for k in
                                    ("pressure_tensor", "pressure_tensor_kinetic", "pressure_tensor_collisional"))
    assert np.allclose(tensor, kinetic + collisional, rtol=1e-12, atol=1e-12)
    # The kinetic trace is d n T by definition of T (system units of pressure, as the theory's).
    density = 400 / sheared["parameters"]["box_length"] ** 2
    temperature = sheared["T_star"] * 0.5 * system.mean_mass * system.delta_scale**2
    assert abs(np.trace(kinetic) / 2 / (density * temperature) - 1) < 0.02
    assert sheared["eta"] > 0 and sheared["pressure_tensor"][0][1] < 0  # momentum flows down the gradient
    unsheared = json.loads(md.run(system, 400, 10, seed=1).to_json())
    assert not any(key in unsheared for key in ("shear_rate", *SHEAR_KEYS))


def test_zero_shear_rate_is_the_unsheared_run():
    system = delta_disks()
    a, b = md.Simulation(system, 300, seed=4), md.Simulation(system, 300, seed=4, shear_rate=0.0)
    a.run(collisions=5000)
    b.run(collisions=5000)
    assert a.same_state(b) and b.shear_rate == 0.0 and b.shear_offset == 0.0


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf"), "fast", True])
def test_bad_shear_rates_are_refused_in_one_line(bad):
    with pytest.raises(ValueError, match=r"^shear_rate: must be finite and >= 0"):
        md.Simulation(delta_disks(), 300, shear_rate=bad)


def test_cli_shear_rate(tmp_path):
    toml = tmp_path / "system.toml"
    delta_disks().save(toml)
    for bad in ("-1", "nan", "x"):
        out = _cli("md", toml, "--particles", 300, "--collisions-per-particle", 5, "--shear-rate", bad)
        assert out.returncode == 2 and "--shear-rate" in out.stderr and out.stdout == ""
    out = _cli("md", toml, "--particles", 300, "--collisions-per-particle", 40, "--shear-rate", 0.05, "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["shear_rate"] == 0.05 and data["eta"] is not None
    table = _cli("md", toml, "--particles", 300, "--collisions-per-particle", 40, "--shear-rate", 0.05)
    assert table.returncode == 0 and "a = 0.05, a* = a/ν" in table.stdout and "eta       = " in table.stdout


def test_sheared_resume_is_bit_identical(tmp_path):
    system = System([1.0], [1.0], [1.0], dim=3, phi=0.1, alpha=0.85, delta=0.4)
    full = md.run(system, 400, 30, seed=5, shear_rate=0.1)
    md.run(system, 400, 15, seed=5, shear_rate=0.1, checkpoint=tmp_path / "s.ckpt")
    resumed = md.run(None, None, 15, resume=tmp_path / "s.ckpt")
    assert resumed.extra["shear_rate"] == 0.1
    assert _comparable(resumed) == _comparable(full)


def test_gsd_box_is_tilted_by_the_shear_offset(tmp_path):
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    sim = md.Simulation(delta_disks(), 300, seed=2, shear_rate=0.3)
    sim.run(collisions=3000)
    sim.snapshot(tmp_path / "s.gsd")
    with gsd_hoomd.open(str(tmp_path / "s.gsd"), "r") as trajectory:
        frame = trajectory[0]
    L = sim.box_length
    assert frame.configuration.box[3] == pytest.approx(sim.shear_offset / L, rel=1e-6)
    assert 0 < sim.shear_offset < L
    x, y = frame.particles.position[:, 0], frame.particles.position[:, 1]
    tilt = frame.configuration.box[3]
    # Every particle inside the tilted cell, and the same configuration as the box's, modulo L.
    assert np.all(np.abs(x - tilt * y) <= 0.5 * L * (1 + 1e-6))
    shift = (x - (sim.positions[:, 0] - 0.5 * L)) / L
    assert np.allclose(shift, np.round(shift), atol=1e-5)


def test_elastic_gas_under_shear_heats_and_reports_no_steady_state():
    system = System([1.0], [1.0], [1.0], dim=2, phi=0.05, alpha=1.0, delta=0.0)
    result = md.run(system, 300, 80, seed=3, shear_rate=0.1)
    data = json.loads(result.to_json())
    assert data["status"] == "heating" and "no steady state exists" in data["no_steady_state"]
    assert data["shear_rate"] == 0.1 and all(data[key] is None for key in SHEAR_KEYS)
    T = result.series.partial_temperatures[:, 0]
    assert T[-1] > 1.2 * T[0]


def test_diffusion_and_neighbour_lists_are_refused_under_shear():
    system = System([1.0], [1.0], [1.0], dim=3, phi=0.35, alpha=0.9, delta=0.3)
    with pytest.raises(ValueError, match="neighbour_shell: neighbour lists are not available under shear"):
        md.Simulation(system, 500, shear_rate=0.1, neighbour_shell=0.5)
    sim = md.Simulation(system, 500, shear_rate=0.1)  # automatic: cells
    with pytest.raises(ValueError, match="diffusion: .*not available under shear"):
        sim.enable_diffusion()
    with pytest.raises(ValueError, match="diffusion: .*not available under shear"):  # before anything is built
        md.run(system, 500, 1, shear_rate=0.1, msd="never-written.csv")


# -- validation: against the theory -------------------------------------------------------------


def _sheared_steady_state(system, a_star_target, particles, collisions_per_particle, seed):
    """MD of the Δ-model ``system`` at the shear rate that the dilute Grad theory puts at
    ``a_star_target``, with that theory's state. The dilute (Boltzmann) theory uses n = 1; at
    φ → 0 the Boltzmann equation depends on n only through the time unit 1/n, so the same state
    (T, P/(nT), η — density independent) is at ``a = n a_theory``."""
    dilute = system.with_parameter("phi", 0.0)
    a_theory = 0.05
    for _ in range(30):  # a* of the theory grows monotonically with a here
        usf = uniform_shear_flow(dilute, a_theory)
        a_theory *= a_star_target / usf.a_star
        if abs(usf.a_star / a_star_target - 1) < 1e-6:
            break
    usf = uniform_shear_flow(dilute, a_theory)
    n = system.number_density
    result = md.run(system, particles, collisions_per_particle, seed=seed, shear_rate=a_theory * n)
    return result, usf


@pytest.mark.validation
@pytest.mark.parametrize("a_star", [0.1, 0.3])
def test_dilute_md_against_the_grad_uniform_shear_flow(a_star):
    """φ = 0.005 MD against the dilute Grad-level USF: T and η within 4 standard errors plus a
    systematic allowance fixed beforehand: 3% of the Grad closure (it keeps only the pressure
    tensor's moment equations with a Maxwellian-based closure; its T and η for inelastic hard
    particles at α ≥ 0.9 and a* ≤ 0.5 differ from the Boltzmann solution by about 1–3%) plus the
    density corrections at φ = 0.005, 2φ·(collisional transfer + χ − 1) ≈ 3% for disks, taken
    as 3%: 6% in all, the same for both quantities."""
    system = System([1.0, 2.0], [1.0, 1.0], [0.5, 0.5], dim=2, phi=0.005, alpha=0.95, delta=1.0)
    result, usf = _sheared_steady_state(system, a_star, 2000, 400, seed=11)
    data = json.loads(result.to_json())
    assert data["status"] == "steady"
    T = result.series.partial_temperatures @ system.fractions
    from deltamix.engines.statistics import steady_state_average

    t = steady_state_average(T, result.start)
    allowance = 0.06
    assert abs(t.mean - usf.temperature) < 4 * t.error + allowance * usf.temperature, (t.mean, t.error, usf.temperature)
    assert abs(data["eta"] - usf.eta) < 4 * data["eta_err"] + allowance * usf.eta, (data["eta"], data["eta_err"], usf.eta)
    assert abs(data["a_star"] / a_star - 1) < 4 * t.error / t.mean + allowance


@pytest.mark.validation
def test_weakly_sheared_dense_delta_gas_against_the_enskog_viscosity():
    """φ = 0.2 Δ-model disks near elastic (α = 0.98), a steady state, at a* ≈ 0.1: η from MD
    against the Enskog Navier–Stokes η of the elastic gas at the run's measured T
    (theory.viscosity.shear_viscosity with ``temperature``: the sheared T is above the
    unsheared steady one, viscous heating), within 4 standard errors plus 12% fixed
    beforehand: Enskog neglects the velocity correlations that raise the MD viscosity of
    moderately dense hard disks by several per cent, α = 0.98 changes η* by O(1 − α²) ≈ 4%, and
    a* = 0.1 shear-thins by O(a*²) ≈ 1%."""
    system = System([1.0], [1.0], [1.0], dim=2, phi=0.2, alpha=0.98, delta=0.5)
    from deltamix.engines.statistics import steady_state_average
    from deltamix.theory.transient import collision_frequency

    steady = shear_viscosity(system).temperature
    rate = 0.1 * collision_frequency(system, steady)
    result = md.run(system, 2000, 500, seed=12, shear_rate=rate)
    data = json.loads(result.to_json())
    assert data["status"] == "steady"
    T = steady_state_average(result.series.partial_temperatures[:, 0], result.start).mean
    assert T > steady  # viscous heating
    elastic = shear_viscosity(system.with_parameter("alpha", 1.0).with_parameter("delta", 0.0), temperature=T).eta
    assert abs(data["eta"] - elastic) < 4 * data["eta_err"] + 0.12 * elastic, (data["eta"], data["eta_err"], elastic)
