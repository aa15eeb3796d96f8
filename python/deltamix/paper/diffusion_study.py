"""The diffusion study (``deltamix reproduce --study diffusion``, docs/studies.md): the reduced
self-diffusion coefficient ``D*`` (DESIGN §1) of the paper's Cases I–III against α, and of a
tracer against the Δ contrast, from the Enskog theory (Sonine orders 1 and 2,
:func:`deltamix.theory.diffusion.diffusion_coefficients`), DSMC and MD, with the simulations run as
one resumable sweep in the same results store as the paper's figures.

Written into the output folder: ``diffusion_alpha.csv/.png/.pdf`` (D* against α),
``diffusion_tracer.csv/.png/.pdf`` (the tracer's D* against Δ_12/Δ_22) and
``diffusion_report.md`` (:mod:`deltamix.paper.diffusion_report`).

D* is compared, not D: the simulation's D* is D over the dilute elastic value at the run's own
measured temperature, the theory's at its own steady temperature, so a temperature the theory
misses (the paper's subject) does not enter the diffusion comparison.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

from ..sweeps.spec import RunSpec
from ..sweeps.store import ResultsStore
from ..system import System
from ..theory.diffusion import diffusion_coefficients
from .cases import case_one, case_three, case_two
from .study_common import (MARKERS, PHI_COLORS, draw_symbols, marker, run_study_sweep, save_figure, steady_temperatures,
                           write_rows)

__all__ = ["StudyPreset", "QUICK", "FULL", "PRESETS", "StudyCase", "CASES", "ORDERS", "APPROXIMATIONS",
           "PLOTTED_APPROXIMATION", "MARKERS", "marker", "tracer_system", "dsmc_spec", "md_spec", "alpha_specs",
           "tracer_specs", "alpha_theory_rows", "tracer_theory_rows", "alpha_simulation_rows",
           "tracer_simulation_rows", "ALPHA_COLUMNS", "TRACER_COLUMNS", "write_rows", "draw_alpha_figure",
           "draw_tracer_figure", "run_study"]

#: The Sonine orders of the theory lines: order 1 solid, order 2 dashed.
ORDERS = (1, 2)
#: The steady states the theory is evaluated with (both in the CSV and the report).
APPROXIMATIONS = ("maxwellian", "sonine")
#: The steady state of the drawn theory lines: the first-Sonine one, whose kurtosis the second
#: order needs (with the Maxwellian state the order-2 D* misses DSMC by up to 5 %; the CSV and the
#: report have both, docs/validation.md "Diffusion").
PLOTTED_APPROXIMATION = "sonine"
#: The line style of each Sonine order.
ORDER_STYLES = {1: "-", 2: "--"}

#: The MD densities of the D*-against-α figure.
MD_PHIS = (0.01, 0.1, 0.2)
#: The densities whose theory lines are drawn (φ = 0.01 is within 1 % of φ = 0 in D*).
THEORY_LINE_PHIS = (0.0, 0.1, 0.2)

ALPHA_LINE = np.linspace(0.3, 0.99, 35)
CONTRAST_LINE = np.geomspace(0.2, 5.0, 33)


@dataclass(frozen=True)
class StudyCase:
    """One of the paper's cases at fixed parameters: ``build(alpha, phi)`` makes its system."""

    name: str
    label: str
    build: Callable[[float, float], System]


#: Case I with the mass ratio where the second order matters most (docs/transport.md §6);
#: Cases II and III at the λ of the paper's three-density figures (Figs. 5, 8, 9).
CASES = (
    StudyCase("I", r"Case I: $m_1/m_2=5$, $\sigma_1=\sigma_2$", lambda a, phi: case_one(5.0, 1.0, a, phi)),
    StudyCase("II", r"Case II: $\lambda=0$", lambda a, phi: case_two(0.0, a, phi)),
    StudyCase("III", r"Case III: $\lambda=5$", lambda a, phi: case_three(5.0, a, phi)),
)


