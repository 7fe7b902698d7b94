"""Log-odds, clamps, transmittance and the ray traversal against hand-computed values."""

import numpy as np
import pytest
from rpm_ros.config import ExportConfig, OccupancyConfig
from rpm_ros.occupancy.export import export_window, to_grid
from rpm_ros.occupancy.log_odds import exclusive_transmittance, LogOddsMap, peaks_along_rays
from rpm_ros.occupancy.raycast import traverse, wedge_angles
from rpm_ros.occupancy.rayleigh import inverse_sensor_model, rayleigh_cdf


RES = 0.1


def test_rayleigh_cdf_and_inverse_sensor_model_by_hand():
    assert rayleigh_cdf(np.array([0.0]), 1.0)[0] == 0.0
    assert rayleigh_cdf(np.array([2.0]), 1.0)[0] == pytest.approx(1 - np.exp(-2.0))
    logit = inverse_sensor_model(np.array([0.0, 0.5, 0.99]), 0.2, 0.7)
    np.testing.assert_allclose(logit, [np.log(0.2 / 0.8), 0.0, np.log(0.7 / 0.3)])


def test_transmittance_is_the_exclusive_product():
    t = exclusive_transmittance(np.array([0.5, 0.2, 1.0, 0.3]))
    np.testing.assert_allclose(t, [1.0, 0.5, 0.4, 0.0])


def test_traversal_visits_every_crossed_cell_once_in_order():
    ix, iy, valid = traverse(np.array([0.05, 0.05]), np.array([np.radians(30.0)]), 0.0, 1.0, RES)
    cells = list(zip(ix[0][valid[0]], iy[0][valid[0]]))
    assert cells[0] == (0, 0)
    assert len(set(cells)) == len(cells)
    steps = np.abs(np.diff(np.array(cells), axis=0)).sum(axis=1)
    assert np.all(steps == 1)  # 4-connected: no cell skipped
    end = np.array([0.05, 0.05]) + 1.0 * np.array([np.cos(np.radians(30)), np.sin(np.radians(30))])
    assert cells[-1] == tuple(np.floor(end / RES).astype(int))


def test_a_diagonal_one_cell_wall_cannot_be_skipped():
    """
    Cells on the diagonal ix == iy form a wall that touches only at corners.

    Every ray must hit it.
    """
    origin = np.array([0.95, 0.05])
    for angle in np.radians(np.linspace(95, 175, 33)):
        ix, iy, valid = traverse(origin, np.array([angle]), 0.0, 3.0, RES)
        hit = (ix[0] == iy[0]) & valid[0]
        assert hit.any(), f'ray at {np.degrees(angle):.1f} deg skipped the diagonal wall'


def _wall_update(n_updates: int, weight: float = 1.0):
    cfg = OccupancyConfig(
        sigma_a=1.0,
        update_weight=weight,
        near_free=0.0,
        fov_deg=5.0,
        ray_step_deg=1.0,
        range_min=0.2,
        range_max=5.0,
    )
    lom = LogOddsMap(cfg, RES, 64)
    wall_ix = 30  # x in [3.0, 3.1)

    def amplitude(ix, iy):
        return np.where(ix == wall_ix, 100.0, 0.0)

    pose = np.eye(4)  # at the origin, looking along +x
    for _ in range(n_updates):
        lom.update(amplitude, lambda ix, iy: np.ones(ix.shape, bool), pose)
    return lom, wall_ix


def test_a_wall_makes_the_space_before_it_free_and_behind_it_unknown():
    lom, wall = _wall_update(1)
    before = lom.layer.get(np.arange(5, wall), np.zeros(wall - 5, int))
    np.testing.assert_allclose(before, np.log(0.2 / 0.8), rtol=1e-6)  # R = 0 -> p_miss, T = 1
    assert lom.layer.get(np.array([wall]), np.array([0]))[0] == pytest.approx(
        np.log(0.7 / 0.3), rel=1e-6
    )
    behind = lom.layer.get(np.arange(wall + 1, 48), np.zeros(48 - wall - 1, int))
    assert np.all(np.isnan(behind))


def test_log_odds_accumulate_and_clamp():
    lom, wall = _wall_update(5)
    assert lom.layer.get(np.array([10]), np.array([0]))[0] == pytest.approx(
        -2.0
    )  # 5 * -1.386 -> l_min
    assert lom.layer.get(np.array([wall]), np.array([0]))[0] == pytest.approx(
        3.5
    )  # 5 * 0.847 -> l_max
    lom3, _ = _wall_update(2, weight=1.0)
    assert lom3.layer.get(np.array([wall]), np.array([0]))[0] == pytest.approx(
        2 * np.log(0.7 / 0.3), rel=1e-6
    )


