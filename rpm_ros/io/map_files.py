"""nav2_map_server maps (YAML + PGM) and ``.npz`` maps with explicit metadata.

PGM pixels: 254 free, 0 occupied, 205 unknown; the image's first row is the
map's top (max y). The YAML's ``free_thresh`` is written as 0.196 (what
nav2_map_saver writes), so that pixel 205 (p = 0.196) reads back as unknown
under map_server's trinary rules; 0.25 would turn every unknown cell free.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from rpm_ros.errors import ConfigError
from rpm_ros.io.files import read_yaml
from rpm_ros.occupancy.grid_map import FREE, OCCUPIED, GridMap

PIXEL_FREE, PIXEL_OCCUPIED, PIXEL_UNKNOWN = 254, 0, 205
OCCUPIED_THRESH, FREE_THRESH = 0.65, 0.196


def write_map_server(grid: GridMap, yaml_path: str | Path, occupied: float = 0.65, free: float = 0.25) -> Path:
    """Write ``yaml_path`` and the PGM beside it (same stem); trinary with the given probability thresholds."""
    yaml_path = Path(yaml_path)
    tri = grid.trinary(occupied, free)
    pixels = np.full(tri.shape, PIXEL_UNKNOWN, np.uint8)
    pixels[tri == FREE] = PIXEL_FREE
    pixels[tri == OCCUPIED] = PIXEL_OCCUPIED
    pgm = yaml_path.with_suffix(".pgm")
    h, w = pixels.shape
    pgm.write_bytes(f"P5\n{w} {h}\n255\n".encode() + np.flipud(pixels).tobytes())
    doc = {"image": pgm.name, "mode": "trinary", "resolution": float(grid.resolution),
           "origin": [float(grid.origin[0]), float(grid.origin[1]), 0.0], "negate": 0,
           "occupied_thresh": OCCUPIED_THRESH, "free_thresh": FREE_THRESH}
    yaml_path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return yaml_path


def read_map_server(yaml_path: str | Path) -> GridMap:
    """Read a map_server map with its trinary rules: P = 1 occupied, 0 free, NaN unknown."""
    yaml_path = Path(yaml_path)
    doc = read_yaml(yaml_path, ConfigError, "map file")
    for key in ("image", "resolution", "origin"):
        if not isinstance(doc, dict) or key not in doc:
            raise ConfigError(f"{yaml_path}: map YAML lacks '{key}'")
    mode = doc.get("mode", "trinary")
    if mode != "trinary":
        raise ConfigError(f"{yaml_path}: mode is {mode!r}; only 'trinary' maps are read")
    pixels = read_pgm(yaml_path.parent / doc["image"])
    p = (255.0 - pixels) / 255.0 if not doc.get("negate", 0) else pixels / 255.0
    occ, free = float(doc.get("occupied_thresh", 0.65)), float(doc.get("free_thresh", 0.25))
    prob = np.full(p.shape, np.nan)
    prob[p > occ] = 1.0
    prob[p < free] = 0.0
    origin = doc["origin"]
    if abs(float(origin[2] if len(origin) > 2 else 0.0)) > 1e-9:
        raise ConfigError(f"{yaml_path}: origin yaw {origin[2]} is not supported (expected 0)")
    return GridMap(np.flipud(prob), (float(origin[0]), float(origin[1])), float(doc["resolution"]))


def read_pgm(path: Path) -> np.ndarray:
    """An 8-bit binary PGM (P5) as uint8 (H, W), first row first."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{path}: map image not found") from None
    tokens, pos = [], 0
    while len(tokens) < 4:
        while raw[pos:pos + 1].isspace():
            pos += 1
        if raw[pos:pos + 1] == b"#":
            pos = raw.index(b"\n", pos) + 1
            continue
        end = pos
        while not raw[end:end + 1].isspace():
            end += 1
        tokens.append(raw[pos:end])
        pos = end
    if tokens[0] != b"P5" or int(tokens[3]) != 255:
        raise ConfigError(f"{path}: expected a binary 8-bit PGM (P5, maxval 255), found {tokens[0]!r} maxval {tokens[3]!r}")
    w, h = int(tokens[1]), int(tokens[2])
    data = np.frombuffer(raw, np.uint8, count=w * h, offset=pos + 1)
    return data.reshape(h, w)


def write_npz(grid: GridMap, path: str | Path, **extra: np.ndarray) -> Path:
    """Probability (NaN unknown), origin, resolution and any extra arrays."""
    path = Path(path)
    np.savez_compressed(path, probability=grid.probability, origin=np.array(grid.origin), resolution=grid.resolution,
                        frame_id=grid.frame_id, **extra)
    return path


def read_npz(path: str | Path) -> GridMap:
    """A map written by :func:`write_npz`."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            return GridMap(z["probability"], tuple(float(v) for v in z["origin"]), float(z["resolution"]),
                           str(z["frame_id"]) if "frame_id" in z else "map")
    except FileNotFoundError:
        raise ConfigError(f"{path}: map file not found") from None
    except KeyError as exc:
        raise ConfigError(f"{path}: npz map lacks {exc}") from None
