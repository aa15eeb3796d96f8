"""The paper's figures (Brito, Soto & Garzó), numbered in the order they appear in the paper:
their definitions (panels, curves, where the simulation symbols are), the theory lines as CSV
rows, and the plotting (matplotlib, imported only when a figure is drawn).

Figs. 1–3: Case I; Figs. 4–5: Case II; Figs. 6–9: Case III (:mod:`deltamix.paper.cases`).
Fig. 10: dense Case III snapshot and pair correlations (MD only). Each figure is written as PNG
and PDF with its numbers in ``figureK.csv``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Sequence

import numpy as np

from .. import theory
from .._files import atomic_open
from ..system import System
from .cases import case_one, case_three, case_two

__all__ = ["FIGURES", "THEORY_FIGURES", "CSV_COLUMNS", "Figure", "Panel", "Curve", "theory_rows", "write_csv",
           "draw_figure", "plot_figure", "draw_figure_ten", "plot_figure_ten", "snapshot_geometry", "figure_ten_rows",
           "draw_distributions", "plot_distributions", "positive_part", "APPROACHING_NOTE", "SONINE_MASK_NOTE"]


@dataclass
class Curve:
    """One theory line and its simulation symbols.

    ``build(x, phi)`` makes the system at abscissa ``x``; ``simulations`` lists the
    ``(method, phi)`` series the paper shows as symbols at ``simulation_x``.
    """

    label: str
    build: Callable[[float, float], System]
    parameters: Dict[str, float]
    simulations: List[tuple] = field(default_factory=list)


@dataclass
class Panel:
    title: str
    x_name: str  # "alpha" or "mass_ratio"
    y_name: str  # "scaled_T" or "T_ratio"
    curves: List[Curve]
    theory_x: np.ndarray
    simulation_x: np.ndarray
    log_x: bool = False


#: The paper's symbols, as its captions say: DSMC circles, dilute MD triangles, and in the three-
#: density figures (Figs. 3 and 5) φ = 0.0016 triangles, 0.1 circles, 0.2 squares.
DEFAULT_MARKERS: Dict[tuple, str] = {("dsmc", 0.0): "o", ("md", 0.0016): "^", ("md", 0.01): "^",
                                     ("md", 0.1): "o", ("md", 0.2): "s"}
#: Figs. 8 and 9 (Case III, λ = 5): "φ = 0.01 (solid line and circles), φ = 0.1 (triangles), and
#: φ = 0.2 (squares)".
CASE_THREE_DENSITY_MARKERS: Dict[tuple, str] = {("md", 0.01): "o", ("md", 0.1): "^", ("md", 0.2): "s"}


@dataclass
class Figure:
    number: int
    caption: str
    panels: List[Panel]
    theory_phi: float = 0.0
    #: (method, φ) → matplotlib marker of the simulation symbols, where it differs from
    #: :data:`DEFAULT_MARKERS` (the paper's captions do not use one map for every figure).
    markers: Dict[tuple, str] = field(default_factory=dict)

    def marker(self, method: str, phi: float) -> str:
        """The marker of the ``(method, φ)`` symbols, as the paper's caption of this figure says."""
        for table in (self.markers, DEFAULT_MARKERS):
            for (m, p), marker in table.items():
                if m == method and abs(float(p) - float(phi)) < 1e-12:
                    return marker
        return "o" if method == "dsmc" else "^"


ALPHA_LINE = np.linspace(0.3, 0.99, 70)
ALPHA_POINTS = np.array([0.4, 0.5, 0.6, 0.7, 0.8, 0.9])
MASS_LINE = np.linspace(1.0, 10.0, 91)
MASS_POINTS = np.array([1.0, 2.0, 4.0, 6.0, 8.0, 10.0])
DILUTE_MD_PHI = 0.0016
DILUTE_PHI_CASE_II_III = 0.01
DENSE_PHIS = (0.1, 0.2)


def _y_label(name: str) -> str:
    return {"scaled_T": r"$(1-\alpha)^2\,T^*$", "T_ratio": r"$T_1/T_2$"}[name]


def _x_label(name: str) -> str:
    return {"alpha": r"$\alpha$", "mass_ratio": r"$m_1/m_2$"}[name]


