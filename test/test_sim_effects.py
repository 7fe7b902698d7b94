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
SIMPLE = SCENES / 'simple'  # walls along the path, nothing behind them


def _scene(tmp_path, name='hall', **edits):
    doc = yaml.safe_load((SIMPLE / f'{name}.yaml').read_text())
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


def test_the_ground_truth_drifts_with_the_odometry_as_a_lidar_map_built_on_it_does(tmp_path):
    """
    A run whose odometry drifts 0.08 m/m: its LiDAR ground truth's walls move with the odometry.

    Near the end of the corridor the walls (along x) come out shifted across by the odometry's
    position error there (its y part), to a cell, against a run that does not drift. The LiDAR
    reaches 1.6 m, so each wall cell is seen from the poses beside it only.
    """
    from rpm_ros.io.map_files import read_map_server

    runs = {}
    for name, xy in (('still', 0.0), ('drifting', 0.08)):
        drift = {'xy_per_m': xy, 'yaw_deg_per_m': 0.0}
        scene = _scene(tmp_path, 'corridor', **{'odometry.drift': drift, 'lidar.range': 1.6})
        simulate(scene, tmp_path / name, duration=6.0, loops=1, radars=['radar0'], write_bag=False)
        runs[name] = read_map_server(tmp_path / name / 'gt' / 'map.yaml').occupied_points()
    odom = read_poses_csv(tmp_path / 'drifting' / 'odometry.csv')
    truth = read_poses_csv(tmp_path / 'drifting' / 'gt' / 'trajectory.csv')
    t_end = truth.stamps[-1] - 0.5
    err = odom.at(np.array([t_end]))[0, :3, 3] - truth.at(np.array([t_end]))[0, :3, 3]
    x_end = truth.at(np.array([t_end]))[0, 0, 3]
    assert abs(err[1]) > 0.15  # a shift of cells, not of a fraction of one

    def wall_y(pts, side):  # mean y of the wall cells on one side, within 0.5 m of x_end [m]
        near = (np.abs(pts[:, 0] - x_end) <= 0.5) & (np.sign(pts[:, 1]) == side)
        near &= np.abs(np.abs(pts[:, 1]) - 1.25) <= 0.6
        return float(pts[near, 1].mean())

    for side in (1, -1):
        shift = wall_y(runs['drifting'], side) - wall_y(runs['still'], side)
        assert shift == pytest.approx(err[1], abs=0.1)


def test_a_scene_without_odometry_keys_drifts_as_a_fast_lio_class_odometry(tmp_path):
    """
    The default drift: 0.005 m/m and 0.07 deg/m (docs/simulator.md, odometry.drift).

    In a scene that leaves them out, as the realistic ones do: the heading error after s metres
    is 0.07 s deg and the position error grows as 0.005 m/m plus the heading's lever arm.
    """
    from rpm_ros.poses.se3 import yaw_of

    assert 'drift' not in yaml.safe_load((SCENES / 'office.yaml').read_text())['odometry']
    doc = yaml.safe_load((SIMPLE / 'corridor.yaml').read_text())
    del doc['odometry']['drift']
    (tmp_path / 'corridor.yaml').write_text(yaml.safe_dump(doc))
    scene = load_scene(tmp_path / 'corridor.yaml')
    assert (scene.odometry.drift_xy_per_m, scene.odometry.drift_yaw_deg_per_m) == (0.005, 0.07)
    simulate(scene, tmp_path / 'run', duration=5.0, loops=1, radars=['radar0'], write_bag=False)
    odom = read_poses_csv(tmp_path / 'run' / 'odometry.csv')
    truth = read_poses_csv(tmp_path / 'run' / 'gt' / 'trajectory.csv')
    t = odom.stamps[(odom.stamps > truth.stamps[0]) & (odom.stamps < truth.stamps[-1])]
    travelled = (t - t[0]) * 1.0 + (t[0] - scene.trajectory.start_time)  # 1 m/s
    dyaw = np.degrees(np.angle(np.exp(1j * (yaw_of(odom.at(t)) - yaw_of(truth.at(t))))))
    np.testing.assert_allclose(dyaw, 0.07 * travelled, atol=2e-3)
    err = np.linalg.norm(odom.at(t)[:, :3, 3] - truth.at(t)[:, :3, 3], axis=1)
    assert np.all(err >= 0.005 * travelled - 1e-3) and err[-1] < 0.01 * travelled[-1]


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


