"""
The paper's public dataset: one sequence folder (docs/dataset.md).

    radar0/, radar1/                  MMWCAS captures
    config/radarN.mmwave.json         chirp configuration
    config/radarN_calib.mat           TI calibration
    config/T_radarN_epson.yaml        radar -> IMU extrinsic (the radar's pose in the IMU frame)
    stamp/radar_start.txt             a line per sensor with its name; last token = start [s]
    pose/pose_imu_lio.txt             LiDAR-inertial trajectory of the IMU
    pose/pose_radarN.pkl              per-chirp radar poses (pickle: loaded only with allow_pickle)
    map/lidar.pkl                     ground-truth grid (pickle: loaded only with allow_pickle)

The trajectory's column layout is not documented: the accepted layouts are
detected by their column count (see :data:`TRAJECTORY_LAYOUTS`). Pickles can
run code when loaded, so they are read only when the user asks explicitly.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import pickle
import re
import warnings

import numpy as np
from rpm_ros.errors import ConfigError, PoseError
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.poses.interpolation import PoseTrack
from rpm_ros.poses.se3 import matrix_to_quaternion, quaternion_to_matrix, transform
from rpm_ros.radar.calibration import load_calibration
from rpm_ros.radar.capture import Capture
from rpm_ros.radar.profile import ChirpProfile
import yaml


TRAJECTORY_LAYOUTS = {
    8: 'stamp x y z qx qy qz qw (TUM)',
    13: 'stamp r11 r12 r13 tx r21 r22 r23 ty r31 r32 r33 tz (stamp + 3x4, row-major)',
    17: 'stamp + 4x4 matrix, row-major',
}


def is_sequence(folder: Path) -> bool:
    """Whether ``folder`` looks like a dataset sequence (radar0/ and stamp/radar_start.txt)."""
    return (folder / 'radar0').is_dir() and (folder / 'stamp' / 'radar_start.txt').exists()


def _need(path: Path, what: str) -> Path:
    if not path.exists():
        raise ConfigError(f'{path}: missing ({what})')
    return path


def radar_names(folder: Path) -> list[str]:
    return sorted(
        p.name for p in folder.iterdir() if p.is_dir() and re.fullmatch(r'radar\d+', p.name)
    )


def start_time(folder: Path, radar: str) -> float:
    """Capture start time [s] of ``radar`` from ``stamp/radar_start.txt``."""
    path = _need(folder / 'stamp' / 'radar_start.txt', 'capture start times')
    for line in path.read_text().splitlines():
        if radar in line.split() or re.search(rf'\b{radar}\b', line):
            token = line.split()[-1]
            try:
                return float(token)
            except ValueError:
                raise ConfigError(
                    f'{path}: the line for {radar} ends in {token!r}, expected a start time [s]'
                ) from None
    raise ConfigError(f"{path}: no line names {radar} (expected '<name> ... <start time [s]>')")


def read_extrinsic(path: Path) -> np.ndarray:
    """IMU_T_radar (4, 4) from the accepted YAML layouts; errors name the keys found."""
    _need(path, 'radar to IMU extrinsic')
    text = re.sub(r'!!opencv-matrix', '', path.read_text()).replace('%YAML:1.0', '')
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: not YAML ({exc})') from None
    T = _find_matrix(doc)
    if T is None:
        keys = sorted(doc) if isinstance(doc, dict) else type(doc).__name__
        raise ConfigError(
            f'{path}: no 4x4 transform found (looked for 16 numbers, a 4x4 list, OpenCV '
            'rows/cols/data, '
            f'or translation + rotation quaternion); keys found: {keys}'
        )
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-4):
        raise ConfigError(f'{path}: the rotation part is not orthonormal')
    return T


def _find_matrix(node) -> np.ndarray | None:
    if isinstance(node, dict):
        if {'rows', 'cols', 'data'} <= set(node) and int(node['rows']) * int(node['cols']) == 16:
            return np.asarray(node['data'], float).reshape(4, 4)
        if 'translation' in node and ('rotation' in node or 'quaternion' in node):
            t = _vector(node['translation'], 'xyz')
            q = _vector(node.get('rotation', node.get('quaternion')), 'xyzw')
            if t is not None and q is not None and len(q) == 4:
                return transform(quaternion_to_matrix(q), t)
        for value in node.values():
            found = _find_matrix(value)
            if found is not None:
                return found
        return None
    try:
        arr = np.asarray(node, float)
    except (TypeError, ValueError):
        return None
    if arr.size == 16:
        return arr.reshape(4, 4)
    if arr.shape == (3, 4):
        return np.vstack([arr, [0, 0, 0, 1]])
    return None


def _vector(node, keys: str):
    if isinstance(node, dict):
        return np.array([float(node[k]) for k in keys]) if all(k in node for k in keys) else None
    return np.asarray(node, float)


def read_lio_trajectory(path: Path) -> PoseTrack:
    """
    Return the IMU trajectory in any accepted layout.

    Errors name the file and the columns found.
    """
    _need(path, 'LiDAR-inertial trajectory')
    rows = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if not line or line.startswith('#'):
            continue
        parts = line.replace(',', ' ').split()
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            if rows:
                raise PoseError(f'{path}: line {line[:60]!r} is not numbers') from None
            continue  # a header line
    widths = {len(r) for r in rows}
    if not rows or len(widths) != 1 or widths.pop() not in TRAJECTORY_LAYOUTS:
        found = sorted({len(r) for r in rows}) or 'no numeric rows'
        raise PoseError(
            f'{path}: rows have {found} columns; accepted layouts: '
            + '; '.join(f'{n} columns = {d}' for n, d in TRAJECTORY_LAYOUTS.items())
        )
    data = np.array(rows)
    n = data.shape[1]
    if n == 8:
        pos, quat = data[:, 1:4], data[:, 4:8]
    else:
        M = data[:, 1:].reshape(-1, 3 if n == 13 else 4, 4)
        pos, quat = M[:, :3, 3], matrix_to_quaternion(M[:, :3, :3])
    order = np.argsort(data[:, 0], kind='stable')
    return PoseTrack(data[order, 0], pos[order], quat[order])


def _load_pickle(path: Path, what: str, allow_pickle: bool):
    """Return what ``path`` pickles (``what`` it holds); refuses without ``allow_pickle``."""
    _need(path, what)
    if not allow_pickle:
        raise ConfigError(
            f'{path}: is a pickle, which can execute code when loaded; pass --allow-pickle to '
            'load it'
        )
    with open(path, 'rb') as f:
        return pickle.load(f)  # noqa: S301 - the user asked for it explicitly


def read_pose_pickle(
    path: Path, n_frames: int, allow_pickle: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Per-chirp poses (frames, loops, 12, 4, 4) and stamps; refuses without ``allow_pickle``."""
    doc = _load_pickle(path, 'per-chirp radar poses', allow_pickle)
    if not isinstance(doc, dict) or 'pose' not in doc:
        raise ConfigError(
            f"{path}: expected a dict with 'stamp' and 'pose', found {type(doc).__name__} "
            f'{sorted(doc) if isinstance(doc, dict) else ""}'
        )
    pose = np.asarray(doc['pose'], float)
    if pose.ndim != 5 or pose.shape[2:] != (12, 4, 4):
        raise ConfigError(
            f"{path}: 'pose' has shape {pose.shape}, expected frames x loops x 12 x 4 x 4"
        )
    if pose.shape[0] != n_frames:
        raise ConfigError(
            f"{path}: 'pose' holds {pose.shape[0]} frames, the capture has {n_frames}"
        )
    return pose, np.asarray(doc.get('stamp', np.arange(len(pose))), float)