def _figures() -> Dict[int, Figure]:
    figures: Dict[int, Figure] = {}
    dilute_sims = [("dsmc", 0.0), ("md", DILUTE_MD_PHI)]
    figures[1] = Figure(1, r"Case I: $(1-\alpha)^2T^*$ vs $\alpha$, $\sigma_1=2\sigma_2$, $\phi=0$", [
        Panel(f"({tag}) $m_1/m_2={ratio:g}$", "alpha", "scaled_T",
              [Curve(f"$m_1/m_2={ratio:g}$", lambda a, phi, r=ratio: case_one(r, 2.0, a, phi),
                     {"mass_ratio": ratio, "diameter_ratio": 2.0}, dilute_sims)],
              ALPHA_LINE, ALPHA_POINTS)
        for tag, ratio in (("a", 2.0), ("b", 0.5))
    ])
    figures[2] = Figure(2, r"Case I: $T_1/T_2$ vs $m_1/m_2$, $\sigma_1=\sigma_2$", [
        Panel("", "mass_ratio", "T_ratio",
              [Curve(rf"$\alpha={alpha:g}$", lambda r, phi, a=alpha: case_one(r, 1.0, a, phi),
                     {"alpha": alpha, "diameter_ratio": 1.0}, dilute_sims) for alpha in (0.9, 0.8, 0.7)],
              MASS_LINE, MASS_POINTS)
    ])
    dense = [("md", DILUTE_MD_PHI)] + [("md", phi) for phi in DENSE_PHIS]
    figures[3] = Figure(3, r"Case I: $T_1/T_2$ vs $m_1/m_2$, $\sigma_1=\sigma_2$, $\alpha=0.7$, three densities", [
        Panel("", "mass_ratio", "T_ratio",
              [Curve(r"$\alpha=0.7$", lambda r, phi: case_one(r, 1.0, 0.7, phi), {"alpha": 0.7, "diameter_ratio": 1.0}, dense)],
              MASS_LINE, MASS_POINTS)
    ])
    dilute_sims_ii = [("dsmc", 0.0), ("md", DILUTE_PHI_CASE_II_III)]
    figures[4] = Figure(4, r"Case II: $(1-\alpha)^2T^*$ vs $\alpha$, $\Delta_{12}=\lambda\Delta_{11}$", [
        Panel("", "alpha", "scaled_T",
              [Curve(rf"({tag}) $\lambda={lam:g}$", lambda a, phi, l=lam: case_two(l, a, phi), {"lambda": lam}, dilute_sims_ii)
               for tag, lam in (("a", 2.0), ("b", 0.9), ("c", 0.0))],
              ALPHA_LINE, ALPHA_POINTS)
    ])
    figures[5] = Figure(5, r"Case II, $\lambda=0$: $(1-\alpha)^2T^*$ vs $\alpha$, three densities", [
        Panel("", "alpha", "scaled_T",
              [Curve(r"$\lambda=0$", lambda a, phi: case_two(0.0, a, phi), {"lambda": 0.0}, dense)],
              ALPHA_LINE, ALPHA_POINTS)
    ])
    for number, y_name in ((6, "scaled_T"), (7, "T_ratio")):
        figures[number] = Figure(number, rf"Case III: {_y_label(y_name)} vs $\alpha$, $\Delta_{{22}}=\lambda\Delta_{{11}}$", [
            Panel("", "alpha", y_name,
                  [Curve(rf"({tag}) $\lambda={lam:g}$", lambda a, phi, l=lam: case_three(l, a, phi), {"lambda": lam}, dilute_sims_ii)
                   for tag, lam in (("a", 2.0), ("b", 5.0), ("c", 10.0))],
                  ALPHA_LINE, ALPHA_POINTS)
        ])
    dense_iii = [("md", DILUTE_PHI_CASE_II_III)] + [("md", phi) for phi in DENSE_PHIS]
    for number, y_name in ((8, "scaled_T"), (9, "T_ratio")):
        figures[number] = Figure(number, rf"Case III, $\lambda=5$: {_y_label(y_name)} vs $\alpha$, three densities", [
            Panel("", "alpha", y_name,
                  [Curve(r"$\lambda=5$", lambda a, phi: case_three(5.0, a, phi), {"lambda": 5.0}, dense_iii)],
                  ALPHA_LINE, ALPHA_POINTS)
        ], markers=dict(CASE_THREE_DENSITY_MARKERS))
    return figures