def _ghosts_of(doc: dict, **effects):
    """Return the direct returns and the bounce returns of one pose at the origin, looking +y."""
    from rpm_ros.sim.returns import radar_returns
    from rpm_ros.sim.scene import Effects, parse_scene
    from rpm_ros.sim.surfaces import scene_segments, surface_scatterers

    doc = {
        'name': 'mirror',
        'trajectory': {'waypoints': [[-0.2, 0], [0.8, 0]]},
        'radars': [{'name': 'radar0', 'extrinsic': {'rpy': [0, 0, 90]}}],
        **doc,
    }
    segments = scene_segments(parse_scene(doc))
    scat = surface_scatterers(segments, np.random.default_rng(0))
    got = radar_returns(
        np.zeros(3), np.array([0.0, 1.0]), scat, segments, Effects(**effects), 15.0
    )
    return got, slice(got.n_direct, None)


def test_a_box_face_mirrors_a_reflector_as_a_wall_does_and_the_clean_preset_does_not():
    # a metal post at (0.5, 1) before a metal box whose face is the line y = 2
    doc = {
        'boxes': [{'center': [0, 2.5], 'size': [2, 1], 'material': 'metal'}],
        'circles': [{'center': [0.5, 1], 'radius': 0.05, 'material': 'metal'}],
    }
    on, ghosts = _ghosts_of(doc)
    image_y = np.concatenate([on.a[ghosts, 1], on.b[ghosts, 1]])
    assert np.any(np.abs(image_y - 3.0) < 0.06)  # the post's image behind the face
    off, _ = _ghosts_of(doc, solid_mirrors=False)
    assert len(off) == off.n_direct


def test_the_specular_point_on_a_circle_makes_equal_angles_and_the_shortest_path():
    from rpm_ros.sim.returns import circle_specular_point

    rng = np.random.default_rng(3)
    centre, radius, origin = np.array([0.4, 2.0]), 0.3, np.zeros(2)
    q = np.c_[rng.uniform(-2, 2, 40), rng.uniform(0.2, 1.5, 40)]
    points, valid = circle_specular_point(origin, q, centre, radius)
    assert valid.all()
    n = (points - centre) / radius
    to_o = (origin - points) / np.linalg.norm(origin - points, axis=1, keepdims=True)
    to_q = (q - points) / np.linalg.norm(q - points, axis=1, keepdims=True)
    # the law of reflection: the normal bisects the directions to the radar and to the source
    np.testing.assert_allclose(
        np.einsum('ij,ij->i', n, to_o), np.einsum('ij,ij->i', n, to_q), atol=2e-4
    )
    # and the path is the shortest over the circle, from a dense search
    phi = np.linspace(-np.pi, np.pi, 200_000)
    p = centre + radius * np.c_[np.cos(phi), np.sin(phi)]
    for k in range(0, 40, 7):
        dense = (np.linalg.norm(p - origin, axis=1) + np.linalg.norm(p - q[k], axis=1)).min()
        mine = np.linalg.norm(points[k] - origin) + np.linalg.norm(points[k] - q[k])
        assert mine == pytest.approx(dense, abs=1e-7)


