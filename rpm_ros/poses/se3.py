"""Small SE(3) helpers on numpy arrays: rotations, quaternions (x, y, z, w), 4x4 transforms."""

from __future__ import annotations

import numpy as np


def rot_z(yaw: np.ndarray | float) -> np.ndarray:
    """Rotation matrices about z for ``yaw`` [rad], shape (..., 3, 3)."""
    yaw = np.asarray(yaw, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    z, o = np.zeros_like(yaw), np.ones_like(yaw)
    return np.stack(
        [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2
    )


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation matrix from roll, pitch, yaw [rad] (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    cr, sr, cp, sp, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def transform(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """4x4 homogeneous transforms from (..., 3, 3) rotations and (..., 3) translations."""
    rotation, translation = np.asarray(rotation), np.asarray(translation)
    out = np.zeros(rotation.shape[:-2] + (4, 4))
    out[..., :3, :3] = rotation
    out[..., :3, 3] = translation
    out[..., 3, 3] = 1.0
    return out


def invert(T: np.ndarray) -> np.ndarray:
    """Inverse of (..., 4, 4) rigid transforms."""
    R = T[..., :3, :3]
    Rt = np.swapaxes(R, -1, -2)
    return transform(Rt, -np.einsum('...ij,...j->...i', Rt, T[..., :3, 3]))


def apply(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply (..., 4, 4) transforms to (..., 3) points (broadcasting)."""
    return np.einsum('...ij,...j->...i', T[..., :3, :3], points) + T[..., :3, 3]


def matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    """
    Return unit quaternions (x, y, z, w) of (..., 3, 3) rotations, w >= 0.

    Shepperd's method, vectorised: each rotation takes the branch of its largest of ``trace``
    and the diagonal, so no square root is of a small number.
    """
    R = np.asarray(R, dtype=np.float64)
    m = R.reshape(-1, 3, 3)
    diag = np.diagonal(m, axis1=1, axis2=2)
    tr = diag.sum(axis=1)
    q = np.empty((len(m), 4))
    by_trace = tr > 0
    if by_trace.any():
        r = m[by_trace]
        s = 2.0 * np.sqrt(tr[by_trace] + 1.0)
        q[by_trace] = np.stack(
            [
                (r[:, 2, 1] - r[:, 1, 2]) / s,
                (r[:, 0, 2] - r[:, 2, 0]) / s,
                (r[:, 1, 0] - r[:, 0, 1]) / s,
                0.25 * s,
            ],
            axis=1,
        )
    largest = np.argmax(diag, axis=1)
    for k in range(3):
        sel = ~by_trace & (largest == k)
        if not sel.any():
            continue
        j, h = (k + 1) % 3, (k + 2) % 3
        r = m[sel]
        s = 2.0 * np.sqrt(1.0 + r[:, k, k] - r[:, j, j] - r[:, h, h])
        v = np.empty((len(r), 4))
        v[:, k] = 0.25 * s
        v[:, j] = (r[:, j, k] + r[:, k, j]) / s
        v[:, h] = (r[:, h, k] + r[:, k, h]) / s
        v[:, 3] = (r[:, h, j] - r[:, j, h]) / s
        q[sel] = v
    q *= np.where(q[:, 3:] < 0, -1.0, 1.0)
    return q.reshape(R.shape[:-2] + (4,))


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotations (..., 3, 3) of quaternions (x, y, z, w); the quaternion is normalised first."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def slerp(q0: np.ndarray, q1: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation of quaternions (..., 4) at fractions ``u`` in [0, 1]."""
    q0, q1, u = np.asarray(q0, float), np.asarray(q1, float), np.asarray(u, float)[..., None]
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    small = theta < 1e-6
    sin_t = np.where(small, 1.0, np.sin(theta))
    a = np.where(small, 1 - u, np.sin((1 - u) * theta) / sin_t)
    b = np.where(small, u, np.sin(u * theta) / sin_t)
    out = a * q0 + b * q1
    return out / np.linalg.norm(out, axis=-1, keepdims=True)


def yaw_of(R: np.ndarray) -> np.ndarray:
    """Heading [rad] of the x axis of rotations (..., 3, 3) projected on the xy plane."""
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])
