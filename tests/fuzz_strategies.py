"""Hypothesis strategies of the fuzzing harness (tests/test_fuzz.py): system files (valid and
invalid TOML) and the command lines of ``deltamix theory``, ``dsmc``, ``md`` and ``reproduce``.

Every strategy mixes values an engine accepts with values it must refuse (wrong types, NaN,
±inf, huge and tiny numbers, unicode). Accepted runs are kept tiny — at most 64 particles and a
few collisions per particle — so that a valid engine run takes milliseconds; sizes are either
tiny or far beyond any memory (refused before allocation), never in between.
"""

from __future__ import annotations

import datetime
import math
from typing import Optional

import tomli_w
from hypothesis import strategies as st

# -- numbers ---------------------------------------------------------------------------------------

#: Numbers no field accepts as finite: NaN and ±inf, and the non-numbers TOML can carry.
NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf])
WRONG_TYPES = st.one_of(
    st.text(max_size=8), st.booleans(), st.lists(st.integers(-3, 3), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(0, 3), max_size=2),
    st.just(datetime.date(2020, 11, 9)),
)
#: Extremes: huge, tiny, subnormal, zero, negative, big integers.
EXTREMES = st.sampled_from([0, 0.0, -0.0, -1, -1e-300, 1e-300, 5e-324, 1e-30, 1e30, 1e300, 1.7976931348623157e308,
                            2**63, -(2**63), 2**64 + 1])


def any_number():
    """Any float or integer, including NaN, ±inf and the extremes."""
    return st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**20, 10**20), EXTREMES)


def field(good, wild: float = 0.1):
    """Mostly ``good``; sometimes a wrong type, a non-finite number or an extreme."""
    return st.one_of(good, good, good, good, NON_FINITE, EXTREMES, WRONG_TYPES, any_number()) if wild else good


# -- system files ------------------------------------------------------------------------------

def _matrix(draw, s: int, entry, wild: bool):
    """A scalar or a symmetric s×s matrix of ``entry``; sometimes a wrong shape or asymmetric."""
    kind = draw(st.sampled_from(["scalar", "scalar", "matrix", "matrix"] + (["shape", "asymmetric"] if wild else [])))
    if kind == "scalar":
        return draw(field(entry) if wild else entry)
    if kind == "shape":
        rows = draw(st.integers(0, 5))
        return [[draw(entry) for _ in range(draw(st.integers(0, 5)))] for _ in range(rows)]
    upper = {(i, j): draw(field(entry) if wild else entry) for i in range(s) for j in range(i, s)}
    matrix = [[upper[min(i, j), max(i, j)] for j in range(s)] for i in range(s)]
    if kind == "asymmetric" and s > 1:
        matrix[0][1] = draw(entry)
    return matrix


@st.composite
def system_dicts(draw, wild: bool = True, engine: bool = False):
    """The mapping of a system file. ``wild``: any field may be missing, mistyped, non-finite or
    out of range, and unknown keys (unicode too) appear. ``engine``: a system an engine runs in
    milliseconds when valid (moderate numbers, φ ≤ 0.3)."""
    s = draw(st.integers(1, 4))
    dim = draw(st.sampled_from([2, 3]) if not wild else st.one_of(st.sampled_from([2, 3, 2, 3, 2, 3, 1, 4, 0, -2]),
                                                                    st.just(2.0), st.just("3"), st.just(True)))
    moderate = st.floats(0.2, 5.0)
    species = []
    raw = [draw(st.floats(0.05, 1.0)) for _ in range(s)]
    equal = draw(st.booleans())
    for i in range(s):
        fraction = 1.0 / s if equal else raw[i] / sum(raw)
        entry = {"mass": draw(field(moderate) if wild else moderate),
                 "diameter": draw(field(moderate) if wild else moderate),
                 "fraction": draw(field(st.just(fraction)) if wild else st.just(fraction))}
        if wild and draw(st.integers(0, 9)) == 0:
            del entry[draw(st.sampled_from(sorted(entry)))]
        if wild and draw(st.integers(0, 14)) == 0:
            entry[draw(st.text(min_size=1, max_size=6))] = draw(st.integers(0, 9))
        species.append(entry)
    phi_good = st.one_of(st.just(0.0), st.floats(0.001, 0.3 if engine else 0.6))
    data = {"dim": dim, "phi": draw(field(phi_good) if wild else phi_good), "species": species,
            "collisions": {"alpha": _matrix(draw, s, st.floats(0.3, 1.0), wild),
                           "delta": _matrix(draw, s, st.one_of(st.just(0.0), st.floats(0.0, 3.0)), wild)}}
    if wild:
        for key in ("dim", "phi", "species", "collisions"):
            if draw(st.integers(0, 14)) == 0:
                del data[key]
        if "collisions" in data:
            if draw(st.integers(0, 14)) == 0:
                data["collisions"] = {}
            elif draw(st.integers(0, 14)) == 0:
                del data["collisions"][draw(st.sampled_from(["alpha", "delta"]))]
        if draw(st.integers(0, 9)) == 0:
            data["chi"] = _matrix(draw, s, st.floats(0.5, 3.0), wild)
        if draw(st.integers(0, 14)) == 0:
            data[draw(st.text(min_size=1, max_size=6))] = draw(st.one_of(st.text(max_size=5), st.integers()))
        if draw(st.integers(0, 19)) == 0:
            data["species"] = draw(st.sampled_from([[], {}, "A", 3]))
    return data