FIGURES: Dict[int, Figure] = _figures()
THEORY_FIGURES = tuple(range(1, 10))

#: Columns of every figureK.csv, in order.
CSV_COLUMNS = [
    "figure", "panel", "curve", "method", "approximation", "phi", "alpha", "mass_ratio", "diameter_ratio", "lambda",
    "T_star", "T_star_err", "scaled_T", "scaled_T_err", "T_ratio", "T_ratio_err",
    "kurtosis_1", "kurtosis_1_err", "kurtosis_2", "kurtosis_2_err", "particles", "collisions_per_particle", "seed",
]


def _base_row(figure: Figure, panel_index: int, curve: Curve, x_name: str, x: float, phi: float) -> dict:
    row = {column: "" for column in CSV_COLUMNS}
    row.update(figure=figure.number, panel=panel_index, curve=curve.label, phi=phi)
    row.update({k: v for k, v in curve.parameters.items()})
    row[x_name] = float(x)
    return row


def theory_rows(figure: Figure, approximation: str = "maxwellian") -> List[dict]:
    """The theory lines of a figure as CSV rows (one per abscissa), from :mod:`deltamix.theory`."""
    rows = []
    for panel_index, panel in enumerate(figure.panels):
        for curve in panel.curves:
            systems = [curve.build(float(x), figure.theory_phi) for x in panel.theory_x]
            states = theory.steady_states(systems, approximation=approximation)
            for x, state in zip(panel.theory_x, states):
                row = _base_row(figure, panel_index, curve, panel.x_name, x, figure.theory_phi)
                row.update(method="theory", approximation=approximation, T_star=state.T_star,
                           scaled_T=state.scaled_temperature, T_ratio=state.T_ratio)
                if state.kurtosis is not None:
                    row.update(kurtosis_1=float(state.kurtosis[0]), kurtosis_2=float(state.kurtosis[1]))
                rows.append(row)
    return rows


def write_csv(path: Path, rows: Sequence[dict]) -> None:
    with atomic_open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=CSV_COLUMNS, lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if row.get(k) is None else row.get(k, "")) for k in CSV_COLUMNS})


def _save(fig, directory: Path, stem: str, dpi: int = 150) -> List[Path]:
    """Writes ``stem.png`` (at ``dpi``) and ``stem.pdf`` and closes the figure."""
    import matplotlib.pyplot as plt

    outputs = []
    for suffix in ("png", "pdf"):
        path = directory / f"{stem}.{suffix}"
        fig.savefig(path, dpi=dpi)
        outputs.append(path)
    plt.close(fig)
    return outputs


#: The denser MD series, drawn filled (the dilute ones and DSMC open).
_DENSE_PHIS = (0.1, 0.2)


def plot_figure(figure: Figure, rows: Sequence[dict], directory: Path) -> List[Path]:
    """Draws a figure (:func:`draw_figure`) and writes figureK.png and figureK.pdf."""
    return _save(draw_figure(figure, rows), directory, f"figure{figure.number}")


