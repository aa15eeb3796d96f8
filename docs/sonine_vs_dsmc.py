"""The first and second Sonine approximations against DSMC for the paper's Cases I–III (issue 6).

For every case and α in {0.9, 0.7, 0.5, 0.4} it computes the Maxwellian (eq. 3.3), the first
Sonine ("S1", a2) and the second Sonine ("S2", a2 and a3) steady states, runs DSMC
(``deltamix dsmc ... --json``, DESIGN §3) on the same mixture and writes a Markdown table with T*,
T1/T2 and the kurtoses κ_i, and the two acceptance checks of the issue for each Sonine order:
|κ_i(Sonine) − κ_i(DSMC)| ≤ 0.02, and at every α ≤ 0.7 the Sonine T* and T1/T2 closer to DSMC
than the Maxwellian ones ("gap closed" = 1 − |Sonine − DSMC|/|Maxwell − DSMC|). The exit status
is 1 if a check of the order named by ``--check`` (default: sonine2) fails.

    python docs/sonine_vs_dsmc.py --theory-only              # predictions only (no DSMC needed)
    python docs/sonine_vs_dsmc.py [--particles N] [--collisions-per-particle C] [--seed S]
                                  [--out docs/sonine_vs_dsmc.md] [--jobs J] [--check sonine]

The DSMC runs are the slow part (40 systems); with ``--jobs`` they run J at a time. The DSMC
results are cached in ``--cache`` (JSON lines, keyed by system and run parameters), so an
interrupted run resumes.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from deltamix import theory
try:
    from deltamix.paper.cases import case_one, case_three, case_two
except ImportError:  # the layout before issue 17; remove once deltamix.paper is merged
    from deltamix.reproduce import case_one, case_three, case_two

ALPHAS = (0.9, 0.7, 0.5, 0.4)
KURTOSIS_TOLERANCE = 0.02

#: (label, builder(α)) — Fig. 1: σ1 = 2σ2, φ = 0, m1/m2 = 2 and 1/2; Fig. 2: σ1 = σ2, m1/m2 up to 10;
#: Case II: Δ12 = λΔ11; Case III: Δ22 = λΔ11, Δ12 = (Δ11+Δ22)/2. All equimolar, d = 2, φ = 0.
CASES = [
    ("I  m1/m2=2,   σ1/σ2=2", lambda a: case_one(2.0, 2.0, a)),
    ("I  m1/m2=1/2, σ1/σ2=2", lambda a: case_one(0.5, 2.0, a)),
    ("I  m1/m2=5,   σ1/σ2=1", lambda a: case_one(5.0, 1.0, a)),
    ("I  m1/m2=10,  σ1/σ2=1", lambda a: case_one(10.0, 1.0, a)),
    ("II λ=2", lambda a: case_two(2.0, a)),
    ("II λ=0.9", lambda a: case_two(0.9, a)),
    ("II λ=0", lambda a: case_two(0.0, a)),
    ("III λ=2", lambda a: case_three(2.0, a)),
    ("III λ=5", lambda a: case_three(5.0, a)),
    ("III λ=10", lambda a: case_three(10.0, a)),
]

#: DSMC kurtoses quoted in the paper's text (Sec. IV, Case I).
PAPER_DSMC = {
    ("I  m1/m2=1/2, σ1/σ2=2", 0.9): (-0.046, -0.034),
    ("I  m1/m2=1/2, σ1/σ2=2", 0.4): (-0.13, -0.087),
    ("I  m1/m2=10,  σ1/σ2=1", 0.7): (-0.039, -0.12),
}


def run_dsmc(system, particles: int, collisions: int, seed: int) -> dict:
    """One DSMC steady state through the command line of DESIGN §3 (JSON: T_star, T_ratio,
    kurtosis and their _err)."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "system.toml"
        system.save(path)
        command = [sys.executable, "-m", "deltamix.cli", "dsmc", str(path), "--particles", str(particles),
                   "--collisions-per-particle", str(collisions), "--seed", str(seed), "--json"]
        run = subprocess.run(command, capture_output=True, text=True)
    if run.returncode != 0:
        raise RuntimeError(f"deltamix dsmc failed ({run.returncode}): {run.stderr.strip()}")
    return json.loads(run.stdout)


_CACHE_LOCK = threading.Lock()


def cached_dsmc(cache: Path, system, particles: int, collisions: int, seed: int) -> dict:
    key = json.dumps([system.to_dict(), particles, collisions, seed], sort_keys=True)
    with _CACHE_LOCK:
        if cache.exists():
            for line in cache.read_text().splitlines():
                entry = json.loads(line)
                if entry["key"] == key:
                    return entry["result"]
    result = run_dsmc(system, particles, collisions, seed)
    with _CACHE_LOCK, cache.open("a") as handle:
        handle.write(json.dumps({"key": key, "result": result}) + "\n")
    return result


