"""The reproduction report: for every figure, how far the theory is from DSMC and from MD, and
the numbers the paper quotes in its text beside ours. Written as ``report.md`` next to the figures."""

from __future__ import annotations

import math
import platform
from pathlib import Path
from typing import Dict, List, Optional, Sequence

from .. import __version__
from .._files import write_atomically
from . import quoted as paper
from .cases import case_three
from .figures import FIGURES

__all__ = ["write_report", "deviations", "chi_note", "SIGN_CONVENTION", "INDEPENDENT_MD_CHI11_SHIFT"]

#: The one sign convention of every deviation in the report (stated once at its top).
SIGN_CONVENTION = ("Every deviation in this report is (simulation − theory)/theory, signed, in per cent: positive "
                   "where the simulation is above the theory. The theory is evaluated at the very system simulated "
                   "(its φ included). A column \"largest \\|deviation\\|\" picks the point of largest absolute "
                   "value and shows its signed deviation.")

#: An independent event-driven MD of Fig. 10's system (φ = 0.2, α = 0.7, λ = 5): χ11/χ_Enskog − 1.
INDEPENDENT_MD_CHI11_SHIFT = 0.136


def chi_note(measured: Optional[dict] = None, enskog: Optional[float] = None) -> str:
    """What the report says about the χ11 shift beside the paper's +20 %: ours (from ``measured``,
    the run's ``chi_measured``, against ``enskog``), the independent MD, and what the paper may
    have measured differently."""
    ours = ""
    if measured and enskog:
        def shift(key, i):
            value = measured.get(key)
            return None if value is None or _number(value[i][i]) is None else float(value[i][i]) / enskog - 1

        a11, a22, all11 = shift("approaching", 0), shift("approaching", 1), shift("all", 0)
        if a11 is not None:
            ours = f"Ours: χ11 {_percent(a11)}" + (f", χ22 {_percent(a22)}" if a22 is not None else "") + \
                   " from approaching pairs" + (f" (χ11 {_percent(all11)} from all pairs)" if all11 is not None else "") + \
                   " against the paper's +20 %, −15 %. "
    return (ours + f"An independent event-driven MD of the same system (φ = 0.2, α = 0.7, λ = 5) gives "
            f"χ11/χ_Enskog − 1 = {_percent(INDEPENDENT_MD_CHI11_SHIFT)}, so our χ11 stands. Ours is a straight line "
            "fitted to g_ij of approaching pairs (r·g < 0, normalised to 1 at large r) over the bins within 0.05σ "
            "above contact, evaluated at σ. The paper may have measured it differently: extrapolated to contact "
            "from the full g(r) (all pairs) rather than from approaching pairs (ours from all pairs is in the table "
            "above: not by itself +20 %); a wider bin or fitting window, or "
            "the first bin read off, where g_ij falls steeply from contact; a slightly different φ; or a smaller "
            "system.")

_QUANTITY = {"scaled_T": "(1−α)²T*", "T_ratio": "T1/T2"}


def _number(value) -> Optional[float]:
    if value is None or value == "":
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def deviations(rows: Sequence[dict], method: str, quantity: str, reference: str = "theory") -> List[dict]:
    """Signed relative deviations ``(simulation − reference)/reference`` of ``quantity`` at every
    simulated point of ``method`` (:data:`SIGN_CONVENTION`), largest ``|deviation|`` first, with
    the simulation's standard error relative to the reference."""
    out = []
    for row in rows:
        if row.get("method") != method:
            continue
        simulated, predicted = _number(row.get(quantity)), _number(row.get(f"{reference}_{quantity}"))
        if simulated is None or predicted is None:
            continue
        error = _number(row.get(f"{quantity}_err")) or 0.0
        out.append({"deviation": (simulated - predicted) / predicted, "error": error / abs(predicted), "row": row})
    return sorted(out, key=lambda d: -abs(d["deviation"]))


