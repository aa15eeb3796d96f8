"""Event-driven MD throughput: collisions per CPU-second of the Rust engine.

For N = 10³ … 10⁶, φ = 0.002, 0.1, 0.3, 0.45 (and 0.6 in 2D), d = 2 and 3, elastic and
Δ-model (α = 0.9, Δ = 1, started at the Enskog steady temperature), monodisperse. Each run is
warmed up for 2 collisions per particle, then timed (CPU time of this process) over
max(2N, 3·10⁵) collisions with sampling switched off (engine only). Dense states (disks
φ > 0.45, spheres φ > 0.30) start from a lattice melted for 20 collisions per particle: at
φ = 0.45 spheres keep crystalline order (collision frequency ~20% low at N = 10⁶) for about that
long. bench/bench_md_vs_edmd.py times the same engine side by side with F. Smallenburg's EDMD.

Anchors (the issue): elastic monodisperse spheres, N = 10⁴, on a 2-core machine of this kind,
the fastest public EDMD reaches 0.48–0.54 M/s at φ = 0.1, 0.42–0.48 M/s at φ = 0.3 and
0.68–0.8 M/s at φ = 0.45; target ≥ 1 M/s for disks at φ = 0.3, N = 10⁴.

Collision partners come from neighbour lists (spheres from φ = 0.32) or from the cells with
cell-crossing events (everything else), as chosen automatically; `--neighbour-shell S` forces
lists of shell S (units of σ), `--neighbour-shell 0` forces cells.

The default run beside the engine: `--default-run` (or `--default-run-only`) times, in this
process, the run a user makes — `md.Simulation` with its defaults (window-averaged moments,
S(k_min) and the near-contact histograms every 10 samples, the result with `chi_measured`,
`Z` and the homogeneity flag) — and the same simulation with sampling off (engine only), on
the same trajectory (same seed: measurement does not change the dynamics), interleaved over
--repeats rounds; it prints both rates and their ratio (median of the paired ratios), for the
paper's Case I (disks), a disparate sphere mixture (m1/m2 = 10, σ1/σ2 = 2) and elastic
monodisperse spheres at φ = 0.3.

`--memory` adds the peak resident bytes per particle at N = 10⁶ and 10⁷ (bench/peak_memory.py:
a fresh process per N builds the default start through md.Simulation, runs 2 collisions per
particle and builds the result) for the densest default cases, disks φ = 0.6 and spheres
φ = 0.45 (neighbour lists), and spheres φ = 0.1 (cells).

`--shear-rate A` (or `--shear-only A`) times, side by side in this process, the sheared engine
(Lees–Edwards boundaries at a* = A, i.e. a = A ν at the initial temperature, docs/md.md
"Shear") against the unsheared engine at the same N and φ, both with sampling off, each warmed
up for 20 collisions per particle (the sheared one towards its heated state), interleaved over
--repeats rounds; it prints both rates and the median of the paired ratios (target ≥ 0.85).

Usage: python bench/bench_md.py [--quick] [--dims 2 3] [--sizes 1000 10000 ...] [--neighbour-shell S]
           [--default-run | --default-run-only] [--repeats K] [--memory] [--shear-rate A | --shear-only A]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

from deltamix import System
from deltamix._core import MdSimulation
from deltamix.engines import md
from deltamix.engines.md import _default_temperature
from deltamix.paper.cases import case_one

sys.path.insert(0, str(Path(__file__).resolve().parent))
from peak_memory import bytes_per_particle  # noqa: E402

# Collisions per particle melting a lattice start before timing: at φ = 0.45 spheres keep
# crystalline order (collision frequency ~20% below the fluid's at N = 10⁶) for ~20.
MELT = 20.0

ANCHORS_3D = {0.1: (0.48, 0.54), 0.3: (0.42, 0.48), 0.45: (0.68, 0.80)}


def measure(dim: int, phi: float, n: int, model: str, neighbour_shell: "float | None" = None) -> dict:
    alpha, delta = (1.0, 0.0) if model == "elastic" else (0.9, 1.0)
    system = System([1.0], [1.0], [1.0], dim=dim, phi=phi, alpha=alpha, delta=delta)
    args = system.core_arguments()
    lattice = phi > (0.45 if dim == 2 else 0.30)
    start = time.process_time()
    engine = MdSimulation(
        args["dim"], args["masses"], args["diameters"], args["fractions"], args["phi"], args["alpha"], args["delta"],
        args["chi"], n, seed=1, temperature=_default_temperature(system), sample_interval=1e300,
        placement="lattice" if lattice else "random",
        # The old engine counted a melt of C per particle as C·N pair collisions: 2·MELT now.
        melt_collisions_per_particle=2 * MELT if lattice else None, gr_every=0, neighbour_shell=neighbour_shell,
    )
    setup = time.process_time() - start
    engine.run(collisions=2 * n)
    count = max(2 * n, 300_000)
    events = engine.events
    start = time.process_time()
    engine.run(collisions=count)
    seconds = time.process_time() - start
    return {
        "rate": count / seconds, "events_per_collision": (engine.events - events) / count, "setup": setup,
        "placement": "lattice" if lattice else "random",
    }


def default_run_cases() -> list:
    """(name, system, N) of the default-run comparison."""
    disparate = System([10.0, 1.0], [2.0, 1.0], [0.5, 0.5], dim=3, phi=0.2, alpha=0.8, delta=1.0)
    return [
        ("Case I disks (m1/m2=0.5, s1/s2=2, a=0.9, phi=0.2)", case_one(0.5, 2.0, 0.9, phi=0.2), 10_000),
        ("disparate spheres (m1/m2=10, s1/s2=2, a=0.8, phi=0.2)", disparate, 10_000),
        ("elastic spheres (phi=0.3)", System([1.0], [1.0], [1.0], dim=3, phi=0.3), 13_500),
    ]


def measure_default_run(system: System, n: int, collisions_per_particle: float) -> dict:
    """CPU seconds of the same trajectory run with the defaults (and its result) and with
    sampling off: both simulations built and warmed up for 2 collisions per particle untimed."""
    count = int(round(collisions_per_particle * n / 2))
    rates = {}
    for mode in ("engine", "default"):
        options = {"sample_interval": 1e300} if mode == "engine" else {}
        simulation = md.Simulation(system, n, seed=1, **options)
        simulation.run(collisions=2 * n)
        start = time.process_time()
        simulation.run(collisions=count)
        if mode == "default":
            simulation.result().to_json()
        rates[mode] = count / (time.process_time() - start)
    return rates


def default_run_table(repeats: int, collisions_per_particle: float) -> None:
    print(f"\ndefault run vs engine only (same trajectory, {collisions_per_particle:g} collisions per particle timed, "
          f"median over {repeats} interleaved rounds)")
    header = f"{'system':<56} {'N':>7} {'engine M/s':>11} {'default M/s':>12} {'default/engine':>15}"
    print(header)
    print("-" * len(header))
    for name, system, n in default_run_cases():
        rounds = [measure_default_run(system, n, collisions_per_particle) for _ in range(repeats)]
        engine = sorted(r["engine"] for r in rounds)[repeats // 2]
        default = sorted(r["default"] for r in rounds)[repeats // 2]
        ratio = sorted(r["default"] / r["engine"] for r in rounds)[repeats // 2]
        print(f"{name:<56} {n:>7} {engine / 1e6:>11.3f} {default / 1e6:>12.3f} {ratio:>15.3f}", flush=True)


def shear_cases() -> list:
    """(name, system, N) of the sheared-vs-unsheared comparison: Δ-model, steady under shear."""
    return [
        (f"Delta-model {'disks' if dim == 2 else 'spheres'} (a=0.9, Delta=1, phi={phi})",
         System([1.0], [1.0], [1.0], dim=dim, phi=phi, alpha=0.9, delta=1.0), 10_000)
        for dim in (2, 3) for phi in (0.01, 0.1, 0.3)
    ]


def measure_shear(system: System, n: int, a_star: float, repeats: int) -> dict:
    """Engine-only rates (collisions per CPU-second) of the sheared and the unsheared run of
    ``system``, interleaved chunk by chunk over ``repeats`` rounds."""
    from deltamix.theory.transient import collision_frequency

    temperature = _default_temperature(system)
    rate = a_star * collision_frequency(system, temperature)
    runs = {mode: md.Simulation(system, n, seed=1, sample_interval=1e300, shear_rate=rate if mode == "sheared" else 0.0)
            for mode in ("unsheared", "sheared")}
    for simulation in runs.values():
        simulation.run(collisions=10 * n)
    count = max(20 * n, 200_000)
    rounds = []
    for _ in range(repeats):
        timed = {}
        for mode, simulation in runs.items():
            start = time.process_time()
            simulation.run(collisions=count)
            timed[mode] = count / (time.process_time() - start)
        rounds.append(timed)
    middle = repeats // 2
    return {
        "unsheared": sorted(r["unsheared"] for r in rounds)[middle], "sheared": sorted(r["sheared"] for r in rounds)[middle],
        "ratio": sorted(r["sheared"] / r["unsheared"] for r in rounds)[middle],
    }


def shear_table(a_star: float, repeats: int) -> None:
    print(f"\nsheared (a* = {a_star:g}) vs unsheared engine (sampling off, same N and phi, median over {repeats} "
          f"interleaved rounds)")
    header = f"{'system':<48} {'N':>7} {'unsheared M/s':>14} {'sheared M/s':>12} {'sheared/unsheared':>18}"
    print(header)
    print("-" * len(header))
    for name, system, n in shear_cases():
        r = measure_shear(system, n, a_star, repeats)
        print(f"{name:<48} {n:>7} {r['unsheared'] / 1e6:>14.3f} {r['sheared'] / 1e6:>12.3f} {r['ratio']:>18.3f}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="N = 10^3 and 10^4 only")
    parser.add_argument("--dims", type=int, nargs="+", default=[2, 3])
    parser.add_argument("--sizes", type=int, nargs="+")
    parser.add_argument("--models", nargs="+", default=["elastic", "delta"], choices=["elastic", "delta"])
    parser.add_argument("--neighbour-shell", type=float, default=None,
                        help="neighbour-list shell in units of sigma (0: cells; default: automatic)")
    parser.add_argument("--default-run", action="store_true", help="also time the default run beside the engine")
    parser.add_argument("--default-run-only", action="store_true", help="only the default run beside the engine")
    parser.add_argument("--repeats", type=int, default=3, help="rounds of the default-run comparison (>= 1)")
    parser.add_argument("--default-collisions", type=float, default=300.0,
                        help="collisions per particle timed in the default-run comparison (> 0)")
    parser.add_argument("--shear-rate", type=float, default=None, metavar="A",
                        help="also time the sheared engine (a* = A > 0) beside the unsheared one")
    parser.add_argument("--shear-only", type=float, default=None, metavar="A", help="only that comparison")
    parser.add_argument("--memory", action="store_true",
                        help="also the peak resident bytes per particle at N = 1e6 and 1e7 (a fresh process each)")
    options = parser.parse_args()
    if options.repeats < 1:
        parser.error(f"--repeats: allowed >= 1, got {options.repeats}")
    if not options.default_collisions > 0:
        parser.error(f"--default-collisions: allowed > 0, got {options.default_collisions}")
    for name in ("shear_rate", "shear_only"):
        value = getattr(options, name)
        if value is not None and not (value > 0 and value < float("inf")):
            parser.error(f"--{name.replace('_', '-')}: allowed finite and > 0, got {value}")
    if options.shear_only is not None:
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        print(f"deltamix MD benchmark on {platform.node()} ({os.cpu_count()} CPUs, load average {load:.2f} at start)")
        shear_table(options.shear_only, options.repeats)
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        print(f"\nload average at end {load:.2f} (other processes share the CPU: figures are lower bounds)")
        return
    if options.default_run_only:
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        print(f"deltamix MD benchmark on {platform.node()} ({os.cpu_count()} CPUs, load average {load:.2f} at start)")
        default_run_table(options.repeats, options.default_collisions)
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        print(f"\nload average at end {load:.2f} (other processes share the CPU: figures are lower bounds)")
        return
    sizes = options.sizes or ([1000, 10_000] if options.quick else [1000, 10_000, 100_000, 1_000_000])
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"deltamix MD benchmark on {platform.node()} ({os.cpu_count()} CPUs, load average {load:.2f} at start)")
    print("collisions per CPU-second (M/s), engine only; events per collision in brackets\n")
    header = f"{'d':>2} {'phi':>6} {'model':>8} " + " ".join(f"{'N=' + format(n, '.0e'):>16}" for n in sizes)
    print(header)
    print("-" * len(header))
    rows = {}
    for dim in options.dims:
        for phi in ([0.002, 0.1, 0.3, 0.45] + ([0.6] if dim == 2 else [])):
            for model in options.models:
                cells = []
                for n in sizes:
                    result = measure(dim, phi, n, model, options.neighbour_shell)
                    rows[(dim, phi, model, n)] = result
                    cells.append(f"{result['rate'] / 1e6:8.3f} [{result['events_per_collision']:4.2f}]")
                print(f"{dim:>2} {phi:>6g} {model:>8} " + " ".join(f"{c:>16}" for c in cells), flush=True)
    if 3 in options.dims and 10_000 in sizes and "elastic" in options.models:
        print("\nAnchors, elastic spheres, N = 10^4 (fastest public EDMD on a comparable machine):")
        for phi, (low, high) in ANCHORS_3D.items():
            rate = rows[(3, phi, "elastic", 10_000)]["rate"] / 1e6
            print(f"  phi = {phi:<5} deltamix {rate:.3f} M/s   anchor {low:.2f}-{high:.2f} M/s   ratio {rate / high:.2f}-{rate / low:.2f}")
    if 2 in options.dims and 10_000 in sizes and "elastic" in options.models:
        rate = rows[(2, 0.3, "elastic", 10_000)]["rate"] / 1e6
        print(f"  disks phi = 0.3, N = 10^4: {rate:.3f} M/s (target >= 1 M/s)")
    if options.default_run:
        default_run_table(options.repeats, options.default_collisions)
    if options.shear_rate is not None:
        shear_table(options.shear_rate, options.repeats)
    if options.memory:
        print("\npeak resident memory (VmHWM of a fresh process: default start, 2 collisions per particle, result)")
        for dim, phi in [(2, 0.6), (3, 0.1), (3, 0.45)]:
            for n in (10**6, 10**7):
                m = bytes_per_particle("md", dim, phi, n)
                print(f"  d = {dim}, phi = {phi:<4}, N = {n:.0e}: peak {m['peak'] / 1e6:8.1f} MB, {m['per_particle']:6.0f} B/particle, "
                      f"growth from 1e4 {m['growth']:6.0f} B/particle", flush=True)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"\nload average at end {load:.2f} (other processes share the CPU: figures are lower bounds)")


if __name__ == "__main__":
    main()
