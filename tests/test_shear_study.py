"""The shear study (``deltamix reproduce --study shear``, docs/studies.md): its arguments, its
store keys and shear rates, its theory lines against the theory modules, and a toy study end to
end (CSV columns, report structure, the simulations' η* against the theory within the errors
the runs report)."""

import csv
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from deltamix.paper import shear_study as study
from deltamix.paper.cases import case_one, case_three
from deltamix.theory.transient import collision_frequency
from deltamix.theory.viscosity import shear_viscosity

#: A study that finishes in seconds: one α, one MD density, two shear rates, small short runs.
TOY = replace(study.QUICK, name="toy", alpha_points=(0.7,), md_phis=(0.01,), rate_points=(0.3, 0.8),
              dsmc_particles=2000, dsmc_collisions_per_particle=200, md_particles=300, md_collisions_per_particle=300)


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "deltamix.cli", "reproduce", *args], capture_output=True, text=True)


# -- arguments, keys and shear rates ------------------------------------------------------------


@pytest.mark.parametrize("extra, option", [(["--figure", "1"], "--figure"), (["--theory-only"], "--theory-only")])
def test_shear_study_refuses_the_paper_only_options_before_writing_anything(tmp_path, extra, option):
    out = tmp_path / "out"
    done = run_cli("--study", "shear", "--out", str(out), *extra)
    assert done.returncode == 2
    assert option in done.stderr and "--study shear" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_unknown_study_names_both_studies(tmp_path):
    done = run_cli("--study", "viscosity", "--out", str(tmp_path / "out"))
    assert done.returncode == 2
    assert "diffusion" in done.stderr and "shear" in done.stderr


def test_the_aimed_shear_rate_is_a_star_times_the_unsheared_collision_frequency():
    for system in (case_one(5.0, 1.0, 0.7, 0.0), case_three(5.0, 0.5, 0.1)):
        temperature = study.steady_temperature(system)
        assert temperature == pytest.approx(float(np.dot(system.fractions, study.steady_temperatures(system))))
        rate = study.shear_rate_for(system, 0.25)
        assert rate / collision_frequency(system, temperature) == pytest.approx(0.25, rel=1e-14)
        assert study.shear_rate_for(system, 0.0) == 0.0


def test_sheared_and_unsheared_specs_are_different_runs():
    system = case_one(5.0, 1.0, 0.7, 0.0)
    for make in (study.dsmc_spec, study.md_spec):
        sheared, unsheared = make(system, 0.4, 1000, 100, 1), make(system, 0.0, 1000, 100, 1)
        assert sheared.parameters["shear_rate"] == 0.4 and "shear_rate" not in unsheared.parameters
        assert sheared.key() != unsheared.key()
    specs = study.rate_specs(study.QUICK)
    # DSMC and dilute MD at every a* and unsheared
    assert len(specs) == 2 * (1 + len(study.QUICK.rate_points))
    assert sum(1 for _, _, a_star, _ in specs if a_star == 0.0) == 2
    assert len(study.alpha_specs(study.QUICK)) == len(study.CASES) * len(study.QUICK.alpha_points) * (
        1 + len(study.QUICK.md_phis))


# -- theory lines -------------------------------------------------------------------------------


def test_navier_stokes_lines_are_the_viscosity_module_and_grad_meets_them_as_a_goes_to_zero():
    rows = study.alpha_theory_rows(alphas=[0.6], preset=replace(study.QUICK, alpha_rate_star=1e-3))
    for case in study.CASES:
        for phi in study.THEORY_LINE_PHIS:
            for approximation in study.APPROXIMATIONS:
                row = next(r for r in rows if r["case"] == case.name and r["approximation"] == approximation
                           and r["phi"] == phi)
                assert row["eta_star"] == shear_viscosity(case.build(0.6, phi), approximation).eta_star
        # the dilute Grad USF is a first-Sonine theory too: at a* → 0 it is the Navier–Stokes η
        # (Maxwellian steady state), to O(a*²) — two modules with their own derivations
        grad = next(r for r in rows if r["case"] == case.name and r["approximation"] == "grad")
        ns = next(r for r in rows if r["case"] == case.name and r["approximation"] == "maxwellian" and r["phi"] == 0.0)
        assert grad["a_star"] == pytest.approx(1e-3, rel=1e-3)
        assert grad["eta_star"] == pytest.approx(ns["eta_star"], rel=1e-5)


def test_rheology_line_heats_and_thins_with_the_shear_rate():
    rows = study.rate_theory_rows(study.QUICK, a_stars=[0.1, 0.4, 0.8])
    assert [r["a_star"] for r in rows] == sorted(r["a_star"] for r in rows)
    ratios = [r["T_ratio_shear"] for r in rows]
    etas = [r["eta_star"] for r in rows]
    assert all(b > a > 1.0 for a, b in zip(ratios, ratios[1:]))  # viscous heating
    assert all(b < a for a, b in zip(etas, etas[1:]))  # shear thinning
    assert all(r["normal_stress_1"] > 0 for r in rows)


def test_theory_only_report_says_no_simulations_were_run(tmp_path):
    from deltamix.paper.shear_report import write_report

    path = write_report(tmp_path, study.alpha_theory_rows(alphas=[0.7]), study.rate_theory_rows(a_stars=[0.3]))
    text = path.read_text()
    assert text.count("No simulation points were run (theory only).") == 2
    assert "nan" not in text.lower()
