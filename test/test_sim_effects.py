"""
The switchable realism effects do what they say.

And the mapper's inputs undo what they should.
"""

from pathlib import Path

import numpy as np
import pytest
from rpm_ros.io.trajectory_csv import read_poses_csv
from rpm_ros.radar.calibration import load_calibration
from rpm_ros.radar.capture import Capture
from rpm_ros.sim.run import simulate
from rpm_ros.sim.scene import load_scene
import yaml


SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes'


def _scene(tmp_path, name='hall', **edits):
    doc = yaml.safe_load((SCENES / f'{name}.yaml').read_text())
    for key, value in edits.items():
        section, _, field = key.partition('.')
        doc.setdefault(section, {})[field] = value
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump(doc))
    return load_scene(path)


def test_channel_mismatch_is_removed_by_the_calibration_file_the_simulator_writes(tmp_path):
    quiet = {'effects.noise_std': 0.0, 'effects.multipath': False}
    simulate(
        _scene(tmp_path, **quiet, **{'effects.channel_mismatch': True}),
        tmp_path / 'bad',
        duration=0.3,
        loops=1,
        radars=['radar0'],
        write_bag=False,
    )
    simulate(
        _scene(tmp_path, **quiet),
        tmp_path / 'good',
        duration=0.3,
        loops=1,
        radars=['radar0'],
        write_bag=False,
    )
    params = yaml.safe_load((tmp_path / 'bad' / 'params.yaml').read_text())['/**'][
        'ros__parameters'
    ]
    assert params['radar0']['calibration'] == 'radar0/calib.mat'
    bad, good = Capture(tmp_path / 'bad' / 'radar0'), Capture(tmp_path / 'good' / 'radar0')
    calib = load_calibration(tmp_path / 'bad' / 'radar0' / 'calib.mat')
    fixed = calib.apply(bad.frame(0), bad.profile)
    ref = good.frame(0)
    scale = np.abs(ref).max()
    assert np.abs(bad.frame(0) - ref).max() > 0.3 * scale
    assert np.abs(fixed - ref).max() < 0.01 * scale


def test_odometry_drift_grows_with_distance_travelled(tmp_path):
    scene = _scene(
        tmp_path, 'corridor', **{'odometry.drift': {'xy_per_m': 0.01, 'yaw_deg_per_m': 0.0}}
    )
    simulate(scene, tmp_path / 'run', duration=5.0, loops=1, radars=['radar0'], write_bag=False)
    odom = read_poses_csv(tmp_path / 'run' / 'odometry.csv')
    truth = read_poses_csv(tmp_path / 'run' / 'gt' / 'trajectory.csv')
    t = odom.stamps[(odom.stamps > truth.stamps[0]) & (odom.stamps < truth.stamps[-1])]
    err = np.linalg.norm(odom.at(t)[:, :3, 3] - truth.at(t)[:, :3, 3], axis=1)
    travelled = (t - t[0]) * 1.0 + (t[0] - scene.trajectory.start_time)
    np.testing.assert_allclose(err, 0.01 * travelled, atol=1e-3)


def test_odometry_jitter_is_white_noise_of_the_asked_size_and_leaves_the_radar_data_alone(
    tmp_path,
):
    from rpm_ros.poses.se3 import yaw_of
    from rpm_ros.sim.scene import with_effects

    base = _scene(tmp_path, 'corridor')
    jittered = with_effects(base, ['odometry.jitter.xy=0.002', 'odometry.jitter.yaw_deg=0.1'])
    for name, scene in (('still', base), ('shaky', jittered)):
        simulate(scene, tmp_path / name, duration=8.0, loops=1, radars=['radar0'], write_bag=False)
    still = read_poses_csv(tmp_path / 'still' / 'odometry.csv')
    shaky = read_poses_csv(tmp_path / 'shaky' / 'odometry.csv')
    assert np.array_equal(still.stamps, shaky.stamps)
    t = still.stamps
    a, b = still.at(t), shaky.at(t)
    # the error in the body frame, per axis: 2 mm and 0.1 deg (std of ~80 samples: within 25 %)
    local = np.einsum('nji,nj->ni', a[:, :3, :3], b[:, :3, 3] - a[:, :3, 3])
    assert np.std(local[:, :2], axis=0) == pytest.approx([0.002, 0.002], rel=0.25)
    dyaw = np.angle(np.exp(1j * (yaw_of(b) - yaw_of(a))))
    assert np.std(np.degrees(dyaw)) == pytest.approx(0.1, rel=0.25)
    # white: neighbouring samples' errors are not correlated
    assert abs(np.corrcoef(local[:-1, 0], local[1:, 0])[0, 1]) < 0.3
    # the radar saw the true path either way
    frames = [Capture(tmp_path / name / 'radar0').frame(3) for name in ('still', 'shaky')]
    assert np.array_equal(*frames)


def test_timing_offset_shifts_the_radar_stamps(tmp_path):
    scene = _scene(tmp_path, 'corridor', **{'effects.timing_offset': 0.02})
    simulate(scene, tmp_path / 'run', duration=0.5, loops=1, radars=['radar0'], write_bag=False)
    cap = Capture(tmp_path / 'run' / 'radar0')
    assert cap.timestamps[0] == pytest.approx(scene.trajectory.start_time + 0.05 + 0.02, abs=1e-6)
    assert np.diff(cap.timestamps) == pytest.approx(0.1, abs=1e-6)


def test_multipath_adds_the_mirror_images_of_a_reflector_in_the_wall():
    """
    A metal post at (0.5, 1) before a wall at y = 2.

    Bounces via the wall come from its image at (0.5, 3).
    """
    from rpm_ros.sim.returns import radar_returns
    from rpm_ros.sim.scene import Effects, parse_scene
    from rpm_ros.sim.surfaces import scene_segments, surface_scatterers

    doc = {
        'name': 'mirror',
        'walls': [{'points': [[-1, 2], [1, 2]], 'material': 'concrete'}],
        'circles': [{'center': [0.5, 1], 'radius': 0.05, 'material': 'metal'}],
        'trajectory': {'waypoints': [[-0.2, 0], [0.8, 0]]},
        'radars': [{'name': 'radar0', 'extrinsic': {'rpy': [0, 0, 90]}}],
    }
    segments = scene_segments(parse_scene(doc))
    scat = surface_scatterers(segments, np.random.default_rng(0))
    origin, boresight = np.zeros(3), np.array([0.0, 1.0])
    off = radar_returns(origin, boresight, scat, segments, Effects(multipath=False), 15.0)
    on = radar_returns(origin, boresight, scat, segments, Effects(multipath=True), 15.0)
    assert len(off) == off.n_direct and len(on) > on.n_direct
    ghosts = slice(on.n_direct, None)
    image_y = np.concatenate([on.a[ghosts, 1], on.b[ghosts, 1]])
    assert np.any(np.abs(image_y - 3.0) < 0.06)  # the post's mirror image behind the wall
    half_path = 0.5 * (np.linalg.norm(on.a[ghosts], axis=1) + np.linalg.norm(on.b[ghosts], axis=1))
    post = (
        np.abs(np.hypot(on.a[: on.n_direct, 0] - 0.5, on.a[: on.n_direct, 1] - 1.0) - 0.05) < 0.01
    )
    assert np.abs(on.amplitude[ghosts]).max() < np.abs(on.amplitude[: on.n_direct][post]).max()
    single, double = (np.hypot(0.5, 1.0) + np.hypot(0.5, 3.0)) / 2, np.hypot(0.5, 3.0)
    assert np.any(np.abs(half_path - double) < 0.06) and np.any(np.abs(half_path - single) < 0.06)
