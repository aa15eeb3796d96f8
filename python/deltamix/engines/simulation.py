"""What ``dsmc.Simulation`` and ``md.Simulation`` share: one API shape for both engines.

A simulation wraps one engine of the Rust core (``self._engine``) and the
:class:`~deltamix.system.System` it simulates (``self.system``). Both engines are driven with
the same verbs (``run``, ``result``, ``save_checkpoint``, ``load_checkpoint``) and show the same
state as properties; each engine module adds what is its own (MD: positions, the box,
snapshots; DSMC: the run's plan, the speed histograms).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Union

import numpy as np

from . import checkpoint as _checkpoint

__all__ = ["EngineSimulation", "read_only"]


def read_only(array: np.ndarray) -> np.ndarray:
    """The array, marked read-only: a simulation's state is shown, never changed from outside."""
    array.flags.writeable = False
    return array


class EngineSimulation:
    """The base of both engines' ``Simulation``; subclasses provide ``checkpoint_bytes()`` and
    the classmethod ``from_checkpoint_bytes(data)``."""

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

    def checkpoint_bytes(self) -> bytes:  # pragma: no cover - every engine module defines it
        raise NotImplementedError

    @classmethod
    def from_checkpoint_bytes(cls, data: bytes) -> "EngineSimulation":  # pragma: no cover
        raise NotImplementedError

    def save_checkpoint(self, path: Union[str, Path]) -> None:
        """Writes the whole state (engine, system, bookkeeping) atomically: temporary file,
        fsync, rename. :meth:`load_checkpoint` continues it bit for bit."""
        _checkpoint.write(path, self.checkpoint_bytes())

    @classmethod
    def load_checkpoint(cls, path: Union[str, Path]):
        """Restores a simulation written by :meth:`save_checkpoint`."""
        return cls.from_checkpoint_bytes(_checkpoint.read(path))
