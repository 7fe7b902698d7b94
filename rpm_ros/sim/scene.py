"""
Scene files (docs/simulator.md): YAML in metres and degrees, world frame z up.

Every key is checked: unknown keys and bad values raise :class:`SceneError`
naming the key path (``walls[1].points``) and what was expected. Optional
keys (``trajectory.turn_radius``, ``lidar.rate``, ``lidar.beams``, ``effects``)
have defaults; see :class:`Effects` for the realism switches.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from rpm_ros.errors import SceneError
from rpm_ros.files import read_yaml
from rpm_ros.sim.materials import MATERIALS
from rpm_ros.sim.scene_model import (  # noqa: F401 (the scene's types, read from here too)
    Box,
    Ceiling,
    Circle,
    Duct,
    Effects,
    Lidar,
    Light,
    Odometry,
    PRESETS,
    RadarMount,
    Scene,
    Trajectory,
    Wall,
)


class _Reader:
    """Pulls typed values out of nested YAML, naming the key path in every error."""

    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, message: str):
        raise SceneError(f'{self.source}: {key}: {message}')

    def mapping(self, node, key: str, allowed: set[str], required: set[str] = frozenset()) -> dict:
        if not isinstance(node, dict):
            self.fail(key, f'expected a mapping, found {type(node).__name__}')
        unknown = sorted(set(node) - allowed)
        if unknown:
            self.fail(
                f'{key}.{unknown[0]}' if key else unknown[0],
                f'unknown key (allowed: {", ".join(sorted(allowed))})',
            )
        missing = sorted(required - set(node))
        if missing:
            self.fail(f'{key}.{missing[0]}' if key else missing[0], 'required key is missing')
        return node

    def number(
        self, node, key: str, lo: float = -np.inf, hi: float = np.inf, strict_lo: bool = False
    ) -> float:
        if isinstance(node, bool) or not isinstance(node, (int, float)):
            self.fail(key, f'expected a number, found {node!r}')
        value = float(node)
        if not np.isfinite(value) or value < lo or value > hi or (strict_lo and value <= lo):
            bound = f'> {lo}' if strict_lo else f'in [{lo}, {hi}]'
            self.fail(key, f'expected a number {bound}, found {value}')
        return value

    def points(self, node, key: str, n: int | None = None, min_len: int = 1) -> np.ndarray:
        arr = np.asarray(node, dtype=object)
        try:
            values = np.array(node, dtype=np.float64)
        except (TypeError, ValueError):
            self.fail(key, f'expected numbers, found {node!r}')
        if arr.dtype == object and any(isinstance(v, bool) for v in np.ravel(values.tolist())):
            self.fail(key, f'expected numbers, found {node!r}')
        if n is None:
            if values.ndim != 2 or values.shape[1] != 2 or len(values) < min_len:
                self.fail(
                    key, f'expected a list of at least {min_len} [x, y] points, found {node!r}'
                )
        elif values.shape != (n,):
            self.fail(key, f'expected {n} numbers, found {node!r}')
        if not np.all(np.isfinite(values)):
            self.fail(key, f'expected finite numbers, found {node!r}')
        return values

    def material(self, node, key: str) -> str:
        if node not in MATERIALS:
            self.fail(key, f'unknown material {node!r} (known: {", ".join(MATERIALS)})')
        return node


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file."""
    path = Path(path)
    doc = read_yaml(path, SceneError, 'scene file')
    scene = parse_scene(doc, source=str(path))
    if scene.radar_config != 'default' and not Path(scene.radar_config).is_absolute():
        resolved = (path.parent / scene.radar_config).resolve()
        scene = Scene(**{**scene.__dict__, 'radar_config': str(resolved)})
    return scene


