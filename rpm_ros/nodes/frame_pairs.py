"""
Raw frames matched with their chirp poses by stamp: the SAR node's bounded queue of work.

Each radar's raw frames and chirp poses wait in tables keyed by stamp; the second of a pair to
arrive makes one piece of work, a (stamp, radar, (frame, poses)). The work is kept in stamp
order and holds at most ``depth`` frames: when full, the oldest is dropped and counted. A frame
or poses without a partner are dropped when their table outgrows the queue (frames, 12.6 MB
each) or three queues (poses, small), or after ``match_timeout`` [s, wall].

Not locked: the node calls it under its own lock.
"""

from __future__ import annotations

from collections import OrderedDict
import time


def _stamp(key: tuple[int, int]) -> str:
    """Return a (sec, nanosec) key as the log writes it."""
    return f'{key[0]}.{key[1]:09d}'


class FramePairs:
    """Each radar's raw frames and chirp poses, paired by stamp into the work queue."""

    def __init__(self, radars: list[str], diag, queue_seconds: float) -> None:
        self.frames: dict[str, OrderedDict] = {r: OrderedDict() for r in radars}
        self.poses: dict[str, OrderedDict] = {r: OrderedDict() for r in radars}
        self.work: list[tuple[tuple[int, int], str, tuple]] = []
        self.diag = diag
        self.queue_seconds = queue_seconds  # for the overload message [s]

    def add_frame(self, radar: str, key: tuple[int, int], msg, depth: int) -> None:
        """Take ``radar``'s raw frame stamped ``key``; ``depth``: the queue's length [frames]."""
        self.diag.count('frames_received')
        self._add(self.frames[radar], depth, radar, key, msg, depth)

    def add_poses(self, radar: str, key: tuple[int, int], msg, depth: int) -> None:
        """Take ``radar``'s chirp poses stamped ``key``; ``depth`` as for :meth:`add_frame`."""
        self.diag.count('poses_received')
        self._add(self.poses[radar], 3 * depth, radar, key, msg, depth)

    def _add(self, table: OrderedDict, keep: int, radar: str, key, msg, depth: int) -> None:
        table[key] = (msg, time.monotonic())
        while len(table) > keep + 10:
            old, _ = table.popitem(last=False)
            self.diag.drop('unmatched', f'{radar} frame {_stamp(old)}: no matching frame or poses')
        if key in self.frames[radar] and key in self.poses[radar]:
            pair = (self.frames[radar].pop(key)[0], self.poses[radar].pop(key)[0])
            self.work.append((key, radar, pair))
            self.work.sort(key=lambda w: (w[0], w[1]))
            while len(self.work) > depth:
                k, r, _ = self.work.pop(0)
                self.diag.drop(
                    'overload',
                    f'{r} frame {_stamp(k)}: back-projection queue full ({depth} frames, '
                    f'queue_seconds {self.queue_seconds:g})',
                )
        self.diag.set('queued_frames', len(self.work))

    def take(self):
        """Return the oldest work, (key, radar, (frame, poses)); None when none waits."""
        if not self.work:
            return None
        item = self.work.pop(0)
        self.diag.set('queued_frames', len(self.work))
        return item

    def expire(self, limit: float) -> None:
        """Drop raw frames and chirp poses that waited ``limit`` [s, wall] for their partners."""
        now = time.monotonic()
        for r in self.frames:
            for table, have, missing in (
                (self.frames[r], 'raw frame', 'chirp poses'),
                (self.poses[r], 'chirp poses', 'raw frame'),
            ):
                for key in [k for k, (_, t) in table.items() if now - t > limit]:
                    del table[key]
                    self.diag.drop(
                        'unmatched',
                        f'{r} frame {_stamp(key)}: {have} received, no {missing} within '
                        f'{limit:g} s',
                    )

    def clear(self) -> None:
        """Forget every frame, poses and piece of work waiting."""
        self.work.clear()
        for table in (*self.frames.values(), *self.poses.values()):
            table.clear()

    def __len__(self) -> int:
        """Return the pieces of work waiting."""
        return len(self.work)