def test_update_weight_scales_one_update():
    lom, wall = _wall_update(1, weight=2.0)
    assert lom.layer.get(np.array([wall]), np.array([0]))[0] == pytest.approx(
        2 * np.log(0.7 / 0.3), rel=1e-6
    )


def test_cells_near_the_radar_are_set_free():
    cfg = OccupancyConfig(near_free=0.2)
    lom = LogOddsMap(cfg, RES, 64)
    lom.update(
        lambda ix, iy: np.zeros(ix.shape), lambda ix, iy: np.ones(ix.shape, bool), np.eye(4)
    )
    assert lom.layer.get(np.array([-1]), np.array([0]))[0] == pytest.approx(
        -2.0
    )  # behind the radar, 0.05 m away


def test_low_count_cells_are_not_updated():
    cfg = OccupancyConfig(near_free=0.0)
    lom = LogOddsMap(cfg, RES, 64)
    lom.update(
        lambda ix, iy: np.zeros(ix.shape), lambda ix, iy: np.zeros(ix.shape, bool), np.eye(4)
    )
    assert not lom.layer.tiles


def test_wedge_angles_span_the_half_angle():
    a = np.degrees(wedge_angles(0.0, 15.0, 0.5))
    assert len(a) == 61 and a[0] == pytest.approx(-15.0) and a[-1] == pytest.approx(15.0)


def test_export_grows_in_large_aligned_steps_and_thresholds_trinary():
    lom = LogOddsMap(OccupancyConfig(), RES, 16)
    lom.layer.set(np.array([3, 4, 5]), np.array([2, 2, 2]), np.array([2.0, -2.0, 0.0]))
    win = export_window(lom.layer, RES, 8.0)
    assert win == (0, 0, 80, 80)
    lom.layer.set(np.array([90]), np.array([3]), np.array([1.0]))
    assert export_window(lom.layer, RES, 8.0) == (0, 0, 160, 80)
    grid = to_grid(lom.layer, RES, ExportConfig())
    tri = grid.trinary(0.65, 0.25)
    assert tri[2, 3] == 100 and tri[2, 4] == 0 and tri[2, 5] == -1 and tri[0, 0] == -1


def _faded_wall_map(wide: bool) -> LogOddsMap:
    """
    Update once with a wall at x in [3.0, 3.1) whose cell on the ray axis is speckle-faded.

    That cell is iy = 0.
    """
    cfg = OccupancyConfig(
        sigma_a=10.0,
        near_free=0.0,
        fov_deg=3.0,
        ray_step_deg=0.5,
        range_min=0.2,
        range_max=5.0,
        update_weight=1.0,
        wide_occlusion=wide,
        free_needs_return=False,
    )
    lom = LogOddsMap(cfg, RES, 64)
    # R = 0.90 on the wall (21.5 counts at sigma_a 10), 0.005 on the faded cell, 0 elsewhere
    lom.update(
        lambda ix, iy: np.where(ix == 30, np.where(iy == 0, 1.0, 21.5), 0.0),
        lambda ix, iy: np.ones(ix.shape, bool),
        np.eye(4),
    )
    return lom


def test_a_speckle_faded_wall_cell_lets_rays_through_unless_occlusion_is_widened():
    behind = (np.arange(31, 45), np.zeros(14, int))
    narrow, wide = _faded_wall_map(False), _faded_wall_map(True)
    assert np.all(narrow.layer.get(*behind) < 0)  # the leak: free space marked behind the wall
    assert np.all(
        np.isnan(wide.layer.get(*behind))
    )  # widened: opacity 0.90 from the neighbours, T < 0.2
    before = (np.arange(5, 30), np.zeros(25, int))
    np.testing.assert_array_equal(
        wide.layer.get(*before), narrow.layer.get(*before)
    )  # nothing widened along a ray
    faded = (np.array([30]), np.array([0]))
    assert wide.layer.get(*faded)[0] == pytest.approx(
        narrow.layer.get(*faded)[0]
    )  # the cell keeps its own R


def _open_ray_map(free_needs_return: bool, wall_amplitude: float) -> LogOddsMap:
    """
    Update once along +x, one ray.

    A return of ``wall_amplitude`` at x in [3.0, 3.1) and nothing else.
    """
    cfg = OccupancyConfig(
        sigma_a=1.0,
        near_free=0.0,
        fov_deg=0.5,
        ray_step_deg=1.0,
        range_min=0.2,
        range_max=5.0,
        update_weight=1.0,
        free_needs_return=free_needs_return,
    )
    lom = LogOddsMap(cfg, RES, 64)
    lom.update(
        lambda ix, iy: np.where(ix == 30, wall_amplitude, 0.0),
        lambda ix, iy: np.ones(ix.shape, bool),
        np.eye(4),
    )
    return lom