def _where(row: dict) -> str:
    parts = [f"φ={row['phi']:g}"]
    for name in ("alpha", "mass_ratio", "lambda", "diameter_ratio"):
        if row.get(name) not in ("", None):
            parts.append(f"{name}={float(row[name]):g}")
    return ", ".join(parts)


def _percent(value: Optional[float]) -> str:
    return "—" if value is None else f"{100 * value:+.2f} %"


def _figure_section(number: int, rows: Sequence[dict], quantity_of_panel: Sequence[str]) -> List[str]:
    lines = [f"## Figure {number}", "", f"![Figure {number}](figure{number}.png)", ""]
    quantities = sorted(set(quantity_of_panel))
    table = ["| comparison | quantity | points | largest \\|deviation\\| (signed) | its standard error (relative) | at |",
             "|---|---|---|---|---|---|"]
    any_row = False
    for quantity in quantities:
        for method in ("dsmc", "md"):
            by_phi: Dict[float, list] = {}
            for d in deviations(rows, method, quantity):
                by_phi.setdefault(float(d["row"]["phi"]), []).append(d)
            for phi, found in sorted(by_phi.items()):
                worst = found[0]
                table.append(f"| Maxwellian theory vs {method.upper()} (φ={phi:g}) | {_QUANTITY[quantity]} | {len(found)} | "
                             f"{_percent(worst['deviation'])} | {100 * worst['error']:.2f} % | {_where(worst['row'])} |")
                any_row = True
                for reference, name in (("sonine", "First-Sonine"), ("sonine2", "Second-Sonine")):
                    sonine = deviations([d["row"] for d in found], method, quantity, reference=reference)
                    if sonine:
                        table.append(f"| {name} theory vs {method.upper()} (φ={phi:g}) | {_QUANTITY[quantity]} | "
                                     f"{len(sonine)} | {_percent(sonine[0]['deviation'])} | "
                                     f"{100 * sonine[0]['error']:.2f} % | {_where(sonine[0]['row'])} |")
    lines += table if any_row else ["No simulation points were run for this figure (theory only)."]
    return lines + [""]


def _relative_to_theory(rows: Sequence[dict], quantity: str) -> List[tuple]:
    """(MD − theory)/theory of ``quantity`` at every MD point, largest ``|…|`` first (the paper's measure)."""
    return [(d["deviation"], d["row"]) for d in deviations(rows, "md", quantity)]


def _cell(text: str) -> str:
    """Markdown table cells cannot hold a bare '|'."""
    return text.replace("|", "\\|")


def _find(rows: Sequence[dict], **criteria) -> Optional[dict]:
    for row in rows:
        if all(row.get(k) not in ("", None) and (abs(float(row[k]) - v) < 1e-12 if isinstance(v, float) else row[k] == v)
               for k, v in criteria.items()):
            return row
    return None


def _pair(row: Optional[dict], name: str) -> str:
    if row is None:
        return "not run"
    values = [(_number(row.get(f"{name}_1")), _number(row.get(f"{name}_1_err"))),
              (_number(row.get(f"{name}_2")), _number(row.get(f"{name}_2_err")))]
    return ", ".join("—" if v is None else f"{v:.3f} ± {e or 0:.3f}" for v, e in values)


