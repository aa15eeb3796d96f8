"""The collision-count progress bar of the simulation commands (stderr), shared by DSMC and MD."""

from __future__ import annotations

import math
import sys
import time
from typing import Optional, TextIO


class CollisionProgress:
    """``bar(done, total)`` redraws ``label [####....] 42.0%  done/total collisions  elapsed  ETA``
    at most every half second; ``close()`` ends the line. Silent unless ``enabled`` (by default:
    when the stream is a terminal)."""

    width = 30

    def __init__(self, label: str, stream: Optional[TextIO] = None, enabled: Optional[bool] = None):
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.start = time.monotonic()
        self.last = -1.0
        self.drawn = False

    def __call__(self, done: int, total: int, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self.last < 0.5 and done < total:
            return
        self.last = now
        fraction = done / total if total else 1.0
        elapsed = now - self.start
        eta = elapsed * (1.0 - fraction) / fraction if fraction > 0 else float("nan")
        filled = int(self.width * fraction)
        eta_text = f"{eta:.0f} s" if math.isfinite(eta) else "? s"
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {100 * fraction:5.1f}%  "
                          f"{done:.3e}/{total:.3e} collisions  {elapsed:.0f} s elapsed  ETA {eta_text}")
        self.stream.flush()
        self.drawn = True

    def close(self) -> None:
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()
            self.drawn = False
