"""
Where a frame's time goes: wall seconds and calls per named stage of the method.

The mapper and each node keep one :class:`StageTimes`; ``with times.stage('range_fft'):`` adds
the block's wall time to its stage. The offline mapper writes them to ``stats.json``
(``stage_seconds``, ``stage_calls``), the nodes publish them on ``/diagnostics``
(``stage_<name>_s`` and ``stage_<name>_calls``), and ``bench/pipeline.py`` prints them per frame
and radar. A stage costs two clock reads and a lock (well under a microsecond).
:class:`BusyTime` counts the wall time in which any of several frames side by side is in
progress (the SAR node's projectors).
"""

from __future__ import annotations

from contextlib import contextmanager
import threading
import time


class StageTimes:
    """Seconds [s] and calls per stage, summed since the start (thread safe)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self._lock = threading.Lock()

    @contextmanager
    def stage(self, name: str):
        """Add the wall time of the ``with`` block to stage ``name``."""
        start = time.perf_counter()
        try:
            yield
        finally:
            self.add(name, time.perf_counter() - start)

    def add(self, name: str, seconds: float) -> None:
        """Add ``seconds`` [s] and one call to stage ``name``."""
        with self._lock:
            self.seconds[name] = self.seconds.get(name, 0.0) + seconds
            self.calls[name] = self.calls.get(name, 0) + 1

    def snapshot(self) -> dict[str, tuple[float, int]]:
        """Return {stage: (seconds [s], calls)} as they stand."""
        with self._lock:
            return {k: (v, self.calls[k]) for k, v in self.seconds.items()}

    def watch_on(self, diag) -> None:
        """Publish each stage's seconds and calls with ``diag`` (a node's Diagnostics)."""
        diag.watch_many(self._diagnostic_values)

    def _diagnostic_values(self) -> dict[str, float]:
        out = {}
        for name, (seconds, calls) in self.snapshot().items():
            out[f'stage_{name}_s'], out[f'stage_{name}_calls'] = seconds, calls
        return out


class BusyTime:
    """Wall time in which at least one frame is in progress [s] (the caller holds a lock)."""

    def __init__(self) -> None:
        self.active, self.total, self.since, self.reported = 0, 0.0, 0.0, 0.0

    def begin(self) -> None:
        """Count a frame in progress."""
        self._advance()
        self.active += 1

    def end(self) -> None:
        """Count a frame done."""
        self._advance()
        self.active -= 1

    def since_last(self) -> float:
        """Return the busy time since the last call [s]."""
        self._advance()
        out, self.reported = self.total - self.reported, self.total
        return out

    def _advance(self) -> None:
        now = time.monotonic()
        if self.active:
            self.total += now - self.since
        self.since = now
