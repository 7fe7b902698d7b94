"""Progress on stderr: a tqdm bar on a terminal, a few plain lines in a log file, or nothing."""

from __future__ import annotations

import sys
import time


class ProgressBar:
    """
    ``bar(done, total)``: a tqdm bar when ``stream`` is a terminal.

    Otherwise one line at each quarter and one at the end, so a log file gets whole lines, not
    carriage returns.
    """

    def __init__(self, label: str, stream=None) -> None:
        self.label, self.stream, self.start = label, stream or sys.stderr, time.monotonic()
        self._bar, self._quarter, self._finished = None, 0, False
        self._tty = bool(getattr(self.stream, 'isatty', lambda: False)())

    def __call__(self, done: int, total: int) -> None:
        if self._finished:
            return
        if self._tty:
            self._draw(done, total)
        else:
            quarter = 4 * done // max(total, 1)
            if done < total and quarter > self._quarter:
                self._quarter = quarter
                self.stream.write(
                    f'{self.label}: {done}/{total} ({100 * done // max(total, 1)} %), '
                    f'{time.monotonic() - self.start:.1f} s\n'
                )
                self.stream.flush()
        if done >= total and not self._finished:
            self._finished = True
            self._close(total)

    def _draw(self, done: int, total: int) -> None:
        from tqdm import tqdm

        if self._bar is None:
            self._bar = tqdm(
                total=total,
                desc=self.label,
                file=self.stream,
                leave=False,
                mininterval=0.5,
                dynamic_ncols=True,
            )
        self._bar.total = total
        self._bar.update(done - self._bar.n)

    def _close(self, total: int) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        self.stream.write(f'{self.label}: {total} done in {time.monotonic() - self.start:.1f} s\n')
        self.stream.flush()


class NoProgress:
    """The null object: same call, no output."""

    def __call__(self, done: int, total: int) -> None:
        pass


def progress_for(label: str, quiet: bool):
    """Return a :class:`ProgressBar`, or :class:`NoProgress` when ``quiet``."""
    return NoProgress() if quiet else ProgressBar(label)
