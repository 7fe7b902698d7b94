"""
The offline mapper: every frame of a recorded run, in stamp order, into one map folder.

``map_run`` reads like a table of contents: open the input, map every frame,
flush the focus queue, write the results (map_server YAML + PGM, npz,
pictures, resolved config, stats).
"""

from __future__ import annotations

import json
from pathlib import Path
import time

import numpy as np
from rpm_ros.config import MapperConfig
from rpm_ros.errors import ConfigError, FrameError, PoseError
from rpm_ros.in_order import run_in_order
from rpm_ros.io import figures, map_files
from rpm_ros.io.run_input import open_input, RunInput
from rpm_ros.methods import make_method, method_class
from rpm_ros.methods.base import MappingMethod
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.poses.chirp_poses import chirp_radar_poses
import torch
import yaml


PROJECTORS = 2  # frames back-projected at once by the offline mapper, each with its share of cores


def map_run(
    input_path: str | Path,
    out: str | Path,
    config: MapperConfig | None = None,
    params_path: str | Path | None = None,
    radars: list[str] | None = None,
    progress=None,
    poses: str = 'lio',
    allow_pickle: bool = False,
    method: str = 'sar',
    recorder=None,
    resume: str | Path | None = None,
    save_state: str | Path | None = None,
    until: float | None = None,
) -> dict:
    """
    Map ``input_path`` into ``out``; returns the stats written to ``stats.json``.

    ``recorder``: an :class:`~rpm_ros.occupancy.replay.UpdateRecorder` that keeps what every
    occupancy update read (SAR and RA), for replays and estimates. Without one, SAR and RA maps
    still report the estimate of ``sigma_a`` from the run's ray echoes
    (``stats["sigma_a_estimate"]``, None under 50 rays). ``resume``: a state file
    (:mod:`rpm_ros.mapper_state`) to go on from, mapping only the frames after each radar's last
    one in it; ``save_state``: write the state there before the final flush (so that a later run
    can resume); ``until`` [s]: map only the frames of the input's first ``until`` seconds.
    """
    out = Path(out)
    run = open_input(input_path, params_path, radars, poses, allow_pickle)
    out.mkdir(parents=True, exist_ok=True)
    mapper = make_method(method, config or run.params.config, run.setups)
    config = mapper.config  # as the method maps: sar-paper's occupancy update, for one
    tracker = None
    if recorder is not None:
        if not mapper.records_updates:
            raise ConfigError(f'method {method!r} has no Rayleigh occupancy update to record')
        mapper.recorder = recorder
    elif mapper.records_updates:  # every map says what sigma_a its run's echoes suggest
        from rpm_ros.occupancy.sigma_estimate import RayEchoTracker

        mapper.recorder = tracker = RayEchoTracker(
            config.occupancy, config.sar.resolution, method=method
        )
    last_stamps = mapper.load_state(resume)['last_stamps'] if resume is not None else {}
    stats = _map_frames(run, mapper, config, progress, last_stamps, until)
    reached = {**last_stamps, **stats.pop('_last_stamps')}
    if save_state is not None:
        stats['state'] = str(mapper.save_state(save_state, reached))
    mapper.flush()
    if tracker is not None:
        estimate = tracker.estimate()
        stats['sigma_a_estimate'] = (
            None if estimate is None else {**estimate, 'mapped_with': config.occupancy.sigma_a}
        )
    grid = mapper.grid()
    _write_results(out, mapper, grid, run, config, stats, input_path)
    return stats


