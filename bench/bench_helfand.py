"""What the Einstein–Helfand viscosity measurement costs in MD: the same run with it off and on,
side by side.

For each case, runs the same seeded simulation twice in alternation (off, on, off, on, …
``--repeats`` times each, the order swapped every other pair) in this one process, and prints the
ratio of the median CPU times of this process (``time.process_time``), on/off. Absolute times mean
little on a shared machine; the ratio of interleaved runs is what to read (record dated results
in docs/performance.md).

    python bench/bench_helfand.py [--repeats R] [--collisions-per-particle C]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from deltamix import System, md

CASES = [(2, 0.1, 10_000), (2, 0.3, 10_000), (3, 0.1, 10_000), (3, 0.3, 10_000)]


def _timed(dim: int, phi: float, n: int, cpp: float, on: bool) -> float:
    system = System([1.0], [1.0], [1.0], dim=dim, phi=phi, alpha=0.9, delta=1.0)
    sim = md.Simulation(system, n, seed=1, viscosity=on)
    start = time.process_time()
    sim.run(collisions=int(cpp * n / 2))
    return time.process_time() - start


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--collisions-per-particle", type=float, default=100.0)
    args = parser.parse_args(argv)
    if args.repeats < 1:
        sys.stderr.write(f"--repeats: must be >= 1 (allowed: 1, 2, ...), got {args.repeats}\n")
        return 2
    if not args.collisions_per_particle > 0:
        sys.stderr.write(f"--collisions-per-particle: must be > 0 (allowed: > 0), got {args.collisions_per_particle}\n")
        return 2
    print("d   phi      N   off [cpu s]  on [cpu s]  on/off")
    for dim, phi, n in CASES:
        off, on = [], []
        for repeat in range(args.repeats):
            for measured in ((False, True) if repeat % 2 == 0 else (True, False)):
                (on if measured else off).append(_timed(dim, phi, n, args.collisions_per_particle, measured))
        a, b = statistics.median(off), statistics.median(on)
        print(f"{dim}  {phi:4.2f}  {n:6d}  {a:11.3f}  {b:10.3f}  {b / a:6.3f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
