import numpy as np
import pytest
from rpm_ros.errors import PoseError
from rpm_ros.poses.interpolation import PoseTrack
from rpm_ros.poses.se3 import matrix_to_quaternion, quaternion_to_matrix, rot_z, yaw_of


def _track():
    stamps = np.array([0.0, 0.1, 0.2, 0.5])
    pos = np.array([[0, 0, 0], [1, 0, 0], [1, 2, 0], [1, 2, 3]], float)
    q = matrix_to_quaternion(rot_z(np.radians([0, 90, 90, 90])))
    return PoseTrack(stamps, pos, q)


def test_linear_translation_and_slerp_rotation_between_brackets():
    T = _track().at(np.array([0.05, 0.15, 0.025]), interpolation='linear')
    np.testing.assert_allclose(T[0, :3, 3], [0.5, 0, 0])
    np.testing.assert_allclose(T[1, :3, 3], [1, 1, 0])
    assert np.degrees(yaw_of(T[0, :3, :3])) == pytest.approx(
        45.0
    )  # slerp halfway from 0 to 90 deg
    assert np.degrees(yaw_of(T[2, :3, :3])) == pytest.approx(22.5)


def test_samples_are_reproduced_exactly():
    tr = _track()
    T = tr.at(tr.stamps)
    np.testing.assert_allclose(T[:, :3, 3], tr.positions, atol=1e-12)


def test_no_extrapolation():
    with pytest.raises(PoseError, match='not inside the odometry'):
        _track().at(np.array([0.6]))
    with pytest.raises(PoseError, match='not inside the odometry'):
        _track().at(np.array([-0.01]))


def test_wide_bracket_is_refused():
    with pytest.raises(PoseError, match='bracket of 0.300 s.*exceeds max_gap 0.250'):
        _track().at(np.array([0.3]), max_gap=0.25)


def test_stamps_must_increase():
    with pytest.raises(PoseError, match='stamps must increase'):
        PoseTrack(np.array([0.0, 0.0]), np.zeros((2, 3)), np.tile([0, 0, 0, 1.0], (2, 1)))


def test_quaternion_round_trip():
    R = quaternion_to_matrix(np.array([0.1, -0.2, 0.3, 0.9]))
    np.testing.assert_allclose(quaternion_to_matrix(matrix_to_quaternion(R)), R, atol=1e-12)


def _circle_track(rate=10.0, radius=1.0, speed=1.0, seconds=4.0):
    """
    Odometry of a circle driven at ``speed`` [m/s] (yaw rate speed / radius).

    Sampled at ``rate`` [Hz].
    """
    t = np.arange(0.0, seconds + 1e-9, 1.0 / rate)
    return t, _circle(t, radius, speed)


def _circle(t, radius, speed):
    a = speed / radius * t
    pos = np.c_[radius * np.sin(a), radius * (1 - np.cos(a)), np.zeros_like(a)]
    return PoseTrack(t, pos, matrix_to_quaternion(rot_z(a)))


def test_cubic_interpolation_follows_a_turn_to_a_tenth_of_a_millimetre_where_a_line_errs_1():
    """
    1 m/s, 1 rad/s, odometry at 10 Hz (FAST-LIO's rate).

    The chord's sagitta is r (1 - cos(w dt / 2)) = 1.25 mm at mid-interval, 3.9 rad of phase at 77
    GHz; the cubic must stay below 0.1 mm.
    """
    t, track = _circle_track()
    times = np.linspace(0.5, 3.5, 3001)
    truth = _circle(times, 1.0, 1.0).at(times)[:, :3, 3]
    linear = np.linalg.norm(track.at(times, interpolation='linear')[:, :3, 3] - truth, axis=1)
    cubic = np.linalg.norm(track.at(times, interpolation='cubic')[:, :3, 3] - truth, axis=1)
    assert linear.max() == pytest.approx(
        1.0 * (1 - np.cos(0.05)), rel=1e-3
    )  # the sagitta, by hand
    assert cubic.max() < 1e-4


def test_cubic_interpolation_is_exact_for_constant_acceleration_and_keeps_the_samples():
    t = np.array([0.0, 0.1, 0.25, 0.3, 0.5])  # uneven spacing, as real odometry
    pos = np.c_[0.5 * 2.0 * t**2 + 0.3 * t, -t, np.zeros_like(t)]  # 2 m/s^2 along x
    track = PoseTrack(t, pos, np.tile([0, 0, 0, 1.0], (5, 1)))
    times = np.linspace(0.1, 0.3, 41)  # interior intervals
    expected = np.c_[times**2 + 0.3 * times, -times, np.zeros_like(times)]
    np.testing.assert_allclose(track.at(times)[:, :3, 3], expected, atol=1e-12)
    np.testing.assert_allclose(track.at(t)[:, :3, 3], pos, atol=1e-12)
    with pytest.raises(
        PoseError, match="interpolation must be 'cubic' or 'linear', found 'spline'"
    ):
        track.at(times, interpolation='spline')


