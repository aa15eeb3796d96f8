"""``deltamix md SYSTEM.toml --particles N --collisions-per-particle C [--seed S] [--json]
[--snapshots FILE.gsd [--snapshot-every C]] [--checkpoint FILE] [--resume FILE] [--gij FILE.csv]
[--msd FILE.csv] [--vacf FILE.csv] [--helfand FILE.csv] [--melt-collisions-per-particle C] [--shear-rate A]``: an event-driven MD run (:mod:`deltamix.engines.md`), its steady averages as a table or one JSON
object."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from .. import __version__
from .common import (
    UsageError, add_diffusion_arguments, add_run_arguments, add_shear_argument, check_output_file, diffusion_lines,
    non_negative_float, positive_float, run_inputs, run_simulation, shear_lines, state_lines,
)

if TYPE_CHECKING:
    from ..engines.results import SimulationResult


def add_command(commands) -> None:
    """Adds ``deltamix md SYSTEM.toml --particles N --collisions-per-particle C [--seed S] [--json]
    [--snapshots FILE.gsd [--snapshot-every C]] [--checkpoint FILE] [--resume FILE] [--gij FILE.csv]``
    to the CLI's subparsers."""
    parser = commands.add_parser("md", help="event-driven molecular dynamics (hard disks/spheres)")
    add_run_arguments(parser)
    parser.add_argument("--snapshots", metavar="FILE.gsd", help="GSD trajectory (OVITO reads it)")
    parser.add_argument("--snapshot-every", metavar="C", type=positive_float(),
                        help="a frame every C collisions per particle (default: first and last)")
    parser.add_argument("--gij", metavar="FILE.csv", help="write g_ij(r) (all and approaching pairs) over the averaged window (the full-range "
                        "histograms are then taken every 10 samples: the run takes about 3x as long)")
    add_diffusion_arguments(parser, msd=True)
    parser.add_argument("--helfand", metavar="FILE.csv",
                        help="measure the shear viscosity by Einstein-Helfand; write the Helfand moments' mean-square "
                             "increment and eta(lag) (docs/md.md, Shear viscosity)")
    parser.add_argument("--melt-collisions-per-particle", metavar="C", type=non_negative_float(),
                        help="melt a dense start for exactly C elastic collisions per particle "
                             "(default: until the fluid is there, measured)")
    add_shear_argument(parser)
    parser.set_defaults(handler=command_md)


def _table(result: SimulationResult) -> str:
    system = result.system
    extra = result.extra

    def value(name: str, index=None) -> str:
        mean, error = getattr(result, name, None), getattr(result, f"{name}_err", None)
        if index is not None and mean is not None:
            mean, error = mean[index], error[index]
        if mean is None:
            return "null"
        return f"{mean:.6g} ± {error:.2g}" if error is not None else f"{mean:.6g}"

    lines = [
        f"deltamix {__version__} — event-driven MD (d = {system.dim}, s = {system.species}, φ = {system.phi:g}, "
        f"N = {result.parameters['particles']}, seed = {result.seed})"
        + ("  [interrupted]" if result.interrupted else ""),
        f"  collisions    = {result.collisions} ({result.parameters['collisions_per_particle']:.6g} per particle), "
        f"time = {result.parameters['time']:.6g}, wall = {result.wall_seconds:.3g} s",
        *([f"  preparation   = {result.parameters['placement_used']} placement, {result.parameters['setup_collisions']} "
           f"melt collisions ({result.parameters['melt_stop']}), {result.parameters['setup_seconds']:.3g} s"]
          if result.parameters.get("setup_seconds") is not None else []),
        f"  averaged from t = {result.averaged_from_time:.6g} (sample {result.start} of {len(result.series)})",
    ]
    lines += state_lines(result) or [f"  T*            = {value('T_star')}"]
    if system.species == 2:
        lines.append(f"  T_1/T_2       = {value('T_ratio')}")
    lines.append(f"  Z = P/(nT)    = {value('compressibility_factor')}")
    lines += shear_lines(result)
    for i in range(system.species):
        lines.append(f"  species {i + 1}: gamma = {value('gamma', i)}, kurtosis = {value('kurtosis', i)}")
    chi = extra.get("chi_measured", {})
    lines.append("  chi_ij (Enskog | approaching-pair contact | collision frequency):")
    for i in range(system.species):
        for j in range(i, system.species):
            contact = chi.get("approaching")
            frequency = chi.get("frequency")
            cells = [f"{system.chi[i][j]:.4f}",
                     "n/a" if contact is None or contact[i][j] is None else f"{contact[i][j]:.4f}",
                     "n/a" if frequency is None else f"{frequency[i][j]:.4f}"]
            lines.append(f"    {i + 1}{j + 1}: " + " | ".join(cells))
    homogeneous = extra.get("homogeneous")
    lines.append(f"  homogeneous   = {homogeneous} (max S(k_min) = {extra.get('structure_factor_kmin_max', float('nan')):.3g})")
    lines += diffusion_lines(result)
    lines += _helfand_lines(result)
    for key in ("gij_file", "msd_file", "vacf_file", "helfand_file", "checkpoint_file", "snapshots_file"):
        if key in extra:
            lines.append(f"  {key.replace('_', ' ')}: {extra[key]}")
    return "\n".join(lines)


