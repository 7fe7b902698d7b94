"""Progress bars on stderr, and a silent stand-in with the same interface."""
from __future__ import annotations

import sys
import time


class ProgressBar:
    """``bar(done, total)`` redraws one line on stderr: count, percent, rate and time left."""

    def __init__(self, label: str, stream=sys.stderr) -> None:
        self.label, self.stream, self.start = label, stream, time.monotonic()
        self._last = 0.0

    def __call__(self, done: int, total: int) -> None:
        now = time.monotonic()
        if done < total and now - self._last < 0.5:
            return
        self._last = now
        elapsed = now - self.start
        rate = done / elapsed if elapsed > 0 else 0.0
        left = (total - done) / rate if rate > 0 else float("nan")
        width = 30
        filled = int(width * done / max(total, 1))
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total} "
                          f"{rate:.1f}/s, {left:.0f} s left ")
        if done >= total:
            self.stream.write(f"\r{self.label}: {total} done in {elapsed:.1f} s{' ' * 30}\n")
        self.stream.flush()


class NoProgress:
    """The null object: same call, no output."""

    def __call__(self, done: int, total: int) -> None:
        pass


def progress_for(label: str, quiet: bool):
    """A :class:`ProgressBar`, or :class:`NoProgress` when ``quiet``."""
    return NoProgress() if quiet else ProgressBar(label)
