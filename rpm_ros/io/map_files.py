"""
nav2_map_server maps (YAML + PGM) and ``.npz`` maps with explicit metadata.

A map folder (:func:`save_map_folder`) holds ``map.yaml``, ``map.pgm`` and
``map.npz``; each save writes the new files beside the old ones and renames
them into place, and keeps the maps it replaces in ``previous/1`` (the last),
``previous/2`` ..., so neither a crash mid-save nor a later save loses a map.

PGM pixels: 254 free, 0 occupied, 205 unknown; the image's first row is the
map's top (max y). Cells are binned with the export thresholds (free below
0.25 and occupied above 0.65, map_saver_cli's defaults). The YAML's
``free_thresh`` is written as 0.196, as ROS 1's map_saver and Nav2's trinary
saves write it, so that pixel 205 (p = 0.196) reads back as unknown under
map_server's trinary rules; 0.25 there would turn every unknown cell free.
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil

import numpy as np
from rpm_ros.config import P_FREE, P_OCCUPIED
from rpm_ros.errors import ConfigError
from rpm_ros.files import read_yaml
from rpm_ros.occupancy.grid_map import FREE, GridMap, OCCUPIED
import yaml


PIXEL_FREE, PIXEL_OCCUPIED, PIXEL_UNKNOWN = 254, 0, 205
# the thresholds a saved YAML states (map_server's file format), not the export's
OCCUPIED_THRESH, FREE_THRESH = P_OCCUPIED, 0.196


def write_map_server(
    grid: GridMap, yaml_path: str | Path, occupied: float = P_OCCUPIED, free: float = P_FREE
) -> Path:
    """
    Write ``yaml_path`` and the PGM beside it (same stem).

    Trinary with the given probability thresholds.
    """
    yaml_path = Path(yaml_path)
    tri = grid.trinary(occupied, free)
    pixels = np.full(tri.shape, PIXEL_UNKNOWN, np.uint8)
    pixels[tri == FREE] = PIXEL_FREE
    pixels[tri == OCCUPIED] = PIXEL_OCCUPIED
    pgm = yaml_path.with_suffix('.pgm')
    h, w = pixels.shape
    pgm.write_bytes(f'P5\n{w} {h}\n255\n'.encode() + np.flipud(pixels).tobytes())
    doc = {
        'image': pgm.name,
        'mode': 'trinary',
        'resolution': float(grid.resolution),
        'origin': [float(grid.origin[0]), float(grid.origin[1]), 0.0],
        'negate': 0,
        'occupied_thresh': OCCUPIED_THRESH,
        'free_thresh': FREE_THRESH,
    }
    yaml_path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return yaml_path


def read_map_server(yaml_path: str | Path) -> GridMap:
    """
    Read a map_server map (PGM or PNG image) with its trinary rules.

    P = 1 occupied, 0 free, NaN unknown.
    """
    yaml_path = Path(yaml_path)
    doc = read_yaml(yaml_path, ConfigError, 'map file')
    for key in ('image', 'resolution', 'origin'):
        if not isinstance(doc, dict) or key not in doc:
            raise ConfigError(f"{yaml_path}: map YAML lacks '{key}'")
    mode = doc.get('mode', 'trinary')
    if mode != 'trinary':
        raise ConfigError(f"{yaml_path}: mode is {mode!r}; only 'trinary' maps are read")
    resolution = _number(yaml_path, 'resolution', doc['resolution'])
    if resolution <= 0:
        raise ConfigError(
            f'{yaml_path}: resolution must be a positive number of metres, found '
            f'{doc["resolution"]!r}'
        )
    origin = doc['origin']
    if not isinstance(origin, list) or len(origin) not in (2, 3):
        raise ConfigError(f'{yaml_path}: origin must be [x, y, yaw], found {origin!r}')
    x0, y0, *yaw = (_number(yaml_path, f'origin[{k}]', v) for k, v in enumerate(origin))
    if yaw and abs(yaw[0]) > 1e-9:
        raise ConfigError(f'{yaml_path}: origin yaw {yaw[0]} is not supported (expected 0)')
    image = yaml_path.parent / str(doc['image'])
    pixels = read_png(image) if image.suffix.lower() == '.png' else read_pgm(image)
    p = (255.0 - pixels) / 255.0 if not doc.get('negate', 0) else pixels / 255.0
    occ = _number(yaml_path, 'occupied_thresh', doc.get('occupied_thresh', P_OCCUPIED))
    free = _number(yaml_path, 'free_thresh', doc.get('free_thresh', P_FREE))
    prob = np.full(p.shape, np.nan)
    prob[p > occ] = 1.0
    prob[p < free] = 0.0
    return GridMap(np.flipud(prob), (x0, y0), resolution)


MAP_FILES = ('map.pgm', 'map.npz', 'map.yaml')  # the YAML last: it names the image
PREVIOUS = 'previous'


def save_map_folder(
    grid: GridMap,
    folder: str | Path,
    occupied: float = P_OCCUPIED,
    free: float = P_FREE,
    keep: int = 3,
) -> Path:
    """
    Write ``map.yaml``, ``map.pgm`` and ``map.npz`` into ``folder`` atomically; return the YAML.

    The files are written under temporary names in ``folder`` and renamed into place, so a save
    that fails (disk full, no permission) or is cut short leaves the map that was there as it was.
    The map replaced moves to ``previous/1`` first (``previous/1`` to ``previous/2`` ..., ``keep``
    of them; 0 keeps none).
    """
    folder = Path(folder).expanduser()
    folder.mkdir(parents=True, exist_ok=True)
    staging = folder / '.saving'
    if staging.exists():
        shutil.rmtree(staging)  # what a save cut short left
    staging.mkdir()
    try:
        write_map_server(grid, staging / 'map.yaml', occupied, free)
        write_npz(grid, staging / 'map.npz')
        for name in MAP_FILES:
            with open(staging / name, 'rb') as f:
                os.fsync(f.fileno())
        if keep > 0 and any((folder / name).exists() for name in MAP_FILES):
            _shift_previous(folder, keep)
        for name in MAP_FILES:
            os.replace(staging / name, folder / name)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return folder / 'map.yaml'


def _shift_previous(folder: Path, keep: int) -> None:
    """Move ``previous/k`` to ``previous/k+1`` (dropping the oldest) and the map into ``1``."""
    previous = folder / PREVIOUS
    oldest = previous / str(keep)
    if oldest.exists():
        shutil.rmtree(oldest)
    for k in range(keep - 1, 0, -1):
        if (previous / str(k)).exists():
            os.replace(previous / str(k), previous / str(k + 1))
    last = previous / '1'
    last.mkdir(parents=True)
    for name in MAP_FILES:
        if (folder / name).exists():
            shutil.copy2(folder / name, last / name)  # the live files stay until replaced


def _number(path: Path, key: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'{path}: {key} must be a number, found {value!r}')
    return float(value)


def read_pgm(path: Path) -> np.ndarray:
    """Return an 8-bit binary PGM (P5) as uint8 (H, W), first row first."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f'{path}: map image not found') from None
    tokens, pos = [], 0
    while len(tokens) < 4:
        while pos < len(raw) and raw[pos: pos + 1].isspace():
            pos += 1
        if pos >= len(raw):
            raise ConfigError(
                f'{path}: PGM header cut short: expected P5, width, height and maxval, found '
                f'{[t.decode(errors="replace") for t in tokens]}'
            )
        if raw[pos: pos + 1] == b'#':
            newline = raw.find(b'\n', pos)
            pos = len(raw) if newline < 0 else newline + 1
            continue
        end = pos
        while end < len(raw) and not raw[end: end + 1].isspace():
            end += 1
        tokens.append(raw[pos:end])
        pos = end
    if tokens[0] != b'P5' or tokens[3] != b'255':
        raise ConfigError(
            f'{path}: expected a binary 8-bit PGM (P5, maxval 255), found {tokens[0]!r} maxval '
            f'{tokens[3]!r}'
        )
    try:
        w, h = int(tokens[1]), int(tokens[2])
    except ValueError:
        raise ConfigError(
            f'{path}: PGM width and height must be integers, found {tokens[1]!r} {tokens[2]!r}'
        ) from None
    if len(raw) - (pos + 1) < w * h:
        raise ConfigError(
            f'{path}: PGM truncated: {w} x {h} needs {w * h} bytes of pixels, found '
            f'{len(raw) - pos - 1}'
        )
    data = np.frombuffer(raw, np.uint8, count=w * h, offset=pos + 1)
    return data.reshape(h, w)


