"""The paper's figures as the captions say (issue 19): markers per φ, Fig. 10's disks, the Sonine
curves on a log axis, one sign convention in the report, the reproduction's closing lines."""

import io
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402

from deltamix.paper import figures as paper_figures  # noqa: E402
from deltamix.paper import report as paper_report  # noqa: E402
from deltamix.paper.figures import FIGURES, theory_rows  # noqa: E402
from deltamix.paper.reproduce import Preset, distribution_specs, figure_ten_spec, reproduce  # noqa: E402
from deltamix.sweeps import ResultsStore  # noqa: E402
from deltamix.sweeps.runner import run_sweep  # noqa: E402

TINY = Preset("tiny", (0.4,), (10.0,), 3_000, 150, 400, 150, 400, 100)


def _simulation_row(figure, phi, alpha, value, theory_value, error=0.001):
    panel = figure.panels[0]
    curve = panel.curves[0]
    row = paper_figures._base_row(figure, 0, curve, panel.x_name, alpha, phi)
    quantity = panel.y_name
    row.update(method="md", approximation="")
    row[quantity], row[f"{quantity}_err"] = value, error
    row[f"theory_{quantity}"] = theory_value
    for order in ("sonine", "sonine2"):
        row[f"{order}_{quantity}"] = theory_value
    return row


# -- 1. markers -------------------------------------------------------------------------------


@pytest.mark.parametrize("number", [8, 9])
def test_figures_8_and_9_markers_follow_the_caption(number):
    """Figs. 8, 9: "φ = 0.01 (solid line and circles), φ = 0.1 (triangles), φ = 0.2 (squares)"."""
    figure = FIGURES[number]
    expected = {0.01: "o", 0.1: "^", 0.2: "s"}
    assert {phi: figure.marker("md", phi) for phi in expected} == expected
    rows = theory_rows(figure) + [_simulation_row(figure, phi, 0.6, 0.3, 0.3) for phi in expected]
    fig = paper_figures.draw_figure(figure, rows)
    try:
        drawn = {}
        for container in fig.axes[0].containers:  # one ErrorbarContainer per (method, φ) series
            label = container.get_label()
            if label.startswith("MD φ="):
                drawn[float(label.split("=")[1])] = container.lines[0].get_marker()
        assert drawn == expected
    finally:
        plt.close(fig)


@pytest.mark.parametrize("number", [3, 5])
def test_figures_3_and_5_keep_their_caption_markers(number):
    """Figs. 3, 5: "φ = 0.0016 (triangles), 0.1 (circles) and 0.2 (squares)"."""
    figure = FIGURES[number]
    assert {phi: figure.marker("md", phi) for phi in (0.0016, 0.1, 0.2)} == {0.0016: "^", 0.1: "o", 0.2: "s"}
    for number_dilute in (1, 2, 4, 6, 7):
        assert FIGURES[number_dilute].marker("dsmc", 0.0) == "o"


# -- 2. Fig. 10 ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def figure_ten_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig10")
    reproduce(out, [10], preset=TINY, workers=1, log=io.StringIO())
    return out, ResultsStore(out / "runs").load_run(figure_ten_spec(TINY))


def test_figure_ten_draws_disks_of_their_diameter_covering_phi(figure_ten_run):
    out, run = figure_ten_run
    assert (out / "figure10.png").is_file()
    fig = paper_figures.draw_figure_ten(run)
    try:
        top = fig.axes[0]
        disks = [c for c in top.collections if c.get_gid() == "particles"]
        assert len(disks) == 1 and isinstance(disks[0], EllipseCollection)
        disks = disks[0]
        assert disks._units == "xy"  # sizes in data units: a disk is as wide as the particle
        widths, heights = disks.get_widths(), disks.get_heights()
        np.testing.assert_array_equal(widths, heights)
        system = run.spec.to_system()
        assert len(widths) == run.spec.parameters["particles"]
        assert set(np.round(widths, 12)) <= set(np.round(system.diameters, 12))
        (x0, x1), (y0, y1) = top.get_xlim(), top.get_ylim()
        covered = float(np.sum(math.pi * widths**2 / 4.0)) / ((x1 - x0) * (y1 - y0))
        assert abs(covered - system.phi) < 1e-9, covered
        assert abs(covered - 0.2) < 1e-9
        # species coloured: type 1 black, type 2 blue
        assert len({tuple(c) for c in disks.get_facecolors()}) == 2
        # the enlarged square draws the same disks, also in data units
        zoom = [c for axis in fig.axes for c in axis.collections if c.get_gid() == "particles_zoom"]
        assert len(zoom) == 1 and zoom[0]._units == "xy"
        np.testing.assert_array_equal(zoom[0].get_widths(), widths)
        bottom = fig.axes[2]
        legend = " ".join(t.get_text() for t in bottom.get_legend().get_texts())
        legend += bottom.get_legend().get_title().get_text()
        assert "approaching" in legend and "r·g < 0" in legend
    finally:
        plt.close(fig)


def test_figure_ten_report_section_is_a_table(figure_ten_run):
    out, _ = figure_ten_run
    report = (out / "report.md").read_text()
    section = report[report.index("## Figure 10"):]
    assert "| estimator | χ11 | χ12 | χ22 |" in section
    assert "[[" not in section  # no raw Python lists
    assert "+13.60 %" in section  # the independent MD's χ11 shift


# -- 4. the Sonine curves ------------------------------------------------------------------------


