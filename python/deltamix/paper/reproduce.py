"""The reproduction of the paper's figures: the simulations behind their symbols (one sweep,
stored and resumable), then every figure's CSV, PNG and PDF and ``report.md``.

Every run starts from Maxwellians at the theory's steady partial temperatures (so the transient
is short) and averages over its detected steady part. The figures themselves are defined in
:mod:`deltamix.paper.figures`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

from .. import theory
from .._files import copy_atomically
from ..sweeps.runner import run_sweep
from ..sweeps.spec import RunSpec
from ..sweeps.store import ResultsStore
from ..system import System
from .cases import case_three
from .figures import (
    ALPHA_POINTS,
    FIGURES,
    MASS_POINTS,
    THEORY_FIGURES,
    Curve,
    Figure,
    _base_row,
    figure_ten_rows,
    plot_distributions,
    plot_figure,
    plot_figure_ten,
    theory_rows,
    write_csv,
)
from .report import write_report

__all__ = ["Preset", "QUICK", "FULL", "PRESETS", "SimulationPoint", "run_spec", "simulation_points", "figure_ten_spec",
           "simulation_rows", "distribution_specs", "reproduce", "written_summary"]


# -- simulations ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Preset:
    """How hard the reproduction works: where the symbols are and how long each run is.

    Every run starts from Maxwellians at the theory's steady partial temperatures (so the
    transient is short) and averages over its detected steady part.
    """

    name: str
    alpha_points: tuple
    mass_points: tuple
    dsmc_particles: int
    dsmc_collisions_per_particle: float
    md_particles: int
    md_collisions_per_particle: float
    figure_ten_particles: int
    figure_ten_collisions_per_particle: float
    seed: int = 1


QUICK = Preset("quick", tuple(ALPHA_POINTS), tuple(MASS_POINTS), 20_000, 500, 2_000, 500, 8_000, 1_000)
FULL = Preset("full", tuple(ALPHA_POINTS), tuple(MASS_POINTS), 40_000, 1_000, 4_000, 1_000, 20_000, 2_000)
PRESETS = {"quick": QUICK, "full": FULL}


@dataclass(frozen=True)
class SimulationPoint:
    """One simulation symbol of a figure and the run that makes it."""

    panel: int
    curve: Curve
    method: str
    phi: float
    x: float
    spec: "object"  # deltamix.sweeps.RunSpec


def _initial_temperatures(system: System) -> List[float]:
    """The theory's steady T_i, in the system's units: where the runs start (DSMC at these T_i,
    MD at their mean), so that the transient is short."""
    state = theory.steady_state(system)
    unit = 0.5 * system.mean_mass * system.delta_scale**2
    return [float(t * unit) for t in state.temperatures]


def run_spec(system: System, method: str, preset: Preset, **options):
    particles = preset.dsmc_particles if method == "dsmc" else preset.md_particles
    collisions = preset.dsmc_collisions_per_particle if method == "dsmc" else preset.md_collisions_per_particle
    parameters = {"particles": particles, "collisions_per_particle": collisions}
    temperatures = _initial_temperatures(system)
    if method == "dsmc":
        parameters["initial_temperatures"] = temperatures
    else:  # MD starts at one common temperature: the theory's T = Σ x_i T_i
        parameters["temperature"] = float(np.dot(system.fractions, temperatures))
    parameters.update(options)
    return RunSpec(system, method, parameters, seed=preset.seed)


def simulation_points(figure: Figure, preset: Preset) -> List[SimulationPoint]:
    """The runs behind a figure's symbols: every curve × every (method, φ) it shows × the
    preset's abscissae."""
    points = []
    for panel_index, panel in enumerate(figure.panels):
        xs = preset.alpha_points if panel.x_name == "alpha" else preset.mass_points
        for curve in panel.curves:
            for method, phi in curve.simulations:
                for x in xs:
                    system = curve.build(float(x), phi)
                    points.append(SimulationPoint(panel_index, curve, method, phi, float(x), run_spec(system, method, preset)))
    return points


def figure_ten_spec(preset: Preset):
    """The dense Case III run of Fig. 10 (λ = 5, α = 0.7, φ = 0.2): a GSD snapshot and g_ij."""
    system = case_three(5.0, 0.7, 0.2)
    spec = run_spec(system, "md", preset, snapshots="snapshot.gsd", gij="gij.csv")
    parameters = dict(spec.parameters, particles=preset.figure_ten_particles,
                      collisions_per_particle=preset.figure_ten_collisions_per_particle)
    return RunSpec(system, "md", parameters, seed=preset.seed)


def _simulation_row(figure: Figure, point: SimulationPoint, result: dict) -> dict:
    panel = figure.panels[point.panel]
    row = _base_row(figure, point.panel, point.curve, panel.x_name, point.x, point.phi)
    alpha = float(row["alpha"])
    scale = (1.0 - alpha) ** 2
    row.update(method=point.method, approximation="", T_star=result.get("T_star"), T_star_err=result.get("T_star_err"),
               T_ratio=result.get("T_ratio"), T_ratio_err=result.get("T_ratio_err"),
               particles=point.spec.parameters["particles"],
               collisions_per_particle=point.spec.parameters["collisions_per_particle"], seed=point.spec.seed)
    if result.get("T_star") is not None:
        row.update(scaled_T=scale * result["T_star"], scaled_T_err=scale * (result.get("T_star_err") or 0.0))
    for i in range(2):
        row[f"kurtosis_{i + 1}"] = result["kurtosis"][i]
        row[f"kurtosis_{i + 1}_err"] = result["kurtosis_err"][i]
    return row


