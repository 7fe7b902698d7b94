"""
A 2-D probability grid with exact cell geometry, shared by radar maps and ground truth.

Cell (row i, column j) covers x in [x0 + j r, x0 + (j+1) r) and y in
[y0 + i r, y0 + (i+1) r): row 0 is the *bottom* (min y), as in
nav_msgs/OccupancyGrid. Unknown cells hold NaN. Cell centres are computed
from integer indices, never from ``linspace`` (docs/evaluation.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.config import P_FREE, P_OCCUPIED


FREE, OCCUPIED, UNKNOWN = 0, 100, -1


@dataclass(frozen=True)
class GridMap:
    """
    A probability grid: ``probability`` (H, W) in [0, 1] or NaN, ``origin``, ``resolution``.

    ``origin``: (x0, y0) of cell (0, 0)'s corner [m]; ``resolution``: the cell size [m].
    """

    probability: np.ndarray
    origin: tuple[float, float]
    resolution: float
    frame_id: str = 'map'

    @property
    def shape(self) -> tuple[int, int]:
        return self.probability.shape

    @property
    def known(self) -> np.ndarray:
        return ~np.isnan(self.probability)

    def centres(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Return the exact centres [m] of the cells given by row and column indices, as (k, 2)."""
        x = self.origin[0] + (np.asarray(cols) + 0.5) * self.resolution
        y = self.origin[1] + (np.asarray(rows) + 0.5) * self.resolution
        return np.stack([x, y], axis=-1)

    def occupied_points(self, threshold: float = 0.6) -> np.ndarray:
        """Centres of cells with P > ``threshold`` (k, 2) [m]."""
        rows, cols = np.nonzero(np.nan_to_num(self.probability, nan=0.0) > threshold)
        return self.centres(rows, cols)

    def cell_of(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) of the cells holding points (..., 2) [m]; may be out of bounds."""
        xy = np.asarray(xy, dtype=np.float64)
        cols = np.floor((xy[..., 0] - self.origin[0]) / self.resolution).astype(np.int64)
        rows = np.floor((xy[..., 1] - self.origin[1]) / self.resolution).astype(np.int64)
        return rows, cols

    def trinary(self, occupied: float = P_OCCUPIED, free: float = P_FREE) -> np.ndarray:
        """Return int8 (H, W): 100 where P > ``occupied``, 0 where P < ``free``, else -1."""
        p = self.probability
        out = np.full(p.shape, UNKNOWN, np.int8)
        with np.errstate(invalid='ignore'):
            out[p > occupied] = OCCUPIED
            out[p < free] = FREE
        return out

    def scaled(self) -> np.ndarray:
        """int8 (H, W): round(100 P), -1 where unknown."""
        out = np.full(self.probability.shape, UNKNOWN, np.int8)
        known = self.known
        out[known] = np.rint(100 * self.probability[known]).astype(np.int8)
        return out