def test_a_metal_cylinder_mirrors_weaker_than_a_plate_by_the_divergence_factor():
    # a source at (1, 1); a metal cylinder of radius 0.3; a metal plate tangent to it at the
    # specular point: the same bounce and image, the cylinder's field weaker by
    # sqrt((s1 + s2) / (s1 + s2 + 2 s1 s2 / (a cos theta))) (by hand below), the plate's by 1
    from rpm_ros.sim.returns import _circle_bounces, _flat_bounces, circle_specular_point
    from rpm_ros.sim.scene import parse_scene
    from rpm_ros.sim.surfaces import scene_segments

    source, centre, radius = np.array([1.0, 1.0]), np.array([-0.2, 2.4]), 0.3
    p, _ = circle_specular_point(np.zeros(2), source[None], centre, radius)
    p = p[0]
    n = (p - centre) / radius
    s1, s2 = np.linalg.norm(p), np.linalg.norm(source - p)
    cos_t = float(np.dot(p / s1, -n))
    by_hand = np.sqrt((s1 + s2) / (s1 + s2 + 2 * s1 * s2 / (radius * cos_t)))

    def segments(**doc):
        return scene_segments(parse_scene({
            'name': 'mirror',
            'trajectory': {'waypoints': [[-0.2, 0], [0.8, 0]]},
            'radars': [{'name': 'radar0'}],
            **doc,
        }))

    q = np.array([[*source, 0.0]])
    cylinder = segments(circles=[{'center': centre.tolist(), 'radius': radius}])
    got = _circle_bounces(q, np.zeros(3), cylinder)
    plate = {'center': (p - 0.05 * n).tolist(), 'size': [1.0, 0.1],
             'yaw': float(np.degrees(np.arctan2(n[1], n[0])) + 90.0), 'material': 'metal'}
    flat_segments = segments(boxes=[plate])
    flat = _flat_bounces(q, np.zeros(3), flat_segments, np.arange(len(flat_segments)))
    assert len(got[0]) == 1
    # the plate's face through p (its far face's bounce is behind it: the legs' check drops it)
    k = int(np.argmin(np.linalg.norm(flat[2] - p, axis=1)))
    np.testing.assert_allclose(got[2][0], p, atol=1e-9)  # the bounce
    np.testing.assert_allclose(flat[2][k], p, atol=1e-5)  # 10 um: 0.03 rad at 77 GHz
    np.testing.assert_allclose(got[3][0], flat[3][k], atol=1e-5)  # the same image
    np.testing.assert_allclose(got[4][0], n, atol=1e-9)  # the normal at the bounce
    assert got[5][0] == pytest.approx(by_hand, rel=1e-9) and flat[5][k] == 1.0
    assert by_hand < 0.8


