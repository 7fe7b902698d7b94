"""Stage times add up each block's wall time, from any thread."""

import threading
import time

from rpm_ros.stage_times import StageTimes


def test_each_stage_sums_the_wall_time_and_calls_of_its_blocks_from_every_thread():
    times = StageTimes()

    def work():
        for _ in range(5):
            with times.stage('sleep'):
                time.sleep(0.002)
            times.add('given', 0.25)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    got = times.snapshot()
    assert got['sleep'][1] == 20 and got['given'] == (5.0, 20)
    assert got['sleep'][0] >= 20 * 0.002  # a sleep lasts at least as long as asked


def test_an_exception_inside_a_stage_still_counts_its_time():
    times = StageTimes()
    try:
        with times.stage('failing'):
            raise ValueError('bad frame')
    except ValueError:
        pass
    assert times.snapshot()['failing'][1] == 1