def parse_scene(doc, source: str = '<memory>') -> Scene:
    """Validate a scene given as parsed YAML."""
    r = _Reader(source)
    top = r.mapping(
        doc,
        '',
        {
            'name',
            'seed',
            'walls',
            'boxes',
            'circles',
            'trajectory',
            'radars',
            'radar_config',
            'odometry',
            'lidar',
            'effects',
            'ceiling',
        },
        {'name', 'trajectory', 'radars'},
    )
    name = top['name']
    if not isinstance(name, str) or not name or any(c in name for c in '/\\ '):
        r.fail('name', f'expected a non-empty name without spaces or slashes, found {name!r}')
    seed = top.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        r.fail('seed', f'expected a non-negative integer, found {seed!r}')
    walls = tuple(
        _wall(r, w, f'walls[{i}]') for i, w in enumerate(_list(r, top.get('walls', []), 'walls'))
    )
    boxes = tuple(
        _box(r, b, f'boxes[{i}]') for i, b in enumerate(_list(r, top.get('boxes', []), 'boxes'))
    )
    circles = tuple(
        _circle(r, c, f'circles[{i}]')
        for i, c in enumerate(_list(r, top.get('circles', []), 'circles'))
    )
    radars = tuple(
        _radar(r, m, f'radars[{i}]') for i, m in enumerate(_list(r, top['radars'], 'radars'))
    )
    if not radars:
        r.fail('radars', 'expected at least one radar')
    names = [m.name for m in radars]
    if len(set(names)) != len(names):
        r.fail('radars', f'radar names must be unique, found {names}')
    config = top.get('radar_config', 'default')
    if not isinstance(config, str):
        r.fail(
            'radar_config', f"expected 'default' or a path to a *.mmwave.json, found {config!r}"
        )
    return Scene(
        name,
        seed,
        walls,
        boxes,
        circles,
        _trajectory(r, top['trajectory']),
        radars,
        config,
        _odometry(r, top.get('odometry', {})),
        _lidar(r, top.get('lidar', {})),
        _effects(r, top.get('effects', {})),
        source,
        _ceiling(r, top['ceiling']) if top.get('ceiling') is not None else None,
    )


def _list(r: _Reader, node, key: str) -> list:
    if node is None:
        return []
    if not isinstance(node, list):
        r.fail(key, f'expected a list, found {type(node).__name__}')
    return node


def _wall(r, node, key) -> Wall:
    m = r.mapping(node, key, {'points', 'material', 'thickness', 'sheets', 'studs'}, {'points'})
    pts = r.points(m['points'], f'{key}.points', min_len=2)
    if np.any(np.linalg.norm(np.diff(pts, axis=0), axis=1) < 1e-6):
        r.fail(f'{key}.points', 'two consecutive points coincide')
    sheets = m.get('sheets')
    if sheets is not None and (
        isinstance(sheets, bool) or not isinstance(sheets, int) or not 1 <= sheets <= 10
    ):
        r.fail(f'{key}.sheets', f'expected an integer in [1, 10], found {sheets!r}')
    thickness = m.get('thickness')
    if thickness is not None:
        thickness = r.number(thickness, f'{key}.thickness', 0.0, 2.0, True)
    studs = m.get('studs')
    if studs is not None:
        studs = r.number(studs, f'{key}.studs', 0.0, 10.0)
    return Wall(
        pts, r.material(m.get('material', 'drywall'), f'{key}.material'), thickness, sheets, studs
    )


def _box(r, node, key) -> Box:
    m = r.mapping(node, key, {'center', 'size', 'yaw', 'material'}, {'center', 'size'})
    size = r.points(m['size'], f'{key}.size', n=2)
    if np.any(size <= 0):
        r.fail(f'{key}.size', f'expected positive length and width, found {size.tolist()}')
    return Box(
        r.points(m['center'], f'{key}.center', n=2),
        size,
        r.number(m.get('yaw', 0.0), f'{key}.yaw'),
        r.material(m.get('material', 'wood'), f'{key}.material'),
    )


def _circle(r, node, key) -> Circle:
    m = r.mapping(node, key, {'center', 'radius', 'material'}, {'center', 'radius'})
    return Circle(
        r.points(m['center'], f'{key}.center', n=2),
        r.number(m['radius'], f'{key}.radius', 0.0, 100.0, True),
        r.material(m.get('material', 'metal'), f'{key}.material'),
    )