def read_png(path: Path) -> np.ndarray:
    """
    Return a PNG map image as uint8 (H, W), first row first.

    Colour channels averaged and alpha ignored, as map_server reads them.
    """
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as img:
            img.load()
            mode = img.mode
            pixels = np.asarray(
                img.convert(
                    'RGBA' if mode in ('RGBA', 'LA', 'P') else 'RGB' if mode != 'L' else 'L'
                )
            )
    except FileNotFoundError:
        raise ConfigError(f'{path}: map image not found') from None
    except (UnidentifiedImageError, OSError) as exc:
        raise ConfigError(f'{path}: not a readable PNG image ({exc})') from None
    if pixels.ndim == 3:
        pixels = np.rint(pixels[..., :3].astype(float).mean(axis=-1)).astype(np.uint8)
    return pixels


def write_npz(grid: GridMap, path: str | Path, **extra: np.ndarray) -> Path:
    """Probability (NaN unknown), origin, resolution and any extra arrays."""
    path = Path(path)
    np.savez_compressed(
        path,
        probability=grid.probability,
        origin=np.array(grid.origin),
        resolution=grid.resolution,
        frame_id=grid.frame_id,
        **extra,
    )
    return path


def read_npz(path: str | Path) -> GridMap:
    """Return a map written by :func:`write_npz`."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            return GridMap(
                z['probability'],
                tuple(float(v) for v in z['origin']),
                float(z['resolution']),
                str(z['frame_id']) if 'frame_id' in z else 'map',
            )
    except FileNotFoundError:
        raise ConfigError(f'{path}: map file not found') from None
    except KeyError as exc:
        raise ConfigError(f'{path}: npz map lacks {exc}') from None