def test_a_ray_without_any_return_clears_nothing_unless_free_space_needs_no_return():
    """No return within range: the ray may have crossed an obstacle the radar does not see."""
    assert not _open_ray_map(True, 0.0).layer.tiles
    cleared = _open_ray_map(False, 0.0).layer.get(np.arange(2, 50), np.zeros(48, int))
    np.testing.assert_allclose(
        cleared, np.log(0.2 / 0.8), rtol=1e-6
    )  # the paper as written: all free


def test_a_ray_that_nothing_absorbs_clears_only_up_to_its_last_return():
    # amplitude 1.354 at sigma_a 1: R = 1 - exp(-1.354**2 / 2) = 0.60 > 0.5, a return; T behind it
    # 0.40 > cut 0.2
    r = 1.0 - np.exp(-(1.354**2) / 2)
    lom = _open_ray_map(True, 1.354)
    before = lom.layer.get(np.arange(2, 30), np.zeros(28, int))
    np.testing.assert_allclose(before, np.log(0.2 / 0.8), rtol=1e-6)
    assert lom.layer.get(np.array([30]), np.array([0]))[0] == pytest.approx(
        np.log(r / (1 - r)), rel=1e-4
    )
    assert np.all(np.isnan(lom.layer.get(np.arange(31, 50), np.zeros(19, int))))  # behind: unknown
    behind = _open_ray_map(False, 1.354).layer.get(np.arange(31, 50), np.zeros(19, int))
    np.testing.assert_allclose(
        behind, np.log(0.2 / 0.8) * (1 - r), rtol=1e-4
    )  # cleared, weighted by T = 1 - R


def test_a_wider_occlusion_closes_a_wider_speckle_hole():
    """
    A wall at x in [3.0, 3.1) (R = 0.90) with a hole three cells wide about the +x axis.

    The hole: iy = -1..1.
    """

    def axis_behind(cells_across: int) -> np.ndarray:
        cfg = OccupancyConfig(
            sigma_a=10.0,
            near_free=0.0,
            fov_deg=6.0,
            ray_step_deg=0.5,
            range_min=0.2,
            range_max=5.0,
            update_weight=1.0,
            free_needs_return=False,
            occlusion_cells=cells_across,
        )
        lom = LogOddsMap(cfg, RES, 64)
        lom.update(
            lambda ix, iy: np.where(ix == 30, np.where(np.abs(iy) <= 1, 1.0, 21.5), 0.0),
            lambda ix, iy: np.ones(ix.shape, bool),
            np.eye(4),
        )
        return lom.layer.get(np.arange(31, 45), np.zeros(14, int))

    assert np.all(axis_behind(1) < 0)  # the neighbours one cell across are in the hole too
    assert np.all(np.isnan(axis_behind(2)))  # two cells across reach the wall either side


def _seen_map(seen_amplitude) -> LogOddsMap:
    """
    One ray along +x.

    The map has a wall at x in [8.0, 8.1) (known from its far side) and nothing at 3 m, where an
    obstacle the radar cannot see stands; ``seen_amplitude`` is what the radar sees from here.
    """
    cfg = OccupancyConfig(
        sigma_a=1.0,
        near_free=0.0,
        fov_deg=0.5,
        ray_step_deg=1.0,
        range_min=0.2,
        range_max=9.5,
        update_weight=1.0,
    )
    lom = LogOddsMap(cfg, RES, 64)
    lom.update(
        lambda ix, iy: np.where(ix == 80, 100.0, 0.0),
        lambda ix, iy: np.ones(ix.shape, bool),
        np.eye(4),
        None if seen_amplitude is None else (lambda ix, iy: seen_amplitude(ix)),
    )
    return lom


def test_a_wall_the_radar_does_not_see_from_here_backs_no_free_space():
    cleared = _seen_map(None).layer.get(np.arange(2, 80), np.zeros(78, int))
    assert np.all(cleared < 0)  # the map's own wall backs the whole ray
    unseen = _seen_map(lambda ix: np.zeros(ix.shape)).layer  # seen from here: nothing
    assert np.all(np.isnan(unseen.get(np.arange(2, 80), np.zeros(78, int))))  # so no free evidence
    wall = (np.array([80]), np.array([0]))
    assert unseen.get(*wall)[0] == pytest.approx(
        np.log(0.7 / 0.3), rel=1e-6
    )  # occupied evidence as before
    seen_at_3m = _seen_map(lambda ix: np.where(ix == 30, 100.0, 0.0)).layer
    assert np.all(
        seen_at_3m.get(np.arange(2, 30), np.zeros(28, int)) < 0
    )  # up to the return seen from here
    assert np.all(
        np.isnan(seen_at_3m.get(np.arange(31, 80), np.zeros(49, int)))
    )  # behind it: unknown
    assert seen_at_3m.get(*wall)[0] == pytest.approx(np.log(0.7 / 0.3), rel=1e-6)