def _ceiling(r, node) -> Ceiling:
    m = r.mapping(node, 'ceiling', {'height', 'material', 'grid', 'lights', 'ducts'})
    height = r.number(m.get('height', Ceiling.height), 'ceiling.height', 0.5, 20.0)
    lights = []
    for i, node_i in enumerate(_list(r, m.get('lights', []), 'ceiling.lights')):
        key = f'ceiling.lights[{i}]'
        li = r.mapping(node_i, key, {'center', 'size'}, {'center', 'size'})
        size = r.points(li['size'], f'{key}.size', n=2)
        if np.any(size <= 0):
            r.fail(f'{key}.size', f'expected positive sizes, found {size.tolist()}')
        lights.append(Light(r.points(li['center'], f'{key}.center', n=2), size))
    ducts = []
    for i, node_i in enumerate(_list(r, m.get('ducts', []), 'ceiling.ducts')):
        key = f'ceiling.ducts[{i}]'
        d = r.mapping(node_i, key, {'points', 'radius', 'height'}, {'points', 'radius'})
        radius = r.number(d['radius'], f'{key}.radius', 0.0, 2.0, True)
        axis = d.get('height')
        if axis is not None:  # above the tiles: seen through them
            axis = r.number(axis, f'{key}.height', radius, height + 2.0)
        elif radius > height / 2:
            r.fail(f'{key}.radius', f'expected a duct below the ceiling ({height} m), '
                   f'found a radius of {radius}')
        ducts.append(Duct(r.points(d['points'], f'{key}.points', min_len=2), radius, axis))
    return Ceiling(
        height,
        r.material(m.get('material', Ceiling.material), 'ceiling.material'),
        r.number(m.get('grid', Ceiling.grid), 'ceiling.grid', 0.0, 10.0),
        tuple(lights),
        tuple(ducts),
    )


def _trajectory(r, node) -> Trajectory:
    m = r.mapping(
        node, 'trajectory', {'waypoints', 'speed', 'start_time', 'turn_radius'}, {'waypoints'}
    )
    return Trajectory(
        r.points(m['waypoints'], 'trajectory.waypoints', min_len=2),
        r.number(m.get('speed', 1.0), 'trajectory.speed', 0.0, 20.0, True),
        r.number(m.get('start_time', 1.7e9), 'trajectory.start_time', 0.0),
        r.number(m.get('turn_radius', 0.6), 'trajectory.turn_radius', 0.0, 50.0),
    )


def _radar(r, node, key) -> RadarMount:
    m = r.mapping(node, key, {'name', 'extrinsic'}, {'name'})
    if not isinstance(m['name'], str) or not m['name'].isidentifier():
        r.fail(
            f'{key}.name',
            f'expected a name usable as a ROS namespace (letters, digits, _), found {m["name"]!r}',
        )
    ext = r.mapping(m.get('extrinsic', {}), f'{key}.extrinsic', {'xyz', 'rpy'})
    return RadarMount(
        m['name'],
        r.points(ext.get('xyz', [0, 0, 0]), f'{key}.extrinsic.xyz', n=3),
        r.points(ext.get('rpy', [0, 0, 0]), f'{key}.extrinsic.rpy', n=3),
    )


def _odometry(r, node) -> Odometry:
    m = r.mapping(node, 'odometry', {'rate', 'drift', 'jitter'})
    d = r.mapping(m.get('drift', {}), 'odometry.drift', {'xy_per_m', 'yaw_deg_per_m'})
    j = r.mapping(m.get('jitter', {}), 'odometry.jitter', {'xy', 'yaw_deg'})
    o = Odometry()
    return Odometry(
        r.number(m.get('rate', o.rate), 'odometry.rate', 0.0, 1000.0, True),
        r.number(d.get('xy_per_m', o.drift_xy_per_m), 'odometry.drift.xy_per_m', 0.0, 1.0),
        r.number(
            d.get('yaw_deg_per_m', o.drift_yaw_deg_per_m),
            'odometry.drift.yaw_deg_per_m',
            -90.0,
            90.0,
        ),
        r.number(j.get('xy', o.jitter_xy), 'odometry.jitter.xy', 0.0, 0.5),
        r.number(j.get('yaw_deg', o.jitter_yaw_deg), 'odometry.jitter.yaw_deg', 0.0, 10.0),
    )


# the odometry's keys that ``--effect`` may set, and the Odometry field each one is
ODOMETRY_KEYS = {
    'odometry.drift.xy_per_m': 'drift_xy_per_m',
    'odometry.drift.yaw_deg_per_m': 'drift_yaw_deg_per_m',
    'odometry.jitter.xy': 'jitter_xy',
    'odometry.jitter.yaw_deg': 'jitter_yaw_deg',
}