def _paper_section(all_rows: Dict[int, List[dict]], store) -> List[str]:
    lines = ["## The paper's numbers beside ours", "",
             "Deviations signed as everywhere here, (simulation − theory)/theory.", "",
             "| quantity | where | paper | deltamix | first-Sonine prediction | second-Sonine prediction |",
             "|---|---|---|---|---|---|"]
    fig1, fig2 = all_rows.get(1, []), all_rows.get(2, [])
    cases = [("case_one_m0.5_s2_a0.9", fig1, dict(method="dsmc", mass_ratio=0.5, alpha=0.9)),
             ("case_one_m0.5_s2_a0.4", fig1, dict(method="dsmc", mass_ratio=0.5, alpha=0.4)),
             ("case_one_m10_s1_a0.7", fig2, dict(method="dsmc", mass_ratio=10.0, alpha=0.7))]
    for key, rows, criteria in cases:
        quoted = paper.KURTOSIS_DSMC[key]
        row = _find(rows, **criteria)
        predictions = [row.get(f"{name}_kurtosis") if row else None for name in ("sonine", "sonine2")]
        lines.append(f"| {_cell(quoted.description)} | {quoted.where} | {quoted.value[0]:g}, {quoted.value[1]:g} | "
                     f"{_pair(row, 'kurtosis')} | "
                     + " | ".join("—" if not k else ", ".join(f"{v:.3f}" for v in k) for k in predictions) + " |")
    md_row = _find(fig2, method="md", mass_ratio=10.0, alpha=0.7)
    lines.append(f"| {_cell(paper.KURTOSIS_MD.description)} | {paper.KURTOSIS_MD.where} | "
                 f"{paper.KURTOSIS_MD.value[0]:g}, {paper.KURTOSIS_MD.value[1]:g} | {_pair(md_row, 'kurtosis')} | | |")
    at_04 = [d for d in deviations(fig1, "dsmc", "scaled_T") if abs(float(d["row"]["alpha"]) - 0.4) < 1e-12]
    ours = ", ".join(f"{_percent(d['deviation'])} (m1/m2={float(d['row']['mass_ratio']):g})" for d in at_04) or "not run"
    lines.append(f"| {_cell(paper.FIG1_DEVIATION.description)} | {paper.FIG1_DEVIATION.where} | \\|…\\| < 4–5 % | {ours} | | |")
    chi = case_three(5.0, 0.7, 0.2).chi[0, 0]
    lines.append(f"| {_cell(paper.CHI_ENSKOG_PHI_0_2.description)} | {paper.CHI_ENSKOG_PHI_0_2.where} | ≃ 1.43 | {chi:.4f} | | |")
    fig10 = all_rows.get(10)
    shifts = "not run"
    if fig10:
        measured = {r["quantity"]: r["values"] for r in fig10}
        approaching = measured.get("approaching") or measured.get("chi_approaching") or measured.get("from_gij_approaching")
        if approaching is not None:
            shifts = f"{_percent(approaching[0][0] / chi - 1)}, {_percent(approaching[1][1] / chi - 1)}"
    lines.append(f"| {_cell(paper.CHI_SHIFTS.description)} | {paper.CHI_SHIFTS.where} | +20 %, −15 % | {shifts} | | |")
    fig5 = _relative_to_theory(all_rows.get(5, []), "scaled_T")
    worst5 = f"{_percent(fig5[0][0])} at {_where(fig5[0][1])}" if fig5 else "not run"
    lines.append(f"| {_cell(paper.CASE_TWO_DENSITY.description)} | {paper.CASE_TWO_DENSITY.where} | \\|…\\| up to 20 % | {worst5} | | |")
    fig89 = _relative_to_theory(all_rows.get(8, []), "scaled_T") + _relative_to_theory(all_rows.get(9, []), "T_ratio")
    fig89.sort(key=lambda d: -abs(d[0]))
    worst89 = f"{_percent(fig89[0][0])} at {_where(fig89[0][1])}" if fig89 else "not run"
    lines.append(f"| {_cell(paper.CASE_THREE_DISCREPANCY.description)} | {paper.CASE_THREE_DISCREPANCY.where} | \\|…\\| ≤ 7 % | {worst89} | | |")
    return lines + [""]


def _significant(value) -> str:
    number = _number(value)
    return "—" if number is None else f"{number:#.4g}"


