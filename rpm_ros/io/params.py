"""
The run parameter file (``params.yaml``).

A ROS 2 parameter file the nodes and the offline mapper share.

Layout under ``<node or /**>: ros__parameters:``::

    radars: [radar0, radar1]
    odometry_topic: /Odometry
    radar0: {extrinsic_T: [x, y, z], extrinsic_R: [9 numbers, row-major], frame_id: radar0,
             capture: radar0, calibration: radar0/calib.mat}
    sar: {...}  occupancy: {...}  pose: {...}  export: {...}   # optional, see rpm_ros.config

Extrinsics follow FAST-LIO's convention: the radar's pose in the body frame.
Unknown keys are errors.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rpm_ros import node_config
from rpm_ros.config import from_dict, MapperConfig, SECTIONS
from rpm_ros.errors import ConfigError
from rpm_ros.files import read_yaml
from rpm_ros.poses.chirp_poses import extrinsic_matrix


_TOP_KEYS = node_config.file_keys() | set(SECTIONS)
_RADAR_KEYS = set(node_config.RADAR)


@dataclass(frozen=True)
class RadarParams:
    name: str
    body_T_radar: np.ndarray
    frame_id: str
    capture: Path | None
    calibration: Path | None


@dataclass(frozen=True)
class RunParams:
    radars: tuple[RadarParams, ...]
    odometry_topic: str = node_config.DEFAULT_ODOMETRY_TOPIC
    config: MapperConfig = field(default_factory=MapperConfig)
    source: str = '<params>'

    def radar(self, name: str) -> RadarParams:
        for r in self.radars:
            if r.name == name:
                return r
        raise ConfigError(
            f'{self.source}: radar {name!r} has no entry (extrinsic); configured: '
            f'{[r.name for r in self.radars]}'
        )


def load_params(path: str | Path) -> RunParams:
    """Read and validate a run parameter file; paths inside are relative to it."""
    path = Path(path)
    doc = read_yaml(path, ConfigError, 'parameter file')
    if not isinstance(doc, dict) or not doc:
        raise ConfigError(
            f"{path}: expected '<node>: ros__parameters: ...', found {type(doc).__name__}"
        )
    node = doc.get('/**') or next(iter(doc.values()))
    if not isinstance(node, dict) or 'ros__parameters' not in node:
        raise ConfigError(f"{path}: expected 'ros__parameters' under '{next(iter(doc))}'")
    return parse_params(node['ros__parameters'] or {}, path.parent, str(path))


def parse_params(p: dict, base: Path, source: str) -> RunParams:
    """Validate the ``ros__parameters`` mapping of a run parameter file."""
    names = p.get('radars')
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise ConfigError(
            f"{source}: 'radars' must be a non-empty list of radar names, found {names!r}"
        )
    unknown = sorted(set(p) - _TOP_KEYS - set(names))
    if unknown:
        raise ConfigError(
            f"{source}: unknown parameter '{unknown[0]}' (known: {', '.join(sorted(_TOP_KEYS))}, "
            f'and one entry per radar)'
        )
    node_config.check_values({k: v for k, v in p.items() if k in node_config.own_keys()}, source)
    radars = tuple(_radar(p.get(n), n, base, source) for n in names)
    config = from_dict({k: p[k] for k in SECTIONS if k in p}, source)
    topic = p.get('odometry_topic', node_config.DEFAULT_ODOMETRY_TOPIC)
    return RunParams(radars, str(topic), config, source)


def _radar(entry, name: str, base: Path, source: str) -> RadarParams:
    if not isinstance(entry, dict):
        raise ConfigError(
            f"{source}: radar '{name}' has no extrinsic (expected '{name}: {{extrinsic_T: [..], "
            f"extrinsic_R: [..]}}')"
        )
    unknown = sorted(set(entry) - _RADAR_KEYS)
    if unknown:
        raise ConfigError(
            f"{source}: unknown key '{name}.{unknown[0]}' (known: "
            f"{', '.join(sorted(_RADAR_KEYS))})"
        )
    t, r = entry.get('extrinsic_T'), entry.get('extrinsic_R')
    if t is None or r is None:
        raise ConfigError(
            f"{source}: radar '{name}' lacks {'extrinsic_T' if t is None else 'extrinsic_R'}"
        )
    body_T_radar = checked_extrinsic(t, r, name, source)

    def rel(key):
        value = entry.get(key) or ''
        return (base / value) if value else None

    return RadarParams(
        name,
        body_T_radar,
        str(entry.get('frame_id') or name),
        rel('capture'),
        rel('calibration'),
    )


def checked_extrinsic(t, r, name: str, source: str) -> np.ndarray:
    """
    Return body_T_radar (4x4) of ``<name>.extrinsic_T`` [m] and ``extrinsic_R`` (row-major).

    Raises :class:`ConfigError` naming ``source`` and the key where they are not 3 numbers and a
    rotation matrix of 9.
    """
    try:
        t, r = np.asarray(t, dtype=float), np.asarray(r, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(
            f'{source}: {name}.extrinsic_T and extrinsic_R must be lists of numbers, found '
            f'{t!r} and {r!r}'
        ) from None
    if t.shape != (3,) or r.shape != (9,):
        raise ConfigError(
            f'{source}: {name}.extrinsic_T needs 3 numbers and extrinsic_R 9, found {t.size} and '
            f'{r.size}'
        )
    rot = r.reshape(3, 3)
    if not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
        raise ConfigError(f'{source}: {name}.extrinsic_R is not a rotation matrix (row-major 3x3)')
    return extrinsic_matrix(t, r)
