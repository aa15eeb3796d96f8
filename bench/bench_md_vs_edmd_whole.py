"""Whole processes side by side: the user's `deltamix md` command against F. Smallenburg's EDMD
(spheres) and against bench/edmd2d_reference.c (disks).

bench/bench_md_vs_edmd.py compares the engines (sampling off, timed inside each process). This
script compares what a user runs: the whole `deltamix md SYSTEM --particles N
--collisions-per-particle C --json` process with its defaults (interpreter start-up, imports,
placement, the melt where the default does it, the run with every observable it reports —
window-averaged T_i and κ_i, Z, the contact values chi_measured, S(k_min) and the
homogeneity flag — and the JSON report) against the whole peer process running the same number
of pair collisions on the same system: elastic monodisperse particles, kT = 1, N = 13 500 by
default.

* Spheres (d = 3): EDMD's `Cell` variant at phi = 0.1 and `Single` at 0.3 and 0.45 (the faster
  variant at each density, bench_md_vs_edmd.py's measurements), thermostat off, unmodified
  event loop, built as bench_md_vs_edmd.py builds it (a copy patched outside the repository;
  its benchmark driver replaces main(): it reads init.sph, runs the collisions with EDMD's own
  init() and step(), writes nothing).
* Disks (d = 2, phi = 0.3): EDMD has no 2D code and no public 2D code of its standing was found,
  so the peer is bench/edmd2d_reference.c, a compact C EDMD of the standard algorithm (cell
  lists, one event per particle with collision counters, lazy clocks, crossings scanning only
  the new layer, an indexed binary heap), compiled with cc -O3 -march=native.

Each peer starts from deltamix's initial configuration at the same seed (written before the
timing: random sequential addition up to phi = 0.30, above uniform positions pushed apart and
melted until the fluid is there), ordered cell by cell; so the peer's process does not pay for
a placement or a melt, deltamix's does.

Both are timed by the CPU time of the child process (resource.getrusage(RUSAGE_CHILDREN)),
interleaved over --repeats rounds, the order alternating; printed: the medians and the median
of the paired ratios peer CPU / deltamix CPU (> 1: deltamix faster), and the load average
before each system's rounds. The machine may be shared: say so with the figures.

Usage: python bench/bench_md_vs_edmd_whole.py --edmd DIR [--particles N]
           [--collisions-per-particle C] [--repeats K] [--systems 3:0.1 3:0.3 3:0.45 2:0.3]
"""

from __future__ import annotations

import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import bench_md_vs_edmd as peer
from deltamix import System
from deltamix.engines import md

#: The peer of each system (d, phi): the faster EDMD variant at each packing fraction of spheres
#: (bench_md_vs_edmd.py; docs/performance.md), the C reference for disks.
VARIANT = {(3, 0.1): "Cell", (3, 0.3): "Single", (3, 0.45): "Single", (2, 0.3): "ref2d"}
#: The 2D reference EDMD, beside this script.
REFERENCE_2D = Path(__file__).with_name("edmd2d_reference.c")


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def write_start(system: System, n: int, workdir: Path) -> None:
    """deltamix's initial configuration at seed 1 (diameter 1), ordered cell by cell as EDMD
    orders its own lattice start (bench_md_vs_edmd.py does the same): EDMD's init.sph (3D) or
    the 2D reference's init.dsk."""
    simulation = md.Simulation(system, n, seed=1)
    box = simulation.box_length
    positions = np.asarray(simulation.positions, dtype=float)
    dim = positions.shape[1]
    cells = max(1, int(box / 1.5))
    index = np.minimum((positions / box * cells).astype(np.int64), cells - 1)
    flat = index[:, 0] * cells + index[:, 1] if dim == 2 else (index[:, 0] * cells + index[:, 1]) * cells + index[:, 2]
    order = np.argsort(flat, kind="stable")
    if dim == 3:
        with open(workdir / "init.sph", "w") as f:
            f.write(f"{n}\n{box:.17g} {box:.17g} {box:.17g}\n")
            np.savetxt(f, positions[order], fmt="a %.17g %.17g %.17g 0.5")
    else:
        with open(workdir / "init.dsk", "w") as f:
            f.write(f"{n}\n{box:.17g}\n")
            np.savetxt(f, positions[order], fmt="%.17g %.17g")


def build_reference_2d(build: Path) -> Path:
    build.mkdir(parents=True, exist_ok=True)
    command = ["cc", "-O3", "-march=native", str(REFERENCE_2D), "-o", str(build / "edmd2d"), "-lm"]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"compiling {REFERENCE_2D.name} failed ({' '.join(command)}):\n{done.stderr}")
    return build / "edmd2d"


def run_deltamix(toml: Path, n: int, per_particle: float) -> tuple[float, int]:
    command = [sys.executable, "-m", "deltamix", "md", str(toml), "--particles", str(n), "--collisions-per-particle",
               f"{per_particle:g}", "--seed", "1", "--json"]
    before = children_cpu()
    done = subprocess.run(command, capture_output=True, text=True)
    cpu = children_cpu() - before
    if done.returncode != 0:
        raise RuntimeError(f"deltamix md failed (exit {done.returncode}): {done.stderr.strip()[-400:]}")
    report = json.loads(done.stdout)
    for key in ("chi_measured", "compressibility_factor", "homogeneous", "kurtosis"):
        if key not in report:
            raise RuntimeError(f"deltamix md reported no {key}")
    return cpu, int(report["collisions"])


