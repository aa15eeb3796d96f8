"""Event-driven MD work per collision against N: instructions per collision, counted.

Time per collision on a real machine mixes the work the algorithm does with the price of the
memory it touches, which grows with the working set (15 ns per dependent load within 8 MiB,
110–270 ns beyond 32 MiB on this project's machines: `cargo run --release -p deltamix-core
--example memory_latency`). This benchmark counts the work alone: it runs the engine
(`md_smoke`, elastic, monodisperse, random placement) under valgrind's cachegrind without cache
simulation, twice per N, for C1 and C2 collisions per particle after the same warm-up, and
reports (instructions(C2) − instructions(C1)) / ((C2 − C1)·N), so that set-up, warm-up and the
final checks cancel. The count is exact for the run, not a sample; only the trajectory (the
seed is fixed) makes it one run's.

An O(log N) calendar would show as instructions growing like log N; the bucket calendar's work
per event is O(1). From N·128 B > 2 MiB of particle records the engine switches on its
prefetch pipeline (more instructions, less waiting), so the count steps once between N = 10⁴
and 10⁵ and is flat on either side.

Needs valgrind on the PATH. Usage:
    python bench/bench_md_work.py [--sizes 1000 10000 100000 [1000000]] [--systems 3:0.1 2:0.3 ...]
(N = 10⁶ takes 5–10 minutes per system under valgrind.)
"""

from __future__ import annotations

import argparse
import math
import pathlib
import re
import shutil
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
SMOKE = ROOT / "target" / "release" / "examples" / "md_smoke"
WARMUP = 0.5
LENGTHS = (0.2, 0.6)


def instructions(dim: int, phi: float, n: int, collisions_per_particle: float) -> tuple[int, float]:
    """Instructions of one md_smoke run (cachegrind's `I refs`) and its events per collision."""
    command = ["valgrind", "--tool=cachegrind", "--cache-sim=no", "--cachegrind-out-file=/dev/null",
               str(SMOKE), str(dim), str(phi), str(n), str(collisions_per_particle), "0", "0", "-1", str(WARMUP)]
    run = subprocess.run(command, capture_output=True, text=True, check=True)
    refs = re.search(r"I\s+refs:\s+([0-9,]+)", run.stderr)
    events = re.search(r"events/coll ([0-9.]+)", run.stdout)
    if refs is None or events is None:
        raise RuntimeError(f"unexpected output of {' '.join(command)}:\n{run.stdout}\n{run.stderr}")
    return int(refs.group(1).replace(",", "")), float(events.group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000])
    parser.add_argument("--systems", nargs="+", default=["3:0.1", "3:0.3", "2:0.3"],
                        help="d:phi pairs, random placement (phi <= 0.3 in 3D, <= 0.45 in 2D)")
    options = parser.parse_args()
    if shutil.which("valgrind") is None:
        sys.exit("bench_md_work: valgrind is not on the PATH (it counts the instructions)")
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "deltamix-core", "--example", "md_smoke"],
                   cwd=ROOT, check=True)
    sizes = sorted(options.sizes)
    print("instructions per collision (cachegrind), engine only; events per collision in brackets")
    print(f"log N / log N0 for N0 = {sizes[0]}: " + ", ".join(f"{math.log(n) / math.log(sizes[0]):.2f}" for n in sizes) + "\n")
    header = f"{'d':>2} {'phi':>6} " + " ".join(f"{'N=' + format(n, '.0e'):>16}" for n in sizes) + "   growth  log N allows"
    print(header)
    print("-" * len(header))
    for system in options.systems:
        dim, phi = int(system.split(":")[0]), float(system.split(":")[1])
        per_collision = []
        cells = []
        for n in sizes:
            (short, _), (long, events) = (instructions(dim, phi, n, c) for c in LENGTHS)
            per_collision.append((long - short) / ((LENGTHS[1] - LENGTHS[0]) * n))
            cells.append(f"{per_collision[-1]:8.0f} [{events:5.2f}]")
        growth = per_collision[-1] / per_collision[0]
        allowed = math.log(sizes[-1]) / math.log(sizes[0])
        print(f"{dim:>2} {phi:>6g} " + " ".join(f"{c:>16}" for c in cells) + f"   x{growth:5.2f}  x{allowed:.2f}", flush=True)


if __name__ == "__main__":
    main()