def command_md(args) -> int:
    from ..engines.md import run  # here, not at the top: `import deltamix.cli` loads no engine
    from ..engines.progress import CollisionProgress, PreparationProgress

    system, particles = run_inputs(args)
    if system is not None and system.phi <= 0:
        raise UsageError(f"{args.system}: phi: MD needs a solid fraction > 0 (the box size follows from it), got {system.phi!r}")
    if args.melt_collisions_per_particle is not None and args.resume is not None:
        raise UsageError("--melt-collisions-per-particle: a resumed run continues its checkpoint's state (nothing is melted)")
    if args.shear_rate is not None and args.resume is not None:
        raise UsageError("--shear-rate: a resumed run continues its checkpoint's shear rate")
    if args.snapshot_every is not None and args.snapshots is None:
        raise UsageError("--snapshot-every: needs --snapshots FILE.gsd")
    for option, path, suffix, what in (("--snapshots", args.snapshots, ".gsd", "a GSD trajectory"),
                                       ("--gij", args.gij, ".csv", "CSV"), ("--msd", args.msd, ".csv", "CSV"),
                                       ("--vacf", args.vacf, ".csv", "CSV"), ("--helfand", args.helfand, ".csv", "CSV")):
        check_output_file(option, path, suffix, what)

    def simulate() -> SimulationResult:
        progress = CollisionProgress("md")
        preparing = PreparationProgress(f"preparing {particles} particles")
        options = {} if args.melt_collisions_per_particle is None else {"melt_collisions_per_particle": args.melt_collisions_per_particle}
        if args.shear_rate:
            options["shear_rate"] = args.shear_rate
        try:
            return run(
                system, particles, args.collisions_per_particle, args.seed,
                snapshots=args.snapshots, snapshot_every=args.snapshot_every, checkpoint=args.checkpoint,
                checkpoint_every=args.checkpoint_every, resume=args.resume, gij=args.gij, msd=args.msd, vacf=args.vacf, helfand=args.helfand,
                progress=progress, preparing=None if args.resume else preparing, **options,
            )
        finally:
            preparing.close()
            progress.close()

    def interruption(result: SimulationResult) -> str:
        where = f"; checkpoint written to {args.checkpoint}" if args.checkpoint else " (no --checkpoint: state not saved)"
        return f" ({result.parameters['collisions_per_particle']:.6g} per particle){where}"

    return run_simulation(args, simulate, _table, interruption)


def _helfand_lines(result: SimulationResult) -> "list[str]":
    """The table's line of the Einstein–Helfand viscosity (none when it was off)."""
    if "eta_helfand" not in result.extra:
        return []
    eta, err, star = (result.extra.get(k) for k in ("eta_helfand", "eta_helfand_err", "eta_helfand_star"))
    if eta is None:
        return ["  eta (Einstein-Helfand) = n/a (run too short for the plateau)"]
    shown = f"{eta:.6g} ± {err:.2g}" if err is not None else f"{eta:.6g}"
    return [f"  eta (Einstein-Helfand) = {shown}, eta* = {star:.6g}"]
