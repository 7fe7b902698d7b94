"""The C allocator keeps a frame's freed memory for the next one (rpm_ros/native/allocator.py)."""

import subprocess
import sys

import pytest

# A frame's temporaries, as a message holds them: a 3 MB array built, held, dropped, 30 times;
# prints the minor page faults per round after the first and the pages the array spans.
ROUNDS = """
import array, resource, sys
import numpy as np
if sys.argv[1] == 'keep':
    from rpm_ros.native.allocator import keep_freed_memory
    assert keep_freed_memory()
values = np.ones(3 << 20, np.uint8)

class Message:
    pass

def frame():
    m = Message()
    m.data = array.array('B')
    m.data.frombytes(memoryview(values))

frame()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(30):
    frame()
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 30, values.nbytes / 4096)
"""


def faults_per_round(mode: str) -> tuple[float, float]:
    out = subprocess.run(
        [sys.executable, '-c', ROUNDS, mode], capture_output=True, text=True, check=True
    ).stdout.split()
    return float(out[0]), float(out[1])


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='glibc: Linux')
def test_a_frames_temporaries_reuse_the_heap_instead_of_faulting_in_fresh_pages():
    kept, pages = faults_per_round('keep')
    given_back, _ = faults_per_round('default')
    # glibc's defaults return the freed 3 MB and fault it in again each round; kept, the same
    # memory serves every round
    assert kept <= 0.02 * pages, (kept, pages)
    assert given_back > 10 * max(kept, 1.0), (given_back, kept)
