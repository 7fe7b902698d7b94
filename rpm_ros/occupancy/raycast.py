"""
Rays over the occupancy wedge, traversed cell by cell (docs/method.md).

Every grid cell a ray passes through is visited exactly once, in order:
the ray is cut at each crossing of a grid line (an exact traversal, as
Amanatides and Woo's). Sampling a ray at fixed steps with bilinear
interpolation can step past a one-cell wall, keep the transmittance high
and mark the space behind the wall free; a traversal cannot skip a cell.
Each visited cell contributes its own value (the bilinear interpolant at
its centre). A ray through a grid corner exactly would slip between two
diagonal cells; the origin is nudged by a fixed sub-micrometre offset so
that such a ray crosses one of the side cells instead (4-connected).
"""

from __future__ import annotations

import numpy as np


_CORNER_NUDGE = np.array([1.3e-7, 2.9e-7])  # [m]


def wedge_angles(yaw: float, half_angle_deg: float, step_deg: float) -> np.ndarray:
    """Ray headings [rad] from ``yaw - half`` to ``yaw + half`` every ``step``."""
    n = int(np.floor(2 * half_angle_deg / step_deg + 1e-9)) + 1
    offsets = -half_angle_deg + step_deg * np.arange(n)
    return yaw + np.radians(offsets)


def traverse(
    origin: np.ndarray, angles: np.ndarray, r0: float, r1: float, resolution: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the cells crossed by rays from ``origin`` (2,) [m] at ``angles``.

    Between ranges ``r0`` and ``r1`` [m].

    Returns ``ix``, ``iy`` (rays, M) global cell indices in order along each
    ray and ``valid`` (rays, M); invalid entries pad the shorter rays.
    """
    origin = np.asarray(origin, dtype=np.float64) + _CORNER_NUDGE
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)  # (R, 2)
    ts = [np.full((len(angles), 1), r0), np.full((len(angles), 1), r1)]
    for axis in (0, 1):
        start = origin[axis] + r0 * d[:, axis]
        end = origin[axis] + r1 * d[:, axis]
        lo, hi = np.minimum(start, end), np.maximum(start, end)
        k_min = np.ceil(lo.min() / resolution)
        k_max = np.floor(hi.max() / resolution)
        lines = (np.arange(k_min, k_max + 1) * resolution)[None, :]  # (1, K)
        with np.errstate(divide='ignore', invalid='ignore'):
            t = (lines - origin[axis]) / d[:, axis: axis + 1]
        t = np.where((t > r0) & (t < r1) & np.isfinite(t), t, np.inf)
        ts.append(t)
    t = np.sort(np.concatenate(ts, axis=1), axis=1)
    t0, t1 = t[:, :-1], t[:, 1:]
    with np.errstate(invalid='ignore'):
        valid = np.isfinite(t1) & (t1 - t0 > 1e-9)
    mid = np.where(valid, 0.5 * (t0 + np.where(valid, t1, 0.0)), r0)
    px = origin[0] + mid * d[:, :1]
    py = origin[1] + mid * d[:, 1:]
    ix = np.floor(px / resolution).astype(np.int64)
    iy = np.floor(py / resolution).astype(np.int64)
    return ix, iy, valid