@dataclass(frozen=True)
class StudyPreset:
    """How hard the study works: where the symbols are and how long each run is.

    DSMC tags every particle (``tracers_per_species`` = N) for the smallest error; the tracer
    runs tag every tracer. The relative error of D is about ``sqrt(60/(d N_i C))``
    (docs/diffusion.md), N_i the tagged particles of the species, C the collisions per particle.
    """

    name: str
    alpha_points: tuple
    contrast_points: tuple
    tracer_alpha: float
    tracer_fraction: float
    dsmc_particles: int
    dsmc_collisions_per_particle: float
    md_particles: int
    md_collisions_per_particle: float
    tracer_particles: int
    tracer_collisions_per_particle: float
    md_phis: tuple = MD_PHIS
    seed: int = 1


QUICK = StudyPreset("quick", (0.5, 0.7, 0.9), (0.2, 0.5, 1.0, 2.0, 5.0), 0.7, 0.05,
                    10_000, 500, 1_000, 1_000, 20_000, 1_000)
FULL = StudyPreset("full", (0.4, 0.5, 0.6, 0.7, 0.8, 0.9), (0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0), 0.7, 0.02,
                   40_000, 1_000, 4_000, 4_000, 100_000, 2_000)
PRESETS = {"quick": QUICK, "full": FULL}


def tracer_system(contrast: float, alpha: float, fraction: float) -> System:
    """A tracer (species 1, mole fraction ``fraction``) in a gas (species 2), mechanically equal
    (same m, σ, α), with ``Δ_22 = 1`` and ``Δ_12 = Δ_11 = contrast`` (the tracer's Δ with the gas
    over the gas's own; Δ_11 matters at O(fraction) only). d = 2, φ = 0."""
    c = float(contrast)
    return System([1.0, 1.0], [1.0, 1.0], [fraction, 1.0 - fraction], dim=2, phi=0.0, alpha=alpha,
                  delta=[[c, c], [c, 1.0]])


def dsmc_spec(system: System, particles: int, collisions_per_particle: float, seed: int,
              tracers_per_species: Optional[int] = None) -> RunSpec:
    """A DSMC run with the diffusion measurement on (its VACF table in the run directory), from
    the theory's steady T_i."""
    parameters = {"particles": particles, "collisions_per_particle": collisions_per_particle,
                  "initial_temperatures": steady_temperatures(system), "vacf": "vacf.csv",
                  "tracers_per_species": particles if tracers_per_species is None else tracers_per_species}
    return RunSpec(system, "dsmc", parameters, seed=seed)


def md_spec(system: System, particles: int, collisions_per_particle: float, seed: int) -> RunSpec:
    """An MD run with the diffusion measurement on (MSD and VACF tables in the run directory),
    from the theory's mixture temperature."""
    temperature = float(np.dot(system.fractions, steady_temperatures(system)))
    parameters = {"particles": particles, "collisions_per_particle": collisions_per_particle,
                  "temperature": temperature, "msd": "msd.csv", "vacf": "vacf.csv"}
    return RunSpec(system, "md", parameters, seed=seed)


def alpha_specs(preset: StudyPreset) -> List[tuple]:
    """``(case, method, φ, α, spec)`` of every symbol of the D*-against-α figure."""
    points = []
    for case in CASES:
        for alpha in preset.alpha_points:
            points.append((case, "dsmc", 0.0, float(alpha),
                           dsmc_spec(case.build(alpha, 0.0), preset.dsmc_particles,
                                     preset.dsmc_collisions_per_particle, preset.seed)))
            for phi in preset.md_phis:
                points.append((case, "md", float(phi), float(alpha),
                               md_spec(case.build(alpha, phi), preset.md_particles,
                                       preset.md_collisions_per_particle, preset.seed)))
    return points