def run_edmd(binary: Path, workdir: Path, count: int) -> tuple[float, int]:
    before = children_cpu()
    done = subprocess.run([str(binary), "0", str(count)], cwd=workdir, capture_output=True, text=True)
    cpu = children_cpu() - before
    if done.returncode != 0 or "BENCH" not in done.stdout:
        raise RuntimeError(f"peer {binary} failed (exit {done.returncode}): {done.stderr.strip()[-400:]}")
    line = next(l for l in done.stdout.splitlines() if l.startswith("BENCH")).split()[1:]
    fields = dict(zip(line[::2], line[1::2]))
    return cpu, int(fields["collisions"])


def main() -> None:
    parser = peer.Parser(description=__doc__.splitlines()[0])
    parser.add_argument("--edmd", required=True, type=Path, help="checkout of https://github.com/FSmallenburg/EDMD")
    parser.add_argument("--particles", type=int, default=13_500)
    parser.add_argument("--collisions-per-particle", type=float, default=300.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--systems", nargs="+", default=[f"{d}:{phi:g}" for d, phi in VARIANT],
                        help="d:phi of each system (default: spheres at 0.1, 0.3, 0.45 and disks at 0.3)")
    options = parser.parse_args()
    if not peer.SIZE_RANGE[0] <= options.particles <= peer.SIZE_RANGE[1]:
        parser.error(f"--particles: allowed {peer.SIZE_RANGE[0]} ... {peer.SIZE_RANGE[1]}, got {options.particles}")
    if not options.collisions_per_particle > 0:
        parser.error(f"--collisions-per-particle: allowed > 0, got {options.collisions_per_particle}")
    if not 1 <= options.repeats <= 20:
        parser.error(f"--repeats: allowed 1 ... 20, got {options.repeats}")
    systems = []
    for text in options.systems:
        try:
            d, phi = text.split(":")
            systems.append((int(d), float(phi)))
        except ValueError:
            parser.error(f"--systems: each d:phi, e.g. 3:0.45, got {text!r}")
        if systems[-1] not in VARIANT:
            parser.error(f"--systems: allowed {', '.join(f'{d}:{p:g}' for d, p in VARIANT)}, got {text!r}")
    if any(d == 3 for d, _ in systems) and not (options.edmd / "Single" / "mdSingle.c").is_file():
        parser.error(f"--edmd: {options.edmd} holds no Single/mdSingle.c (an EDMD checkout is needed)")
    n, per_particle = options.particles, options.collisions_per_particle
    count = int(round(per_particle * n / 2))
    print(f"whole processes: deltamix md (defaults) vs EDMD (spheres) / edmd2d_reference.c (disks), elastic, N = {n}, "
          f"{count} collisions, on {platform.node()} ({os.cpu_count()} CPUs); median of {options.repeats} rounds")
    header = f"{'d':>2} {'phi':>5} {'peer':>7} {'load':>5} {'deltamix CPU s':>15} {'peer CPU s':>11} {'peer/deltamix':>14}"
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory(prefix="edmd_whole_") as tmp:
        tmp = Path(tmp)
        spheres = [phi for d, phi in systems if d == 3]
        maxcel = max(75, int((n * math.pi / (6 * min(spheres or [0.45]))) ** (1 / 3)) + 2)
        binaries = {variant: peer.build_edmd(options.edmd, variant, tmp / "build", maxcel)[0]
                    for variant in set(VARIANT[key] for key in systems) if variant != "ref2d"}
        if (2, 0.3) in systems:
            binaries["ref2d"] = build_reference_2d(tmp / "build" / "ref2d")
        for dim, phi in systems:
            workdir = tmp / f"d{dim}_phi_{phi}"
            workdir.mkdir()
            system = System([1.0], [1.0], [1.0], dim=dim, phi=phi)
            system.save(workdir / "system.toml")
            write_start(system, n, workdir)
            load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
            rounds = []
            for k in range(options.repeats):
                figures = {}
                for code in (["deltamix", "peer"] if k % 2 == 0 else ["peer", "deltamix"]):
                    if code == "deltamix":
                        figures[code], done = run_deltamix(workdir / "system.toml", n, per_particle)
                    else:
                        figures[code], done = run_edmd(binaries[VARIANT[dim, phi]], workdir, count)
                    if done != count:
                        raise RuntimeError(f"{code} ran {done} collisions, expected {count}")
                rounds.append(figures)
            middle = options.repeats // 2
            ours = sorted(r["deltamix"] for r in rounds)[middle]
            theirs = sorted(r["peer"] for r in rounds)[middle]
            ratio = sorted(r["peer"] / r["deltamix"] for r in rounds)[middle]
            print(f"{dim:>2} {phi:>5g} {VARIANT[dim, phi]:>7} {load:>5.1f} {ours:>15.2f} {theirs:>11.2f} {ratio:>14.2f}", flush=True)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"load average at end {load:.2f} (other processes share the CPU)")


if __name__ == "__main__":
    main()
