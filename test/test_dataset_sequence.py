"""
The paper's dataset layout.

Miniature sequence folders written from a simulated run map like the run itself.
"""

from pathlib import Path
import pickle
import shutil

import numpy as np
import pytest
from rpm_ros.cli import main as cli
from rpm_ros.errors import ConfigError, PoseError
from rpm_ros.io.dataset import read_lidar_pickle, read_lio_trajectory
from rpm_ros.io.map_files import read_npz
from rpm_ros.io.params import load_params
from rpm_ros.io.trajectory_csv import read_poses_csv
from rpm_ros.poses.chirp_poses import chirp_radar_poses
from rpm_ros.poses.se3 import quaternion_to_matrix
from rpm_ros.radar.calibration import calibration_for_errors, write_calibration
from rpm_ros.radar.capture import Capture
import yaml


# the simple scenes (walls along the path, nothing behind them): quick runs of clean geometry
SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes' / 'simple'


@pytest.fixture(scope='module')
def sim(tmp_path_factory):
    out = tmp_path_factory.mktemp('seq')
    assert (
        cli(
            [
                'simulate',
                str(SCENES / 'corridor.yaml'),
                '--out',
                str(out / 'sim'),
                '--duration',
                '1.5',
                '--loops',
                '2',
                '--no-bag',
                '--quiet',
            ]
        )
        == 0
    )
    assert cli(['map', str(out / 'sim'), '--out', str(out / 'simmap'), '--quiet']) == 0
    return out


def _write_trajectory(path: Path, track, layout: int) -> None:
    R = quaternion_to_matrix(track.quaternions)
    rows = []
    for t, p, q, r in zip(track.stamps, track.positions, track.quaternions, R):
        if layout == 8:
            values = [t, *p, *q]
        elif layout == 13:
            values = [t, *np.c_[r, p].reshape(-1)]
        else:
            values = [t, *np.vstack([np.c_[r, p], [0, 0, 0, 1]]).reshape(-1)]
        rows.append(' '.join(f'{v:.9f}' for v in values))
    path.write_text('# timestamp and pose\n' + '\n'.join(rows) + '\n')


def _sequence(sim: Path, dest: Path, layout: int = 8) -> Path:
    """Return a sequence folder holding the simulated run in the dataset's layout."""
    params = load_params(sim / 'sim' / 'params.yaml')
    (dest / 'config').mkdir(parents=True)
    (dest / 'stamp').mkdir()
    (dest / 'pose').mkdir()
    lines = []
    for r in params.radars:
        src = sim / 'sim' / r.name
        shutil.copytree(
            src, dest / r.name, ignore=shutil.ignore_patterns('*.json', 'start_time.txt')
        )
        shutil.copy(src / 'capture.mmwave.json', dest / 'config' / f'{r.name}.mmwave.json')
        cap = Capture(src)
        ones = np.ones((12, 16))
        write_calibration(
            dest / 'config' / f'{r.name}_calib.mat',
            calibration_for_errors(cap.profile, ones, 0 * ones, 0 * ones),
        )  # an ideal board
        T = r.body_T_radar
        (dest / 'config' / f'T_{r.name}_epson.yaml').write_text(
            yaml.safe_dump(
                {
                    'T_radar_epson': {
                        'rows': 4,
                        'cols': 4,
                        'data': [float(v) for v in T.reshape(-1)],
                    }
                }
            )
        )
        lines.append(f'{r.name} start time: {cap.start_time:.9f}')
    (dest / 'stamp' / 'radar_start.txt').write_text('lidar 0.0\n' + '\n'.join(lines) + '\n')
    _write_trajectory(
        dest / 'pose' / 'pose_imu_lio.txt', read_poses_csv(sim / 'sim' / 'odometry.csv'), layout
    )
    return dest


def _same_map(a: Path, b: Path) -> None:
    x, y = read_npz(a / 'map.npz'), read_npz(b / 'map.npz')
    assert x.origin == y.origin and x.shape == y.shape
    np.testing.assert_allclose(x.probability, y.probability, atol=1e-6, equal_nan=True)


@pytest.mark.parametrize('layout', [8, 13, 17])
def test_sequence_maps_like_the_simulator_folder_for_every_trajectory_layout(
    sim, tmp_path, layout
):
    seq = _sequence(sim, tmp_path / 'seq', layout)
    assert cli(['map', str(seq), '--out', str(tmp_path / 'map'), '--quiet']) == 0
    _same_map(sim / 'simmap', tmp_path / 'map')