def map_run_estimating_sigma(
    input_path: str | Path,
    out: str | Path,
    config: MapperConfig | None = None,
    method: str = 'sar',
    progress=None,
    **kwargs,
) -> dict:
    """
    Map ``input_path`` into ``out`` with ``sigma_a`` estimated from the run's own ray echoes.

    Maps once recording the updates (into ``out/recorded``), estimates ``sigma_a`` by the
    method's rule (:func:`~rpm_ros.occupancy.sigma_estimate.rule_of`: SAR from the blur, RA from
    the peaks), then replays the updates with it into ``out``. A method whose reference fixes
    its ``sigma_a`` (``ra-paper``: :meth:`~rpm_ros.methods.base.MappingMethod.own_sigma`) maps
    once with that. Returns the stats, the value used under ``sigma_a_estimate``.
    """
    from dataclasses import replace

    from rpm_ros.occupancy.replay import UpdateRecorder
    from rpm_ros.occupancy.sigma_estimate import estimate_of_recording

    out = Path(out)
    run = open_input(
        input_path,
        kwargs.get('params_path'),
        kwargs.get('radars'),
        kwargs.get('poses', 'lio'),
        kwargs.get('allow_pickle', False),
    )
    config = method_class(method).configured(config or run.params.config)
    own = method_class(method).own_sigma(run.setups)
    if own is not None:
        tuned = replace(config, occupancy=replace(config.occupancy, sigma_a=own))
        stats = map_run(input_path, out, tuned, method=method, progress=progress, **kwargs)
        estimate = {'sigma_a': own, 'rule': 'reference'}
    else:
        recorder = UpdateRecorder()
        stats = map_run(
            input_path,
            out / 'recorded',
            config,
            method=method,
            recorder=recorder,
            progress=progress,
            **kwargs,
        )
        estimate = estimate_of_recording(recorder, config, method)
        tuned = replace(config, occupancy=replace(config.occupancy, sigma_a=estimate['sigma_a']))
        write_replayed(out, recorder, config, tuned)
    stats = {**stats, 'sigma_a_estimate': estimate}
    (out / 'stats.json').write_text(json.dumps(stats, indent=2))
    return stats


def write_replayed(
    out: str | Path, recorder, recorded_with: MapperConfig, config: MapperConfig
) -> None:
    """
    Replay ``recorder``'s updates with ``config``'s occupancy settings into a map folder.

    They were recorded with ``recorded_with``; the folder gets map_server YAML + PGM, npz,
    picture and the resolved config.
    """
    from rpm_ros.occupancy.export import to_grid
    from rpm_ros.occupancy.replay import replay

    logodds = replay(
        recorder,
        recorded_with.occupancy,
        config.occupancy,
        config.sar.resolution,
        config.sar.tile_cells,
    )
    grid = to_grid(logodds.layer, config.sar.resolution, config.export)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    map_files.write_map_server(grid, out / 'map.yaml', config.export.occupied, config.export.free)
    map_files.write_npz(grid, out / 'map.npz')
    figures.occupancy_figure(out / 'occupancy.png', grid)
    (out / 'config.yaml').write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))


