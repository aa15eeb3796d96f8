"""What the ``deltamix`` subcommands share: the exit statuses, :class:`UsageError`, the one-line
argument parser, reading a system file, argument types, and the run-and-print step of the
simulation commands (md, dsmc).

Bad input is refused with one line on stderr naming the field and the allowed range, exit
status 2, nothing on stdout and nothing written. A command that runs but finds no answer (e.g.
a mixture without a steady state) says why on stderr and exits 1.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Callable

from .._files import check_writable
from ..system import System, SystemError

if TYPE_CHECKING:
    from ..engines.results import SimulationResult

EXIT_BAD_INPUT = 2
EXIT_NO_RESULT = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a Ctrl-C


class UsageError(Exception):
    """Bad command-line input: reported as one line, exit status 2."""


def one_line(message: str) -> str:
    """``message`` on one line: characters that would break it (newlines, form feeds, other
    control and unprintable characters, e.g. in a mistyped argument) shown as escapes."""
    return "".join(c if c.isprintable() or c == " " else repr(c)[1:-1] for c in str(message))


class _Parser(argparse.ArgumentParser):
    """argparse, but every error is one line and exit status 2."""

    def error(self, message):  # pragma: no cover - exercised through the CLI tests
        sys.stderr.write(f"deltamix: {one_line(message)}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def load_system(path: str) -> System:
    """Reads and validates a system file; any fault becomes a UsageError naming it."""
    file = Path(path)
    if not file.is_file():
        raise UsageError(f"SYSTEM: no such file: {path}")
    try:
        if file.suffix == ".json":
            return System.from_json(file)
        return System.from_toml(file)
    except SystemError as error:
        raise UsageError(f"{path}: {error}") from None


def positive_int(minimum: int = 1):
    """argparse type: an integer >= minimum (argparse names the option in its message)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, got {value}")
        return value

    return parse


def positive_float():
    """argparse type: a finite number > 0."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number > 0, got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"must be a number > 0, got {text!r}")
        return value

    return parse


def non_negative_float():
    """argparse type: a finite number >= 0."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be finite and >= 0, got {text!r}") from None
        if not (math.isfinite(value) and value >= 0):
            raise argparse.ArgumentTypeError(f"must be finite and >= 0, got {text!r}")
        return value

    return parse


def writable_output(option: str, path) -> None:
    """UsageError naming ``option`` unless the file ``path`` (None: no file) can be written:
    checked before the run starts, so that a read-only or missing directory never costs a run."""
    if path is None:
        return
    problem = check_writable(path)
    if problem is not None:
        raise UsageError(f"{option}: cannot write {path}: {problem}")