def _figure_ten_section(entries: Sequence[dict]) -> List[str]:
    """Fig. 10's contact values as a table (4 significant digits): every estimator the run
    measured, its χ11, χ12, χ22 (± standard error where there is one) and the shift from eq. 3.6."""
    from .figures import APPROACHING_NOTE

    values = {e["quantity"]: e["values"] for e in entries}
    enskog = values.get("chi_enskog")
    names = {"approaching": "g_ij(σ⁺), approaching pairs (the Enskog χ_ij)", "all": "g_ij(σ⁺), all pairs",
             "frequency": "collision frequency / Boltzmann (χ = 1) count", "chi_enskog": "Enskog, eq. 3.6"}
    lines = ["## Figure 10", "", "![Figure 10](figure10.png)", "",
             f"Contact values χ_ij = g_ij(σ⁺), 4 significant digits (± one standard error, Poisson counts). "
             f"{APPROACHING_NOTE[0].upper()}{APPROACHING_NOTE[1:]}. Shifts signed as everywhere here: "
             "(measured − eq. 3.6)/eq. 3.6.", "",
             "| estimator | χ11 | χ12 | χ22 | χ11 shift | χ12 shift | χ22 shift |", "|---|---|---|---|---|---|---|"]
    pairs = ((0, 0), (0, 1), (1, 1))
    other = []
    for key, matrix in values.items():
        if key.endswith("_err"):
            continue
        if not (isinstance(matrix, (list, tuple)) and len(matrix) >= 2 and isinstance(matrix[0], (list, tuple))):
            other.append(f"- {key.replace('_', ' ')}: {_significant(matrix)}")
            continue
        errors = values.get(f"{key}_err")
        cells, shifts = [], []
        for i, j in pairs:
            text = _significant(matrix[i][j])
            if errors is not None and _number(errors[i][j]) is not None:
                text += f" ± {_number(errors[i][j]):.2g}"
            cells.append(text)
            measured = _number(matrix[i][j])
            reference = _number(enskog[i][j]) if enskog is not None else None
            shifts.append("" if key == "chi_enskog" or measured is None or not reference
                          else _percent(measured / reference - 1))
        lines.append(f"| {_cell(names.get(key, key))} | " + " | ".join(cells + shifts) + " |")
    note = chi_note(values, _number(enskog[0][0]) if enskog is not None else None)
    return lines + [""] + other + ([""] if other else []) + [note, ""]


def write_report(out: Path, all_rows: Dict[int, List[dict]], *, preset=None, store=None, sweep=None,
                 distributions: bool = False) -> Path:
    """Writes ``out/report.md`` (atomically) and returns its path; ``distributions``: whether
    distributions.png was drawn (then the report shows it, with what its Sonine curves omit)."""
    lines = ["# deltamix: reproduction of Brito, Soto & Garzó", "",
             f"deltamix {__version__} on {platform.node()}; preset: {preset.name if preset else 'theory only'}.",
             ""]
    if preset is not None:
        lines += [f"DSMC: {preset.dsmc_particles} particles × {preset.dsmc_collisions_per_particle:g} collisions per "
                  f"particle; MD: {preset.md_particles} particles × {preset.md_collisions_per_particle:g}; every run "
                  "starts at the theory's steady partial temperatures and averages over its detected steady part. "
                  "Errors are one standard error, time correlation included.", ""]
    if sweep is not None:
        lines += [f"Sweep: {sweep.summary()}.", ""]
    lines += [SIGN_CONVENTION, ""]
    lines += _paper_section(all_rows, store)
    for number in sorted(all_rows):
        if number == 10:
            lines += _figure_ten_section(all_rows[10])
            continue
        lines += _figure_section(number, all_rows[number], [p.y_name for p in FIGURES[number].panels])
    if distributions:
        from .figures import SONINE_MASK_NOTE

        lines += ["## Velocity distributions", "", "![Velocity distributions](distributions.png)", "",
                  f"DSMC speed distributions against the Maxwellian and the first- and second-Sonine forms; "
                  f"{SONINE_MASK_NOTE}.", ""]
    return write_atomically(Path(out) / "report.md", "\n".join(lines) + "\n")
