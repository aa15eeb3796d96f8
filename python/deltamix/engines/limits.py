"""What a run may ask of the engines and of the machine, checked before anything is allocated:
the planned number of collisions (counted in 64 bits by the engines) and the memory N particles
need against the memory the machine has available. One place for both engines.

The bytes per particle are measured by bench/peak_memory.py (the peak resident memory of a
fresh process that builds the simulation through the public API, runs it and builds its result,
VmHWM; its growth from 10⁴ to 10⁶ particles divided by the particles added), for the densest
case of each engine and dimension, with a margin: they include the engines' work arrays (DSMC:
velocities, species, the majorant's tail lists and candidate batches; MD: the 128-byte particle
record, the event calendar, cells and neighbour lists, the preparation's and the renumbering's
temporaries), not only the state. The interpreter and libraries add a fixed share.
"""

from __future__ import annotations

import os
from typing import Optional

__all__ = ["MAX_COLLISIONS", "BYTES_PER_PARTICLE", "BASE_BYTES", "COOLING_FLOOR", "planned_collisions", "available_memory",
           "check_memory", "check_series_memory", "cooled_to_floor"]

#: The most collisions one run may plan: the engines count them in 64 bits.
MAX_COLLISIONS = 2**63 - 1

#: The measured growth of the peak per added particle (bytes; bench/peak_memory.py, 10⁴ → 10⁶
#: particles, 2026-12-18): DSMC the paper's Case I; MD its densest default cases, disks at
#: φ = 0.6 (cells) and spheres at φ = 0.45 (neighbour lists of 24 slots: the largest).
MEASURED_BYTES_PER_PARTICLE = {("dsmc", 2): 20, ("dsmc", 3): 28, ("md", 2): 224, ("md", 3): 347}

#: Bytes per particle, by engine and dimension: the measured growth with a margin of 15 %
#: (sizes of the calendar's and the lists' arrays move in powers of two with N).
BYTES_PER_PARTICLE = {key: int(-(-value * 115 // 100)) for key, value in MEASURED_BYTES_PER_PARTICLE.items()}

#: The fixed share of a run's peak (the interpreter, numpy, the extension; measured ~60 MB).
BASE_BYTES = 80_000_000


#: How far an undriven gas (the homogeneous cooling state) is followed: down to this fraction of
#: its initial temperature, 24 decades. The total momentum is zero only to rounding, ~1e-16 of
#: the initial thermal velocity; a gas cooled to ~1e-32 of its temperature moves with that
#: residual drift and its relative velocities are rounding noise, so the cooling stops there
#: and collisions become rare (measured: both engines stall at T/T(0) ≈ 1e-34). The floor stays
#: 8 decades above that.
COOLING_FLOOR = 1e-24


def cooled_to_floor(temperatures) -> bool:
    """True when the last of the total temperatures sampled (first to last) has fallen below
    :data:`COOLING_FLOOR` times the first: a homogeneous cooling run ends there."""
    return len(temperatures) >= 2 and float(temperatures[-1]) < COOLING_FLOOR * float(temperatures[0])


def cooling_floor_note(collisions_per_particle: float) -> str:
    """What a homogeneous cooling run that ended at the floor says (JSON ``stopped_early``)."""
    return (f"the gas cooled to {COOLING_FLOOR:g} of its initial temperature after {collisions_per_particle:.6g} "
            "collisions per particle, as far as double precision follows it (the total momentum is zero only to "
            "rounding); the run ends there")


def planned_collisions(collisions_per_particle: float, particles: int) -> int:
    """``round(C N/2)``, the collisions of a run of C per particle (at least 1); ValueError naming
    ``collisions_per_particle`` when that exceeds :data:`MAX_COLLISIONS`."""
    total = float(collisions_per_particle) * int(particles) / 2.0
    if not total < MAX_COLLISIONS:
        raise ValueError(f"collisions_per_particle: C·N/2 must be at most 2^63 - 1 collisions in all; "
                         f"C = {float(collisions_per_particle):g} with N = {int(particles)} gives {total:.3g}")
    return max(1, int(round(total)))


def available_memory() -> Optional[int]:
    """Bytes of memory available to a new allocation (``MemAvailable`` of /proc/meminfo, else
    the free physical pages), or None where neither can be read."""
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - platforms without sysconf
        return None


def _size(count: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if count >= scale:
            return f"{count / scale:.3g} {unit}"
    return f"{count / 1e3:.3g} kB"


def check_memory(engine: str, dim: int, particles: int) -> int:
    """The estimated peak bytes of a run of ``particles`` particles (:data:`BASE_BYTES` plus
    :data:`BYTES_PER_PARTICLE` each); ValueError naming ``particles``, with the estimate and
    what the machine has, when it exceeds the available memory."""
    per_particle = BYTES_PER_PARTICLE[(engine, dim)]
    needed = BASE_BYTES + per_particle * int(particles)
    available = available_memory()
    if available is not None and needed > available:
        raise ValueError(
            f"particles: N = {int(particles)} needs about {_size(needed)} ({per_particle} bytes per particle, "
            f"{engine.upper() if engine == 'md' else 'DSMC'}, d = {dim}), but this machine has {_size(available)} available")
    return needed


def check_series_memory(collisions_per_particle: float, samples_per_collision_per_particle: float, species: int) -> float:
    """The bytes the time series of a run of ``collisions_per_particle`` keeps (a sample holds the
    time, per species T_i and κ_i at the instant and over the window, the contact sums and the
    cumulative pair counts: ``8 (2 + 4s + 2s² + s(s+1)/2)`` bytes at most); ValueError naming
    ``collisions_per_particle``, with the estimate and what the machine has, when it exceeds the
    available memory — a run that could only end in running out of memory is refused before it
    starts."""
    samples = float(collisions_per_particle) * float(samples_per_collision_per_particle)
    per_sample = 8 * (2 + 4 * species + 2 * species**2 + species * (species + 1) // 2)
    needed = samples * per_sample
    available = available_memory()
    if available is not None and needed > available:
        raise ValueError(
            f"collisions_per_particle: a run of {collisions_per_particle:g} collisions per particle keeps about "
            f"{samples:.3g} samples of its time series ({_size(needed)}), but this machine has {_size(available)} "
            "available; run fewer collisions per particle")
    return needed
