"""
Work done side by side, committed one piece at a time in the order it was taken.

Back-projection is most of a frame's time and reads no map, so several frames can be projected
at once; the map must still take them one after another, in stamp order, to be the map of one
frame after another. :class:`InOrder` hands out tickets and lets each piece commit in its turn;
:func:`run_in_order` drives a list of items through it on a thread pool (the offline mapper), and
the SAR node's worker threads take their tickets from it as they take frames.
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
import threading
from typing import Callable, Iterator, Sequence


class InOrder:
    """Tickets in the order work is taken; each ticket's commit waits for every earlier one."""

    def __init__(self) -> None:
        self._turns = threading.Condition()
        self._taken = 0
        self._committed = 0

    def take(self) -> int:
        """Return the next ticket; take it where the work is taken, so tickets follow its order."""
        with self._turns:
            ticket, self._taken = self._taken, self._taken + 1
            return ticket

    @contextmanager
    def turn(self, ticket: int) -> Iterator[None]:
        """
        Wait until every earlier ticket has had its turn; the block is this ticket's commit.

        The turn passes on when the block ends, also when it raises.
        """
        with self._turns:
            self._turns.wait_for(lambda: self._committed == ticket)
        try:
            yield
        finally:
            with self._turns:
                self._committed = ticket + 1
                self._turns.notify_all()


def run_in_order(
    items: Sequence,
    prepare: Callable,
    commit: Callable,
    workers: int,
    progress: Callable[[int, int], None] | None = None,
    expected: tuple[type[BaseException], ...] = (),
) -> None:
    """
    Run ``prepare(item)`` for up to ``workers`` items at once, ``commit`` of each in order.

    ``commit(item, prepared, error)`` runs in the items' order, one at a time; ``error`` is the
    exception of an ``expected`` kind that ``prepare`` raised (``prepared`` is None then), None
    otherwise. Any other exception ends the run, raised here. At most ``workers + 1`` items are in
    flight. ``progress(done, total)`` is called after each commit.
    """
    order = InOrder()

    def task(ticket: int, item) -> None:
        try:
            prepared, error = prepare(item), None
        except expected as exc:
            prepared, error = None, exc
        except BaseException:
            with order.turn(ticket):  # the later items still take their turns
                raise
        with order.turn(ticket):
            commit(item, prepared, error)

    done = 0

    def finish(future) -> None:
        nonlocal done
        future.result()
        done += 1
        if progress:
            progress(done, len(items))

    with ThreadPoolExecutor(max(1, workers), 'rpm_in_order') as pool:
        flying: deque = deque()
        for item in items:
            flying.append(pool.submit(task, order.take(), item))
            if len(flying) > workers:
                finish(flying.popleft())
        while flying:
            finish(flying.popleft())
