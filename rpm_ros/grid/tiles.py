"""
A layer of values on an unbounded grid, stored in square tiles allocated on first touch.

Cells are addressed by global integer indices (ix, iy): cell (ix, iy)
covers [ix r, (ix+1) r) x [iy r, (iy+1) r) of the map frame. Memory grows
with the area seen, not with a bounding box.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TileGroups:
    """
    Cells sorted into tiles (:meth:`TiledLayer.groups`).

    ``parts``: per tile its key, the cells' positions in the input and their flat index in it.
    """

    tile: int
    size: int
    parts: list


class TiledLayer:
    """Values of one dtype on an unbounded grid; untouched cells read as ``fill``."""

    def __init__(self, tile: int, dtype, fill=0) -> None:
        self.tile, self.dtype, self.fill = int(tile), np.dtype(dtype), fill
        self.tiles: dict[tuple[int, int], np.ndarray] = {}

    def groups(self, ix: np.ndarray, iy: np.ndarray) -> TileGroups:
        """
        Return cells (ix, iy) sorted into this layer's tiles, for :meth:`add` and :meth:`get`.

        Any layer of the same tile size takes them: a frame's cells are sorted once for all its
        layers.
        """
        ix, iy = np.asarray(ix).ravel(), np.asarray(iy).ravel()
        parts = []
        if ix.size:
            t = self.tile
            kx, ky = np.floor_divide(ix, t), np.floor_divide(iy, t)
            key = (kx.astype(np.int64) << 32) + (ky.astype(np.int64) & 0xFFFFFFFF)
            order = np.argsort(key, kind='stable')
            ordered = key[order]
            bounds = np.concatenate(
                ([0], np.flatnonzero(ordered[1:] != ordered[:-1]) + 1, [len(key)])
            )
            for a, b in zip(bounds[:-1], bounds[1:]):
                sel = order[a:b]
                tk = (int(kx[sel[0]]), int(ky[sel[0]]))
                parts.append((tk, sel, (iy[sel] - tk[1] * t) * t + ix[sel] - tk[0] * t))
        return TileGroups(self.tile, ix.size, parts)

    def _parts(self, ix, iy, groups: TileGroups | None):
        if groups is None:
            return self.groups(ix, iy).parts
        if groups.tile != self.tile or groups.size != np.size(ix):
            raise ValueError(
                f'cell groups of {groups.size} cells in tiles of {groups.tile} for {np.size(ix)} '
                f'cells of a layer in tiles of {self.tile}'
            )
        return groups.parts

    def _tile(self, key: tuple[int, int]) -> np.ndarray:
        tile = self.tiles.get(key)
        if tile is None:
            tile = self.tiles[key] = np.full((self.tile, self.tile), self.fill, self.dtype)
        return tile

    def add(
        self, ix: np.ndarray, iy: np.ndarray, values, groups: TileGroups | None = None
    ) -> None:
        """Add ``values`` at cells (ix, iy); repeated cells accumulate. ``groups``: theirs."""
        values = np.broadcast_to(np.asarray(values, self.dtype), np.shape(ix)).reshape(-1)
        cells = self.tile * self.tile
        for key, sel, at in self._parts(ix, iy, groups):
            flat, v = self._tile(key).reshape(-1), values[sel]
            if self.dtype.kind == 'c':  # a sum per cell (bincount: np.add.at's result, faster)
                flat += np.bincount(at, v.real, cells) + 1j * np.bincount(at, v.imag, cells)
            elif self.dtype.kind == 'f':
                flat += np.bincount(at, v, cells)
            else:
                np.add.at(flat, at, v)

    def set(  # noqa: A003 (get / set)
        self, ix: np.ndarray, iy: np.ndarray, values, groups: TileGroups | None = None
    ) -> None:
        """Write ``values`` at cells (ix, iy). ``groups``: theirs."""
        values = np.broadcast_to(np.asarray(values, self.dtype), np.shape(ix)).reshape(-1)
        for key, sel, at in self._parts(ix, iy, groups):
            self._tile(key).reshape(-1)[at] = values[sel]

    def get(self, ix: np.ndarray, iy: np.ndarray, groups: TileGroups | None = None) -> np.ndarray:
        """Values at cells (ix, iy); ``fill`` where no tile exists. ``groups``: theirs."""
        out = np.full(np.shape(ix), self.fill, self.dtype)
        for key, sel, at in self._parts(ix, iy, groups):
            tile = self.tiles.get(key)
            if tile is not None:
                out.reshape(-1)[sel] = tile.reshape(-1)[at]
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

    def to_arrays(self, name: str) -> dict[str, np.ndarray]:
        """
        Return the layer as plain arrays under ``name``: its tile keys and the tiles (copies).

        ``{name}/keys`` (n, 2) int64 and ``{name}/tiles`` (n, tile, tile) of the layer's dtype.
        """
        keys = sorted(self.tiles)
        return {
            f'{name}/keys': np.array(keys, np.int64).reshape(-1, 2),
            f'{name}/tiles': (
                np.stack([self.tiles[k] for k in keys])
                if keys
                else np.zeros((0, self.tile, self.tile), self.dtype)
            ),
        }

    def load_arrays(self, arrays, name: str) -> None:
        """
        Replace the layer's tiles with those :meth:`to_arrays` wrote under ``name``.

        Raises ValueError naming the layer where the tiles' size or dtype differ from this layer's.
        """
        keys, tiles = arrays[f'{name}/keys'], arrays[f'{name}/tiles']
        if tiles.shape[1:] != (self.tile, self.tile) or tiles.dtype != self.dtype:
            raise ValueError(
                f'layer {name}: tiles {tiles.shape[1:]} {tiles.dtype}, this layer holds '
                f'{(self.tile, self.tile)} {self.dtype}'
            )
        self.tiles = {(int(kx), int(ky)): tiles[i].copy() for i, (kx, ky) in enumerate(keys)}
