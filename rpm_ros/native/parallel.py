"""
Splitting a C kernel's work over threads: contiguous pieces, run on one shared pool.

ctypes releases the GIL while a kernel runs, so the pieces run side by side.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import threading

import numpy as np


_lock = threading.Lock()
_pools: dict = {}
_local = threading.local()


def _pool(threads: int) -> ThreadPoolExecutor:
    with _lock:
        pool = _pools.get('pool')
        if pool is None or _pools.get('threads') != threads:
            pool = _pools['pool'] = ThreadPoolExecutor(
                max_workers=threads, thread_name_prefix='rpm_bp'
            )
            _pools['threads'] = threads
        return pool


def split(n: int, parts: int, unit: int = 1) -> list[int]:
    """Return the bounds cutting ``range(n)`` into ``parts`` pieces of whole ``unit``s."""
    units = -(-n // unit)
    parts = max(1, min(parts, units))
    return [min(n, (units * k // parts) * unit) for k in range(parts + 1)]


def run_parts(bounds: list[int], fn) -> list:
    """Return ``fn(lo, hi)`` of each piece of ``bounds``, the pieces run on the thread pool."""
    if len(bounds) == 2:
        return [fn(bounds[0], bounds[1])]
    return list(
        _pool(len(bounds) - 1).map(lambda k: fn(bounds[k], bounds[k + 1]), range(len(bounds) - 1))
    )


def scratch(shape: tuple[int, ...]) -> np.ndarray:
    """Return a float32 work array of ``shape``, reused by this thread's next call."""
    size = int(np.prod(shape))
    buf = getattr(_local, 'buf', None)
    if buf is None or buf.size < size:
        buf = _local.buf = np.empty(size, np.float32)
    return buf[:size].reshape(shape)


def check_codes(what: str, codes: list) -> None:
    """Raise RuntimeError where a kernel's part returned non-zero (arguments it refuses)."""
    if any(codes):
        raise RuntimeError(f'{what} kernel refused its arguments (returned {codes})')