def _map_frames(
    run: RunInput,
    mapper: MappingMethod,
    config: MapperConfig,
    progress,
    after: dict | None = None,
    until: float | None = None,
) -> dict:
    """
    Map the run's frames in stamp order.

    Those after ``after[radar]`` [s] (a resumed state's last), within the first ``until`` seconds
    of the input. :data:`PROJECTORS` frames are read and prepared (SAR: back-projected) at once,
    each in a thread of its own with its share of the cores, and committed one after another in
    stamp order (:func:`rpm_ros.in_order.run_in_order`): the same map as one frame after another.
    Two frames apart keep both cores busy where one frame's stages, split over both, leave them
    waiting on each other and on Python.
    """
    setups = {s.name: s for s in run.setups}
    frames = list(run.frames())
    if until is not None and frames:
        frames = [f for f in frames if f.stamp <= frames[0].stamp + until]
    after = after or {}
    frames = [f for f in frames if f.stamp > after.get(f.radar, -np.inf)]
    last = {}
    stats = {
        'frames_used': dict.fromkeys(setups, 0),
        'frames_dropped': [],
        'problems': list(run.problems),
    }
    stages = mapper.stages
    threads = max(1, torch.get_num_threads() // PROJECTORS)  # each frame's share of the cores

    def prepare(ref):
        """Return the frame's chirp poses and samples, prepared for the map."""
        setup = setups[ref.radar]
        with stages.stage('pose_interpolation'):
            if run.frame_poses is not None:
                poses = run.frame_poses(ref)
            else:
                poses = chirp_radar_poses(
                    run.track,
                    ref.stamp,
                    setup.profile,
                    setup.body_T_radar,
                    config.pose.max_gap,
                    config.pose.time_offset,
                    config.pose.interpolation,
                )
        with stages.stage('capture_read'):  # the SAR range FFT reads the int16 itself
            frame = (ref.load_iq or ref.load)() if mapper.takes_iq else ref.load()
        return mapper.prepare(ref.radar, frame, poses, threads)

    def commit(ref, prepared, error) -> None:
        """Put the frame into the map, or record why it was dropped."""
        try:
            if error is not None:
                raise error
            mapper.commit(prepared)
            stats['frames_used'][ref.radar] += 1
            last[ref.radar] = ref.stamp
        except (PoseError, FrameError) as exc:
            stats['frames_dropped'].append(
                {'radar': ref.radar, 'frame': ref.index, 'stamp': ref.stamp, 'reason': str(exc)}
            )

    start = time.monotonic()
    run_in_order(frames, prepare, commit, PROJECTORS, progress, (PoseError, FrameError))
    used = sum(stats['frames_used'].values())
    stats['seconds'] = time.monotonic() - start
    stats['seconds_per_frame'] = stats['seconds'] / max(used, 1)
    times = stages.snapshot()  # where the time went, stage by stage [s] (docs/performance.md)
    stats['stage_seconds'] = {name: sec for name, (sec, _) in times.items()}
    stats['stage_calls'] = {name: calls for name, (_, calls) in times.items()}
    stats.update(mapper.run_stats())
    stats['_last_stamps'] = last
    return stats


def _write_results(
    out: Path,
    mapper: MappingMethod,
    grid: GridMap,
    run: RunInput,
    config: MapperConfig,
    stats: dict,
    input_path,
) -> None:
    map_files.write_map_server(grid, out / 'map.yaml', config.export.occupied, config.export.free)
    amplitude, counts = _sar_window(mapper, grid)
    with np.errstate(divide='ignore'):  # a ternary map (cfar-paper): +-inf at 1 and 0
        logodds = np.log(grid.probability / (1.0 - grid.probability))
    map_files.write_npz(
        grid, out / 'map.npz', logodds=logodds, sar_amplitude=amplitude, counts=counts
    )
    _write_pictures(out, grid, amplitude, run, input_path)
    for name, arrays in mapper.outputs().items():
        np.savez_compressed(out / name, **arrays)
    (out / 'config.yaml').write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
    stats['map'] = {
        'width': grid.shape[1],
        'height': grid.shape[0],
        'origin': list(grid.origin),
        'resolution': grid.resolution,
        'occupied': int(np.sum(grid.probability > config.export.occupied)),
        'free': int(np.sum(grid.probability < config.export.free)),
        'sar_bytes': mapper.sar_bytes,
    }
    (out / 'stats.json').write_text(json.dumps(stats, indent=2))


def _sar_window(mapper: MappingMethod, grid: GridMap) -> tuple[np.ndarray, np.ndarray]:
    """Return the SAR amplitude and ``Mn`` over the grid's window (zeros without SAR)."""
    res = grid.resolution
    ix0, iy0 = int(round(grid.origin[0] / res)), int(round(grid.origin[1] / res))
    h, w = grid.shape
    return mapper.amplitude_window(ix0, iy0, w, h)


def _write_pictures(
    out: Path, grid: GridMap, amplitude: np.ndarray, run: RunInput, input_path
) -> None:
    """
    ``sar.png`` and ``occupancy.png``.

    With the input's own ground truth (a simulated run's ``gt/``) ``overview.png`` too: SAR
    amplitude, occupancy and ground truth side by side.
    """
    xy = run.track.positions[:, :2]
    figures.sar_figure(out / 'sar.png', grid, amplitude, xy)
    figures.occupancy_figure(out / 'occupancy.png', grid, xy)
    gt = Path(input_path) / 'gt' / 'map.yaml'
    if gt.is_file():
        figures.overview_figure(
            out / 'overview.png', grid, amplitude, map_files.read_map_server(gt), xy
        )