def test_the_pose_node_poses_a_frame_from_the_samples_around_it_as_from_the_whole_buffer():
    import collections

    from rpm_ros.nodes.pose import PoseInterpolator

    t, track = _circle_track(rate=200.0, seconds=30.0)
    node = PoseInterpolator.__new__(PoseInterpolator)  # only the windowing, no ROS node
    node.odom = collections.deque(zip(t, track.positions, track.quaternions))
    times = np.linspace(12.3, 12.34, 50)
    window = node._track_around(t, times[0], times[-1])
    assert len(window.stamps) < 20
    np.testing.assert_array_equal(window.at(times), track.at(times))


def test_a_simulated_turn_focuses_with_cubic_poses_and_blurs_with_straight_ones(tmp_path):
    """
    Point targets around a circle driven at 1 m/s, 1 rad/s.

    Each frame back-projected with the simulator's true chirp poses (the reference image) and with
    poses interpolated from its 10 Hz odometry.
    """
    from rpm_ros.cli import main as cli
    from rpm_ros.io.run_input import open_input
    from rpm_ros.methods.sar import SarMethod
    from rpm_ros.poses.chirp_poses import chirp_radar_poses
    from rpm_ros.sim.run import plan, radar_extrinsic
    from rpm_ros.sim.scene import load_scene
    from rpm_ros.sim.trajectory import body_poses
    import yaml

    ang = np.radians(np.arange(0, 200, 10))
    scene = {
        'name': 'circle',
        'seed': 4,
        'walls': [{'points': [[-3.5, -2.5], [3.5, -2.5]], 'material': 'concrete'}],
        'circles': [
            {
                'center': [float(2.4 * np.cos(a)), float(1 + 2.4 * np.sin(a))],
                'radius': 0.05,
                'material': 'metal',
            }
            for a in np.radians([-60, -20, 20, 60])
        ],
        'trajectory': {
            'waypoints': np.c_[np.cos(ang - np.pi / 2), 1 + np.sin(ang - np.pi / 2)].tolist(),
            'speed': 1.0,
            'turn_radius': 1.5,
            'start_time': 1700000000.0,
        },
        'radars': [
            {'name': 'radar1', 'extrinsic': {'xyz': [0.0, -0.12, 0.0], 'rpy': [0, 0, -90]}}
        ],
        'effects': {'multipath': False, 'floor_clutter': 0, 'clutter_objects': 0},
        # the interpolation alone: an odometry that does not drift
        'odometry': {'drift': {'xy_per_m': 0.0, 'yaw_deg_per_m': 0.0}},
    }
    (tmp_path / 'circle.yaml').write_text(yaml.safe_dump(scene))
    assert (
        cli(
            [
                'simulate',
                str(tmp_path / 'circle.yaml'),
                '--out',
                str(tmp_path / 'sim'),
                '--duration',
                '2.5',
                '--loops',
                '2',
                '--no-bag',
                '--quiet',
            ]
        )
        == 0
    )
    run = open_input(tmp_path / 'sim')
    sc = load_scene(tmp_path / 'circle.yaml')
    p = plan(sc, 2.5, 2)
    odom_T_world = np.linalg.inv(
        body_poses(p.path, p.arc_length(np.array(p.t0)))
    )  # camera_init: the first pose
    setup = run.setups[0]
    maps = {k: SarMethod(run.params.config, run.setups) for k in ('true', 'linear', 'cubic')}
    for ref in list(run.frames())[3:]:  # past the path's first straight piece
        times = ref.stamp + setup.profile.chirp_start_times()
        poses = {
            'true': odom_T_world
            @ body_poses(p.path, p.arc_length(times))
            @ radar_extrinsic(sc.radars[0])
        }
        for m in ('linear', 'cubic'):
            poses[m] = chirp_radar_poses(
                run.track, ref.stamp, setup.profile, setup.body_T_radar, 1.0, 0.0, m
            )
        frame = ref.load()
        for k, mapper in maps.items():
            mapper.integrate(ref.radar, frame, poses[k])
    b = maps['true'].integration.sar.count.bounds()
    truth = maps['true'].integration.sar.sum.dense(b[0], b[1], b[2] - b[0], b[3] - b[1])
    bright = np.abs(truth) > np.percentile(np.abs(truth), 99)
    ser = {
        m: 10
        * np.log10(
            np.sum(np.abs(truth[bright]) ** 2)
            / np.sum(
                np.abs(
                    maps[m].integration.sar.sum.dense(b[0], b[1], b[2] - b[0], b[3] - b[1])[bright]
                    - truth[bright]
                )
                ** 2
            )
        )
        for m in ('linear', 'cubic')
    }
    assert ser['cubic'] > 20.0 and ser['linear'] < 3.0, ser