def _odometry_with(odometry: Odometry, items: dict, source: str) -> Odometry:
    """Return ``odometry`` with ``items`` ({scene-file key path: value}) set, checked."""
    node: dict = {'rate': odometry.rate, 'drift': {}, 'jitter': {}}
    for path, name in ODOMETRY_KEYS.items():
        _, group, key = path.split('.')
        node[group][key] = items.get(path, getattr(odometry, name))
    return _odometry(_Reader(source), node)


def _lidar(r, node) -> Lidar:
    m = r.mapping(node, 'lidar', {'range', 'rate', 'beams'})
    beams = m.get('beams', 1440)
    if isinstance(beams, bool) or not isinstance(beams, int) or not 16 <= beams <= 100_000:
        r.fail('lidar.beams', f'expected an integer in [16, 100000], found {beams!r}')
    return Lidar(
        r.number(m.get('range', 10.0), 'lidar.range', 0.0, 200.0, True),
        r.number(m.get('rate', 10.0), 'lidar.rate', 0.0, 100.0, True),
        beams,
    )


_CHOICES = {'preset': tuple(PRESETS), 'polarisation': ('te', 'tm')}


def _effects(r, node) -> Effects:
    names = set(Effects.__dataclass_fields__)
    m = r.mapping(node, 'effects', names)
    preset = m.get('preset', Effects.preset)
    if preset not in PRESETS:
        r.fail('effects.preset', f'expected one of {", ".join(PRESETS)}, found {preset!r}')
    defaults = replace(Effects(), preset=preset, **PRESETS[preset])
    values = {}
    for name in names:
        value = m.get(name, getattr(defaults, name))
        default = getattr(defaults, name)
        if name in _CHOICES:
            if value not in _CHOICES[name]:
                r.fail(f'effects.{name}', f'expected one of {", ".join(_CHOICES[name])}, '
                       f'found {value!r}')
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                r.fail(f'effects.{name}', f'expected true or false, found {value!r}')
        elif name == 'saturation':
            if value is not None:
                value = r.number(value, 'effects.saturation', 1.0, 32767.0)
        elif name in ('timing_offset', 'floor_height'):
            value = r.number(value, f'effects.{name}', -10.0, 10.0)
        elif name == 'face_reflectivity':
            value = r.number(value, 'effects.face_reflectivity', 0.0, 1.0)
        else:
            value = r.number(value, f'effects.{name}', 0.0)
        values[name] = value
    return Effects(**values)


def with_effects(scene: Scene, items: list[str], source: str = '--effect') -> Scene:
    """
    Return ``scene`` with its effects overridden by ``KEY=VALUE`` items (values in YAML).

    ``preset=NAME`` first resets the switches that preset decides (``PRESETS``) to its values;
    the other items then apply in order. Each is checked as the scene file's ``effects`` key
    would be, and an error names the item. The odometry's imperfections are items too, named by
    their path in the scene file
    (``odometry.jitter.xy=0.001``, ``odometry.drift.yaw_deg_per_m=0.01``).
    """
    if not items:
        return scene
    import yaml

    given, odometry = {}, {}
    for item in items:
        key, sep, text = item.partition('=')
        if sep and key in ODOMETRY_KEYS:
            odometry[key] = yaml.safe_load(text) if text else None
            continue
        if not sep or key not in Effects.__dataclass_fields__:
            raise SceneError(
                f'{source} {item!r}: expected KEY=VALUE with KEY one of '
                f'{", ".join(sorted(Effects.__dataclass_fields__) + sorted(ODOMETRY_KEYS))}'
            )
        given[key] = yaml.safe_load(text) if text else None
    if odometry:
        scene = replace(scene, odometry=_odometry_with(scene.odometry, odometry, source))
    checked = _effects(_Reader(source), given)   # every value checked as in a scene file
    values = dict(scene.effects.__dict__)
    if 'preset' in given:
        values.update(preset=checked.preset, **PRESETS[checked.preset])
    values.update({k: getattr(checked, k) for k in given})
    return replace(scene, effects=Effects(**values))