def test_a_wall_seen_square_on_comes_back_at_twice_its_range_via_the_radars_own_face():
    # a metal wall at y = R = 2 before the radar at the origin looking +y; the face (0.2 m wide)
    # mirrors the wall's return back to it: a patch at (s, R) is seen via its image in the face
    # (s, -R) and then in the wall (s, 3R), on one leg; the ray meets the face at 2 s / 3, so
    # only patches with |s| <= 0.15 m have the ghost, at half path (hypot(s, R) + hypot(s, 3R)) / 2
    from rpm_ros.radar.antenna import antenna_pattern
    from rpm_ros.sim.materials import ament_factor, MATERIALS

    wall = {'walls': [{'points': [[-2, 2], [2, 2]], 'material': 'metal'}]}
    on, ghosts = _ghosts_of(wall)
    a, b, amp = on.a[ghosts], on.b[ghosts], on.amplitude[ghosts]
    face = (np.abs(a[:, 1] - 6.0) < 1e-9) != (np.abs(b[:, 1] - 6.0) < 1e-9)  # one leg via both
    assert face.sum() >= 10
    src = np.where((np.abs(a[:, 1] - 6.0) < 1e-9)[:, None], b, a)[face]
    img = np.where((np.abs(a[:, 1] - 6.0) < 1e-9)[:, None], a, b)[face]
    np.testing.assert_allclose(src[:, 1], 2.0)  # sources on the wall
    np.testing.assert_allclose(img[:, 0], src[:, 0])  # their images straight behind
    assert np.abs(src[:, 0]).max() <= 0.15 + 1e-9
    half_path = 0.5 * (np.linalg.norm(src, axis=1) + np.linalg.norm(img, axis=1))
    np.testing.assert_allclose(half_path, 0.5 * (np.hypot(src[:, 0], 2) + np.hypot(src[:, 0], 6)))
    # the ghost's field against the same patch's direct one, by the image method: the face's
    # reflectivity, the wall's coherent reflection, the pattern on the bounced leg, the
    # spreading of that leg over 3 R instead of R, and the wall's column over the path's Fresnel
    # zone (stationary phase of exp(-j k z^2 (1 / r1 + 1 / r2) / 2) against the direct 2 / R)
    direct = {
        tuple(np.round(p[:2], 9)): x
        for p, x in zip(on.a[: on.n_direct], on.amplitude[: on.n_direct])
    }
    s = src[:, 0]
    ratio = np.abs(amp[face]) / np.abs([direct[tuple(np.round(p[:2], 9))] for p in src])
    cos_img = 6.0 / np.hypot(s, 6.0)
    by_hand = (
        0.5 * ament_factor(MATERIALS['metal'].roughness_mm, cos_img, 78.0e9)
        * antenna_pattern(cos_img) / antenna_pattern(2.0 / np.hypot(s, 2.0))
        * np.hypot(s, 2.0) / np.hypot(s, 6.0)
        * np.sqrt((1 / np.hypot(s, 2.0) + 1 / np.hypot(s, 2.0))
                  / (1 / np.hypot(s, 2.0) + 1 / np.hypot(s, 6.0)))
    )
    np.testing.assert_allclose(ratio, by_hand, rtol=1e-9)
    assert by_hand.max() == pytest.approx(0.5 / 3 * np.sqrt(1.5), rel=0.01)
    narrow, g = _ghosts_of(wall, face_width=0.05)
    keep = np.abs(narrow.a[g, 1] - 6.0) < 1e-9
    assert 0 < keep.sum() and np.abs(narrow.b[g][keep, 0]).max() <= 0.0375 + 1e-9
    for off in ({'face_ghost': False}, {'face_reflectivity': 0.0}):
        got, g = _ghosts_of(wall, **off)
        assert not np.any(np.abs(np.r_[got.a[g, 1], got.b[g, 1]] - 6.0) < 1e-9)


def test_calibration_leaves_no_pointing_error_by_default_and_the_reported_bias_as_a_switch(
    tmp_path,
):
    # a metal pole 3 m straight ahead; beamformed over the elevation-0 virtual array at its
    # range bin, it peaks where it stands with nothing left by calibration, at the residue's
    # +-2.5 deg from there with the reported bias (the phase ramp of a calibration target that
    # far off boresight), and the default per-channel and per-chip drift leaves it there
    from rpm_ros.radar.antenna import virtual_elevation_index, virtual_positions
    from rpm_ros.radar.range_fft import range_spectrum
    from rpm_ros.sim.scene import parse_scene

    def peak_deg(name: str, **residue) -> float:
        doc = {
            'name': 'pole', 'seed': 2,
            'circles': [{'center': [0.0, 3.0], 'radius': 0.05, 'material': 'metal'}],
            'trajectory': {'waypoints': [[0, 0], [0.2, 0]], 'speed': 0.5},
            'radars': [{'name': 'radar0', 'extrinsic': {'rpy': [0, 0, 90]}}],
            'effects': {'noise_std': 0.0, 'multipath': False, 'floor_clutter': 0.0,
                        'clutter_objects': 0.0, **residue},
        }
        out = simulate(parse_scene(doc), tmp_path / name, duration=0.3, loops=1,
                       write_bag=False)
        cap = Capture(out / 'radar0')
        spec = range_spectrum(cap.frame(0))[0]  # (slots, rx, bins)
        k_bin = int(np.argmax(np.abs(spec).sum(axis=(0, 1))))
        flat = virtual_elevation_index() == 0
        x, y = spec[..., k_bin][flat], virtual_positions()[..., 1][flat]
        k = 2 * np.pi * cap.profile.centre_sample_freq / 299792458.0
        angles = np.radians(np.arange(-8.0, 8.0, 0.02))
        beam = np.abs(np.exp(1j * k * np.sin(angles)[:, None] * y[None]) @ x)
        return float(np.degrees(angles[np.argmax(beam)]))

    none = {'residue_chip_phase_deg': 0.0, 'residue_phase_deg': 0.0, 'residue_gain_db': 0.0}
    clean = peak_deg('none', **none)
    assert clean == pytest.approx(0.0, abs=0.3)  # the pole, seen from the array's centre
    assert peak_deg('default') == pytest.approx(clean, abs=0.1)
    assert abs(peak_deg('ramp', residue_aoa_deg=2.5, **none) - clean) == pytest.approx(
        2.5, abs=0.15
    )


