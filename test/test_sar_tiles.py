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
    layer.add(np.array([100_000]), np.array([-100_000]), 1.0)   # 10 km away at 0.1 m cells
    assert len(layer.tiles) == 2 and layer.nbytes == 2 * 16 * 16 * 8