def test_positive_part_masks_what_a_log_axis_cannot_show():
    masked = paper_figures.positive_part([1.0, 0.5, 0.0, -0.5, 2.0, np.inf])
    assert list(masked[:2]) == [1.0, 0.5] and np.isnan(masked[2:]).all()  # ends at the first zero
    assert list(paper_figures.positive_part([1.0, 2.0])) == [1.0, 2.0]


def test_distribution_sonine_lines_are_positive_or_masked(tmp_path):
    store = ResultsStore(tmp_path / "runs")
    found = distribution_specs(TINY)
    assert len(found) == 2
    run_sweep([spec for spec, _ in found], store, progress=False, workers=1)
    runs = [(store.load_run(spec), title) for spec, title in found]
    fig = paper_figures.draw_distributions(runs)
    try:
        sonine_lines = [line for axis in fig.axes for line in axis.get_lines() if line.get_linestyle() in ("--", ":")]
        assert sonine_lines
        for line in sonine_lines:
            y = np.asarray(line.get_ydata(), dtype=float)
            assert np.all((y > 0) | np.isnan(y)), line.get_label()
        assert "first reaches 0" in fig._suptitle.get_text()
        report = paper_report.write_report(tmp_path, {}, distributions=True).read_text()
        assert "## Velocity distributions" in report and paper_figures.SONINE_MASK_NOTE in report
    finally:
        plt.close(fig)


# -- 3. one sign convention in the report --------------------------------------------------------


def test_report_has_one_sign_convention(tmp_path):
    """The same point gives the same signed number in the summary and in its figure's table,
    both (simulation − theory)/theory."""
    fig5, fig8 = FIGURES[5], FIGURES[8]
    rows5 = [_simulation_row(fig5, 0.2, 0.4, 0.40, 0.50), _simulation_row(fig5, 0.1, 0.6, 0.55, 0.50)]
    rows8 = [_simulation_row(fig8, 0.2, 0.5, 0.33, 0.30)]
    path = paper_report.write_report(tmp_path, {5: rows5, 8: rows8})
    text = path.read_text()
    assert paper_report.SIGN_CONVENTION in text.split("## ")[0]  # defined once, at the top
    assert "(theory − sim" not in text and "(theory − simulation" not in text
    # Fig. 5: (0.40 − 0.50)/0.50 = −20 %, the largest |…|; Fig. 8: (0.33 − 0.30)/0.30 = +10 %
    summary = text[text.index("## The paper's numbers"):text.index("## Figure 5")]
    assert "-20.00 % at φ=0.2" in summary
    assert "+10.00 % at φ=0.2" in summary
    table5 = text[text.index("## Figure 5"):text.index("## Figure 8")]
    assert "| -20.00 % |" in table5 and "| +10.00 % |" in table5
    assert "largest \\|deviation\\| (signed)" in table5
    table8 = text[text.index("## Figure 8"):]
    assert "| +10.00 % |" in table8
    assert "-10.00 %" not in text  # the opposite sign nowhere
    deviation = paper_report.deviations(rows5, "md", "scaled_T")[0]
    assert deviation["deviation"] == pytest.approx(-0.2)


# -- 5. the closing lines and the first ETA ------------------------------------------------------


def test_reproduction_names_every_file_it_wrote(tmp_path):
    log = io.StringIO()
    reproduce(tmp_path, [4], preset=None, log=log)
    last = log.getvalue().strip().splitlines()[-1]
    assert last == f"wrote 4 files to {tmp_path}: figure4.png/.pdf/.csv, report.md"


def test_sweep_shows_no_eta_until_a_few_runs_finished():
    from deltamix.sweeps import runner

    stream = io.StringIO()
    bar = runner._Progress(40, stream)
    for _ in range(runner.ETA_AFTER):
        bar.advance(stored=1)
    lines = stream.getvalue().splitlines()
    assert all(line.endswith("ETA --:--") for line in lines[:runner.ETA_AFTER - 1])
    assert not lines[runner.ETA_AFTER - 1].endswith("ETA --:--")
    short = runner._Progress(2, io.StringIO())
    short.advance(stored=1)
    short.advance(stored=1)
    assert not short.stream.getvalue().splitlines()[-1].endswith("ETA --:--")


def test_sweep_eta_scales_the_elapsed_time_by_the_planned_work_left(monkeypatch):
    from deltamix.sweeps import runner

    clock = [100.0]
    monkeypatch.setattr(runner.time, "monotonic", lambda: clock[0])
    stream = io.StringIO()
    bar = runner._Progress(10, stream, costs=[1.0] * 5 + [10.0] * 5)
    for _ in range(5):
        clock[0] += 2.0
        bar.advance(stored=1, cost=1.0)
    # 8 s for the 4 units of work after the first run, 50 left: 100 s (a runs-per-second ETA
    # would say 10 s)
    assert stream.getvalue().splitlines()[-1].endswith("ETA 01:40")


def test_planned_cost_weights_md_collisions_above_dsmc_ones():
    from deltamix.paper.reproduce import QUICK, run_spec
    from deltamix.paper.cases import case_three
    from deltamix.sweeps.runner import planned_cost

    dsmc = planned_cost(run_spec(case_three(5.0, 0.7, 0.0), "dsmc", QUICK))
    md = planned_cost(run_spec(case_three(5.0, 0.7, 0.01), "md", QUICK))
    assert dsmc == QUICK.dsmc_particles * QUICK.dsmc_collisions_per_particle
    assert 1.0 < md / dsmc < 10.0  # 10× fewer MD collisions, each ~30–45× dearer