@st.composite
def system_texts(draw, wild: bool = True, engine: bool = False) -> str:
    """A system file's text: TOML of :func:`system_dicts`, or (wild) broken TOML."""
    text = tomli_w.dumps(draw(system_dicts(wild=wild, engine=engine)))
    if wild:
        damage = draw(st.integers(0, 19))
        if damage == 0:
            text = text[:draw(st.integers(0, len(text)))]
        elif damage == 1:
            text = draw(st.text(max_size=60))
        elif damage == 2:
            text = text.replace("=", draw(st.sampled_from([":", "==", ""])), 1)
    return text


# -- command lines ---------------------------------------------------------------------------------

def numbers_as_text(good):
    """An option's value as typed: a good value, or junk (non-numbers, NaN, inf, huge, empty, unicode)."""
    junk = st.one_of(st.sampled_from(["nan", "inf", "-inf", "1e309", "-1", "0", "", " ", "1e30", "0x10", "١٢",
                                      "3.5", "1_000", "²", "--", "-0"]),
                     st.text(max_size=6), st.integers(-10**25, 10**25).map(str), st.floats().map(repr))
    return st.one_of(good, good, good, junk)


TINY_PARTICLES = st.integers(2, 64).map(str)
#: Tiny (runs in ms) or beyond any machine's memory (refused before allocation); never between.
PARTICLES = numbers_as_text(st.one_of(TINY_PARTICLES, TINY_PARTICLES, TINY_PARTICLES,
                                      st.sampled_from(["4000000000", "4294967295", "4294967296", "1000000000000",
                                                       "18446744073709551616"])))
COLLISIONS = numbers_as_text(st.one_of(st.floats(0.001, 4.0).map(lambda c: f"{c:.4g}"),
                                       st.sampled_from(["1e20", "1e30", "1e300", "9.3e18"])))
SEEDS = numbers_as_text(st.one_of(st.integers(0, 2**64 - 1).map(str), st.sampled_from([str(2**64), str(2**80)])))
JUNK_TOKENS = st.one_of(st.sampled_from(["--unknown", "-x", "--json=1", "--particles", "--seed", "extra.toml", "--",
                                         "-", "—json"]), st.text(min_size=1, max_size=6))


@st.composite
def run_arguments(draw, engine: str, paths: dict) -> "tuple[list, list]":
    """``deltamix dsmc|md`` arguments and the files it may write (relative to the case's folder).
    ``paths``: ``system`` (this case's system file), ``checkpoint`` (a real checkpoint of a tiny
    run of this engine, read-only), ``garbage`` (a file that is not a checkpoint)."""
    argv, outputs = [engine], []
    resume = draw(st.integers(0, 7)) == 0
    if resume:
        argv += ["--resume", draw(st.sampled_from([paths["checkpoint"], paths["checkpoint"], paths["garbage"],
                                                   paths["system"], "missing.ckpt", paths["other_checkpoint"]]))]
    if not resume or draw(st.integers(0, 3)) == 0:
        argv.append(draw(st.sampled_from([paths["system"]] * 8 + ["missing.toml", ".", paths["garbage"]])))
    if not resume or draw(st.integers(0, 3)) == 0:
        if draw(st.integers(0, 19)):
            argv += ["--particles", draw(PARTICLES)]
    if draw(st.integers(0, 19)):
        argv += ["--collisions-per-particle", draw(COLLISIONS)]
    if draw(st.integers(0, 3)) == 0:
        argv += ["--seed", draw(SEEDS)]
    if draw(st.booleans()):
        argv.append("--json")
    if draw(st.integers(0, 4)) == 0:
        name = draw(st.sampled_from(["run.ckpt", "out/run.ckpt", "run", "ü.ckpt", "missing/dir/run.ckpt"]))
        argv += ["--checkpoint", name]
        outputs.append(name)
    if draw(st.integers(0, 5)) == 0:  # uniform shear: good rates, 0, and the refused ones
        argv += ["--shear-rate", draw(st.sampled_from(["0.05", "0.5", "0", "3", "-0.1", "nan", "inf", "1e308", "x", ""]))]
    if engine == "md":
        if draw(st.integers(0, 6)) == 0:
            name = draw(st.sampled_from(["h.csv", "h.txt", "missing/h.csv"]))
            argv += ["--helfand", name]
            outputs.append(name)
        if draw(st.integers(0, 4)) == 0:
            name = draw(st.sampled_from(["s.gsd", "s.GSD", "s.txt", "s", "missing/s.gsd"]))
            argv += ["--snapshots", name]
            outputs.append(name)
        if draw(st.integers(0, 6)) == 0:
            argv += ["--snapshot-every", draw(numbers_as_text(st.floats(0.5, 3.0).map(lambda c: f"{c:.3g}")))]
        if draw(st.integers(0, 4)) == 0:
            name = draw(st.sampled_from(["g.csv", "g.CSV", "g.dat", "missing/g.csv"]))
            argv += ["--gij", name]
            outputs.append(name)
    if draw(st.integers(0, 9)) == 0:
        argv.insert(draw(st.integers(1, len(argv))), draw(JUNK_TOKENS))
    return argv, outputs


