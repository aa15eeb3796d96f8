"""Benchmark: first- and second-Sonine steady states solved per second (one core), on the
figure-style grids of bench_theory.py (binary Case I α × m_1/m_2, and a ternary 3D grid), against
the Maxwellian solver on the same grids, measured interleaved in one process.

    python bench/bench_sonine.py [--points N]
"""

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from bench_theory import grid, rate, ternary_grid  # noqa: E402

from deltamix import theory  # noqa: E402
from deltamix.theory import sonine  # noqa: E402


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=2_000)
    args = parser.parse_args()
    binary, ternary = grid(args.points), ternary_grid(args.points)
    sonine.steady_states(binary[:10])  # warm-up
    sonine.steady_states(binary[:10], order=2)
    second = lambda systems: sonine.steady_states(systems, order=2)  # noqa: E731
    print(f"{'grid':<28}{'systems':>9}{'Sonine /s':>12}{'Sonine2 /s':>12}{'Maxwellian /s':>16}{'ratio':>8}{'ratio2':>8}")
    for name, systems in (("binary (batched)", binary), ("ternary 3D (batched)", ternary)):
        fast, slow, slower = rate(theory.steady_states, systems), rate(sonine.steady_states, systems), rate(second, systems)
        print(f"{name:<28}{len(systems):>9}{slow:>12.0f}{slower:>12.0f}{fast:>16.0f}{fast / slow:>8.1f}{fast / slower:>8.1f}")
    one = binary[:200]
    print(f"{'binary (one at a time)':<28}{len(one):>9}{rate(lambda s: [sonine.steady_state(x) for x in s], one):>12.0f}"
          f"{rate(lambda s: [sonine.steady_state(x, order=2) for x in s], one):>12.0f}"
          f"{rate(lambda s: [theory.steady_state(x) for x in s], one):>16.0f}")
    print("target: >= 1000 Sonine steady states/s on one core (batched), enough for figure sweeps")


if __name__ == "__main__":
    main()
