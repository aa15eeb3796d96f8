"""``deltamix reproduce [--quick | --full | --theory-only] [--figure K ...] [--out DIR]``: the
paper's figures (CSV, PNG, PDF) and the report, with the simulations behind their symbols run
as one resumable sweep (:mod:`deltamix.paper.reproduce`).

``deltamix reproduce --study diffusion|shear [--quick | --full] [--out DIR]``: a study beyond
the paper (:mod:`deltamix.paper.diffusion_study`, :mod:`deltamix.paper.shear_study`,
docs/studies.md) on the same store and sweeps."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..sweeps.executors import MissingExtra, add_executor_arguments, executor_from_arguments
from .common import EXIT_NO_RESULT, UsageError, writable_directory


def add_command(commands) -> None:
    parser = commands.add_parser("reproduce", help="the paper's figures: CSV, PNG, PDF and a report")
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="fewer points, shorter runs (default; < 15 min on 2 cores)")
    size.add_argument("--full", action="store_true", help="publication precision (relative error of T* < 0.5%% per point)")
    size.add_argument("--theory-only", action="store_true", help="draw the theory lines only (seconds)")
    parser.add_argument("--figure", type=int, action="append", metavar="K", help="only figure K (repeatable; 1..10)")
    parser.add_argument("--out", default="results", help="output folder (default: results)")
    parser.add_argument("--study", choices=STUDIES, default=None,
                        help="a study beyond the paper instead of its figures: 'diffusion' (D* from theory, DSMC "
                             "and MD), 'shear' (η* and the uniform-shear rheology from theory, DSMC and MD); "
                             "docs/studies.md")
    parser.add_argument("--maxwellian-only", action="store_true",
                        help="draw only the paper's Maxwellian theory lines (default: also the first-Sonine lines, dashed)")
    add_executor_arguments(parser)
    parser.set_defaults(handler=command_reproduce)


#: The studies ``--study`` runs.
STUDIES = ("diffusion", "shear")


def command_reproduce(args) -> int:
    if args.study is not None:
        return command_study(args)
    # here, not at the top: `import deltamix.cli` loads neither the paper's figures nor the store
    from ..paper.figures import FIGURES
    from ..paper.reproduce import PRESETS, reproduce
    from ..engines.interrupt import terminations_interrupt
    from ..sweeps.runner import SweepWriteError

    figures = args.figure or list(FIGURES) + [10]
    unknown = [k for k in figures if k not in FIGURES and k != 10]
    if unknown:
        raise UsageError(f"--figure: must be in 1..10, got {unknown[0]}")
    preset = None if args.theory_only else PRESETS["full" if args.full else "quick"]
    approximations = ("maxwellian",) if args.maxwellian_only else ("maxwellian", "sonine")
    out = Path(args.out)
    problem = writable_directory(out / "runs" if preset is not None else out)
    if problem is not None:
        raise UsageError(f"--out: cannot write the results into {out}: {problem}")
    start = time.perf_counter()
    executor = None
    if preset is not None and (args.scheduler or args.slurm):
        try:
            executor = executor_from_arguments(args)
        except MissingExtra as error:
            raise UsageError(str(error)) from None
    try:
        with terminations_interrupt():  # SIGTERM, SIGHUP: stop the sweep as Ctrl-C does (resumable)
            reproduce(out, sorted(set(figures)), preset=preset, executor=executor,
                      workers=args.workers, approximations=approximations)
    except SweepWriteError as error:  # a full disk: the sweep stopped at the first failed write
        sys.stderr.write(f"deltamix reproduce: {error}\n")
        return EXIT_NO_RESULT
    finally:
        if executor is not None:
            executor.shutdown()
    print(f"deltamix reproduce ({'theory only' if preset is None else preset.name}): {len(set(figures))} figure(s) "
          f"in {time.perf_counter() - start:.1f} s -> {args.out}", file=sys.stderr)
    return 0


def command_study(args) -> int:
    """``--study diffusion|shear``: its sweep, figures and report into ``--out``."""
    import importlib

    from ..engines.interrupt import terminations_interrupt
    from ..sweeps.runner import SweepWriteError

    study = importlib.import_module(f"..paper.{args.study}_study", __package__)
    PRESETS, run_study = study.PRESETS, study.run_study

    for option, given in (("--figure", args.figure), ("--theory-only", args.theory_only),
                          ("--maxwellian-only", args.maxwellian_only)):
        if given:
            raise UsageError(f"{option}: applies to the paper's figures, not to --study {args.study}")
    preset = PRESETS["full" if args.full else "quick"]
    out = Path(args.out)
    problem = writable_directory(out / "runs")
    if problem is not None:
        raise UsageError(f"--out: cannot write the results into {out}: {problem}")
    start = time.perf_counter()
    executor = None
    if args.scheduler or args.slurm:
        try:
            executor = executor_from_arguments(args)
        except MissingExtra as error:
            raise UsageError(str(error)) from None
    try:
        with terminations_interrupt():
            run_study(out, preset, executor=executor, workers=args.workers)
    except SweepWriteError as error:
        sys.stderr.write(f"deltamix reproduce: {error}\n")
        return EXIT_NO_RESULT
    finally:
        if executor is not None:
            executor.shutdown()
    print(f"deltamix reproduce --study {args.study} ({preset.name}) in {time.perf_counter() - start:.1f} s "
          f"-> {args.out}", file=sys.stderr)
    return 0