def draw_figure(figure: Figure, rows: Sequence[dict]):
    """Draws a figure as the paper does: theory as lines, the simulation symbols with the marker
    the figure's caption gives each (method, φ) (:meth:`Figure.marker`: DSMC circles, dilute MD
    triangles; Figs. 3, 5: φ = 0.1 circles, 0.2 squares; Figs. 8, 9: φ = 0.01 circles, 0.1
    triangles, 0.2 squares), the denser series filled; error bars drawn where given. Returns the
    matplotlib figure (not saved)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = figure.panels
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 3.8), squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for panel_index, (axis, panel) in enumerate(zip(axes[0], panels)):
        for curve_index, curve in enumerate(panel.curves):
            color = colors[curve_index % len(colors)] if len(panel.curves) > 1 else "black"
            mine = [r for r in rows if r["panel"] == panel_index and r["curve"] == curve.label]
            for approximation, style in (("maxwellian", "-"), ("sonine", "--")):
                line = [r for r in mine if r["method"] == "theory" and r["approximation"] == approximation]
                if line:
                    label = curve.label if approximation == "maxwellian" else f"{curve.label}, Sonine"
                    axis.plot([r[panel.x_name] for r in line], [r[panel.y_name] for r in line], style, color=color,
                              label=label if len(panel.curves) > 1 or approximation == "sonine"
                              else f"Enskog theory, φ={figure.theory_phi:g}")
            for method in ("dsmc", "md"):
                for phi in sorted({r["phi"] for r in mine if r["method"] == method}):
                    points = [r for r in mine if r["method"] == method and r["phi"] == phi and r[panel.y_name] != ""]
                    if not points:
                        continue
                    marker = figure.marker(method, phi)
                    dense = method == "md" and any(abs(float(phi) - p) < 1e-12 for p in _DENSE_PHIS)
                    errors = [r.get(f"{panel.y_name}_err") or 0.0 for r in points]
                    axis.errorbar([r[panel.x_name] for r in points], [r[panel.y_name] for r in points], yerr=errors,
                                  fmt=marker, mfc=color if dense else "none", color=color, ms=6,
                                  capsize=2, label=f"{method.upper()} φ={phi:g}" if curve_index == 0 else None)
        axis.set_xlabel(_x_label(panel.x_name))
        axis.set_ylabel(_y_label(panel.y_name))
        if panel.title:
            axis.set_title(panel.title, fontsize=10)
        if axis.get_legend_handles_labels()[0]:
            axis.legend(fontsize=8, frameon=False)
    fig.suptitle(f"Fig. {figure.number}. {figure.caption}", fontsize=9)
    fig.tight_layout()
    return fig


# -- Fig. 10 -----------------------------------------------------------------------------------


#: What "(approaching)" means in Fig. 10, for its legend and the report.
APPROACHING_NOTE = ("approaching: pairs with r·g < 0 only (about to collide), normalised to 1 at large r; "
                    "their contact value is the χ_ij that enters the Enskog collision frequency")


def snapshot_geometry(run) -> dict:
    """The last snapshot of a Fig. 10 run: positions (centred box), species, the diameters
    (float64, from the system) and the box side. The box side is the one of the system's φ,
    ``L^d = Σ_particles v(σ_i)/φ``, which the GSD file holds in float32 (checked against it)."""
    import gsd.hoomd

    with gsd.hoomd.open(str(run.output("snapshot.gsd")), "r") as trajectory:
        frame = trajectory[len(trajectory) - 1]
    system = run.spec.to_system()
    types = np.asarray(frame.particles.typeid, dtype=int)
    diameters = np.asarray(system.diameters, dtype=float)[types]
    if system.dim != 2:
        raise ValueError("Fig. 10 draws a two-dimensional snapshot")
    box = math.sqrt(float(np.sum(math.pi * diameters**2 / 4.0)) / system.phi)
    stored = float(frame.configuration.box[0])
    if abs(stored - box) > 1e-5 * box:
        raise ValueError(f"snapshot box {stored} is not the box {box} of φ = {system.phi:g}")
    return {"positions": np.asarray(frame.particles.position[:, :2], dtype=float), "types": types,
            "diameters": diameters, "box": box, "phi": float(system.phi), "system": system}


def draw_figure_ten(run):
    """Fig. 10 as a matplotlib figure (not saved). Top: the last snapshot, every particle a disk
    of its diameter in data units (species 1 black, species 2 blue), so the covered area is the
    run's φ. Bottom: g_ij(r) of approaching pairs against r/σ, with the Enskog χ of eq. 3.6 as an
    asterisk at contact."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import EllipseCollection

    snapshot = snapshot_geometry(run)
    positions, types, diameters, box = (snapshot[k] for k in ("positions", "types", "diameters", "box"))
    system = snapshot["system"]
    table = _read_gij(run.output("gij.csv"))

    fig = plt.figure(figsize=(9.0, 9.0))
    grid = fig.add_gridspec(2, 2, height_ratios=[1.0, 0.95])
    top, zoom, bottom = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, :])
    colors = np.where(types == 0, "black", "tab:blue")
    side = min(box, 30.0 * float(np.max(diameters)))  # the zoom: a square of 30 σ in the middle
    for axis, half, gid in ((top, box / 2, "particles"), (zoom, side / 2, "particles_zoom")):
        disks = EllipseCollection(diameters, diameters, np.zeros(len(types)), units="xy", offsets=positions,
                                  offset_transform=axis.transData, facecolors=colors, edgecolors="none")
        disks.set_gid(gid)
        axis.add_collection(disks)
        axis.set_xlim(-half, half)
        axis.set_ylim(-half, half)
        axis.set_aspect("equal")
        axis.set_xticks([])
        axis.set_yticks([])
    top.add_patch(plt.Rectangle((-side / 2, -side / 2), side, side, fill=False, edgecolor="red", lw=0.8))
    top.set_title(f"Case III, λ=5, α=0.7, φ={snapshot['phi']:g}: N={len(types)}, box {box:.4g}σ\n"
                  "every particle a disk of its diameter (type 1 black, type 2 blue)", fontsize=8)
    zoom.set_title(f"the red square enlarged ({side:.3g}σ × {side:.3g}σ)", fontsize=8)
    styles = {"11": ("black", "-"), "12": ("tab:purple", "--"), "22": ("tab:blue", "-.")}
    r_over_sigma = table["r"] / system.mean_diameter
    for pair, (color, style) in styles.items():
        bottom.plot(r_over_sigma, table[f"g_approaching_{pair}"], style, color=color,
                    label=f"$g_{{{pair}}}$, approaching pairs")
    bottom.plot([1.0], [system.chi[0, 0]], "*", color="red", ms=12, label=f"Enskog χ (eq. 3.6) = {system.chi[0, 0]:.3f}")
    bottom.axhline(1.0, color="grey", lw=0.5)
    bottom.set_xlim(0.9, 3.0)
    bottom.set_xlabel(r"$r/\sigma$")
    bottom.set_ylabel(r"$g_{ij}(r)$")
    bottom.legend(fontsize=8, frameon=False, title="approaching: r·g < 0 (about to collide)", title_fontsize=8)
    fig.suptitle("Fig. 10. Dense Case III: snapshot and pair correlations", fontsize=9)
    fig.text(0.5, 0.005, "g_ij of approaching pairs (r·g < 0): its contact value is the χ_ij that\n"
                         "enters the Enskog collision frequency", ha="center", va="bottom", fontsize=7)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    return fig