def tracer_specs(preset: StudyPreset) -> List[tuple]:
    """``(contrast, spec)`` of every DSMC symbol of the tracer figure (every tracer tagged)."""
    tracers = int(round(preset.tracer_fraction * preset.tracer_particles))
    return [(float(c), dsmc_spec(tracer_system(c, preset.tracer_alpha, preset.tracer_fraction),
                                 preset.tracer_particles, preset.tracer_collisions_per_particle, preset.seed,
                                 tracers_per_species=tracers))
            for c in preset.contrast_points]


# -- rows ---------------------------------------------------------------------------------------

ALPHA_COLUMNS = ["case", "method", "approximation", "order", "phi", "alpha",
                 "D_star_1", "D_star_1_err", "D_star_2", "D_star_2_err", "D_1", "D_1_err", "D_2", "D_2_err",
                 "particles", "collisions_per_particle", "seed", "key"]
TRACER_COLUMNS = ["method", "approximation", "order", "alpha", "contrast", "tracer_fraction",
                  "D_star_tracer", "D_star_tracer_err", "D_star_gas", "D_star_gas_err",
                  "particles", "collisions_per_particle", "seed", "key"]
#: Theory columns of the simulation rows (the theory at the very system simulated):
#: ``theory_<approximation>_<order>_D_star_<i>``.
THEORY_COLUMNS = [f"theory_{a}_{o}_D_star_{i}" for a in APPROXIMATIONS for o in ORDERS for i in (1, 2)]
ALPHA_COLUMNS += THEORY_COLUMNS
TRACER_COLUMNS += THEORY_COLUMNS


def _theory_D_star(system: System, approximation: str, order: int) -> List[Optional[float]]:
    try:
        return [float(v) for v in diffusion_coefficients(system, approximation, order).D_star]
    except ValueError:  # no steady state of this approximation there: no point, never a NaN
        return [None] * system.species


def alpha_theory_rows(approximations: Sequence[str] = APPROXIMATIONS, alphas=None,
                      phis: Sequence[float] = THEORY_LINE_PHIS + (0.01,)) -> List[dict]:
    """The theory lines of the α figure (``alphas`` default :data:`ALPHA_LINE`)."""
    alphas = ALPHA_LINE if alphas is None else alphas
    rows = []
    for case in CASES:
        for approximation in approximations:
            for order in ORDERS:
                for phi in phis:
                    for alpha in alphas:
                        values = _theory_D_star(case.build(float(alpha), float(phi)), approximation, order)
                        rows.append({"case": case.name, "method": "theory", "approximation": approximation,
                                     "order": order, "phi": float(phi), "alpha": float(alpha),
                                     "D_star_1": values[0], "D_star_2": values[1]})
    return rows


def tracer_theory_rows(preset: StudyPreset, approximations: Sequence[str] = APPROXIMATIONS,
                       contrasts=None) -> List[dict]:
    """The theory lines of the tracer figure (``contrasts`` default :data:`CONTRAST_LINE`)."""
    contrasts = CONTRAST_LINE if contrasts is None else contrasts
    rows = []
    for approximation in approximations:
        for order in ORDERS:
            for contrast in contrasts:
                values = _theory_D_star(tracer_system(contrast, preset.tracer_alpha, preset.tracer_fraction),
                                        approximation, order)
                rows.append({"method": "theory", "approximation": approximation, "order": order,
                             "alpha": preset.tracer_alpha, "contrast": float(contrast),
                             "tracer_fraction": preset.tracer_fraction,
                             "D_star_tracer": values[0], "D_star_gas": values[1]})
    return rows


def _measured(result: dict, name: str, i: int) -> Optional[float]:
    values = result.get(name)
    if not values or values[i] is None:
        return None
    return float(values[i])


