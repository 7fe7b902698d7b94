"""
A node's heavy work in a thread of its own, woken when work arrives.

rclpy's executors poll in Python. A long callback in the executor (a back-projection) keeps
the entities that wait for its callback group ready, so the executor's thread keeps waking on
them and holds the GIL the callback's Python parts need. A plain thread that sleeps on a
condition until it is signalled costs nothing while idle and keeps the executor free for
messages.
"""

from __future__ import annotations

import threading


class Worker:
    """
    A thread that calls ``step()`` until it returns False, on each :meth:`notify`.

    Also every ``period`` [s], and after ``wake_in()`` [s] where that returns a number: the
    time until the node wants its step again without new work (a map due to go out), None for
    none.
    """

    def __init__(self, name: str, step, on_error, period: float = 0.5, wake_in=None) -> None:
        self._step, self._on_error, self._period = step, on_error, period
        self._wake_in = wake_in
        self._cond = threading.Condition()
        self._pending, self._stopping = False, False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def notify(self) -> None:
        """There is work: wake the thread (cheap; may be called from any thread)."""
        with self._cond:
            self._pending = True
            self._cond.notify()

    def stop(self, timeout: float = 30.0) -> None:
        """Let the step in progress finish, then end the thread."""
        with self._cond:
            self._stopping = True
            self._cond.notify()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    def _run(self) -> None:
        while True:
            with self._cond:
                if not self._pending and not self._stopping:
                    self._cond.wait(self._timeout())  # the period: a safety net, work notifies
                if self._stopping:
                    return
                self._pending = False
            try:
                while not self._stopping and self._step():
                    pass
            except Exception as exc:  # a bug in one step must not end the node's work silently
                self._on_error(exc)

    def _timeout(self) -> float:
        """Return how long the thread sleeps without a notify [s]: the period, or less."""
        try:
            due = self._wake_in() if self._wake_in is not None else None
        except Exception as exc:  # as a failed step: said, and the period still holds
            self._on_error(exc)
            due = None
        return self._period if due is None else min(self._period, max(due, 0.0))
