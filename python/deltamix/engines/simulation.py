"""What ``dsmc.Simulation`` and ``md.Simulation`` share: one API shape for both engines.

A simulation wraps one engine of the Rust core (``self._engine``) and the
:class:`~deltamix.system.System` it simulates (``self.system``). Both engines are driven with
the same verbs (``run``, ``result``, ``save_checkpoint``, ``load_checkpoint``) and show the same
state as properties; each engine module adds what is its own (MD: positions, the box,
snapshots; DSMC: the run's plan, the speed histograms).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from . import checkpoint as _checkpoint

__all__ = ["EngineSimulation", "read_only"]


def read_only(array: np.ndarray) -> np.ndarray:
    """The array, marked read-only: a simulation's state is shown, never changed from outside."""
    array.flags.writeable = False
    return array


class EngineSimulation(ABC):
    """The base of both engines' ``Simulation``: each engine module implements
    :meth:`checkpoint_bytes` and :meth:`from_checkpoint_bytes`; the rest is shared."""

    _engine: Any

    @property
    def particles(self) -> int:
        """N, the number of simulated particles."""
        return self._engine.particles

    @property
    def dim(self) -> int:
        """2 (disks) or 3 (spheres)."""
        return self._engine.dim

    @property
    def time(self) -> float:
        """Time now, in the system's time unit."""
        return self._engine.time

    @property
    def collisions(self) -> int:
        """Pair collisions so far."""
        return self._engine.collisions

    def same_state(self, other: "EngineSimulation") -> bool:
        """True if both engines are in exactly the same state (every bit)."""
        return self._engine.same_state(other._engine)

    @abstractmethod
    def checkpoint_bytes(self) -> bytes:
        """The whole state as the bytes of one deltamix checkpoint."""

    @classmethod
    @abstractmethod
    def from_checkpoint_bytes(cls, data: bytes) -> "EngineSimulation":
        """The simulation of :meth:`checkpoint_bytes`' bytes."""

    def save_checkpoint(self, path: Union[str, Path]) -> None:
        """Writes the whole state (engine, system, bookkeeping) atomically: temporary file,
        fsync, rename. :meth:`load_checkpoint` continues it bit for bit."""
        _checkpoint.write(path, self.checkpoint_bytes())

    @classmethod
    def load_checkpoint(cls, path: Union[str, Path]):
        """Restores a simulation written by :meth:`save_checkpoint`."""
        return cls.from_checkpoint_bytes(_checkpoint.read(path))

    @classmethod
    def resumed(cls, path: Union[str, Path], system=None, particles: Optional[int] = None,
                seed: Optional[int] = None):
        """The simulation of the checkpoint ``path``, ready to go on: ``system``, ``particles``
        and ``seed`` may be left out (the checkpoint has them) and, given, must be its own;
        ValueError naming the field otherwise."""
        simulation = cls.load_checkpoint(path)
        if system is not None and simulation.system != system:
            raise ValueError(f"resume: the checkpoint {path} holds a different system than the one given")
        if particles is not None and simulation.particles != particles:
            raise ValueError(f"particles: the checkpoint {path} has N = {simulation.particles}, got {particles}")
        if seed is not None and seed != simulation.seed:
            raise ValueError(f"seed: a resumed run continues its checkpoint's random stream, seed {simulation.seed}; "
                             f"got {seed}: leave the seed out (or give the checkpoint's)")
        simulation.interrupted = False
        return simulation
