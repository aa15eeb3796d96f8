"""Elastic hard spheres and disks in MD against Enskog: the self-diffusion coefficient D at
φ = 0.05 … 0.3 and its system-size dependence (docs/validation.md, "Diffusion", "Elastic MD
against Enskog").

    python -m deltamix.paper.diffusion_validation [--out DIR] [--quick] [--report-only]

Runs one seeded MD run per (d, φ, N) of :data:`RUNS` (every particle tagged, T = 1, m = σ = 1),
each in chunks with a checkpoint after every chunk (``DIR/<run>.ckpt``; an interrupted run
resumes from it) and its result in ``DIR/<run>.json`` once done (a finished run is not rerun),
then prints the markdown tables of docs/validation.md. D(L), the D of the periodic box, is the
running Green–Kubo integral read at one lag for all sizes of a φ (:func:`box_diffusion`, at the
largest box's :func:`readout_time`); D_E is the Enskog value (Sonine order 1 = the classical
``D⁰/χ``, and order 2).

* **d = 3**: D(L)/D_E per size, the Yeh–Hummer correction ``D_∞ = D(L) + ξ k T/(6π η L)``
  (ξ = 2.837297, η the Enskog shear viscosity, :func:`deltamix.theory.viscosity.shear_viscosity`)
  applied to each size, and the weighted straight-line fit of D(L) against 1/L with its measured
  and predicted slope; Speedy's published fit beside (:func:`speedy_ratio`).
* **d = 2**: D(L)/D_E per size (no finite limit exists: the velocity autocorrelation's long-time
  tail ``⟨v(0)·v(t)⟩ ≈ (kT/m)/(n·4π(D+ν)t)`` makes D grow like ln t until the box's slowest shear
  mode has decayed, so D(L) grows like ln L), the running Green–Kubo integral D(t) at a few times,
  and the fitted dD/d ln L against the mode-coupling value ``kT/(4π m n (D+ν))`` (D, ν = η/(m n)
  from Enskog theory).

The published MD ratios are set beside these in docs/validation.md (which of them were looked
up and which are recalled is said there).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

from .._files import atomic_open
from ..engines import md
from ..engines.diffusion import PLATEAU_CORRELATION_TIMES
from ..engines.md import enskog_collision_rates
from ..system import System
from ..theory.diffusion import diffusion_coefficients
from ..theory.viscosity import shear_viscosity

__all__ = ["ElasticRun", "RUNS", "QUICK_RUNS", "YEH_HUMMER_XI", "TEMPERATURE", "elastic_system", "run_one",
           "theory_of", "speedy_ratio", "yeh_hummer_correction", "box_relaxation_time", "box_diffusion",
           "tail_slope", "report", "main"]

#: The Yeh–Hummer constant of a cubic periodic box (Yeh & Hummer, J. Phys. Chem. B 108, 15873 (2004)).
YEH_HUMMER_XI = 2.837297
#: The temperature of every run (m = σ = k = 1: D in units of σ (kT/m)^{1/2}).
TEMPERATURE = 1.0
MASS = 1.0
#: Collisions per chunk between two checkpoints.
CHUNK_COLLISIONS = 5_000_000
#: The running Green–Kubo integral D(t) of the 2D table is read at these many mean free times.
TAIL_TIMES = (10.0, 30.0, 100.0)
SEED = 1
#: D(L) is read off the running Green–Kubo integral at this many box relaxation times
#: (:func:`box_relaxation_time`): the slowest box mode is then down to e^{-5}.
READOUT_RELAXATION_TIMES = 5.0


@dataclass(frozen=True)
class ElasticRun:
    """One MD run: dimension, solid fraction, particles and pair collisions in total."""

    dim: int
    phi: float
    particles: int
    collisions: int

    @property
    def name(self) -> str:
        return f"d{self.dim}_phi{self.phi:g}_N{self.particles}"


#: Equal work per run (1.5·10⁷ collisions, ≈ 30 CPU s on the shared machine): the
#: statistical error is then about the same at every size. Sphere sizes N = 250, 1000, 4000 (1/L in
#: the ratio 1 : 0.63 : 0.40); disk sizes 100, 400, 1600 (L doubling).
PHIS = (0.05, 0.1, 0.2, 0.3)
RUNS: List[ElasticRun] = ([ElasticRun(3, phi, n, 15_000_000) for phi in PHIS for n in (250, 1000, 4000)]
                          + [ElasticRun(2, phi, n, 15_000_000) for phi in PHIS for n in (100, 400, 1600)])
#: A ten-times shorter version of the same table (≈ 1 CPU min).
QUICK_RUNS: List[ElasticRun] = [ElasticRun(r.dim, r.phi, r.particles, r.collisions // 10) for r in RUNS]


def elastic_system(dim: int, phi: float) -> System:
    """One component of elastic (α = 1, Δ = 0) spheres or disks, m = σ = 1."""
    return System([MASS], [1.0], [1.0], dim=dim, phi=phi, alpha=1.0, delta=0.0)


def mean_free_time(system: System) -> float:
    """The Enskog mean free time at :data:`TEMPERATURE`."""
    rates = enskog_collision_rates(system, np.full(system.species, TEMPERATURE))
    return system.number_density / (2.0 * float(rates.sum()))


def run_one(run: ElasticRun, folder: Path, *, log=None) -> dict:
    """The result of ``run`` (read from ``folder`` if done, else run, resuming its checkpoint)."""
    done = folder / f"{run.name}.json"
    if done.exists():
        return json.loads(done.read_text())
    checkpoint = folder / f"{run.name}.ckpt"
    system = elastic_system(run.dim, run.phi)
    if checkpoint.exists():
        simulation = md.Simulation.load_checkpoint(checkpoint)
    else:
        simulation = md.Simulation(system, run.particles, seed=SEED, temperature=TEMPERATURE)
        simulation.enable_diffusion()
    started = time.process_time()
    while simulation.collisions < run.collisions:
        simulation.run(collisions=min(CHUNK_COLLISIONS, run.collisions - simulation.collisions))
        simulation.save_checkpoint(checkpoint)
        if log is not None:
            log(f"{run.name}: {simulation.collisions}/{run.collisions} collisions")
    result = simulation.result()
    measurement = simulation.diffusion()
    free = mean_free_time(system)
    running = []
    for t in TAIL_TIMES:
        k = int(np.searchsorted(measurement.lag_time, t * free))
        if k >= len(measurement.lag_time):
            running.append(None)
            continue
        groups = measurement.green_kubo_blocks[k, 0]
        running.append({"t": float(measurement.lag_time[k]), "t_free": float(measurement.lag_time[k] / free),
                        "D": float(measurement.green_kubo[k, 0]),
                        "D_err": float(np.std(groups, ddof=1) / math.sqrt(len(groups)))})
    record = {
        "dim": run.dim, "phi": run.phi, "particles": run.particles, "collisions": int(simulation.collisions),
        "seed": SEED, "box_length": float(simulation.box_length), "mean_free_time": free,
        "run_time": float(simulation.time), "temperature": float(simulation.kinetic_energy * 2.0 / (run.dim * run.particles)),
        "D": float(result.extra["D"][0]), "D_err": float(result.extra["D_err"][0]),
        "D_star": float(result.extra["D_star"][0]), "D_star_err": float(result.extra["D_star_err"][0]),
        "D_green_kubo": float(result.extra["D_green_kubo"][0]),
        "D_green_kubo_err": float(result.extra["D_green_kubo_err"][0]),
        "running": running, "cpu_seconds_this_process": time.process_time() - started,
        # The whole running Green–Kubo integral, for the read-out at the box's relaxation time.
        "lag_time": [float(t) for t in measurement.lag_time],
        "green_kubo": [float(v) for v in measurement.green_kubo[:, 0]],
        "green_kubo_blocks": [[float(v) for v in row] for row in measurement.green_kubo_blocks[:, 0, :]],
    }
    with atomic_open(done) as handle:
        json.dump(record, handle, indent=1)
    checkpoint.unlink()
    return record


def theory_of(dim: int, phi: float) -> Dict[str, float]:
    """Enskog D (orders 1, 2), D* (order 1 = 1/χ), η and ν = η/(m n) at :data:`TEMPERATURE`."""
    system = elastic_system(dim, phi)
    first = diffusion_coefficients(system, order=1, temperature=TEMPERATURE)
    second = diffusion_coefficients(system, order=2, temperature=TEMPERATURE)
    eta = shear_viscosity(system, temperature=TEMPERATURE).eta
    return {"D1": float(first.D[0]), "D2": float(second.D[0]), "D_star1": float(first.D_star[0]),
            "D_star2": float(second.D_star[0]), "eta": float(eta), "nu": float(eta / system.number_density),
            "n": float(system.number_density)}


def speedy_ratio(phi: float) -> float:
    """The published MD self-diffusion coefficient of hard spheres over the dilute first-Sonine
    value ``D⁰ = (3/(8nσ²))(kT/πm)^{1/2}``: Speedy's fit to the simulation data of his time,
    ``D/D⁰ = (1 − n/1.09)(1 + n²(0.4 − 0.83 n²))``, ``n = ρσ³ = 6φ/π`` (R. J. Speedy, Mol. Phys.
    62, 509 (1987); that paper, its ``n`` and ``D⁰`` were looked up, the fit's coefficients are
    recalled: docs/validation.md says so)."""
    n = 6.0 * phi / math.pi
    return (1.0 - n / 1.09) * (1.0 + n * n * (0.4 - 0.83 * n * n))


def yeh_hummer_correction(box_length: float, eta: float) -> float:
    """``ξ k T/(6π η L)``, what a cubic periodic box of side L takes off D (d = 3)."""
    return YEH_HUMMER_XI * TEMPERATURE / (6.0 * math.pi * eta * box_length)


def tail_slope(dim: int, phi: float) -> float:
    """The mode-coupling dD/d ln L of a periodic box of disks, ``kT/(4π m n (D+ν))`` (Enskog D, ν)."""
    if dim != 2:
        raise ValueError(f"dim: the ln L growth is the two-dimensional tail's, got d = {dim}")
    values = theory_of(dim, phi)
    return TEMPERATURE / (4.0 * math.pi * values["n"] * (values["D2"] + values["nu"]))


def box_relaxation_time(dim: int, phi: float, box_length: float) -> float:
    """``L²/(4π²(D+ν))``: the decay time of the periodic box's slowest shear (and tagged-particle)
    mode, k = 2π/L, with the Enskog D and ν = η/(m n)."""
    values = theory_of(dim, phi)
    return box_length ** 2 / (4.0 * math.pi ** 2 * (values["D2"] + values["nu"]))


def readout_time(record: dict) -> float:
    """The read-out lag of one run: the later of the measurement's plateau lag (``τ ≥ 10 τ_v``,
    docs/diffusion.md) and :data:`READOUT_RELAXATION_TIMES` box relaxation times
    (:func:`box_relaxation_time`, after which the box's long-time tail has died out and D(t) is
    the periodic system's D(L)). NaN if the run never reaches its plateau."""
    lags = np.asarray(record["lag_time"])
    # τ_v(τ) = d·green_kubo(τ)/vacf(0), vacf(0) = d T/m.
    tau_v = np.asarray(record["green_kubo"]) * MASS / record["temperature"]
    plateau = np.nonzero((tau_v > 0) & (lags >= PLATEAU_CORRELATION_TIMES * tau_v))[0]
    if not len(plateau):
        return float("nan")
    t_box = READOUT_RELAXATION_TIMES * box_relaxation_time(record["dim"], record["phi"], record["box_length"])
    return max(float(lags[plateau[0]]), t_box)


def box_diffusion(record: dict, t_read: Optional[float] = None) -> tuple:
    """``(D, D_err, t)``: the running Green–Kubo integral at the first lag ``t ≥ t_read``
    (default :func:`readout_time`), the error from the particle groups (it grows ∝ t: the
    read-out is as early as the box allows). NaN if the run is shorter."""
    if t_read is None:
        t_read = readout_time(record)
    lags = np.asarray(record["lag_time"])
    k = int(np.searchsorted(lags, t_read)) if math.isfinite(t_read) else len(lags)
    if k >= len(lags):
        return float("nan"), float("nan"), float("nan")
    groups = np.asarray(record["green_kubo_blocks"][k])
    return float(record["green_kubo"][k]), float(np.std(groups, ddof=1) / math.sqrt(len(groups))), float(lags[k])


def _line_fit(x: np.ndarray, y: np.ndarray, err: np.ndarray):
    """Weighted straight line y = a + b x: (a, a_err, b, b_err)."""
    w = 1.0 / err ** 2
    design = np.vstack([np.ones_like(x), x]).T
    cov = np.linalg.inv(design.T @ (design * w[:, None]))
    a, b = cov @ (design.T @ (w * y))
    return float(a), float(math.sqrt(cov[0, 0])), float(b), float(math.sqrt(cov[1, 1]))


def _per_particle(record: dict) -> str:
    """Collisions per particle C = 2 × pair collisions / N, as a table cell."""
    return f"{2 * record['collisions'] / record['particles']:.3g}"


def report(records: Sequence[dict]) -> str:
    """The markdown tables of docs/validation.md from the runs' records. D(L) is
    :func:`box_diffusion`'s; D/D_E is over the Enskog D at Sonine order 1 (``D⁰/χ``, the classical
    Enskog value the published ratios use) and order 2."""
    lines: List[str] = []
    by: Dict[tuple, List[dict]] = {}
    for r in records:
        by.setdefault((r["dim"], r["phi"]), []).append(r)
    for dim in (3, 2):
        if dim == 3:
            lines.append("**Spheres (d = 3)**: D(L)/D_E per N (the running Green–Kubo integral at one lag for all N "
                         "of a φ: the largest box's read-out time); D_∞ = D(L) + ξkT/(6πηL) per N (η Enskog); the weighted "
                         "fit D(L) = D_∞ − b/L over the sizes")
            extra = ("ξkT/(6πηL)/D_E | D_∞/D_E (order 1) | fit D_∞/D_E (order 1) | fit b / predicted ξkT/(6πη) | "
                     "Speedy 1987 D/D_E |")
        else:
            lines.append("**Disks (d = 2)**: D(L)/D_E per N (read as for spheres), the running Green–Kubo integral "
                         "D(t)/D_E at " + ", ".join(f"{t:g}" for t in TAIL_TIMES) + " mean free times t_f (the long-time "
                         "tail: equal at short t, a small box saturating first), and the fit D(L) = a + b ln L against "
                         "the mode-coupling b = kT/(4πmn(D+ν))")
            extra = (" | ".join(f"D({t:g} t_f)/D_E" for t in TAIL_TIMES) + " | fit b/D_E: MD | mode coupling |")
        lines.append("")
        lines.append("| φ | N | L/σ | C | read at t/t_f | D(L)/D_E (order 1) | D(L)/D_E (order 2) | MSD-fit D/D_E (order 1) | "
                     + extra)
        lines.append("|---" * (8 + extra.count("|")) + "|")
        for (d, phi), runs in sorted(by.items()):
            if d != dim:
                continue
            th = theory_of(dim, phi)
            runs = sorted(runs, key=lambda r: r["particles"])
            # Every size at the same lag, the largest box's read-out: relaxed in every box.
            common = max(readout_time(r) for r in runs)
            read = [box_diffusion(r, common) for r in runs]
            L = np.array([r["box_length"] for r in runs])
            D = np.array([x[0] for x in read])
            err = np.array([x[1] for x in read])
            ok = np.isfinite(D) & np.isfinite(err) & (err > 0)
            fit = None
            if ok.sum() >= 2:
                fit = _line_fit(1.0 / L[ok], D[ok], err[ok]) if dim == 3 else _line_fit(np.log(L[ok]), D[ok], err[ok])
            for k, r in enumerate(runs):
                value, error, t = read[k]
                cells = [f"{phi:g}", str(r["particles"]), f"{r['box_length']:.2f}", _per_particle(r),
                         f"{t / r['mean_free_time']:.0f}", f"{value / th['D1']:.4f} ± {error / th['D1']:.4f}",
                         f"{value / th['D2']:.4f} ± {error / th['D2']:.4f}",
                         f"{r['D'] / th['D1']:.3f} ± {r['D_err'] / th['D1']:.3f}"]
                first = k == 0 and fit is not None
                if dim == 3:
                    correction = yeh_hummer_correction(r["box_length"], th["eta"])
                    predicted = YEH_HUMMER_XI * TEMPERATURE / (6.0 * math.pi * th["eta"])
                    cells += [f"{correction / th['D1']:.4f}", f"{(value + correction) / th['D1']:.4f} ± {error / th['D1']:.4f}",
                              f"{fit[0] / th['D1']:.4f} ± {fit[1] / th['D1']:.4f}" if first else "",
                              f"{-fit[2]:.3f} ± {fit[3]:.3f} / {predicted:.3f}" if first else "",
                              f"{speedy_ratio(phi) / th['D_star1']:.3f}" if k == 0 else ""]
                else:
                    cells += ["—" if p is None else f"{p['D'] / th['D1']:.3f} ± {p['D_err'] / th['D1']:.3f}"
                              for p in r["running"]]
                    cells += [f"{fit[2] / th['D1']:.3f} ± {fit[3] / th['D1']:.3f}" if first else "",
                              f"{tail_slope(dim, phi) / th['D1']:.3f}" if first else ""]
                lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/diffusion_validation", help="folder of the runs' checkpoints and results")
    parser.add_argument("--quick", action="store_true", help="ten times shorter runs (≈ 1 CPU min)")
    parser.add_argument("--dim", type=int, choices=(2, 3), help="only this dimension's runs")
    parser.add_argument("--report-only", action="store_true", help="tabulate the finished runs, run nothing")
    args = parser.parse_args(argv)
    folder = Path(args.out)
    folder.mkdir(parents=True, exist_ok=True)
    runs = [r for r in (QUICK_RUNS if args.quick else RUNS) if args.dim is None or r.dim == args.dim]
    records = []
    for run in runs:
        if args.report_only:
            path = folder / f"{run.name}.json"
            if path.exists():
                records.append(json.loads(path.read_text()))
            continue
        records.append(run_one(run, folder, log=lambda line: print(line, file=sys.stderr, flush=True)))
    print(report(records))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
