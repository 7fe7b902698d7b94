import numpy as np
from rpm_ros.sar.tiles import TiledLayer


def test_tiles_accumulate_and_read_back_across_negative_indices():
    layer = TiledLayer(8, np.float64)
    ix, iy = np.array([-1, -1, 0, 7, 8, -9]), np.array([0, 0, -1, 7, 8, 3])
    layer.add(ix, iy, np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0]))
    np.testing.assert_array_equal(layer.get(ix, iy), [3.0, 3.0, 3.0, 4.0, 5.0, 6.0])
    assert layer.get(np.array([100]), np.array([100]))[0] == 0.0
    dense = layer.dense(-9, -1, 18, 10)
    assert dense[1, 8] == 3.0 and dense[0, 9] == 3.0 and dense[9, 17] == 5.0


def test_memory_grows_with_the_area_seen_not_the_bounding_box():
    layer = TiledLayer(16, np.float64)
    layer.add(np.array([0]), np.array([0]), 1.0)
    layer.add(np.array([100_000]), np.array([-100_000]), 1.0)  # 10 km away at 0.1 m cells
    assert len(layer.tiles) == 2 and layer.nbytes == 2 * 16 * 16 * 8


def test_recent_frames_hold_the_coherent_sum_of_the_frames_not_yet_removed():
    from rpm_ros.sar.recent_frames import RecentFrames
    from rpm_ros.sar.sar_map import FrameCells

    recent = RecentFrames(4)
    a = FrameCells(np.array([0, 1, 9]), np.array([0, 0, 9]), np.array([3 + 4j, 1.0, 2j]), 10.0)
    b = FrameCells(np.array([1, 2]), np.array([0, 0]), np.array([-1.0, 6.0]), 2.0)
    recent.add(a)
    recent.add(b)
    ix, iy = np.array([0, 1, 2, 9, 5]), np.array([0, 0, 0, 9, 5])
    np.testing.assert_allclose(
        recent.normalised_amplitude(ix, iy), [5 / 11, 0 / 13, 6 / 3, 2 / 11, 0.0]
    )
    recent.remove(a)
    np.testing.assert_allclose(
        recent.normalised_amplitude(ix, iy), [0.0, 1 / 3, 6 / 3, 0.0, 0.0], atol=1e-15
    )
    assert list(recent.count.tiles) == [(0, 0)]  # the tile of cell (9, 9) is freed once empty
    recent.remove(b)
    assert not recent.count.tiles and not recent.sum.tiles
