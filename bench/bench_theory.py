"""Benchmark: Maxwellian steady states solved per second (one core), for a figure-style grid.

Grid: α × m_1/m_2 for binary mixtures (Case I, σ_1 = σ_2), and a ternary grid. Prints the
rate of `deltamix.theory.steady_states` (systems built beforehand) and, for reference, the
rate of solving them one at a time with `steady_state`.

    python bench/bench_theory.py [--points N]
"""

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from deltamix import System, theory  # noqa: E402


def grid(points: int):
    side = int(round(points**0.5))
    base = System([1.0, 1.0], [1.0, 1.0], [0.5, 0.5], alpha=0.7, delta=1.0)
    return [base.replace(masses=[m, 1.0], alpha=a) for a in np.linspace(0.3, 0.99, side) for m in np.logspace(-1, 1, side)]


def ternary_grid(points: int):
    side = int(round(points**0.5))
    base = System([1.0, 2.0, 4.0], [1.0, 1.5, 2.0], [0.3, 0.3, 0.4], dim=3, phi=0.2, alpha=0.7, delta=1.0)
    return [base.replace(masses=[m, 2.0, 4.0], alpha=a) for a in np.linspace(0.3, 0.99, side) for m in np.logspace(-1, 1, side)]


def rate(function, systems):
    start = time.perf_counter()
    function(systems)
    return len(systems) / (time.perf_counter() - start)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=10_000)
    args = parser.parse_args()
    binary, ternary = grid(args.points), ternary_grid(args.points)
    theory.steady_states(binary[:10])  # warm-up
    one_by_one = rate(lambda s: [theory.steady_state(x) for x in s], binary[:500])
    print(f"{'grid':<28}{'systems':>9}{'steady states/s':>18}")
    print(f"{'binary (batched)':<28}{len(binary):>9}{rate(theory.steady_states, binary):>18.0f}")
    print(f"{'ternary 3D (batched)':<28}{len(ternary):>9}{rate(theory.steady_states, ternary):>18.0f}")
    print(f"{'binary (one at a time)':<28}{500:>9}{one_by_one:>18.0f}")
    print("target: >= 10000 steady states/s on one core (batched)")


if __name__ == "__main__":
    main()
