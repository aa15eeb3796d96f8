"""The command line as a user meets it: real subprocesses of the installed console script."""

import csv
import io
import json
import subprocess
import sys

import pytest

from deltamix import System, theory
from test_system import BINARY_TOML


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "deltamix.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.fixture
def system_file(tmp_path):
    path = tmp_path / "system.toml"
    path.write_text(BINARY_TOML)
    return path


def test_theory_json_has_the_documented_keys_and_the_theory_values(system_file):
    result = run("theory", str(system_file), "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    for key in ("T_star", "gamma", "T_ratio", "temperatures", "chi", "converged", "residual", "system"):
        assert key in data
    expected = theory.steady_state(System.from_toml(system_file))
    assert data["T_star"] == expected.T_star and data["T_ratio"] == expected.T_ratio
    assert System.from_dict(data["system"]) == System.from_toml(system_file)
    assert data["converged"] is True and data["residual"] < 1e-10


def test_theory_table_is_readable(system_file):
    result = run("theory", str(system_file))
    assert result.returncode == 0
    assert "T_1/T_2" in result.stdout and "gamma_i" in result.stdout


def test_vary_prints_a_csv_and_names_points_without_steady_state(system_file):
    result = run("theory", str(system_file), "--vary", "alpha=0.4:1.0:7")
    assert result.returncode == 0, result.stderr
    rows = list(csv.DictReader(io.StringIO(result.stdout)))
    assert [float(r["alpha"]) for r in rows] == pytest.approx([0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
    for row in rows[:-1]:
        assert row["converged"] == "True" and float(row["T_star"]) > 0 and row["note"] == ""
    # α = 1 with Δ > 0 has no steady state: the row says why instead of printing a number.
    assert rows[-1]["converged"] == "False" and rows[-1]["T_star"] == "" and "heats forever" in rows[-1]["note"]


def test_vary_with_a_valid_range(system_file):
    result = run("theory", str(system_file), "--vary", "mass_ratio=0.1:10:5:log")
    assert result.returncode == 0, result.stderr
    rows = list(csv.DictReader(io.StringIO(result.stdout)))
    assert [float(r["mass_ratio"]) for r in rows] == pytest.approx([0.1, 0.316227766, 1.0, 3.16227766, 10.0])
    base = System.from_toml(system_file)
    for row in rows:
        state = theory.steady_state(base.with_parameter("mass_ratio", float(row["mass_ratio"])))
        assert float(row["T_ratio"]) == pytest.approx(state.T_ratio, rel=1e-12)


BAD_SYSTEMS = [
    ("alpha = 0.7", "alpha = 1.5", "collisions.alpha"),
    ("mass = 2.0", "mass = -2.0", "species 2.mass"),
    ("diameter = 1.0\nfraction = 0.5\n[collisions]", "diameter = 0.0\nfraction = 0.5\n[collisions]", "species 2.diameter"),
    ("fraction = 0.5\n[collisions]", "fraction = 0.6\n[collisions]", "species.fraction"),
    ("phi = 0.1", "phi = 0.95", "phi"),
    ("delta = [[1.0, 1.0], [1.0, 1.0]]", "delta = [[1.0, 2.0], [1.0, 1.0]]", "collisions.delta"),
    ("delta = [[1.0, 1.0], [1.0, 1.0]]", "delta = [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]", "collisions.delta"),
    ("delta = [[1.0, 1.0], [1.0, 1.0]]", "delta = -1.0", "collisions.delta"),
    ("dim = 2", "dim = 5", "dim"),
    ("alpha = 0.7", "alpha = 0.7\nbeta = 1", "collisions.beta"),
]


@pytest.mark.parametrize("old, new, field", BAD_SYSTEMS)
def test_bad_input_is_one_line_exit_2_nothing_on_stdout(tmp_path, old, new, field):
    path = tmp_path / "bad.toml"
    assert old in BINARY_TOML
    path.write_text(BINARY_TOML.replace(old, new, 1))
    before = sorted(p.name for p in tmp_path.iterdir())
    result = run("theory", str(path), "--json", cwd=tmp_path)
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.parametrize("args, word", [
    (["theory", "missing.toml"], "no such file"),
    (["theory", "{system}", "--vary", "alpha=0.4:1.0"], "--vary"),
    (["theory", "{system}", "--vary", "colour=1:2:3"], "colour"),
    (["theory", "{system}", "--approximation", "exact"], "approximation"),
    (["nonsense"], "invalid choice"),
])
def test_bad_arguments_exit_2(system_file, args, word):
    result = run(*[a.format(system=system_file) for a in args])
    assert result.returncode == 2 and result.stdout == ""
    assert len(result.stderr.strip().splitlines()) == 1 and word in result.stderr


def test_no_steady_state_exits_1_with_the_reason(tmp_path):
    path = tmp_path / "cold.toml"
    path.write_text(BINARY_TOML.replace("delta = [[1.0, 1.0], [1.0, 1.0]]", "delta = 0.0"))
    result = run("theory", str(path))
    assert result.returncode == 1 and result.stdout == "" and "cools forever" in result.stderr
