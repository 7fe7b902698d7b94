import numpy as np
import pytest
from rpm_ros.grid.tiles import TiledLayer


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


def test_cells_sorted_once_serve_every_layer_of_their_tile_size_and_no_other():
    """
    One frame's sorting into tiles adds and reads as each layer's own would.

    Other cells or another tile size are refused, not misplaced.
    """
    rng = np.random.default_rng(5)
    ix, iy = rng.integers(-200, 200, 3000), rng.integers(-200, 200, 3000)  # repeats included
    values = rng.normal(size=3000) + 1j * rng.normal(size=3000)
    own, shared = TiledLayer(64, np.complex128), TiledLayer(64, np.complex128)
    groups = TiledLayer(64, np.float64).groups(ix, iy)
    own.add(ix, iy, values)
    shared.add(ix, iy, values, groups)
    assert np.array_equal(shared.get(ix, iy, groups), own.get(ix, iy))
    assert np.array_equal(shared.get(ix, iy), own.get(ix, iy))
    with pytest.raises(ValueError, match='tiles of 64'):
        TiledLayer(32, np.float64).add(ix, iy, 1.0, groups)
    with pytest.raises(ValueError, match='3000 cells'):
        shared.get(ix[:10], iy[:10], groups)
