"""
A layer of values on an unbounded grid, stored in square tiles allocated on first touch.

Cells are addressed by global integer indices (ix, iy): cell (ix, iy)
covers [ix r, (ix+1) r) x [iy r, (iy+1) r) of the map frame. Memory grows
with the area seen, not with a bounding box.
"""

from __future__ import annotations

import numpy as np


class TiledLayer:
    """Values of one dtype on an unbounded grid; untouched cells read as ``fill``."""

    def __init__(self, tile: int, dtype, fill=0) -> None:
        self.tile, self.dtype, self.fill = int(tile), np.dtype(dtype), fill
        self.tiles: dict[tuple[int, int], np.ndarray] = {}

    def _groups(self, ix: np.ndarray, iy: np.ndarray):
        if ix.size == 0:
            return
        t = self.tile
        kx, ky = np.floor_divide(ix, t), np.floor_divide(iy, t)
        key = (kx.astype(np.int64) << 32) + (ky.astype(np.int64) & 0xFFFFFFFF)
        order = np.argsort(key, kind='stable')
        ordered = key[order]
        bounds = np.concatenate(([0], np.flatnonzero(ordered[1:] != ordered[:-1]) + 1, [len(key)]))
        for a, b in zip(bounds[:-1], bounds[1:]):
            sel = order[a:b]
            tk = (int(kx[sel[0]]), int(ky[sel[0]]))
            yield tk, sel, iy[sel] - tk[1] * t, ix[sel] - tk[0] * t

    def _tile(self, key: tuple[int, int]) -> np.ndarray:
        tile = self.tiles.get(key)
        if tile is None:
            tile = self.tiles[key] = np.full((self.tile, self.tile), self.fill, self.dtype)
        return tile

    def add(self, ix: np.ndarray, iy: np.ndarray, values) -> None:
        """Add ``values`` at cells (ix, iy); repeated cells accumulate."""
        values = np.broadcast_to(np.asarray(values, self.dtype), np.shape(ix))
        cells = self.tile * self.tile
        for key, sel, r, c in self._groups(np.asarray(ix), np.asarray(iy)):
            flat, v, at = self._tile(key).reshape(-1), values[sel], r * self.tile + c
            if self.dtype.kind == 'c':  # a sum per cell (bincount: np.add.at's result, faster)
                flat += np.bincount(at, v.real, cells) + 1j * np.bincount(at, v.imag, cells)
            elif self.dtype.kind == 'f':
                flat += np.bincount(at, v, cells)
            else:
                np.add.at(flat, at, v)

    def set(self, ix: np.ndarray, iy: np.ndarray, values) -> None:  # noqa: A003 (get / set)
        """Write ``values`` at cells (ix, iy)."""
        values = np.broadcast_to(np.asarray(values, self.dtype), np.shape(ix))
        for key, sel, r, c in self._groups(np.asarray(ix), np.asarray(iy)):
            self._tile(key)[r, c] = values[sel]

    def get(self, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """Values at cells (ix, iy); ``fill`` where no tile exists."""
        ix, iy = np.asarray(ix), np.asarray(iy)
        out = np.full(ix.shape, self.fill, self.dtype)
        for key, sel, r, c in self._groups(ix.ravel(), iy.ravel()):
            tile = self.tiles.get(key)
            if tile is not None:
                out.reshape(-1)[sel] = tile[r, c]
        return out

    def bounds(self) -> tuple[int, int, int, int] | None:
        """Return the cell bounds of all tiles: ix0, iy0, ix1, iy1 (end exclusive), or None."""
        if not self.tiles:
            return None
        keys = np.array(list(self.tiles))
        t = self.tile
        return (
            int(keys[:, 0].min() * t),
            int(keys[:, 1].min() * t),
            int((keys[:, 0].max() + 1) * t),
            int((keys[:, 1].max() + 1) * t),
        )

    def dense(self, ix0: int, iy0: int, width: int, height: int) -> np.ndarray:
        """
        Return the window of cells [ix0, ix0+width) x [iy0, iy0+height) as (height, width).

        Row 0 = iy0.
        """
        out = np.full((height, width), self.fill, self.dtype)
        t = self.tile
        for (kx, ky), tile in self.tiles.items():
            x0, y0 = kx * t - ix0, ky * t - iy0
            xs, ys = max(x0, 0), max(y0, 0)
            xe, ye = min(x0 + t, width), min(y0 + t, height)
            if xs < xe and ys < ye:
                out[ys:ye, xs:xe] = tile[ys - y0: ye - y0, xs - x0: xe - x0]
        return out

    @property
    def nbytes(self) -> int:
        return sum(t.nbytes for t in self.tiles.values())

    def clear(self) -> None:
        self.tiles.clear()