def test_peaks_along_rays_by_hand():
    a = np.array([[0.0, 3.0, 5.0, 5.0, 2.0, 0.0, 1.0], [4.0, 1.0, 0.0, 0.0, 0.0, 0.0, 2.0]])
    np.testing.assert_array_equal(
        peaks_along_rays(a),
        [
            [False, False, True, True, False, False, True],
            [True, False, False, True, True, False, True],
        ],
    )


def _shouldered_wall(amplitudes: dict, peaks_only: bool) -> np.ndarray:
    """
    Log-odds of cells ix 26..33 after one update along +x.

    Of a wall read as ``amplitudes`` {ix: counts}.
    """
    cfg = OccupancyConfig(
        sigma_a=10.0,
        near_free=0.0,
        fov_deg=0.5,
        ray_step_deg=1.0,
        range_min=0.2,
        range_max=5.0,
        update_weight=1.0,
        free_needs_return=False,
        ray_peaks_only=peaks_only,
    )
    lom = LogOddsMap(cfg, RES, 64)
    lom.update(
        lambda ix, iy: np.select([ix == k for k in amplitudes], list(amplitudes.values()), 0.0),
        lambda ix, iy: np.ones(ix.shape, bool),
        np.eye(4),
    )
    return lom.layer.get(np.arange(26, 34), np.zeros(8, int))


def test_a_wall_keeps_its_cell_when_the_cell_in_front_holds_its_range_shoulder():
    """
    Wall at ix 30 (100 counts) with its range response 40 counts either side.

    (R = 0.9997 at sigma_a 10).
    """
    free, occupied = np.log(0.2 / 0.8), np.log(0.7 / 0.3)
    wall = {29: 40.0, 30: 100.0, 31: 40.0}
    method_md = _shouldered_wall(wall, False)
    np.testing.assert_allclose(method_md[:3], free, rtol=1e-6)
    assert method_md[3] == pytest.approx(
        occupied, rel=1e-6
    )  # the shoulder at ix 29 becomes the wall
    assert np.all(np.isnan(method_md[4:]))  # and hides the wall itself
    peaks = _shouldered_wall(wall, True)
    np.testing.assert_allclose(peaks[:4], free, rtol=1e-6)  # the shoulder is free space
    assert peaks[4] == pytest.approx(occupied, rel=1e-6)  # the wall is where its echo peaks
    assert np.all(np.isnan(peaks[5:]))
    tie = _shouldered_wall({29: 100.0, 30: 100.0}, True)  # a wall on a cell boundary: both peaks,
    assert tie[3] == pytest.approx(occupied, rel=1e-6) and np.all(
        np.isnan(tie[4:])
    )  # the nearer one is seen


def test_a_cell_window_gives_the_sorted_cells_means_and_first_values_of_repeated_cells():
    """
    Against np.unique: each distinct cell once, in (ix, iy) order, with the mean of its values.

    And a lookup reads each cell's first value in input order, 0 off the cells given.
    """
    from rpm_ros.occupancy.log_odds import CellWindow

    rng = np.random.default_rng(3)
    ix, iy = rng.integers(-40, 40, 3000), rng.integers(-7, 90, 3000)  # many repeats
    values = rng.normal(size=3000)
    window = CellWindow(ix, iy, margin=2)
    cx, cy, mean = window.means(ix, iy, values)
    cells, inverse = np.unique(np.stack([ix, iy], axis=1), axis=0, return_inverse=True)
    np.testing.assert_array_equal(np.stack([cx, cy], axis=1), cells)
    expected = np.array([values[inverse.ravel() == k].mean() for k in range(len(cells))])
    np.testing.assert_allclose(mean, expected, rtol=1e-12)
    known = window.first_of(ix, iy, values)
    _, first = np.unique((ix.astype(np.int64) << 32) + (iy & 0xFFFFFFFF), return_index=True)
    np.testing.assert_array_equal(window.read(known, ix[first], iy[first]), values[first])
    assert np.all(window.read(known, np.array([-43, 100]), np.array([0, 0])) == 0.0)  # outside
    assert np.all(window.read(known, np.array([-40, 39]), np.array([-9, 91])) == 0.0)  # margin