def closed_fraction(sonine: float, maxwell: float, dsmc: float) -> float:
    """1 − |Sonine − DSMC|/|Maxwell − DSMC|: 1 closes the gap, 0 leaves it, < 0 widens it."""
    gap = abs(maxwell - dsmc)
    return float("nan") if gap == 0 else 1.0 - abs(sonine - dsmc) / gap


ORDERS = ("sonine", "sonine2")
LABELS = {"sonine": "S1", "sonine2": "S2"}


def predictions():
    rows = []
    for label, builder in CASES:
        systems = [builder(a) for a in ALPHAS]
        maxwell = theory.steady_states(systems)
        first = theory.steady_states(systems, approximation="sonine")
        second = theory.steady_states(systems, approximation="sonine2")
        for alpha, system, m, s1, s2 in zip(ALPHAS, systems, maxwell, first, second):
            rows.append(dict(case=label, alpha=alpha, system=system, maxwell=m, sonine=s1, sonine2=s2))
    return rows


def theory_table(rows) -> str:
    lines = [
        "| case | α | T* Maxwell | T* S1 | T* S2 | T1/T2 Maxwell | T1/T2 S1 | T1/T2 S2 | κ1 S1 | κ1 S2 | κ2 S1 | κ2 S2 "
        "| a3 (1, 2) S2 | κ DSMC (paper) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        m, s1, s2 = row["maxwell"], row["sonine"], row["sonine2"]
        paper = PAPER_DSMC.get((row["case"], row["alpha"]))
        lines.append(
            f"| {row['case']} | {row['alpha']} | {m.T_star:.4f} | {s1.T_star:.4f} | {s2.T_star:.4f} | {m.T_ratio:.4f} | "
            f"{s1.T_ratio:.4f} | {s2.T_ratio:.4f} | {s1.kurtosis[0]:+.4f} | {s2.kurtosis[0]:+.4f} | "
            f"{s1.kurtosis[1]:+.4f} | {s2.kurtosis[1]:+.4f} | {s2.a3[0]:+.4f}, {s2.a3[1]:+.4f} | "
            f"{'' if paper is None else f'{paper[0]:+.3f}, {paper[1]:+.3f}'} |"
        )
    return "\n".join(lines)


def checks_of(row, order: str) -> list:
    """The issue's checks failed by one Sonine order on one row: "κ" (some |Δκ_i| > 0.02), and at
    α ≤ 0.7 "T*" / "T1/T2" (not closer to DSMC than the Maxwellian theory)."""
    m, s, d = row["maxwell"], row[order], row["dsmc"]
    failed = [] if all(abs(s.kurtosis[i] - d["kurtosis"][i]) <= KURTOSIS_TOLERANCE for i in range(2)) else ["κ"]
    if row["alpha"] <= 0.7:
        if not abs(s.T_star - d["T_star"]) < abs(m.T_star - d["T_star"]):
            failed.append("T*")
        # Case II has T1/T2 = 1 exactly in both theories and in DSMC: nothing to close.
        if abs(m.T_ratio - s.T_ratio) > 1e-9 and not abs(s.T_ratio - d["T_ratio"]) < abs(m.T_ratio - d["T_ratio"]):
            failed.append("T1/T2")
    return failed


def comparison_table(rows) -> tuple:
    lines = [
        "| case | α | T* DSMC | T* Maxwell | T* S1 | T* S2 | closed S1 | closed S2 | T1/T2 DSMC | T1/T2 Maxwell "
        "| T1/T2 S1 | T1/T2 S2 | closed S1 | closed S2 | κ1 DSMC | κ1 S1 | κ1 S2 | κ2 DSMC | κ2 S1 | κ2 S2 "
        "| checks S1 | checks S2 |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    failures = {order: [] for order in ORDERS}
    for row in rows:
        m, s1, s2, d = row["maxwell"], row["sonine"], row["sonine2"], row["dsmc"]
        verdicts = []
        for order in ORDERS:
            failed = checks_of(row, order)
            if failed:
                failures[order].append((row["case"], row["alpha"], failed))
            verdicts.append("ok" if not failed else "FAIL " + ", ".join(failed))
        closed = [closed_fraction(s.T_star, m.T_star, d["T_star"]) for s in (s1, s2)]
        closed_ratio = [closed_fraction(s.T_ratio, m.T_ratio, d["T_ratio"]) for s in (s1, s2)]
        lines.append(
            f"| {row['case']} | {row['alpha']} | {d['T_star']:.4f} ± {d['T_star_err']:.4f} | {m.T_star:.4f} | "
            f"{s1.T_star:.4f} | {s2.T_star:.4f} | {closed[0]:+.2f} | {closed[1]:+.2f} | "
            f"{d['T_ratio']:.4f} ± {d['T_ratio_err']:.4f} | {m.T_ratio:.4f} | {s1.T_ratio:.4f} | {s2.T_ratio:.4f} | "
            f"{closed_ratio[0]:+.2f} | {closed_ratio[1]:+.2f} | "
            f"{d['kurtosis'][0]:+.4f} ± {d['kurtosis_err'][0]:.4f} | {s1.kurtosis[0]:+.4f} | {s2.kurtosis[0]:+.4f} | "
            f"{d['kurtosis'][1]:+.4f} ± {d['kurtosis_err'][1]:.4f} | {s1.kurtosis[1]:+.4f} | {s2.kurtosis[1]:+.4f} | "
            f"{verdicts[0]} | {verdicts[1]} |"
        )
    return "\n".join(lines), failures


def summary(rows, failures) -> str:
    """Counts per order: systems meeting |Δκ| ≤ 0.02, and α ≤ 0.7 rows with T*, T1/T2 closer to
    DSMC than Maxwell; the largest |Δκ|."""
    lines = ["", "| | S1 (first Sonine, a2) | S2 (second Sonine, a2 and a3) |", "|---|---|---|"]
    low = [row for row in rows if row["alpha"] <= 0.7]
    cells = {key: [] for key in ("kappa", "worst", "T", "ratio", "closed_T", "closed_ratio")}
    for order in ORDERS:
        kappa_ok = sum(1 for row in rows if "κ" not in checks_of(row, order))
        worst = max(abs(row[order].kurtosis[i] - row["dsmc"]["kurtosis"][i]) for row in rows for i in range(2))
        t_ok = sum(1 for row in low if "T*" not in checks_of(row, order))
        with_ratio = [row for row in low if abs(row["maxwell"].T_ratio - row[order].T_ratio) > 1e-9]
        ratio_ok = sum(1 for row in with_ratio if "T1/T2" not in checks_of(row, order))
        closed_T = [closed_fraction(row[order].T_star, row["maxwell"].T_star, row["dsmc"]["T_star"]) for row in low]
        closed_ratio = [closed_fraction(row[order].T_ratio, row["maxwell"].T_ratio, row["dsmc"]["T_ratio"])
                        for row in with_ratio]
        cells["kappa"].append(f"{kappa_ok} of {len(rows)}")
        cells["worst"].append(f"{worst:.4f}")
        cells["T"].append(f"{t_ok} of {len(low)}")
        cells["ratio"].append(f"{ratio_ok} of {len(with_ratio)}")
        cells["closed_T"].append(f"{min(closed_T):+.2f} … {max(closed_T):+.2f} (median {np.median(closed_T):+.2f})")
        cells["closed_ratio"].append(
            f"{min(closed_ratio):+.2f} … {max(closed_ratio):+.2f} (median {np.median(closed_ratio):+.2f})")
    for key, title in (("kappa", "systems with every \\|κ_i − κ_i(DSMC)\\| ≤ 0.02"), ("worst", "largest \\|κ_i − κ_i(DSMC)\\|"),
                       ("T", "α ≤ 0.7: T* closer to DSMC than Maxwell"),
                       ("ratio", "α ≤ 0.7: T1/T2 closer to DSMC than Maxwell (Case II excluded: T1/T2 = 1)"),
                       ("closed_T", "α ≤ 0.7: share of the T* gap closed"),
                       ("closed_ratio", "α ≤ 0.7: share of the T1/T2 gap closed")):
        lines.append(f"| {title} | {cells[key][0]} | {cells[key][1]} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--theory-only", action="store_true", help="print the predictions, run no DSMC")
    parser.add_argument("--particles", type=int, default=20_000)
    parser.add_argument("--collisions-per-particle", type=int, default=2_000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--cache", default="sonine_vs_dsmc.cache.jsonl")
    parser.add_argument("--out", default=None, help="also write the Markdown table to this file")
    parser.add_argument("--check", choices=ORDERS, default="sonine2",
                        help="the Sonine order whose failed checks set the exit status")
    args = parser.parse_args(argv)
    rows = predictions()
    if args.theory_only:
        table = theory_table(rows)
        print(table)
        if args.out:
            Path(args.out).write_text(TITLE + table + "\n")
        return 0
    cache = Path(args.cache)

    def simulate(row):
        return cached_dsmc(cache, row["system"], args.particles, args.collisions_per_particle, args.seed)

    try:
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            for row, result in zip(rows, pool.map(simulate, rows)):
                row["dsmc"] = result
    except RuntimeError as error:
        print(f"sonine_vs_dsmc: {error}", file=sys.stderr)
        return 2
    table, failures = comparison_table(rows)
    header = (f"DSMC: {args.particles} particles, {args.collisions_per_particle} collisions per particle, "
              f"seed {args.seed}; φ = 0, d = 2, x1 = 1/2. S1: first Sonine (a2); S2: second Sonine (a2, a3).\n\n")
    text = header + table + "\n" + summary(rows, failures)
    print(text)
    if args.out:
        Path(args.out).write_text(TITLE + text + "\n")
    for case, alpha, checks in failures[args.check]:
        print(f"check failed ({args.check}): {case}, α = {alpha}: {', '.join(checks)}", file=sys.stderr)
    return 1 if failures[args.check] else 0


# The written file is a page of the documentation (docs/index.md): it needs a title.
TITLE = "# The Sonine approximations against DSMC\n\n"


if __name__ == "__main__":
    sys.exit(main())