def test_per_chirp_pose_pickle_maps_like_the_trajectory(sim, tmp_path):
    seq = _sequence(sim, tmp_path / 'seq')
    track = read_poses_csv(sim / 'sim' / 'odometry.csv')
    for r in load_params(sim / 'sim' / 'params.yaml').radars:
        cap = Capture(sim / 'sim' / r.name)
        poses = np.stack(
            [
                chirp_radar_poses(track, t, cap.profile, r.body_T_radar, 0.25)
                for t in cap.timestamps
            ]
        )
        with open(seq / 'pose' / f'pose_{r.name}.pkl', 'wb') as f:
            pickle.dump({'stamp': cap.timestamps, 'pose': poses}, f)
    from rpm_ros.offline import map_run

    with pytest.raises(ConfigError, match=r'pose_radar0.pkl: is a pickle.*--allow-pickle'):
        map_run(seq, tmp_path / 'refused', poses='pickle')
    assert (
        cli(
            [
                'map',
                str(seq),
                '--out',
                str(tmp_path / 'map'),
                '--poses',
                'pickle',
                '--allow-pickle',
                '--quiet',
            ]
        )
        == 0
    )
    _same_map(sim / 'simmap', tmp_path / 'map')


def test_pose_pickle_with_the_wrong_frame_count_is_named(sim, tmp_path):
    from rpm_ros.offline import map_run

    seq = _sequence(sim, tmp_path / 'seq')
    for name in ('radar0', 'radar1'):
        with open(seq / 'pose' / f'pose_{name}.pkl', 'wb') as f:
            pickle.dump({'stamp': np.zeros(3), 'pose': np.zeros((3, 2, 12, 4, 4))}, f)
    n = len(Capture(sim / 'sim' / 'radar0'))
    with pytest.raises(
        ConfigError, match=rf"pose_radar0.pkl: 'pose' holds 3 frames, the capture has {n}"
    ):
        map_run(seq, tmp_path / 'm', poses='pickle', allow_pickle=True)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_convert_writes_a_bag_that_maps_like_the_sequence(sim, tmp_path, storage):
    seq = _sequence(sim, tmp_path / 'seq')
    assert (
        cli(['convert', str(seq), '--out', str(tmp_path / 'bag'), '--storage', storage, '--quiet'])
        == 0
    )
    assert (tmp_path / 'bag' / 'metadata.yaml').exists()
    assert cli(['map', str(tmp_path / 'bag'), '--out', str(tmp_path / 'map'), '--quiet']) == 0
    _same_map(sim / 'simmap', tmp_path / 'map')


def test_missing_file_is_named(sim, tmp_path):
    from rpm_ros.offline import map_run

    seq = _sequence(sim, tmp_path / 'seq')
    (seq / 'config' / 'T_radar1_epson.yaml').unlink()
    with pytest.raises(
        ConfigError, match=r'T_radar1_epson.yaml: missing \(radar to IMU extrinsic\)'
    ):
        map_run(seq, tmp_path / 'm')


def test_unreadable_trajectory_names_the_columns_found(tmp_path):
    path = tmp_path / 'pose_imu_lio.txt'
    path.write_text('1.0 2.0 3.0 4.0 5.0\n2.0 2.0 3.0 4.0 5.0\n')
    with pytest.raises(
        PoseError, match=r'pose_imu_lio.txt: rows have \[5\] columns; accepted layouts: 8 columns'
    ):
        read_lio_trajectory(path)


def test_lidar_pickle_needs_permission_and_states_its_axis_order(tmp_path):
    path = tmp_path / 'lidar.pkl'
    data = np.zeros((3, 5))
    data[0, 4] = 100
    with open(path, 'wb') as f:
        pickle.dump(
            {
                'data': data,
                'resolution': 0.1,
                'width': 5,
                'height': 3,
                't': [1.0, 2.0, 0.0],
                'r': np.eye(3),
            },
            f,
        )
    with pytest.raises(ConfigError, match='lidar.pkl: is a pickle'):
        read_lidar_pickle(path, allow_pickle=False)
    grid, order = read_lidar_pickle(path, allow_pickle=True)
    assert order.startswith('yx') and 'detected' in order
    assert grid.shape == (3, 5) and grid.probability[0, 4] == 1.0 and grid.origin == (1.0, 2.0)
