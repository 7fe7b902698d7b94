"""Minimal PNG writing (zlib only) and raster drawing for pictures a person can read."""
from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np


def write_png(path: str | Path, rgb: np.ndarray) -> Path:
    """Write an (H, W, 3) uint8 image; row 0 is the top."""
    path = Path(path)
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[i].tobytes() for i in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    path.write_bytes(png)
    return path


def grid_image(probability: np.ndarray) -> np.ndarray:
    """Occupancy picture (H, W, 3), top row = max y: black occupied, white free, grey unknown."""
    p = np.flipud(probability)
    img = np.full(p.shape + (3,), 160, np.uint8)
    known = ~np.isnan(p)
    img[known] = (255 * (1.0 - p[known]))[:, None].astype(np.uint8)
    return img


def draw_polyline(img: np.ndarray, rows: np.ndarray, cols: np.ndarray, colour: tuple[int, int, int]) -> None:
    """Draw a polyline given in image (row, col) coordinates (top row 0), in place."""
    h, w, _ = img.shape
    for r0, c0, r1, c1 in zip(rows[:-1], cols[:-1], rows[1:], cols[1:]):
        n = int(max(abs(r1 - r0), abs(c1 - c0))) + 1
        rr = np.rint(np.linspace(r0, r1, n)).astype(int)
        cc = np.rint(np.linspace(c0, c1, n)).astype(int)
        ok = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
        img[rr[ok], cc[ok]] = colour


def upscale(img: np.ndarray, factor: int) -> np.ndarray:
    """Nearest-neighbour enlargement so small maps are readable."""
    return np.repeat(np.repeat(img, factor, axis=0), factor, axis=1)