def _simulation_columns(spec: RunSpec, result: dict) -> dict:
    row = {"particles": spec.parameters["particles"], "collisions_per_particle": spec.parameters["collisions_per_particle"],
           "seed": spec.seed, "key": spec.key()}
    system = spec.to_system()
    for approximation in APPROXIMATIONS:
        for order in ORDERS:
            for i, value in enumerate(_theory_D_star(system, approximation, order)):
                row[f"theory_{approximation}_{order}_D_star_{i + 1}"] = value
    return row


def alpha_simulation_rows(preset: StudyPreset, store: ResultsStore) -> List[dict]:
    """CSV rows of the α figure's symbols, read from the store (runs not stored are left out)."""
    rows = []
    for case, method, phi, alpha, spec in alpha_specs(preset):
        if not store.has(spec):
            continue
        result = store.load(spec)
        row = {"case": case.name, "method": method, "approximation": "", "order": "", "phi": phi, "alpha": alpha}
        for i in range(2):
            row[f"D_star_{i + 1}"] = _measured(result, "D_star", i)
            row[f"D_star_{i + 1}_err"] = _measured(result, "D_star_err", i)
            row[f"D_{i + 1}"] = _measured(result, "D", i)
            row[f"D_{i + 1}_err"] = _measured(result, "D_err", i)
        row.update(_simulation_columns(spec, result))
        rows.append(row)
    return rows


def tracer_simulation_rows(preset: StudyPreset, store: ResultsStore) -> List[dict]:
    rows = []
    for contrast, spec in tracer_specs(preset):
        if not store.has(spec):
            continue
        result = store.load(spec)
        row = {"method": "dsmc", "approximation": "", "order": "", "alpha": preset.tracer_alpha, "contrast": contrast,
               "tracer_fraction": preset.tracer_fraction,
               "D_star_tracer": _measured(result, "D_star", 0), "D_star_tracer_err": _measured(result, "D_star_err", 0),
               "D_star_gas": _measured(result, "D_star", 1), "D_star_gas_err": _measured(result, "D_star_err", 1)}
        row.update(_simulation_columns(spec, result))
        rows.append(row)
    return rows


# -- figures ------------------------------------------------------------------------------------