@st.composite
def theory_arguments(draw, system: str) -> list:
    """``deltamix theory`` arguments: the approximation, --json, --vary with good and bad specs."""
    argv = ["theory", draw(st.sampled_from([system] * 6 + ["missing.toml", "."]))]
    if draw(st.booleans()):
        argv += ["--approximation", draw(st.sampled_from(["maxwellian", "sonine", "sonine2", "sonine3", "", "MAXWELLIAN"]))]
    if draw(st.booleans()):
        argv.append("--json")
    if draw(st.booleans()):
        name = draw(st.sampled_from(["alpha", "delta", "phi", "mass_ratio", "diameter_ratio", "x1", "alpha_12",
                                     "delta_11", "alpha_21", "alpha_15", "delta_00", "beta", "ϕ", ""]))
        start, stop = draw(COLLISIONS), draw(numbers_as_text(st.floats(0.05, 1.0).map(lambda v: f"{v:.3g}")))
        count = draw(numbers_as_text(st.integers(1, 6).map(str)))
        tail = draw(st.sampled_from(["", "", ":log", ":lin", ":log:x"]))
        argv += ["--vary", draw(st.sampled_from([f"{name}={start}:{stop}:{count}{tail}", f"{name}={start}:{stop}",
                                                 f"{name}", f"{name}={start}:{stop}:{count}{tail}"]))]
    if draw(st.integers(0, 9)) == 0:
        argv.insert(draw(st.integers(1, len(argv))), draw(JUNK_TOKENS))
    return argv


@st.composite
def reproduce_arguments(draw) -> list:
    """``deltamix reproduce`` arguments (checked at the argument level: the test replaces the
    reproduction itself by a stub)."""
    argv = ["reproduce"]
    for flag in ("--quick", "--full", "--theory-only", "--maxwellian-only"):
        if draw(st.integers(0, 3)) == 0:
            argv.append(flag)
    for _ in range(draw(st.integers(0, 3))):
        argv += ["--figure", draw(numbers_as_text(st.integers(0, 12).map(str)))]
    if draw(st.integers(0, 2)) == 0:
        argv += ["--out", draw(st.sampled_from(["results", "ü/out", "missing/deeper", "system.toml"]))]
    if draw(st.integers(0, 3)) == 0:
        argv += ["--workers", draw(numbers_as_text(st.integers(1, 4).map(str)))]
    if draw(st.integers(0, 5)) == 0:
        argv += ["--slurm"]
    for option, good in (("--slurm-cores", st.integers(1, 8).map(str)),
                         ("--slurm-memory", st.sampled_from(["4GB", "500MB", "1 GiB"])),
                         ("--slurm-walltime", st.sampled_from(["30", "01:00:00", "1-00", "2-03:04:05"])),
                         ("--slurm-jobs", st.integers(1, 8).map(str)), ("--slurm-queue", st.just("short"))):
        if draw(st.integers(0, 7)) == 0:
            argv += [option, draw(numbers_as_text(good))]
    if draw(st.integers(0, 9)) == 0:
        argv.insert(draw(st.integers(1, len(argv))), draw(JUNK_TOKENS))
    return argv


def output_names(outputs) -> "set[str]":
    """The top-level names in a case's folder that the requested outputs may create."""
    return {name.split("/")[0] for name in outputs}


def optional(value: Optional[str]) -> list:
    return [] if value is None else [value]


@st.composite
def valid_run_arguments(draw, engine: str, diffusion: bool = True) -> "tuple[list, list]":
    """A valid ``deltamix dsmc|md`` command line of a tiny run (milliseconds), with the optional
    outputs each engine writes (``diffusion`` False: without --vacf/--msd); the system file is
    ``system.toml``."""
    argv = [engine, "system.toml", "--particles", str(draw(st.integers(8, 120) if engine == "dsmc" else st.integers(40, 400))),
            "--collisions-per-particle", f"{draw(st.floats(0.2, 3.0)):.3g}", "--seed", str(draw(st.integers(0, 2**32))),
            "--json"]
    outputs = []
    optional_files = [("--checkpoint", "run.ckpt")] + ([("--vacf", "vacf.csv")] if diffusion else [])
    if engine == "md":
        optional_files += [("--gij", "g.csv"), ("--snapshots", "s.gsd")] + ([("--msd", "msd.csv")] if diffusion else [])
    for option, name in optional_files:
        if draw(st.integers(0, 3)) == 0:
            argv += [option, name]
            outputs.append(name)
    return argv, outputs

