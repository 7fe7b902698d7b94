"""
A mapper's whole state, saved to stop a run and go on with it later (as slam_toolbox does).

One ``.npz`` file (the offline mapper), or a folder of two parts, :data:`SAR_FILE` and
:data:`OCCUPANCY_FILE` (the SAR and occupancy nodes).

The state is everything the next frame's update depends on: the complex SAR
sum ``M`` and count ``Mn``, the log-odds map, each radar's recent image and
the updates still waiting for the focus delay (with their frames' own
contributions), plus what the occupancy node keeps of ``|M|`` where it has a
copy. Saved as ``.npz`` of plain arrays (no pickle) with a JSON header: the
configuration it was made with, the last frame stamp of each radar. A state
loads only into a mapper of the same ``sar`` and ``occupancy`` settings (the
map so far was built with them); a difference is named.

Each object writes and reads its own arrays (``to_arrays`` / ``load_arrays``: the SAR map, the
focus-delayed occupancy, the node's copy of ``|M|``); this module puts them in one file with its
header, checks a file against the mapper it goes into, and puts a folder of parts together.
"""

from __future__ import annotations

import json
from pathlib import Path
import warnings

import numpy as np
import rpm_ros
from rpm_ros.config import MapperConfig
from rpm_ros.errors import ConfigError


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


def save_state(path: str | Path, config: MapperConfig, last_stamps=None, **owners) -> Path:
    """
    Write a state (:func:`state_arrays` of ``owners``) to the .npz file ``path``, atomically.

    The file is whole or absent. Returns the absolute path.
    """
    path = Path(path).expanduser().resolve()
    return write_states(path.parent, {path.name: state_arrays(config, last_stamps, **owners)})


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


def state_arrays(
    config: MapperConfig,
    last_stamps: dict[str, float] | None = None,
    *,
    sar=None,
    frames: dict[str, int] | None = None,
    occupancy=None,
    copy=None,
    odometry_frame: str | None = None,
    part: str = 'all',
) -> dict:
    """
    Return one part of a mapper's state as the arrays of its file (copies: the map goes on).

    ``sar``: the :class:`~rpm_ros.sar.sar_map.SarMap` (``M``, ``Mn``) and ``frames`` the frames in
    it per radar; ``occupancy``: the :class:`~rpm_ros.occupancy.focus.FocusDelayedOccupancy`;
    ``copy``: an occupancy node's :class:`~rpm_ros.sar.sar_map.AmplitudeCopy`; ``last_stamps``:
    each radar's last frame stamp [s], so that a resumed run knows where to go on. ``part``:
    ``all`` (the offline mapper), ``sar`` (the SAR node: ``M`` and ``Mn``) or ``occupancy`` (the
    occupancy node: everything else); :func:`load_state` puts a folder of the two parts together.
    Quick enough to take under the map's lock; the writing (:func:`write_states`) is not.
    """
    arrays: dict[str, np.ndarray] = {}
    header = {'queues': {}, 'occupancy_updates': 0, 'odometry_frame': odometry_frame}
    if part in ('all', 'sar') and sar is not None:
        arrays.update(sar.to_arrays())
    if part in ('all', 'occupancy'):
        if occupancy is not None:
            more, header = occupancy.to_arrays()
            arrays.update(more)
            header['odometry_frame'] = header['odometry_frame'] or odometry_frame
        if copy is not None:
            arrays.update(copy.to_arrays())
    meta = {
        'format': FORMAT,
        'version': rpm_ros.__version__,
        'config': config.to_dict(),
        'queues': header['queues'],
        'stats': {'frames': dict(frames or {}), 'occupancy_updates': header['occupancy_updates']},
        'odometry_frame': header['odometry_frame'],
        'last_stamps': last_stamps or {},
        'layers': sorted(k[: -len('/keys')] for k in arrays if k.endswith('/keys')),
        'part': part,
    }
    arrays['meta'] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    return arrays


def load_state(
    path: str | Path, config: MapperConfig, *, sar=None, occupancy=None, copy=None
) -> dict:
    """
    Restore a state saved by :func:`save_state` into fresh owners; return its header.

    ``sar``, ``occupancy``, ``copy`` as in :func:`state_arrays`, each restored where given and
    in the file; the frames per radar are the header's ``stats.frames``. ``path``: a state file,
    or a folder holding the nodes' parts (:data:`SAR_FILE`, :data:`OCCUPANCY_FILE`), each loaded
    where present. Refuses, by name, a file that is no state, and a state made with ``sar`` or
    ``occupancy`` settings other than ``config``'s.
    """
    path = Path(path)
    if path.is_dir():
        parts = [path / name for name in (SAR_FILE, OCCUPANCY_FILE) if (path / name).is_file()]
        if not parts:
            raise ConfigError(
                f'{path}: a state folder holds {SAR_FILE} and/or {OCCUPANCY_FILE}; found neither'
            )
        metas = [load_state(p, config, sar=sar, occupancy=occupancy, copy=copy) for p in parts]
        stamps = {m.get('part', 'all'): m['last_stamps'] for m in metas}
        if len({json.dumps(s, sort_keys=True) for s in stamps.values()}) > 1:
            warnings.warn(
                f'{path}: its parts end at different frames ({stamps}): saved at different times '
                '(the autosave writes both at once); the frames between are lost or repeated',
                stacklevel=2,
            )
        frames = {}
        for m in metas:
            frames.update(m['stats']['frames'])
        return {
            **metas[-1],
            'stats': {**metas[-1]['stats'], 'frames': frames},
            'last_stamps': metas[0]['last_stamps'],
            'part_stamps': stamps,
        }
    meta, arrays = _read(path, config)
    try:
        if sar is not None and 'sar_sum' in meta['layers']:
            sar.load_arrays(arrays)
        if meta.get('part', 'all') == 'sar':
            return meta
        if occupancy is not None:
            occupancy.load_arrays(
                arrays,
                {
                    'queues': meta['queues'],
                    'occupancy_updates': meta['stats']['occupancy_updates'],
                    'odometry_frame': meta['odometry_frame'],
                },
                meta['layers'],
            )
        if copy is not None and 'copy_magnitude' in meta['layers']:
            copy.load_arrays(arrays)
    except ValueError as exc:
        raise ConfigError(f'{path}: {exc}') from None
    return meta


def _read(path: Path, config: MapperConfig) -> tuple[dict, dict]:
    """Return a state file's header and arrays; refuse a file that is not one, or not ours."""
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
        mine = config.to_dict()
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
        return meta, {k: z[k] for k in z.files}
