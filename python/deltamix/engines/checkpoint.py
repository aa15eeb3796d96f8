"""What the engines' checkpoints share on the Python side: the error, reading the file, and
decoding the container's metadata (JSON with the system). The container itself is the Rust
core's (``crates/core/src/checkpoint.rs``: magic, kind, serde payload, CRC-32), for both engines."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable, Dict, Tuple, Union

from .._files import write_atomically
from ..system import System

__all__ = ["CheckpointError", "read", "write", "decode"]


class CheckpointError(ValueError):
    """A checkpoint file that cannot be read (missing, truncated, damaged, of another engine)."""


def read(path: Union[str, Path]) -> bytes:
    """The bytes of a checkpoint file; CheckpointError (one line) when it cannot be read."""
    try:
        return Path(path).read_bytes()
    except OSError as error:
        raise CheckpointError(f"checkpoint: cannot read {path}: {error.strerror}") from None


def write(path: Union[str, Path], data: bytes) -> None:
    """Writes a checkpoint atomically (temporary file, fsync, rename)."""
    write_atomically(Path(path), data)


def decode(restore: Callable[[bytes], Tuple[Any, str]], data: bytes) -> Tuple[Any, Dict[str, Any], System]:
    """``(engine, metadata, system)`` from checkpoint bytes: ``restore`` is the binding's
    (``_core.MdSimulation.restore``, ``_core.Dsmc.restore``), which checks the container and the
    state; the metadata is the JSON the engine module wrote, with the system under ``system``."""
    try:
        engine, text = restore(bytes(data))
    except ValueError as error:
        raise CheckpointError(str(error)) from None
    try:
        metadata = json.loads(text)
        system = System.from_dict(metadata["system"])
    except (ValueError, KeyError, TypeError) as error:
        raise CheckpointError(f"checkpoint: unreadable ({error})") from None
    return engine, metadata, system