def test_the_calibration_residue_is_a_phase_ramp_chip_steps_and_channel_errors():
    from rpm_ros.radar.antenna import tx_id_of_slot, virtual_positions
    from rpm_ros.sim.effects import calibration_residue
    from rpm_ros.sim.scene import Effects

    f = 78.0e9
    k = 2 * np.pi * f / 299792458.0
    y = virtual_positions()[..., 1]
    none = {'residue_chip_phase_deg': 0.0, 'residue_phase_deg': 0.0, 'residue_gain_db': 0.0}
    assert calibration_residue(Effects(**none), f, np.random.default_rng(0)) is None
    ramp = calibration_residue(Effects(residue_aoa_deg=2.0, **none), f, np.random.default_rng(0))
    sign = np.sign(np.angle(ramp[0, 1] * np.conj(ramp[0, 0])) * (y[0, 0] - y[0, 1]))
    np.testing.assert_allclose(ramp, np.exp(-1j * k * y * np.sin(np.radians(2.0) * sign)))
    chips = calibration_residue(
        Effects(**{**none, 'residue_chip_phase_deg': 20.0}), f, np.random.default_rng(1)
    )
    phase = np.angle(chips)
    np.testing.assert_allclose(np.abs(chips), 1.0)
    # one step per chip's LO path, + on its TX and - on its RX: the same within a chip's four
    # RX, and none where the TX and the RX are on one chip
    np.testing.assert_allclose(np.ptp(phase.reshape(12, 4, 4), axis=2), 0.0, atol=1e-12)
    assert np.ptp(phase[0]) > np.radians(1.0)
    tx_chip = np.array([tx_id_of_slot(s) // 3 for s in range(12)])
    same = tx_chip[:, None] == (np.arange(16) // 4)[None, :]
    np.testing.assert_allclose(phase[same], 0.0, atol=1e-12)
    noisy = calibration_residue(
        Effects(**{**none, 'residue_phase_deg': 5.0, 'residue_gain_db': 1.0}), f,
        np.random.default_rng(2),
    )
    assert np.std(np.angle(noisy)) == pytest.approx(np.radians(5.0), rel=0.2)
    assert np.std(20 * np.log10(np.abs(noisy))) == pytest.approx(1.0, rel=0.2)
    # the default: +-3 deg and +-1 dB of drift per channel as uniform spreads (1.7 deg, 0.58 dB)
    # and a chip's step as large, on the 3/4 of the channels whose TX and RX chips differ:
    # phase std sqrt(1 + 3/4 x 2) x 1.7 deg = 2.7 deg, no ramp
    drawn = [calibration_residue(Effects(), f, np.random.default_rng(s)) for s in range(60)]
    drawn = np.stack(drawn)
    assert np.std(np.angle(drawn)) == pytest.approx(np.radians(np.sqrt(2.5) * 1.7), rel=0.1)
    assert np.std(20 * np.log10(np.abs(drawn))) == pytest.approx(0.58, rel=0.1)
