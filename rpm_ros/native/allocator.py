"""
The C allocator kept from handing a frame's memory back to the kernel between frames.

Each frame allocates and frees the same large temporaries (spectra, cells, messages: 0.1-30 MB).
glibc returns freed memory at the top of its heap once more than 128 KB is free and maps arrays
over its adaptive threshold on their own, so the next frame's arrays come back as fresh pages that
the kernel faults in and zeroes: about 570 of a frame's 750 page faults and 2-3 ms of its system
time, two radars in the real-time setting (``bench/pipeline.py --glibc-defaults``).
:func:`keep_freed_memory` raises those limits once per process, so the temporaries reuse the
heap; the processes ``rpm-ros`` starts call it.
"""

from __future__ import annotations

import ctypes
import functools

# mallopt(3) parameters (malloc.h)
M_TRIM_THRESHOLD = -1
M_TOP_PAD = -2
M_MMAP_THRESHOLD = -3

TRIM_THRESHOLD = 256 << 20  # free memory at the heap's top kept before any is returned [bytes]
TOP_PAD = 64 << 20  # extra heap asked for at each growth [bytes]
MMAP_THRESHOLD = 32 << 20  # allocations mapped on their own from this size, glibc's largest [B]


@functools.cache
def keep_freed_memory() -> bool:
    """
    Let glibc keep freed memory for the next frame's arrays; False where the C library is not.

    Arrays under :data:`MMAP_THRESHOLD` come from the heap, which keeps up to
    :data:`TRIM_THRESHOLD` free at its top. Peak memory is unchanged; between frames the
    process holds the memory its largest frame needed. Once per process: later calls return
    the first one's answer.
    """
    try:  # the C library the process already runs on, no search for it
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):  # musl, macOS: no mallopt
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return all(
        mallopt(param, value) == 1
        for param, value in (
            (M_MMAP_THRESHOLD, MMAP_THRESHOLD),
            (M_TRIM_THRESHOLD, TRIM_THRESHOLD),
            (M_TOP_PAD, TOP_PAD),
        )
    )
