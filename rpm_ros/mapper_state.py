"""
A mapper's whole state in one file.

To stop a run and go on with it later (as slam_toolbox serialises).

The state is everything the next frame's update depends on: the complex SAR
sum ``M`` and count ``Mn``, the log-odds map, each radar's recent image and
the updates still waiting for the focus delay (with their frames' own
contributions), plus what the occupancy node keeps of ``|M|`` where it has a
copy. Saved as ``.npz`` of plain arrays (no pickle) with a JSON header: the
configuration it was made with, the last frame stamp of each radar. A state
loads only into a mapper of the same ``sar`` and ``occupancy`` settings (the
map so far was built with them); a difference is named.
"""

from __future__ import annotations

from collections import deque
import json
from pathlib import Path
import warnings

import numpy as np
import rpm_ros
from rpm_ros.errors import ConfigError
from rpm_ros.pipeline import Mapper, Pending
from rpm_ros.sar.recent_frames import RecentFrames
from rpm_ros.sar.sar_map import FrameCells
from rpm_ros.sar.tiles import TiledLayer


FORMAT = 'rpm_ros mapper state 1'
KERNEL_ONLY = {
    'backend',
    'device',
    'compile',
}  # how M is computed, not what it holds: may differ on resuming


SAR_FILE, OCCUPANCY_FILE = (
    'sar_state.npz',
    'occupancy_state.npz',
)  # the two nodes' parts in a state folder


def part_file(source: str | Path, name: str) -> Path:
    """
    Return the state file a node resumes from.

    ``source`` itself, or its part ``name`` in a state folder.
    """
    source = Path(source)
    return source / name if source.is_dir() else source


def save_state(
    mapper: Mapper,
    path: str | Path,
    last_stamps: dict[str, float] | None = None,
    copy=None,
    part: str = 'all',
) -> Path:
    """
    Write ``mapper``'s state (and an occupancy node's ``copy`` of ``|M|``, ``Mn``) to ``path``.

    (.npz); ``last_stamps``: each radar's last frame stamp [s], so that a resumed run knows where
    to go on.

    ``part``: ``all`` (the offline mapper), ``sar`` (the SAR node: ``M`` and ``Mn``) or
    ``occupancy`` (the occupancy node: everything else); :func:`load_state` puts a folder of the
    two parts together. Atomic: the file is whole or absent. Returns the absolute path.
    """
    path = Path(path).expanduser().resolve()
    return write_states(path.parent, {path.name: state_arrays(mapper, last_stamps, copy, part)})


def write_states(folder: str | Path, parts: dict[str, dict]) -> Path:
    """
    Write parts of the state (``{file name: state_arrays(...)}``) into ``folder``, as one.

    Every part is written under a temporary name before any is renamed into place, so the parts
    in the folder are of the same frame unless the process dies between two renames. Returns the
    path of the last part written.
    """
    folder = Path(folder).expanduser().resolve()
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, arrays in parts.items():
        tmp = folder / (name + '.part.npz')
        np.savez_compressed(tmp, **arrays)
        written.append((tmp, folder / name))
    for tmp, path in written:
        tmp.replace(path)
    return written[-1][1]


def state_arrays(mapper: Mapper, last_stamps=None, copy=None, part: str = 'all') -> dict:
    """
    Return one part of ``mapper``'s state as the arrays of its file (copies: the map goes on).

    ``part`` and ``copy`` as in :func:`save_state`; quick enough to take under the map's lock,
    the writing (:func:`write_states`) is not needed there.
    """
    arrays: dict[str, np.ndarray] = {}
    layers = {}
    if part in ('all', 'sar'):
        layers.update({'sar_sum': mapper.sar.sum, 'sar_count': mapper.sar.count})
    if part in ('all', 'occupancy'):
        layers['logodds'] = mapper.logodds.layer
        for radar, recent in mapper.recent.items():
            layers[f'recent/{radar}/sum'], layers[f'recent/{radar}/count'] = (
                recent.sum,
                recent.count,
            )
        if copy is not None:
            layers['copy_magnitude'], layers['copy_count'] = copy.magnitude, copy.count
    for name, layer in layers.items():
        _put_layer(arrays, name, layer)
    queues = {}
    for radar, queue in mapper.queues.items() if part != 'sar' else ():
        queues[radar] = []
        for k, item in enumerate(queue):
            key = f'queue/{radar}/{k}'
            arrays[f'{key}/pose'] = item.pose
            entry = {
                'min_count': item.min_count,
                'contributions': item.contributions,
                'cells': item.cells is not None,
            }
            if item.cells is not None:
                arrays[f'{key}/ix'], arrays[f'{key}/iy'] = item.cells.ix, item.cells.iy
                arrays[f'{key}/values'] = item.cells.values
                entry['n'] = item.cells.n
            queues[radar].append(entry)
    meta = {
        'format': FORMAT,
        'version': rpm_ros.__version__,
        'config': mapper.config.to_dict(),
        'queues': queues,
        'stats': {
            'frames': mapper.stats.frames,
            'occupancy_updates': mapper.stats.occupancy_updates,
        },
        'odometry_frame': mapper.odometry_frame,
        'last_stamps': last_stamps or {},
        'layers': sorted(layers),
        'part': part,
    }
    arrays['meta'] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    return arrays


