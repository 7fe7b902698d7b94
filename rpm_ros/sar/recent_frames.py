"""
The SAR image of one radar's last few frames: what it sees from where it is now.

The map ``M`` sums every view of a cell, from whichever side the radar saw
it. An occupancy ray from pose t can cross an obstacle the radar does not
see from there (a smooth wall at grazing incidence, a speckle null in a
wall) and meet, metres on, a wall that the map knows only from its other
side: transmittance then stops the ray there, and everything between is
marked free. The recent image holds the frames t .. t + delay of one radar,
the same frames the focus delay waits for, so its returns are returns seen
from pose t's side. The occupancy update asks it which returns back a ray's
free evidence (:func:`rpm_ros.occupancy.log_odds.backed_by_a_return`).
"""

from __future__ import annotations

import numpy as np
from rpm_ros.grid.tiles import TiledLayer
from rpm_ros.sar.amplitude import normalised_amplitude


class RecentFrames:
    """Sum and count of the frames added and not yet removed (a short aperture, sliding)."""

    def __init__(self, tile_cells: int) -> None:
        self.sum = TiledLayer(tile_cells, np.complex128, 0)
        self.count = TiledLayer(tile_cells, np.float64, 0.0)

    def add(self, cells) -> None:
        """
        Add one frame's contribution.

        ``cells`` has ``ix``, ``iy``, ``values`` (complex) and ``n``.
        """
        groups = self._groups(cells)
        self.sum.add(cells.ix, cells.iy, cells.values, groups)
        self.count.add(cells.ix, cells.iy, cells.n, groups)

    def remove(self, cells) -> None:
        """Take out a frame added before (its update is done)."""
        groups = self._groups(cells)
        self.sum.add(cells.ix, cells.iy, -np.asarray(cells.values), groups)
        self.count.add(cells.ix, cells.iy, -cells.n, groups)
        for key in [k for k, c in self.count.tiles.items() if not np.any(c > 0.5)]:
            del self.count.tiles[key]  # nothing left in the tile: memory stays bounded
            self.sum.tiles.pop(key, None)

    def normalised_amplitude(self, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """
        Return ``|M_recent| / (Mn_recent + 1)`` [ADC counts], 0 where no recent frame contributed.

        The ``mean`` normalisation: the recent count hardly varies.
        """
        groups = self.sum.groups(ix, iy)
        return normalised_amplitude(
            np.abs(self.sum.get(ix, iy, groups)), self.count.get(ix, iy, groups), 0.5, 1.0, 'mean'
        )

    def to_arrays(self, name: str) -> dict[str, np.ndarray]:
        """Return the recent image as a state file's arrays under ``name``."""
        return {**self.sum.to_arrays(f'{name}/sum'), **self.count.to_arrays(f'{name}/count')}

    def load_arrays(self, arrays, name: str) -> None:
        """Restore the recent image from a state file's arrays (:meth:`to_arrays`)."""
        self.sum.load_arrays(arrays, f'{name}/sum')
        self.count.load_arrays(arrays, f'{name}/count')

    def _groups(self, cells):
        """Return the frame's cells sorted into tiles: its own sorting where the tiles are ours."""
        groups = getattr(cells, 'groups', None)
        if groups is None or groups.tile != self.sum.tile:
            return self.sum.groups(cells.ix, cells.iy)
        return groups