def read_lidar_pickle(
    path: Path, allow_pickle: bool, axis_order: str | None = None
) -> tuple[GridMap, str]:
    """Ground truth from ``map/lidar.pkl``: (grid, axis order used and how it was chosen)."""
    doc = _load_pickle(path, 'ground-truth grid', allow_pickle)
    missing = [k for k in ('data', 'resolution', 'width', 'height', 't') if k not in doc]
    if missing:
        raise ConfigError(f'{path}: lacks {missing} (found {sorted(doc)})')
    data = np.asarray(doc['data'], float)
    w, h = int(doc['width']), int(doc['height'])
    if data.ndim == 1:
        data = data.reshape(h, w)
    if axis_order is None:
        if data.shape == (h, w) and w != h:
            axis_order, how = 'yx', 'detected: data is height x width'
        elif data.shape == (w, h) and w != h:
            axis_order, how = 'xy', 'detected: data is width x height'
        else:
            raise ConfigError(
                f'{path}: data {data.shape} with width {w}, height {h} does not tell its axis '
                'order; '
                'pass --gt-axis-order xy or yx'
            )
    else:
        how = 'given'
    grid = data if axis_order == 'yx' else data.T
    if grid.max() > 1.0:
        grid = grid / 100.0 if grid.max() <= 100 else grid / 255.0
    grid = np.where(grid < 0, np.nan, grid)
    t = np.asarray(doc['t'], float).reshape(-1)
    return GridMap(
        grid, (float(t[0]), float(t[1])), float(doc['resolution'])
    ), f'{axis_order} ({how})'


@dataclass(frozen=True)
class SequenceRadar:
    name: str
    capture: Capture
    body_T_radar: np.ndarray
    calibration: object


def open_sequence_radars(folder: Path, radars: list[str] | None = None) -> list[SequenceRadar]:
    """
    Return each radar of the sequence (or of ``radars``): capture, extrinsic, calibration.

    The capture with its chirp profile and start time [s]; the extrinsic IMU_T_radar; the
    calibration None where the sequence has none.
    """
    names = radars or radar_names(folder)
    out = []
    for r in names:
        cfg = folder / 'config'
        profile = ChirpProfile.from_mmwave_json(
            _need(cfg / f'{r}.mmwave.json', f'{r} chirp configuration')
        )
        calib_path = cfg / f'{r}_calib.mat'
        calib = load_calibration(calib_path) if calib_path.exists() else None
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            capture = Capture(
                _need(folder / r, f'{r} capture'),
                profile=profile,
                start_time=start_time(folder, r),
            )
        out.append(SequenceRadar(r, capture, read_extrinsic(cfg / f'T_{r}_epson.yaml'), calib))
    return out