def load_state(mapper: Mapper, path: str | Path, copy=None) -> dict:
    """
    Restore a state saved by :func:`save_state` into a fresh ``mapper`` (and ``copy``).

    Returns its header.

    ``path``: a state file, or a folder holding the nodes' parts (:data:`SAR_FILE`,
    :data:`OCCUPANCY_FILE`), each loaded where present. Refuses, by name, a file that is no state,
    and a state made with other ``sar`` or ``occupancy`` settings.
    """
    path = Path(path)
    if path.is_dir():
        parts = [path / name for name in (SAR_FILE, OCCUPANCY_FILE) if (path / name).is_file()]
        if not parts:
            raise ConfigError(
                f'{path}: a state folder holds {SAR_FILE} and/or {OCCUPANCY_FILE}; found neither'
            )
        metas = [load_state(mapper, p, copy) for p in parts]
        stamps = {m.get('part', 'all'): m['last_stamps'] for m in metas}
        if len({json.dumps(s, sort_keys=True) for s in stamps.values()}) > 1:
            warnings.warn(
                f'{path}: its parts end at different frames ({stamps}): saved at different times '
                '(the autosave writes both at once); the frames between are lost or repeated',
                stacklevel=2,
            )
        return {**metas[-1], 'last_stamps': metas[0]['last_stamps'], 'part_stamps': stamps}
    try:
        z = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise ConfigError(f'{path}: no mapper state file') from None
    except (OSError, ValueError) as exc:
        raise ConfigError(f'{path}: not a mapper state (.npz) file ({exc})') from None
    with z:
        if 'meta' not in z:
            raise ConfigError(
                f'{path}: not a mapper state (no header); write one with --save-state or '
                '~/save_state'
            )
        meta = json.loads(bytes(z['meta']).decode())
        if meta.get('format') != FORMAT:
            raise ConfigError(
                f'{path}: state format {meta.get("format")!r}, this rpm_ros reads {FORMAT!r}'
            )
        mine = mapper.config.to_dict()
        wrong = [
            f'{section}.{key}: state {meta["config"][section].get(key)!r}, now {value!r}'
            for section in ('sar', 'occupancy')
            for key, value in mine[section].items()
            if key not in KERNEL_ONLY and meta['config'].get(section, {}).get(key) != value
        ]
        if wrong:
            raise ConfigError(
                f'{path}: the map in this state was built with other settings '
                f'({"; ".join(wrong)}); '
                'resume with the settings it was made with'
            )
        arrays = {k: z[k] for k in z.files}
    for name, layer in (
        ('sar_sum', mapper.sar.sum),
        ('sar_count', mapper.sar.count),
        ('logodds', mapper.logodds.layer),
    ):
        if name in meta['layers']:
            _get_layer(arrays, name, layer)
    if meta.get('part', 'all') == 'sar':
        mapper.stats.frames.update(meta['stats']['frames'])
        return meta
    mapper.recent = {}
    for name in meta['layers']:
        if name.startswith('recent/') and name.endswith('/sum'):
            radar = name.split('/')[1]
            recent = mapper.recent[radar] = RecentFrames(mapper.config.sar.tile_cells)
            _get_layer(arrays, name, recent.sum)
            _get_layer(arrays, f'recent/{radar}/count', recent.count)
    if copy is not None and 'copy_magnitude' in meta['layers']:
        _get_layer(arrays, 'copy_magnitude', copy.magnitude)
        _get_layer(arrays, 'copy_count', copy.count)
    for radar, entries in meta['queues'].items():
        queue = mapper.queues.setdefault(radar, deque())
        for k, e in enumerate(entries):
            key = f'queue/{radar}/{k}'
            cells = (
                FrameCells(
                    arrays[f'{key}/ix'], arrays[f'{key}/iy'], arrays[f'{key}/values'], e['n']
                )
                if e['cells']
                else None
            )
            queue.append(
                Pending(radar, arrays[f'{key}/pose'], e['min_count'], e['contributions'], cells)
            )
    mapper.stats.frames.update(meta['stats']['frames'])
    mapper.stats.occupancy_updates = meta['stats']['occupancy_updates']
    mapper.odometry_frame = meta['odometry_frame']
    return meta


def _put_layer(arrays: dict, name: str, layer: TiledLayer) -> None:
    keys = sorted(layer.tiles)
    arrays[f'{name}/keys'] = np.array(keys, np.int64).reshape(-1, 2)
    arrays[f'{name}/tiles'] = (
        np.stack([layer.tiles[k] for k in keys])
        if keys
        else np.zeros((0, layer.tile, layer.tile), layer.dtype)
    )


def _get_layer(arrays: dict, name: str, layer: TiledLayer) -> None:
    keys, tiles = arrays[f'{name}/keys'], arrays[f'{name}/tiles']
    if tiles.shape[1:] != (layer.tile, layer.tile) or tiles.dtype != layer.dtype:
        raise ConfigError(
            f"state layer {name}: tiles {tiles.shape[1:]} {tiles.dtype}, the mapper's are "
            f'{(layer.tile, layer.tile)} {layer.dtype}'
        )
    layer.tiles = {(int(kx), int(ky)): tiles[i].copy() for i, (kx, ky) in enumerate(keys)}
