"""The Einstein–Helfand shear viscosity of MD (python/deltamix/engines/viscosity.py,
crates/core/src/md/viscosity.rs): elastic hard spheres against Enskog, a Δ-model steady state
with a finite error, checkpoints, refusals and the command line."""

import json
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from deltamix import System, md
from deltamix.theory.viscosity import shear_viscosity

# MD over Enskog for hard spheres at φ ≤ 0.25: Alder, Gass & Wainwright (J. Chem. Phys. 53,
# 3813 (1970)) find η/η_E within a few per cent of 1 below φ ≈ 0.25 and rising above 1 only
# towards φ ≈ 0.35 (recalled, not looked up); docs/validation.md § Shear viscosity measures
# 1.01 ± 0.014 at φ = 0.2 over six seeds. The test allows that deviation beside its own 4σ.
ENSKOG_DEVIATION_AT_PHI_02 = 0.05


def one_component(dim, phi, alpha=1.0, delta=0.0):
    return System([1.0], [1.0], [1.0], dim=dim, phi=phi, alpha=alpha, delta=delta)


def test_elastic_hard_spheres_eta_helfand_equals_enskog():
    system = one_component(3, 0.2)
    simulation = md.Simulation(system, 256, seed=3, viscosity=True)
    simulation.run(collisions=12_000 * 256 // 2)
    extra = simulation.result().extra
    enskog = shear_viscosity(system, temperature=extra["helfand"]["temperature"])
    ratio, error = extra["eta_helfand"] / enskog.eta, extra["eta_helfand_err"] / enskog.eta
    assert extra["helfand"]["blocks"] >= 8 and 0 < error < 0.1
    assert abs(ratio - 1) <= 4 * error + ENSKOG_DEVIATION_AT_PHI_02, (ratio, error)
    # The collisional transfer is 40 % of Enskog's η here: a moment without it would fail.
    assert enskog.eta_collisional / enskog.eta > 0.3
    # η* is η over the dilute reference at the run's T.
    assert extra["eta_helfand_star"] == pytest.approx(extra["eta_helfand"] * enskog.eta_star / enskog.eta, rel=1e-9)


def test_delta_model_steady_state_reports_eta_with_a_finite_error():
    system = one_component(2, 0.1, alpha=0.9, delta=1.0)
    simulation = md.Simulation(system, 256, seed=2, viscosity=True)
    simulation.run(collisions=8000 * 256 // 2)
    result = simulation.result()
    assert result.no_steady_state is None
    extra = result.extra
    assert math.isfinite(extra["eta_helfand"]) and extra["eta_helfand"] > 0
    assert extra["eta_helfand_err"] is not None and 0 < extra["eta_helfand_err"] < 0.25 * extra["eta_helfand"]
    assert extra["eta_helfand_star"] > 0


def test_checkpoint_with_viscosity_resumes_bit_for_bit(tmp_path):
    system = one_component(2, 0.15, alpha=0.9, delta=1.0)
    full, half = (md.Simulation(system, 200, seed=4, viscosity=True) for _ in range(2))
    full.run(collisions=60_000)
    half.run(collisions=30_000)
    half.save_checkpoint(tmp_path / "state.ckpt")
    resumed = md.Simulation.load_checkpoint(tmp_path / "state.ckpt")
    resumed.run(collisions=60_000 - resumed.collisions)
    assert resumed.same_state(full)
    a, b = resumed.helfand(resumed.result()).table(), full.helfand(full.result()).table()
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_off_by_default_and_no_keys():
    simulation = md.Simulation(one_component(2, 0.1, 0.9, 1.0), 100, seed=1)
    simulation.run(collisions=2000)
    assert "eta_helfand" not in simulation.result().extra


def test_homogeneous_cooling_is_refused_in_one_line(tmp_path):
    cooling = one_component(2, 0.1, alpha=0.9, delta=0.0)
    with pytest.raises(ValueError, match="^helfand: the homogeneous cooling state"):
        md.run(cooling, 100, 10, helfand=tmp_path / "h.csv")
    with pytest.raises(ValueError, match="^viscosity: the homogeneous cooling state"):
        md.Simulation(cooling, 100, viscosity=True)
    assert not (tmp_path / "h.csv").exists()


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "deltamix.cli", *map(str, args)], capture_output=True, text=True)


def test_cli_md_helfand(tmp_path):
    toml = tmp_path / "gas.toml"
    one_component(2, 0.1, alpha=0.9, delta=1.0).save(toml)
    done = _cli("md", toml, "--particles", 200, "--collisions-per-particle", 3000, "--json", "--helfand", tmp_path / "h.csv")
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    for key in ("eta_helfand", "eta_helfand_err", "eta_helfand_star"):
        assert key in data
    assert data["helfand_file"] == str(tmp_path / "h.csv")
    table = pd.read_csv(tmp_path / "h.csv")
    assert list(table.columns) == ["lag_time", "origins", "msd_xy", "msd_xx_yy", "eta_xy", "eta_xx_yy", "eta", "eta_err"]
    assert table["lag_time"].is_monotonic_increasing and (table["msd_xy"] > 0).all()
    cooling = tmp_path / "cooling.toml"
    one_component(2, 0.1, alpha=0.9).save(cooling)
    bad = _cli("md", cooling, "--particles", 100, "--collisions-per-particle", 5, "--helfand", tmp_path / "c.csv")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "helfand" in bad.stderr
    assert not (tmp_path / "c.csv").exists()
    wrong = _cli("md", toml, "--particles", 100, "--collisions-per-particle", 5, "--helfand", tmp_path / "h.txt")
    assert wrong.returncode == 2 and "--helfand" in wrong.stderr
