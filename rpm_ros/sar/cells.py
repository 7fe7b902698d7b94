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
    ix = np.arange(
        int(np.floor((x - range_max) / resolution)), int(np.ceil((x + range_max) / resolution)) + 1
    )
    iy = np.arange(
        int(np.floor((y - range_max) / resolution)), int(np.ceil((y + range_max) / resolution)) + 1
    )
    gx, gy = np.meshgrid(ix, iy)
    dx = (gx + 0.5) * resolution - x
    dy = (gy + 0.5) * resolution - y
    r = np.hypot(dx, dy)
    cos_az = (dx * np.cos(boresight_yaw) + dy * np.sin(boresight_yaw)) / np.maximum(r, 1e-12)
    keep = (r >= range_min) & (r <= range_max) & (cos_az >= np.cos(np.radians(fov_deg)) - 1e-12)
    return gx[keep], gy[keep]


def cell_centres(ix: np.ndarray, iy: np.ndarray, resolution: float) -> np.ndarray:
    """Exact centres (Q, 2) [m] of cells (ix, iy), float64."""
    return np.stack([(ix + 0.5) * resolution, (iy + 0.5) * resolution], axis=-1)
