"""``deltamix dsmc SYSTEM.toml --particles N --collisions-per-particle C [--seed S] [--json]
[--checkpoint FILE] [--resume FILE] [--vacf FILE.csv] [--shear-rate A]``:
a DSMC run of the homogeneous Enskog equation (:mod:`deltamix.engines.dsmc`), its steady
averages as a table or one JSON object."""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

import numpy as np

from .. import __version__
from .common import (
    add_diffusion_arguments, add_run_arguments, add_shear_argument, check_output_file, diffusion_lines, run_inputs,
    run_simulation, shear_lines, state_lines,
)

if TYPE_CHECKING:
    from ..engines.results import SimulationResult


def add_command(commands) -> None:
    """Adds ``deltamix dsmc SYSTEM.toml --particles N --collisions-per-particle C [--seed S]
    [--json] [--checkpoint FILE] [--resume FILE]`` to the CLI's subparsers."""
    parser = commands.add_parser("dsmc", help="DSMC of the homogeneous Enskog equation (steady T*, γ_i, κ_i)")
    add_run_arguments(parser)
    add_diffusion_arguments(parser, msd=False)
    add_shear_argument(parser)
    parser.set_defaults(handler=command_dsmc)


def _table(result: SimulationResult) -> str:
    system = result.system
    state = "interrupted" if result.interrupted else "done"
    lines = [f"deltamix {__version__} — DSMC, {result.parameters['particles']} particles, "
             f"{result.collisions} collisions ({state}) in {result.wall_seconds:.1f} s, seed {result.seed} "
             f"(d = {system.dim}, s = {system.species}, φ = {system.phi:g})",
             f"  averaged from t = {result.averaged_from_time:.6g} (sample {result.start} of {len(result.series)})"]
    lines += state_lines(result)
    if result.T_star is not None:
        lines.append(f"  T*        = {result.T_star:.6g} ± {result.T_star_err:.2g}")
        alpha = system.alpha
        if np.all(alpha == alpha.flat[0]) and alpha.flat[0] < 1:
            factor = (1 - alpha.flat[0]) ** 2
            lines.append(f"  (1−α)² T* = {factor * result.T_star:.6g} ± {factor * result.T_star_err:.2g}")
    if result.T_ratio is not None:
        lines.append(f"  T_1/T_2   = {result.T_ratio:.6g} ± {result.T_ratio_err:.2g}")
    lines.append("")
    lines.append("  species   gamma_i                 kurtosis_i")
    for i in range(system.species):
        lines.append(f"  {i + 1:7d}   {result.gamma[i]:.6f} ± {result.gamma_err[i]:.1e}   "
                     f"{result.kurtosis[i]:+.5f} ± {result.kurtosis_err[i]:.1e}")
    lines += shear_lines(result)
    lines += diffusion_lines(result)
    if "vacf_file" in result.extra:
        lines.append(f"  vacf file: {result.extra['vacf_file']}")
    return "\n".join(lines)


def command_dsmc(args) -> int:
    from ..engines.dsmc import run  # here, not at the top: `import deltamix.cli` loads no engine (nor scipy)

    system, particles = run_inputs(args)
    check_output_file("--vacf", args.vacf, ".csv", "CSV")

    def interruption(result: SimulationResult) -> str:
        where = f"; checkpoint written to {args.checkpoint}" if args.checkpoint else " (no --checkpoint: state not saved)"
        return f"; the averages above cover what was done{where}"

    return run_simulation(
        args,
        lambda: run(system, particles, args.collisions_per_particle, seed=args.seed,
                    progress=sys.stderr.isatty(), checkpoint=args.checkpoint, checkpoint_every=args.checkpoint_every,
                    resume=args.resume, vacf=args.vacf, shear_rate=args.shear_rate),
        _table,
        interruption,
    )
