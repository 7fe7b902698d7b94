"""The two-frame focus delay and the final flush (docs/method.md), on the SAR method."""

import numpy as np
import pytest
from rpm_ros.config import MapperConfig, OccupancyConfig, SarConfig
from rpm_ros.errors import FrameError
from rpm_ros.methods.sar import SarMethod
from rpm_ros.radar.profile import ChirpProfile
from rpm_ros.radar.setup import RadarSetup


PROFILE = ChirpProfile(num_loops=1, num_samples=64, ramp_end_us=20.0)


def _mapper(delay=2):
    cfg = MapperConfig(
        SarConfig(backend='eager', compile=False, range_max=3.0),
        OccupancyConfig(delay_frames=delay, range_max=2.9),
    )
    mapper = SarMethod(cfg, [RadarSetup('radar0', PROFILE, np.eye(4))])
    seen = []
    original = mapper.occupancy._update
    mapper.occupancy._update = lambda item: (seen.append(item.pose[0, 3]), original(item))
    return mapper, seen


def _poses(x):
    poses = np.broadcast_to(np.eye(4), (1, 12, 4, 4)).copy()
    poses[..., 0, 3] = x
    return poses


def _frame(seed):
    rng = np.random.default_rng(seed)
    return (rng.normal(size=(1, 12, 16, 64)) + 1j * rng.normal(size=(1, 12, 16, 64))).astype(
        np.complex64
    )


def test_update_for_frame_t_runs_after_frames_t_plus_1_and_t_plus_2():
    mapper, seen = _mapper()
    mapper.integrate('radar0', _frame(0), _poses(0.0))
    mapper.integrate('radar0', _frame(1), _poses(1.0))
    assert seen == []
    mapper.integrate('radar0', _frame(2), _poses(2.0))
    assert seen == [0.0]
    mapper.integrate('radar0', _frame(3), _poses(3.0))
    assert seen == [0.0, 1.0]


def test_flush_runs_the_queued_updates_so_no_frame_is_lost():
    mapper, seen = _mapper()
    for k in range(4):
        mapper.integrate('radar0', _frame(k), _poses(float(k)))
    mapper.flush()
    assert seen == [0.0, 1.0, 2.0, 3.0]
    assert mapper.stats.occupancy_updates == 4


def test_frame_with_the_wrong_layout_is_refused_by_name():
    mapper, _ = _mapper()
    with pytest.raises(
        FrameError, match=r'radar0: frame shape \(1, 12, 8, 64\).*\(1, 12, 16, 64\)'
    ):
        mapper.integrate('radar0', _frame(0)[:, :, :8], _poses(0.0))
    with pytest.raises(FrameError, match="unknown radar 'radar9'"):
        mapper.integrate('radar9', _frame(0), _poses(0.0))


@pytest.mark.parametrize('devices, contributions', [(1, 3 * 4), (2, 6 * 8), (4, 12 * 16)])
def test_device_subsets_use_their_own_tx_and_rx(devices, contributions):
    cfg = MapperConfig(SarConfig(backend='eager', compile=False, range_max=3.0, devices=devices))
    mapper = SarMethod(cfg, [RadarSetup('radar0', PROFILE, np.eye(4))])
    pending = mapper.prepare('radar0', _frame(0), _poses(0.0))
    assert pending.contributions == contributions * PROFILE.num_loops


def test_the_update_sees_the_recent_image_of_exactly_its_frame_and_the_two_after_it():
    """
    What backs a ray's free evidence at update t.

    Frames t, t+1, t+2 of that radar, summed coherently.
    """
    from rpm_ros.occupancy.replay import UpdateRecorder

    mapper, _ = _mapper()
    mapper.recorder = UpdateRecorder()
    contributions = []
    for k in range(4):
        mapper.integrate('radar0', _frame(k), _poses(0.1 * k))
        contributions.append(mapper.integration.last_cells)
    mapper.flush()
    rec = mapper.recorder.updates
    assert len(rec) == 4

    def expected(frames, ix, iy):
        total, n = np.zeros(len(ix), complex), np.zeros(len(ix))
        for c in frames:
            lookup = {(a, b): v for a, b, v in zip(c.ix, c.iy, c.values)}
            for j, key in enumerate(zip(ix, iy)):
                if key in lookup:
                    total[j] += lookup[key]
                    n[j] += c.n
        return np.where(n > 0.5, np.abs(total) / (n + 1.0), 0.0)

    from rpm_ros.occupancy.log_odds import wedge_cells

    for t, frames in [(0, contributions[0:3]), (1, contributions[1:4]), (3, contributions[3:4])]:
        _, ix, iy, valid = wedge_cells(
            rec[t].pose, mapper.config.occupancy, mapper.config.sar.resolution
        )
        read = np.zeros(ix.shape, bool)
        read[valid] = rec[t].counted
        np.testing.assert_allclose(
            rec[t].seen, expected(frames, ix[read], iy[read]), rtol=1e-9, atol=1e-12
        )
    # every frame taken out after its update
    assert not mapper.occupancy.recent['radar0'].count.tiles


def test_a_map_saved_mid_run_holds_every_frame_and_leaves_the_live_map_unharmed():
    saving, _ = _mapper()
    plain, _ = _mapper()
    for k in range(5):
        for mapper in (saving, plain):
            mapper.integrate('radar0', _frame(k), _poses(0.3 * k))
        if k == 2:
            saved = saving.occupancy.grid_flushed()  # what ~/save_map writes after three frames
            assert saving.stats.occupancy_updates == 1 and all(
                len(q) == 2 for q in saving.occupancy.waiting.values()
            )
            reference, _ = _mapper()  # the same three frames, flushed: every frame updated
            for j in range(3):
                reference.integrate('radar0', _frame(j), _poses(0.3 * j))
            reference.flush()
            np.testing.assert_array_equal(saved.probability, reference.grid().probability)
    saving.flush()
    plain.flush()
    np.testing.assert_array_equal(
        saving.grid().probability, plain.grid().probability
    )  # the save changed nothing
    assert saving.stats.occupancy_updates == plain.stats.occupancy_updates == 5
