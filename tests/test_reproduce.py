"""End-to-end reproduction of one figure at tiny size: schema, theory rows, physics of the points."""

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from deltamix import theory
from deltamix.paper.cases import case_two
from deltamix.paper.figures import CSV_COLUMNS, FIGURES
from deltamix.paper.reproduce import Preset, reproduce, simulation_points

TINY = Preset("tiny", (0.6,), (1.0, 5.0), 3_000, 150, 400, 150, 400, 100)


def read_rows(path):
    with path.open() as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def figure_four(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig4")
    log = io.StringIO()
    reproduce(out, [4], preset=TINY, workers=2, log=log)
    return out, log.getvalue()


def test_csv_schema_and_files(figure_four):
    out, _ = figure_four
    for name in ("figure4.csv", "figure4.png", "figure4.pdf", "report.md"):
        assert (out / name).is_file()
    with (out / "figure4.csv").open() as handle:
        assert next(csv.reader(handle)) == CSV_COLUMNS
    methods = {row["method"] for row in read_rows(out / "figure4.csv")}
    assert methods == {"theory", "dsmc", "md"}


def test_theory_rows_equal_the_theory_module_exactly(figure_four):
    out, _ = figure_four
    for row in read_rows(out / "figure4.csv"):
        if row["method"] != "theory":
            continue
        system = case_two(float(row["lambda"]), float(row["alpha"]), float(row["phi"]))
        state = theory.steady_state(system, approximation=row["approximation"])
        assert float(row["T_star"]) == state.T_star
        assert float(row["scaled_T"]) == state.scaled_temperature
        assert float(row["T_ratio"]) == state.T_ratio
    assert {r["approximation"] for r in read_rows(out / "figure4.csv") if r["method"] == "theory"} == {"maxwellian", "sonine"}


def test_case_two_simulations_have_equal_temperatures_within_their_errors(figure_four):
    out, _ = figure_four
    simulated = [r for r in read_rows(out / "figure4.csv") if r["method"] in ("dsmc", "md")]
    assert len(simulated) == 6  # 3 values of λ × (DSMC, MD) × 1 α
    for row in simulated:
        ratio, error = float(row["T_ratio"]), float(row["T_ratio_err"])
        assert 0 < error < 0.05
        assert abs(ratio - 1.0) < 4 * error, row  # Case II: T1 = T2 by symmetry


def test_case_two_species_have_the_same_kurtosis_within_errors(figure_four):
    # Case II is symmetric under relabelling 1 ↔ 2: the two species share one distribution.
    # (DSMC against dilute MD is not such a case: Case II at λ = 0 has a real density effect,
    # about −2 % in T* at φ = 0.01 and α = 0.6, which vanishes as φ → 0.)
    out, _ = figure_four
    for row in read_rows(out / "figure4.csv"):
        if row["method"] in ("dsmc", "md"):
            combined = np.hypot(float(row["kurtosis_1_err"]), float(row["kurtosis_2_err"]))
            assert abs(float(row["kurtosis_1"]) - float(row["kurtosis_2"])) < 4 * combined, row


def test_rerun_resumes_without_recomputing(figure_four):
    out, _ = figure_four
    runs = sorted((out / "runs").glob("*-*/result.json"))
    stamps = [p.stat().st_mtime_ns for p in runs]
    assert len(runs) == len(simulation_points(FIGURES[4], TINY))
    log = io.StringIO()
    reproduce(out, [4], preset=TINY, workers=2, log=log)
    assert "6 already stored, 0 stored now" in log.getvalue()
    assert [p.stat().st_mtime_ns for p in runs] == stamps


def test_report_sets_both_sonine_orders_beside_the_maxwellian_theory(figure_four):
    """Every Maxwellian deviation row of the report has its first- and second-Sonine companion."""
    out, _ = figure_four
    report = (out / "report.md").read_text()
    maxwellian_rows = report.count("| Maxwellian theory vs ")
    assert maxwellian_rows > 0
    assert report.count("| First-Sonine theory vs ") == maxwellian_rows
    assert report.count("| Second-Sonine theory vs ") == maxwellian_rows


def test_cli_ctrl_c_keeps_the_stored_runs_and_says_how_to_resume(tmp_path):
    import sys

    from cli_helpers import interrupt_when_running

    out = tmp_path / "results"
    # Ctrl-C once the bar counts a stored run: the other workers are busy with theirs.
    returncode, _, stderr = interrupt_when_running(
        [sys.executable, "-m", "deltamix", "reproduce", "--quick", "--figure", "1", "--out", str(out)], "sweep",
        ready=r"sweep \[[#.]*\] \d+/\d+ runs \([1-9]\d* stored")
    assert returncode == 130, stderr
    # Nothing after our one line: no traceback, nor the stopped pool's exit-time noise.
    assert "Traceback" not in stderr and "Exception ignored" not in stderr, stderr
    last = [line for line in stderr.replace("\r", "\n").splitlines() if line.strip()][-1]
    assert last.startswith("deltamix reproduce: interrupted after "), stderr
    assert last.endswith("the same command resumes from the stored runs"), stderr
    from deltamix.sweeps import ResultsStore

    assert len(list(ResultsStore(out / "runs").keys())) >= 1, "the runs done before the Ctrl-C were not kept"