def plot_figure_ten(run, directory: Path) -> List[Path]:
    """Draws Fig. 10 (:func:`draw_figure_ten`) and writes figure10.png and figure10.pdf."""
    return _save(draw_figure_ten(run), directory, "figure10", dpi=200)


def _read_gij(path: Path) -> Dict[str, np.ndarray]:
    with path.open() as handle:
        reader = csv.DictReader(line for line in handle if not line.startswith("#"))
        rows = list(reader)
    return {name: np.array([float(r[name]) for r in rows]) for name in rows[0]}


def figure_ten_rows(run) -> List[dict]:
    """Fig. 10's numbers: measured contact values (approaching pairs) beside the Enskog χ."""
    result = run.result
    system = run.spec.to_system()
    measured = result.get("chi_measured") or {}
    rows = []
    for key, values in measured.items():
        rows.append({"quantity": key, "values": values})
    rows.append({"quantity": "chi_enskog", "values": [[float(c) for c in row] for row in system.chi]})
    return rows


# -- velocity distributions -------------------------------------------------------------------


#: Said in the distributions' caption and the report: where the Sonine curves are not drawn.
SONINE_MASK_NOTE = ("the Sonine curves end where 1 + a2 S2 (+ a3 S3) first reaches 0: beyond, the truncated "
                    "expansion is negative (not a distribution, and the log axis cannot show it) or, past a "
                    "second zero, positive again only through its cubic term")