def simulation_rows(figure: Figure, preset: Preset, store) -> List[dict]:
    """CSV rows of the figure's symbols, read from the results store (runs not stored are left out)."""
    rows = []
    for point in simulation_points(figure, preset):
        if store.has(point.spec):
            row = _simulation_row(figure, point, store.load(point.spec))
            # The theory at the very system simulated, for the report's deviations (not in the CSV).
            system = point.spec.to_system()
            state = theory.steady_state(system)
            row["theory_scaled_T"], row["theory_T_ratio"] = state.scaled_temperature, state.T_ratio
            for approximation in ("sonine", "sonine2"):
                predicted = theory.steady_state(system, approximation=approximation)
                row[f"{approximation}_scaled_T"] = predicted.scaled_temperature
                row[f"{approximation}_T_ratio"] = predicted.T_ratio
                row[f"{approximation}_kurtosis"] = [float(k) for k in predicted.kurtosis]
            rows.append(row)
    return rows


# -- velocity distributions -------------------------------------------------------------------

#: The DSMC points whose speed distributions are drawn: (figure, panel, mass ratio, α, title).
DISTRIBUTION_POINTS = ((1, 1, 0.5, 0.4, r"Case I, $m_1/m_2=1/2$, $\sigma_1=2\sigma_2$, $\alpha=0.4$"),
                       (2, 0, 10.0, 0.7, r"Case I, $m_1/m_2=10$, $\sigma_1=\sigma_2$, $\alpha=0.7$"))


def distribution_specs(preset: Preset) -> List[tuple]:
    """The stored DSMC runs behind :data:`DISTRIBUTION_POINTS` (those the preset runs)."""
    found = []
    for number, panel, ratio, alpha, title in DISTRIBUTION_POINTS:
        for point in simulation_points(FIGURES[number], preset):
            if (point.method == "dsmc" and point.panel == panel and abs(point.x - (alpha if number == 1 else ratio)) < 1e-12
                    and abs(float(point.curve.parameters.get("alpha", alpha)) - alpha) < 1e-12
                    and abs(float(point.curve.parameters.get("mass_ratio", ratio)) - ratio) < 1e-12):
                found.append((point.spec, title))
                break
    return found


# -- the whole reproduction ---------------------------------------------------------------------------------


def reproduce(out: Path, figures: Sequence[int] = tuple(FIGURES), *, preset: Optional[Preset] = QUICK,
              executor=None, workers: Optional[int] = None, approximations=("maxwellian", "sonine"),
              log=sys.stderr) -> Dict[int, List[dict]]:
    """Computes and draws the requested figures into ``out``: figureK.csv, .png, .pdf, and
    ``report.md``. With a ``preset``, the simulations behind the symbols run first as one sweep
    (stored in ``out/runs``; a rerun skips what is stored); ``preset=None`` draws theory only."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    store = ResultsStore(out / "runs") if preset is not None else None
    report = None
    if preset is not None:
        specs = [p.spec for number in figures if number in THEORY_FIGURES for p in simulation_points(FIGURES[number], preset)]
        if 10 in figures:
            specs.append(figure_ten_spec(preset))
        report = run_sweep(specs, store, executor, progress=log, workers=workers)
        for failure in report.failed:
            print(f"failed: {failure}", file=log)
    all_rows: Dict[int, List[dict]] = {}
    written: List[Path] = []
    for number in figures:
        if number == 10:
            if store is not None and store.has(figure_ten_spec(preset)):
                run = store.load_run(figure_ten_spec(preset))
                written += plot_figure_ten(run, out)
                all_rows[10] = figure_ten_rows(run)
                _write_figure_ten_csv(out / "figure10.csv", run)
                written.append(out / "figure10.csv")
                print(f"figure 10 -> {out / 'figure10.png'}", file=log)
            continue
        figure = FIGURES[number]
        rows: List[dict] = []
        for approximation in approximations:
            rows += theory_rows(figure, approximation)
        if store is not None:
            rows += simulation_rows(figure, preset, store)
        write_csv(out / f"figure{number}.csv", rows)
        written += plot_figure(figure, rows, out)
        written.append(out / f"figure{number}.csv")
        all_rows[number] = rows
        print(f"figure {number}: {len(rows)} rows -> {out / f'figure{number}.png'}", file=log)
    distributions = False
    if store is not None and "sonine" in theory.APPROXIMATIONS:
        runs = [(store.load_run(spec), title) for spec, title in distribution_specs(preset)
                if any(n in figures for n in (1, 2)) and store.has(spec)]
        if runs:
            written += plot_distributions(runs, out)
            distributions = True
            print(f"distributions -> {out / 'distributions.png'}", file=log)
    written.append(write_report(out, all_rows, preset=preset, store=store, sweep=report, distributions=distributions))
    for line in written_summary(out, written):
        print(line, file=log)
    return all_rows


def written_summary(out: Path, written: Sequence[Path]) -> List[str]:
    """The reproduction's closing lines: every file it wrote into ``out``, grouped by stem
    (``figure1.png/.pdf/.csv``), the report and the distributions named."""
    stems: Dict[str, List[str]] = {}
    for path in written:
        path = Path(path)
        stems.setdefault(path.stem, []).append(path.suffix)
    names = [stem + "/".join(sorted(set(suffixes), key=lambda x: (".png", ".pdf", ".csv", ".md").index(x)
                                      if x in (".png", ".pdf", ".csv", ".md") else 9))
             for stem, suffixes in stems.items()]
    count = len({Path(p) for p in written})
    return [f"wrote {count} files to {out}: " + ", ".join(names)]


def _write_figure_ten_csv(path: Path, run) -> None:
    """figure10.csv: g_ij(r) of the run (all and approaching pairs), as the engine wrote it."""
    copy_atomically(run.output("gij.csv"), path)
