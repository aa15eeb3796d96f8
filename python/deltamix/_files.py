"""Atomic file writes, the one place the package does them.

A file is written to a temporary name beside its target (same directory, so the rename cannot
cross filesystems), flushed to disk, and renamed over the target: a reader or a crash sees the
old file or the new one, never a part. The temporary file is created with mode ``0o666``, so
the process's umask applies as for any new file (``tempfile.mkstemp`` would give ``0o600``);
it is removed if anything fails. Kept by hand: the standard library has no atomic write, and
the small packages that offer one (atomicwrites, now archived) add nothing these 60 lines do not.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
from pathlib import Path
from typing import IO, Iterator, Optional, Union

__all__ = ["atomic_path", "atomic_open", "write_atomically", "copy_atomically", "fsync_directory",
           "apply_umask"]

PathLike = Union[str, os.PathLike]


def fsync_directory(path: PathLike) -> None:
    """Flushes a directory's entries (a rename into it) to disk; a no-op where directories
    cannot be opened."""
    if os.name != "posix":
        return
    try:
        descriptor = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory handles
        return
    try:
        os.fsync(descriptor)
    finally:
        os.close(descriptor)


def apply_umask(path: PathLike) -> None:
    """Gives a file another library created (e.g. gsd, which uses ``0o640``) the mode of a new
    file of this process, ``0o666 & ~umask``."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def _temporary_beside(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


@contextlib.contextmanager
def atomic_path(path: PathLike, *, sync: bool = True) -> Iterator[Path]:
    """Yields a temporary path beside ``path`` for the caller to write (by any means); on leaving
    the block without error the file is synced and renamed over ``path``, else removed."""
    path = Path(path)
    temporary = _temporary_beside(path)
    try:
        yield temporary
        if sync:
            with open(temporary, "rb") as handle:
                os.fsync(handle.fileno())
        os.replace(temporary, path)
    finally:
        if os.path.lexists(temporary):
            os.unlink(temporary)
    if sync:
        fsync_directory(path.resolve().parent)


@contextlib.contextmanager
def atomic_open(path: PathLike, mode: str = "w", *, encoding: Optional[str] = "utf-8",
                newline: Optional[str] = None, sync: bool = True) -> Iterator[IO]:
    """``open(path, mode)`` of a file that appears at ``path`` only once the block completes:
    ``mode`` "w" (text) or "wb" (bytes)."""
    if mode not in ("w", "wb"):
        raise ValueError(f"mode: must be 'w' or 'wb', got {mode!r}")
    with atomic_path(path, sync=sync) as temporary:
        descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        binary = mode == "wb"
        with open(descriptor, mode, encoding=None if binary else encoding, newline=None if binary else newline) as handle:
            yield handle
            handle.flush()


def write_atomically(path: PathLike, data: Union[bytes, str], *, sync: bool = True) -> Path:
    """Writes ``data`` (bytes, or text as UTF-8) to ``path`` atomically; returns the path."""
    binary = isinstance(data, (bytes, bytearray, memoryview))
    with atomic_open(path, "wb" if binary else "w", newline="" if not binary else None, sync=sync) as handle:
        handle.write(data)
    return Path(path)


def copy_atomically(source: PathLike, path: PathLike, *, sync: bool = True) -> Path:
    """Copies the file ``source`` to ``path`` atomically; returns the path."""
    with atomic_path(path, sync=sync) as temporary:
        shutil.copyfile(source, temporary)
    return Path(path)