def positive_part(values) -> np.ndarray:
    """``values`` (along increasing c) up to their first entry ≤ 0 (or not finite), NaN from
    there on: the line ends where the truncated Sonine expansion stops being a distribution,
    instead of vanishing from a log axis and coming back."""
    values = np.array(values, dtype=float)
    bad = ~(np.isfinite(values) & (values > 0.0))
    if bad.any():
        values[int(np.argmax(bad)):] = np.nan
    return values


def plot_distributions(runs: Sequence[tuple], directory: Path) -> List[Path]:
    """Draws :func:`draw_distributions` and writes distributions.png/.pdf."""
    return _save(draw_distributions(runs), directory, "distributions")


def draw_distributions(runs: Sequence[tuple]):
    """DSMC speed distributions φ_i(c), c = v/v_th,i, against the Maxwellian, the first-Sonine
    distribution ``π^{−d/2} e^{−c²} [1 + a2_i S2(c²)]`` (dashed) and the second-Sonine one
    ``π^{−d/2} e^{−c²} [1 + a2_i S2(c²) + a3_i S3(c²)]`` (dotted), with the coefficients each theory
    predicts (top: log scale, for the tails; bottom: the ratio to the Maxwellian). The Sonine
    curves are drawn only where they are positive, up to their first zero (:func:`positive_part`;
    :data:`SONINE_MASK_NOTE`).
    Returns the matplotlib figure (not saved)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..engines import dsmc
    from ..theory import sonine

    fig, axes = plt.subplots(2, len(runs), figsize=(4.8 * len(runs), 7.0), squeeze=False, sharex=True)
    for column, (run, title) in enumerate(runs):
        result = run.simulation()
        system = result.system
        predicted = theory.steady_state(system, approximation="sonine").kurtosis
        second = theory.steady_state(system, approximation="sonine2")
        measured = result.kurtosis
        c = np.linspace(0.0, 4.0, 400)
        maxwellian = math.pi ** (-system.dim / 2) * np.exp(-c * c)
        for species, color in zip(range(system.species), ("black", "tab:blue")):
            histogram = dsmc.velocity_distribution(result, species)
            keep = histogram.counts > 0
            x = histogram.centers[keep]
            density, reference = histogram.density[keep], histogram.maxwellian[keep]
            corrected = positive_part(sonine.sonine_distribution_factor(system.dim, c * c, predicted[species]))
            label = f"species {species + 1}: DSMC κ={measured[species]:.3f}"
            axes[0, column].semilogy(x, density, ".", color=color, ms=3, label=label)
            axes[0, column].semilogy(c, maxwellian * corrected, "--", color=color, lw=1,
                                     label=f"Sonine a2={predicted[species]:.3f}")
            axes[1, column].plot(x, density / reference, ".", color=color, ms=3)
            axes[1, column].plot(c, corrected, "--", color=color, lw=1)
            corrected2 = positive_part(sonine.sonine_distribution_factor(system.dim, c * c, second.kurtosis[species],
                                                                         second.a3[species]))
            axes[0, column].semilogy(c, maxwellian * corrected2, ":", color=color, lw=1.2,
                                     label=f"2nd Sonine a2={second.kurtosis[species]:.3f}, "
                                           f"a3={second.a3[species]:.3f}")
            axes[1, column].plot(c, corrected2, ":", color=color, lw=1.2)
        axes[0, column].semilogy(c, maxwellian, "-", color="grey", lw=1, label="Maxwellian")
        axes[0, column].set_ylim(1e-7, 1.0)
        axes[0, column].set_title(title, fontsize=9)
        axes[0, column].legend(fontsize=7, frameon=False)
        axes[0, column].set_ylabel(r"$\varphi_i(c)$")
        axes[1, column].axhline(1.0, color="grey", lw=1)
        axes[1, column].set_ylim(0.6, 1.6)
        axes[1, column].set_xlabel(r"$c = v/v_{\mathrm{th},i}$")
        axes[1, column].set_ylabel(r"$\varphi_i/\varphi_{M}$")
    fig.suptitle("DSMC velocity distributions against the Maxwellian, first- and second-Sonine forms\n"
                 "(the Sonine curves end where 1 + a2 S2 (+ a3 S3) first reaches 0: negative beyond)", fontsize=9)
    fig.tight_layout()
    return fig