def draw_alpha_figure(rows: Sequence[dict]):
    """D* of species 1 and 2 (columns) against α for Cases I–III (rows): theory lines at φ = 0,
    0.1, 0.2 (order 1 solid, order 2 dashed; :data:`PLOTTED_APPROXIMATION` steady state), DSMC
    open circles, MD filled symbols (:data:`MARKERS`). Returns the matplotlib figure (not saved)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(CASES), 2, figsize=(9.0, 3.2 * len(CASES)), squeeze=False, sharex=True)
    for row_index, case in enumerate(CASES):
        for species in (1, 2):
            axis = axes[row_index, species - 1]
            y = f"D_star_{species}"
            for phi in THEORY_LINE_PHIS:
                for order in ORDERS:
                    line = [r for r in rows if r["case"] == case.name and r["method"] == "theory"
                            and r["approximation"] == PLOTTED_APPROXIMATION and r["order"] == order
                            and abs(r["phi"] - phi) < 1e-12 and r[y] is not None]
                    if line:
                        axis.plot([r["alpha"] for r in line], [r[y] for r in line], ORDER_STYLES[order],
                                  color=PHI_COLORS[phi], lw=1,
                                  label=f"theory order {order}, φ={phi:g}" if species == 1 and row_index == 0 else None)
            simulated = [r for r in rows if r["case"] == case.name and r["method"] != "theory"]
            draw_symbols(axis, simulated, "alpha", y, "dsmc", 0.0, "DSMC" if species == 1 and row_index == 0 else None)
            for phi in MD_PHIS:
                draw_symbols(axis, simulated, "alpha", y, "md", phi,
                         f"MD φ={phi:g}" if species == 1 and row_index == 0 else None)
            axis.set_title(f"{case.label}, species {species}", fontsize=9)
            axis.set_ylabel(rf"$D^*_{species}$")
            if row_index == len(CASES) - 1:
                axis.set_xlabel(r"$\alpha$")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="lower center", ncol=4, fontsize=7, frameon=False)
    fig.suptitle(r"Self-diffusion $D^*=D/D^0$ against $\alpha$: Enskog theory (order 1 solid, order 2 dashed; "
                 f"{PLOTTED_APPROXIMATION} steady state), DSMC (φ=0), MD", fontsize=9)
    fig.tight_layout(rect=(0, 0.07, 1, 0.97))
    return fig


def draw_tracer_figure(rows: Sequence[dict], preset: StudyPreset):
    """The tracer's D* against Δ_12/Δ_22 (log axis): theory orders 1 (solid) and 2 (dashed), DSMC
    open circles. Returns the matplotlib figure (not saved)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axis = plt.subplots(figsize=(5.5, 4.0))
    for order in ORDERS:
        line = [r for r in rows if r["method"] == "theory" and r["approximation"] == PLOTTED_APPROXIMATION
                and r["order"] == order and r["D_star_tracer"] is not None]
        axis.plot([r["contrast"] for r in line], [r["D_star_tracer"] for r in line], ORDER_STYLES[order],
                  color="black", lw=1, label=f"theory order {order}")
    dsmc_rows = [dict(r, phi=0.0) for r in rows if r["method"] == "dsmc"]
    draw_symbols(axis, dsmc_rows, "contrast", "D_star_tracer", "dsmc", 0.0, "DSMC")
    axis.set_xscale("log")
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    axis.set_xticks([0.2, 0.5, 1.0, 2.0, 5.0])
    axis.xaxis.set_major_formatter(ScalarFormatter())
    axis.xaxis.set_minor_formatter(NullFormatter())
    axis.set_xlabel(r"$\Delta_{12}/\Delta_{22}$ (tracer–gas over gas–gas)")
    axis.set_ylabel(r"tracer $D^*_1$")
    axis.set_title(f"Tracer (x₁={preset.tracer_fraction:g}, same m, σ) in a gas, α={preset.tracer_alpha:g}, φ=0\n"
                   f"theory: {PLOTTED_APPROXIMATION} steady state", fontsize=9)
    axis.legend(fontsize=8, frameon=False)
    fig.tight_layout()
    return fig


# -- the study ----------------------------------------------------------------------------------


def run_study(out: Path, preset: StudyPreset = QUICK, *, executor=None, workers: Optional[int] = None,
              log=sys.stderr) -> Dict[str, List[dict]]:
    """Runs the study's simulations as one sweep (stored in ``out/runs``; a rerun skips what is
    stored), then writes its two figures (CSV, PNG, PDF) and ``diffusion_report.md`` into ``out``.
    Returns the rows by figure (``"alpha"``, ``"tracer"``)."""
    from .diffusion_report import write_report

    out = Path(out)
    specs = [point[-1] for point in alpha_specs(preset)] + [spec for _, spec in tracer_specs(preset)]
    store, sweep = run_study_sweep(out, specs, executor=executor, workers=workers, log=log)
    alpha_rows = alpha_theory_rows() + alpha_simulation_rows(preset, store)
    tracer_rows = tracer_theory_rows(preset) + tracer_simulation_rows(preset, store)
    written = [write_rows(out / "diffusion_alpha.csv", alpha_rows, ALPHA_COLUMNS),
               write_rows(out / "diffusion_tracer.csv", tracer_rows, TRACER_COLUMNS)]
    written += save_figure(draw_alpha_figure(alpha_rows), out, "diffusion_alpha")
    written += save_figure(draw_tracer_figure(tracer_rows, preset), out, "diffusion_tracer")
    written.append(write_report(out, alpha_rows, tracer_rows, preset=preset, sweep=sweep,
                                 plotted=PLOTTED_APPROXIMATION))
    print(f"wrote {len(written)} files to {out}: " + ", ".join(p.name for p in written), file=log)
    return {"alpha": alpha_rows, "tracer": tracer_rows}
