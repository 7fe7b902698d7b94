"""Which grid cells a radar frame back-projects onto: the SAR range and azimuth gates."""

from __future__ import annotations

import numpy as np


def cells_in_fov(
    origin_xy: np.ndarray,
    boresight_yaw: float,
    range_min: float,
    range_max: float,
    fov_deg: float,
    resolution: float,
) -> tuple[np.ndarray, np.ndarray]:
    """
    Global indices (ix, iy) of cells whose centres lie within the gates.

    ``origin_xy`` [m] and ``boresight_yaw`` [rad] are the radar's position and
    heading in the map frame; ranges [m]; ``fov_deg`` is the half angle.
    """
    x, y = float(origin_xy[0]), float(origin_xy[1])
    (x0, x1), (y0, y1) = sector_box(boresight_yaw, range_max, fov_deg)
    ix = np.arange(
        int(np.floor((x + x0) / resolution)) - 1, int(np.ceil((x + x1) / resolution)) + 1
    )
    iy = np.arange(
        int(np.floor((y + y0) / resolution)) - 1, int(np.ceil((y + y1) / resolution)) + 1
    )
    gx, gy = np.meshgrid(ix, iy)
    dx = (gx + 0.5) * resolution - x
    dy = (gy + 0.5) * resolution - y
    r = np.hypot(dx, dy)
    cos_az = (dx * np.cos(boresight_yaw) + dy * np.sin(boresight_yaw)) / np.maximum(r, 1e-12)
    keep = (r >= range_min) & (r <= range_max) & (cos_az >= np.cos(np.radians(fov_deg)) - 1e-12)
    return gx[keep], gy[keep]


def sector_box(yaw: float, radius: float, half_angle_deg: float):
    """
    Return the bounding box ((x_lo, x_hi), (y_lo, y_hi)) [m] of a sector about the origin.

    Radius ``radius`` [m], centred on heading ``yaw`` [rad], ``half_angle_deg`` either side: its
    apex, its two edges' ends and the points of its arc due east, north, west and south.
    """
    half = np.radians(half_angle_deg)
    angles = [yaw - half, yaw + half] + [
        a for a in np.arange(4) * np.pi / 2
        if abs((a - yaw + np.pi) % (2 * np.pi) - np.pi) <= half
    ]
    px = [0.0] + [radius * np.cos(a) for a in angles]
    py = [0.0] + [radius * np.sin(a) for a in angles]
    return (min(px), max(px)), (min(py), max(py))


def cell_centres(ix: np.ndarray, iy: np.ndarray, resolution: float) -> np.ndarray:
    """Exact centres (Q, 2) [m] of cells (ix, iy), float64."""
    return np.stack([(ix + 0.5) * resolution, (iy + 0.5) * resolution], axis=-1)
