"""
From the log-odds layer to a grid a consumer can use (probabilities, int8 for OccupancyGrid).

The exported window covers every touched tile, rounded out to multiples of
``grow_step`` on a fixed lattice, so its size and origin change in large
steps and a Nav2 costmap is not resized every frame.
"""

from __future__ import annotations

import numpy as np
from rpm_ros.config import ExportConfig
from rpm_ros.grid.tiles import TiledLayer
from rpm_ros.occupancy.grid_map import GridMap


def export_window(
    layer: TiledLayer, resolution: float, grow_step: float
) -> tuple[int, int, int, int] | None:
    """(ix0, iy0, width, height) [cells] of the exported grid, aligned to ``grow_step`` [m]."""
    b = layer.bounds()
    if b is None:
        return None
    step = max(1, int(round(grow_step / resolution)))
    ix0, iy0 = (b[0] // step) * step, (b[1] // step) * step
    ix1, iy1 = -((-b[2]) // step) * step, -((-b[3]) // step) * step
    return ix0, iy0, ix1 - ix0, iy1 - iy0


# FAST-LIO's odometry frame: the map's frame before any pose names one
ODOMETRY_FRAME = 'camera_init'


def map_frame(export: ExportConfig, odometry_frame: str | None = None) -> str:
    """
    Return the published map's frame.

    ``export.frame_id`` where set, else the odometry's frame (whose coordinates the cells are in),
    else :data:`ODOMETRY_FRAME`.
    """
    return export.frame_id or odometry_frame or ODOMETRY_FRAME


def to_grid(
    layer: TiledLayer, resolution: float, export: ExportConfig, odometry_frame: str | None = None
) -> GridMap:
    """Return the probability grid ``sigmoid(L)`` (NaN unknown) over the export window."""
    frame = map_frame(export, odometry_frame)
    win = export_window(layer, resolution, export.grow_step)
    if win is None:
        return GridMap(np.full((1, 1), np.nan), (0.0, 0.0), resolution, frame)
    ix0, iy0, w, h = win
    logodds = layer.dense(ix0, iy0, w, h).astype(np.float64)
    prob = 1.0 / (1.0 + np.exp(-logodds))
    return GridMap(prob, (ix0 * resolution, iy0 * resolution), resolution, frame)


def occupancy_grid_data(grid: GridMap, export: ExportConfig) -> np.ndarray:
    """int8 values for nav_msgs/OccupancyGrid, row-major from (0, 0): trinary or scaled."""
    return grid.trinary(export.occupied, export.free) if export.trinary else grid.scaled()


def changed_window(old: np.ndarray | None, new: np.ndarray) -> tuple[int, int, int, int] | None:
    """
    Return the smallest window ``(x, y, width, height)`` [cells] holding every changed cell.

    ``x`` runs along a row and ``y`` is the row; changed where ``new`` differs from ``old`` (same
    shape, rows = y). The whole grid when there is no ``old`` or the shapes differ; None when
    nothing changed. What a ``map_updates`` message carries.
    """
    if old is None or old.shape != new.shape:
        return 0, 0, new.shape[1], new.shape[0]
    rows, cols = np.nonzero(old != new)
    if len(rows) == 0:
        return None
    return (
        int(cols.min()),
        int(rows.min()),
        int(cols.max() - cols.min() + 1),
        int(rows.max() - rows.min() + 1),
    )
