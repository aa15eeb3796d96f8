"""The ``deltamix`` command line.

Every command reads a system file (TOML, see :mod:`deltamix.system`). Bad input is refused
with one line on stderr naming the field and the allowed range, exit status 2, nothing on
stdout and nothing written. A command that runs but finds no answer (e.g. a mixture without a
steady state) says why on stderr and exits 1.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Callable, List, Optional, Sequence

import numpy as np

from . import __version__, sonine, theory
from .system import System, SystemError

if TYPE_CHECKING:
    from .results import SimulationResult

EXIT_BAD_INPUT = 2
EXIT_NO_RESULT = 1
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports a Ctrl-C


class UsageError(Exception):
    """Bad command-line input: reported as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """argparse, but every error is one line and exit status 2."""

    def error(self, message):  # pragma: no cover - exercised through the CLI tests
        sys.stderr.write(f"deltamix: {message}\n")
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


# -- shared by the simulation commands (md, dsmc) ---------------------------------------------------


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments every simulation command starts with:
    ``SYSTEM.toml --particles N --collisions-per-particle C [--seed S] [--json]``."""
    parser.add_argument("system", metavar="SYSTEM.toml")
    parser.add_argument("--particles", type=positive_int(2), required=True, metavar="N",
                        help="number of simulated particles (>= 2)")
    parser.add_argument("--collisions-per-particle", type=positive_float(), required=True, metavar="C",
                        help="run length: each particle takes part in C collisions on average, C·N/2 in all (> 0)")
    parser.add_argument("--seed", type=positive_int(0), default=0, metavar="S",
                        help="random seed (>= 0, default 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def run_simulation(args, simulate: Callable[[], "SimulationResult"],
                   table: Callable[["SimulationResult"], str],
                   interruption: Callable[["SimulationResult"], str]) -> int:
    """Runs the simulation command ``args.command``: ``simulate()`` gives its result, a ValueError
    from it (bad parameters, refused before anything is written) is a UsageError, a RuntimeError
    (the run cannot give a result: the collision rate vanished, or the time per collision grew
    without bound) one line on stderr and EXIT_NO_RESULT. The result goes to stdout as one JSON
    object (``--json``) or as ``table(result)``; an interrupted run adds one line on stderr,
    ``interrupted after N collisions`` followed by ``interruption(result)``, and exits with
    EXIT_INTERRUPTED."""
    try:
        result = simulate()
    except ValueError as error:
        raise UsageError(str(error)) from None
    except RuntimeError as error:
        sys.stderr.write(f"deltamix {args.command}: {error}\n")
        return EXIT_NO_RESULT
    print(result.to_json() if args.json else table(result))
    if result.interrupted:
        sys.stderr.write(f"deltamix {args.command}: interrupted after {result.collisions} collisions"
                         f"{interruption(result)}\n")
        return EXIT_INTERRUPTED
    return 0


def parse_vary(text: str):
    """``NAME=START:STOP:COUNT[:log]`` → (name, values)."""
    if "=" not in text:
        raise UsageError(f"--vary: expected NAME=START:STOP:COUNT[:log], got {text!r}")
    name, spec = text.split("=", 1)
    parts = spec.split(":")
    if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] != "log"):
        raise UsageError(f"--vary: expected NAME=START:STOP:COUNT[:log], got {text!r}")
    try:
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise UsageError(f"--vary: START and STOP must be numbers and COUNT an integer, got {text!r}") from None
    if count < 1:
        raise UsageError(f"--vary: COUNT must be >= 1, got {count}")
    if len(parts) == 4:
        if start <= 0 or stop <= 0:
            raise UsageError("--vary: a log range needs START > 0 and STOP > 0")
        return name, np.geomspace(start, stop, count)
    return name, np.linspace(start, stop, count)


def _format_row(cells: Sequence[str], widths: Sequence[int]) -> str:
    return "  ".join(cell.rjust(width) for cell, width in zip(cells, widths))


def _theory_table(result: theory.SteadyState) -> str:
    system = result.system
    lines = [
        f"deltamix {__version__} — Enskog theory, {result.approximation} approximation "
        f"(d = {system.dim}, s = {system.species}, φ = {system.phi:g}, χ: {system.chi_model})",
        f"  T*            = {result.T_star:.10g}    (T/(m̄Δ²/2), Δ = {system.delta_scale:.6g})",
    ]
    if result.scaled_temperature is not None:
        lines.append(f"  (1−α)² T*     = {result.scaled_temperature:.10g}")
    if result.T_ratio is not None:
        lines.append(f"  T_1/T_2       = {result.T_ratio:.10g}")
    measured = "max |ζ*_i|" + (", |ξ*_i|" if result.kurtosis is not None else "") + (
        ", |η*_i|" if result.a3 is not None else "")
    lines.append(f"  residual      = {result.residual:.3g}    ({measured}; converged: {result.converged})")
    header = ["species", "mass", "diameter", "x_i", "gamma_i", "T_i/(m̄Δ²/2)"]
    if result.kurtosis is not None:
        header.append("kurtosis_i")
    if result.a3 is not None:
        header.append("a3_i")
    rows = []
    for i in range(system.species):
        row = [
            str(i + 1), f"{system.masses[i]:.6g}", f"{system.diameters[i]:.6g}", f"{system.fractions[i]:.6g}",
            f"{result.gamma[i]:.8f}", f"{result.temperatures[i]:.8g}",
        ]
        if result.kurtosis is not None:
            row.append(f"{result.kurtosis[i]:.6f}")
        if result.a3 is not None:
            row.append(f"{result.a3[i]:.6f}")
        rows.append(row)
    widths = [max(len(h), *(len(r[k]) for r in rows)) for k, h in enumerate(header)]
    lines += ["", "  " + _format_row(header, widths)] + ["  " + _format_row(r, widths) for r in rows]
    lines += ["", "  chi_ij:"] + ["    " + "  ".join(f"{c:.6f}" for c in row) for row in system.chi]
    return "\n".join(lines)


def _sweep_rows(system: System, name: str, values: np.ndarray, approximation: str) -> List[dict]:
    """One row per value; a value without a steady state gets a row with its reason in ``note``."""
    try:
        systems = [system.with_parameter(name, float(v)) for v in values]
    except SystemError as error:
        raise UsageError(f"--vary: {error}") from None
    reasons = [theory.why_no_steady_state(s) for s in systems]
    solvable = [s for s, reason in zip(systems, reasons) if reason is None]
    if approximation in sonine.APPROXIMATION_NAMES.values():
        # The Sonine branch can be lost for strongly non-Gaussian mixtures: note those values.
        states = []
        indices = [k for k, reason in enumerate(reasons) if reason is None]
        order = 1 if approximation == "sonine" else 2
        for index, state in zip(indices, sonine.steady_states(solvable, strict=False, order=order)):
            if isinstance(state, theory.NoSteadyStateError):
                reasons[index] = str(state).split("; use ")[0]
            else:
                states.append(state)
        solved = iter(states)
    else:
        solved = iter(theory.steady_states(solvable, approximation=approximation))
    rows = []
    for value, reason in zip(values, reasons):
        row = {name: float(value), "T_star": None, "scaled_T": None, "T_ratio": None}
        row.update({f"gamma_{i + 1}": None for i in range(system.species)})
        if approximation != "maxwellian":
            row.update({f"kurtosis_{i + 1}": None for i in range(system.species)})
        if approximation == "sonine2":
            row.update({f"a3_{i + 1}": None for i in range(system.species)})
        row.update(residual=None, converged=False, note=reason or "")
        if reason is None:
            result = next(solved)
            row.update(T_star=result.T_star, scaled_T=result.scaled_temperature, T_ratio=result.T_ratio,
                       residual=result.residual, converged=result.converged)
            row.update({f"gamma_{i + 1}": float(g) for i, g in enumerate(result.gamma)})
            if result.kurtosis is not None:
                row.update({f"kurtosis_{i + 1}": float(k) for i, k in enumerate(result.kurtosis)})
            if result.a3 is not None:
                row.update({f"a3_{i + 1}": float(a) for i, a in enumerate(result.a3)})
        rows.append(row)
    return rows


def command_theory(args) -> int:
    system = load_system(args.system)
    if args.vary:
        name, values = parse_vary(args.vary)
        rows = _sweep_rows(system, name, values, args.approximation)
        writer = csv.DictWriter(sys.stdout, fieldnames=list(rows[0]), lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
        return 0
    result = theory.steady_state(system, approximation=args.approximation)
    if args.json:
        print(json.dumps(result.to_dict()))
    else:
        print(_theory_table(result))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="deltamix", description="Kinetic theory and simulation of Δ-model granular mixtures.")
    parser.add_argument("--version", action="version", version=f"deltamix {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    theory_parser = commands.add_parser("theory", help="Enskog steady state (partial temperatures, T*)")
    theory_parser.add_argument("system", metavar="SYSTEM.toml")
    theory_parser.add_argument("--json", action="store_true", help="print one JSON object")
    theory_parser.add_argument("--approximation", choices=theory.APPROXIMATIONS, default="maxwellian")
    theory_parser.add_argument(
        "--vary", metavar="NAME=START:STOP:COUNT[:log]",
        help="sweep one parameter (alpha, delta, phi, mass_ratio, diameter_ratio, x1, alpha_IJ, delta_IJ); prints CSV",
    )
    theory_parser.set_defaults(handler=command_theory)

    from . import dsmc, md, reproduce

    md.add_command(commands)
    dsmc.add_command(commands)
    reproduce.add_command(commands)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except UsageError as error:
        sys.stderr.write(f"deltamix {args.command}: {error}\n")
        return EXIT_BAD_INPUT
    except theory.NoSteadyStateError as error:
        sys.stderr.write(f"deltamix {args.command}: no steady state: {error}\n")
        return EXIT_NO_RESULT
    except BrokenPipeError:  # pragma: no cover - e.g. `deltamix theory ... | head`
        return 0
    except KeyboardInterrupt as interrupted:
        # The run loops report their own interruption; what reaches here is a Ctrl-C outside them
        # (start-up, or a sweep, whose report says what is kept for the resume).
        report = getattr(interrupted, "report", None)
        if report is not None:
            sys.stderr.write(f"deltamix {args.command}: interrupted after {len(report.stored)} new runs "
                             f"({len(report.not_run)} not run); the same command resumes from the stored runs\n")
        else:
            sys.stderr.write(f"deltamix {args.command}: interrupted before the run started; nothing written\n")
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    # `python -m deltamix.cli` runs this file as __main__, a second copy of the module: use the
    # package's copy, whose UsageError is the one the command modules (md, dsmc, reproduce) raise.
    from deltamix.cli import main as _package_main

    sys.exit(_package_main())