def writable_directory(path: Path) -> "str | None":
    """Why files cannot be written into the directory ``path`` (made, with its parents, when
    missing), or None if they can."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        return error.strerror or str(error)
    return check_writable(path / "probe")


# -- shared by the simulation commands (md, dsmc) ---------------------------------------------------

#: The engines' parameter names as the command line spells them, for their messages.
_OPTIONS = {"collisions_per_particle": "--collisions-per-particle", "particles": "--particles",
            "seed": "--seed", "resume": "--resume", "checkpoint": "--checkpoint", "snapshots": "--snapshots",
            "snapshot_every": "--snapshot-every", "gij": "--gij", "checkpoint_every": "--checkpoint-every",
            "melt_collisions_per_particle": "--melt-collisions-per-particle", "vacf": "--vacf", "msd": "--msd"}


_OPTIONS["shear_rate"] = "--shear-rate"


def _as_option(message: str) -> str:
    """An engine's ValueError message with its leading parameter name spelled as the option."""
    name, colon, rest = message.partition(":")
    return f"{_OPTIONS[name]}:{rest}" if colon and name in _OPTIONS else message


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments every simulation command starts with:
    ``SYSTEM.toml --particles N --collisions-per-particle C [--seed S] [--json]``, and
    ``--checkpoint FILE``, ``--resume FILE``. A resumed run takes its system and N from the
    checkpoint, so SYSTEM and --particles may then be left out (given, they must match)."""
    parser.add_argument("system", metavar="SYSTEM.toml", nargs="?",
                        help="the system file (not needed with --resume)")
    parser.add_argument("--particles", type=positive_int(2), metavar="N",
                        help="number of simulated particles (>= 2; not needed with --resume)")
    parser.add_argument("--collisions-per-particle", type=positive_float(), required=True, metavar="C",
                        help="run length: each particle takes part in C collisions on average, C·N/2 in all (> 0)")
    parser.add_argument("--seed", type=positive_int(0), default=None, metavar="S",
                        help="random seed (>= 0, default 0; a resumed run keeps the checkpoint's)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--checkpoint", metavar="FILE",
                        help="write the complete state at the end and on Ctrl-C, SIGTERM or SIGHUP")
    parser.add_argument("--checkpoint-every", metavar="C", type=positive_float(),
                        help="also write the checkpoint every C collisions per particle (needs --checkpoint)")
    parser.add_argument("--resume", metavar="FILE",
                        help="continue this checkpoint's run for C more collisions per particle")


def add_diffusion_arguments(parser: argparse.ArgumentParser, *, msd: bool) -> None:
    """``--vacf FILE.csv`` (and, for MD, ``--msd FILE.csv``): the self-diffusion measurement."""
    if msd:
        parser.add_argument("--msd", metavar="FILE.csv",
                            help="measure self-diffusion; write the mean-square displacement per species (docs/diffusion.md)")
    parser.add_argument("--vacf", metavar="FILE.csv",
                        help="measure self-diffusion; write the velocity autocorrelation and its running Green-Kubo "
                             "integral per species (docs/diffusion.md)")


def add_shear_argument(parser: argparse.ArgumentParser) -> None:
    """``--shear-rate A``: uniform shear flow ``u_x = a y`` at the rate A (finite, >= 0; default
    none: unsheared; a resumed run keeps its checkpoint's)."""
    parser.add_argument("--shear-rate", type=non_negative_float(), default=None, metavar="A",
                        help="uniform shear flow u_x = A y at the rate A (system units, 1/time; finite, >= 0; "
                             "default 0: unsheared; MD: Lees-Edwards boundaries, y from the box's centre; a resumed "
                             "run keeps the checkpoint's); the result gains the pressure tensor and eta = -P_xy/A")


def shear_lines(result: "SimulationResult") -> "list[str]":
    """The table's lines of a sheared run (none for an unsheared one)."""
    if result.shear_rate is None:
        return []
    fields = result.averages()
    if fields.get("eta") is None:
        return []
    tensor, errors = fields["pressure_tensor"], fields["pressure_tensor_err"]
    d = len(tensor)
    lines = [f"  shear     : a = {result.shear_rate:g}, a* = a/ν = {fields['a_star']:.6g} (peculiar velocities)",
             f"  eta       = {fields['eta']:.6g} ± {fields['eta_err']:.2g}  (eta* = {fields['eta_star']:.6g} "
             f"± {fields['eta_star_err']:.2g})",
             f"  N1, N2    = {fields['normal_stress_1']:.6g} ± {fields['normal_stress_1_err']:.2g}, "
             f"{fields['normal_stress_2']:.6g} ± {fields['normal_stress_2_err']:.2g}  ((P_xx−P_yy)/p, (P_yy−P_zz)/p)",
             "  pressure tensor (kinetic + collisional, system units of pressure, n T):"]
    for a in range(d):
        lines.append("    " + "   ".join(f"{tensor[a][b]:+.5g} ± {errors[a][b]:.1g}" for b in range(d)))
    return lines


def check_output_file(option: str, path, suffix: str, what: str) -> None:
    """Refuses (UsageError, before any run) an output file whose name lacks ``suffix`` or that
    cannot be written (:func:`writable_output`)."""
    if path is None:
        return
    if Path(path).suffix.lower() != suffix:
        raise UsageError(f"{option}: writes {what}: the file name must end in {suffix}, got {path}")
    writable_output(option, path)


def run_inputs(args) -> "tuple[System | None, int | None]":
    """The system and N of a simulation command: from SYSTEM and --particles, which a resumed
    run may leave out (the checkpoint has them); refused in one line when a fresh run lacks them,
    or when a file named by --resume or --checkpoint cannot be there."""
    if args.resume is not None and not Path(args.resume).is_file():
        raise UsageError(f"--resume: no such file: {args.resume}")
    writable_output("--checkpoint", args.checkpoint)
    if args.checkpoint_every is not None and args.checkpoint is None:
        raise UsageError("--checkpoint-every: needs --checkpoint FILE to write")
    if args.seed is not None and args.seed >= 2**64:
        raise UsageError(f"--seed: must be an integer in [0, 2^64), got {args.seed}")
    if args.resume is None and args.seed is None:
        args.seed = 0
    if args.resume is None:
        if args.system is None:
            raise UsageError("SYSTEM.toml: required (or --resume FILE to continue a checkpoint)")
        if args.particles is None:
            raise UsageError("--particles: required (an integer >= 2), unless --resume FILE continues a checkpoint")
    system = load_system(args.system) if args.system is not None else None
    return system, args.particles


def state_lines(result: "SimulationResult") -> "list[str]":
    """The table's lines for the homogeneous cooling state (every Δ_ij = 0, a cooling gas):
    Haff's law and the cooling rate per collision instead of T*; none for any other run."""
    if result.temperature_unit is not None or not result.homogeneous_cooling:
        return []
    haff = result.haff
    return [
        "  state     : homogeneous cooling (every Δ_ij = 0): no steady state, so no T*; Haff's law instead",
        f"  Haff fit  : T(t) = T0/(1 + t/t0)^2, T0 = {haff['T0']:.6g} ± {haff['T0_err']:.2g}, "
        f"t0 = {haff['t0']:.6g} ± {haff['t0_err']:.2g}",
        f"  cooling   : zeta* = -d ln T per collision per particle = {haff['zeta_per_collision']:.6g} "
        f"± {haff['zeta_per_collision_err']:.2g}  (zeta(t) = -d ln T/dt = 2/(t0 + t))",
    ] + ([f"  ended     : {result.extra['stopped_early']}"] if "stopped_early" in result.extra else [])


def diffusion_lines(result: "SimulationResult") -> "list[str]":
    """The table's lines of a diffusion measurement (none when it was off)."""
    D = result.extra.get("D")
    if D is None:
        return []

    def shown(mean, error):
        if mean is None:
            return "n/a (run too short for the plateau)"
        return f"{mean:.6g} ± {error:.2g}" if error is not None else f"{mean:.6g}"

    lines = [f"  self-diffusion ({result.extra['diffusion']['estimate'].replace('_', '-')}; D* = D/D0, DESIGN §1):"]
    for i, (mean, error) in enumerate(zip(D, result.extra["D_err"])):
        star, star_err = result.extra["D_star"][i], result.extra["D_star_err"][i]
        lines.append(f"    species {i + 1}: D = {shown(mean, error)}, D* = {shown(star, star_err)}")
    return lines


def run_simulation(args, simulate: Callable[[], "SimulationResult"],
                   table: Callable[["SimulationResult"], str],
                   interruption: Callable[["SimulationResult"], str]) -> int:
    """Runs the simulation command ``args.command``: ``simulate()`` gives its result, a ValueError
    from it (bad parameters, refused before anything is written) is a UsageError, a RuntimeError
    (the run cannot give a result: the collision rate vanished, or the time per collision grew
    without bound) one line on stderr and EXIT_NO_RESULT, and so is a result whose temperature
    grows (or, driven, still falls) without a steady state (``result.no_steady_state``; with
    ``--json`` its JSON, status and no averages, still goes to stdout). The result goes to
    stdout as one JSON object (``--json``) or as ``table(result)``; an interrupted run adds one line on stderr,
    ``interrupted after N collisions`` followed by ``interruption(result)``, and exits with
    EXIT_INTERRUPTED; SIGTERM and SIGHUP stop the run as Ctrl-C does
    (:mod:`deltamix.engines.interrupt`), the line then says ``terminated by SIGTERM`` and the exit
    status is 128 + the signal's number, as a shell reports it."""
    # here, not at the top: `import deltamix.cli` loads no engine (the engines package imports numpy)
    from ..engines.interrupt import Terminated, received, terminations_interrupt

    try:
        with terminations_interrupt():
            result = simulate()
    except Terminated as terminated:  # a signal after the run loop, while its outputs were written
        sys.stderr.write(f"deltamix {args.command}: terminated by {signal.Signals(terminated.signum).name} while "
                         "writing the outputs; a checkpoint file holds the last complete save, if any\n")
        return 128 + terminated.signum
    except ValueError as error:
        raise UsageError(_as_option(str(error))) from None
    except RuntimeError as error:
        sys.stderr.write(f"deltamix {args.command}: {one_line(error)}\n")
        return EXIT_NO_RESULT
    if result.no_steady_state is not None:  # a state that does not exist: no table, no averages
        if args.json:
            print(result.to_json())
        sys.stderr.write(f"deltamix {args.command}: {one_line(result.no_steady_state)}\n")
        return EXIT_NO_RESULT
    print(result.to_json() if args.json else table(result))
    if result.interrupted:
        stopped_by = received()
        how = "interrupted" if stopped_by is None else f"terminated by {stopped_by.name}"
        sys.stderr.write(f"deltamix {args.command}: {how} after {result.collisions} collisions"
                         f"{interruption(result)}\n")
        return EXIT_INTERRUPTED if stopped_by is None else 128 + int(stopped_by)
    return 0
