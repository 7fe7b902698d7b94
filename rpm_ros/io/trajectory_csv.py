"""Pose tracks as CSV: ``stamp,x,y,z,qx,qy,qz,qw`` ([s], [m], unit quaternion)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from rpm_ros.errors import PoseError
from rpm_ros.poses.interpolation import PoseTrack
from rpm_ros.poses.se3 import matrix_to_quaternion


COLUMNS = ['stamp', 'x', 'y', 'z', 'qx', 'qy', 'qz', 'qw']


def write_poses_csv(path: Path, stamps: np.ndarray, poses: np.ndarray) -> Path:
    """Write 4x4 poses with their stamps."""
    q = matrix_to_quaternion(poses[:, :3, :3])
    with open(path, 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for t, T, qq in zip(stamps, poses, q):
            w.writerow([f'{t:.9f}'] + [f'{v:.9f}' for v in (*T[:3, 3], *qq)])
    return Path(path)


def read_poses_csv(path: str | Path) -> PoseTrack:
    """Read a CSV written by :func:`write_poses_csv`; errors name the file and the problem."""
    path = Path(path)
    try:
        with open(path, newline='') as f:
            rows = list(csv.reader(f))
    except FileNotFoundError:
        raise PoseError(f'{path}: pose file not found') from None
    if not rows or rows[0] != COLUMNS:
        raise PoseError(
            f'{path}: expected header {",".join(COLUMNS)}, found '
            f'{",".join(rows[0]) if rows else "nothing"}'
        )
    try:
        data = np.array(rows[1:], dtype=np.float64).reshape(-1, 8)
    except ValueError:
        raise PoseError(f'{path}: every row needs 8 numbers ({",".join(COLUMNS)})') from None
    return PoseTrack(data[:, 0], data[:, 1:4], data[:, 4:8])
