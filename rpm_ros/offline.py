"""
The offline mapper: every frame of a recorded run, in stamp order, into one map folder.

``map_run`` reads like a table of contents: open the input, map every frame,
flush the focus queue, write the results (map_server YAML + PGM, npz,
pictures, resolved config, stats).
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import ThreadPoolExecutor
import json
from pathlib import Path
import time

import numpy as np
from rpm_ros.config import MapperConfig
from rpm_ros.errors import ConfigError, FrameError, PoseError
from rpm_ros.io import figures, map_files
from rpm_ros.io.run_input import open_input, RunInput
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.pipeline import Mapper
from rpm_ros.poses.chirp_poses import chirp_radar_poses
from rpm_ros.stage_times import StageTimes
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
    config = config or run.params.config
    if method == 'sar':
        mapper = Mapper(config, run.setups)
    elif method == 'ra':
        from rpm_ros.baselines.range_azimuth import RangeAzimuthMapper

        mapper = RangeAzimuthMapper(config, run.setups)
    elif method == 'ra-paper':
        from rpm_ros.baselines.ra_paper import PaperRangeAzimuthMapper

        mapper = PaperRangeAzimuthMapper(config, run.setups)
    elif method == 'cfar':
        from rpm_ros.baselines.cfar_mapper import CfarMapper

        mapper = CfarMapper(config, run.setups)
    else:
        raise ConfigError(
            f"--method must be 'sar', 'ra', 'ra-paper' or 'cfar', found {method!r}"
        )
    tracker = None
    if recorder is not None:
        if not hasattr(mapper, 'recorder'):
            raise ConfigError(f'method {method!r} has no Rayleigh occupancy update to record')
        mapper.recorder = recorder
    elif hasattr(mapper, 'recorder'):  # every map says what sigma_a its run's echoes suggest
        from rpm_ros.occupancy.sigma_estimate import RayEchoTracker

        mapper.recorder = tracker = RayEchoTracker(
            config.occupancy, config.sar.resolution, method=method
        )
    last_stamps = {}
    if resume is not None:
        if method != 'sar':
            raise ConfigError(
                f'--resume continues a SAR map; method {method!r} has no state to resume'
            )
        from rpm_ros.mapper_state import load_state

        last_stamps = load_state(mapper, resume)['last_stamps']
    stats = _map_frames(run, mapper, config, progress, last_stamps, until)
    reached = {**last_stamps, **stats.pop('_last_stamps')}
    if save_state is not None:
        if method != 'sar':
            raise ConfigError(f"--save-state saves a SAR map's state; method {method!r} has none")
        from rpm_ros.mapper_state import save_state as write_state

        stats['state'] = str(write_state(mapper, save_state, reached))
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
    ``sigma_a`` from the data.

    Map once recording the updates (into ``out/recorded``), estimate ``sigma_a`` from the rays'
    peaks, replay the updates with it into ``out``; returns the stats with the estimate under
    ``sigma_a_estimate``. ``ra-paper`` takes ``ra``'s estimate (the same images), then maps again.
    """
    from dataclasses import replace

    from rpm_ros.occupancy.replay import UpdateRecorder
    from rpm_ros.occupancy.sigma_estimate import estimate_of_recording

    out = Path(out)
    if config is None:
        config = open_input(
            input_path,
            kwargs.get('params_path'),
            kwargs.get('radars'),
            kwargs.get('poses', 'lio'),
            kwargs.get('allow_pickle', False),
        ).params.config
    recorder = UpdateRecorder()
    stats = map_run(
        input_path,
        out / 'recorded',
        config,
        method='ra' if method == 'ra-paper' else method,
        recorder=recorder,
        progress=progress,
        **kwargs,
    )
    estimate = estimate_of_recording(recorder, config, method)
    tuned = replace(config, occupancy=replace(config.occupancy, sigma_a=estimate['sigma_a']))
    if method == 'ra-paper':
        stats = map_run(input_path, out, tuned, method=method, progress=progress, **kwargs)
    else:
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
    mapper: Mapper,
    config: MapperConfig,
    progress,
    after: dict | None = None,
    until: float | None = None,
) -> dict:
    """
    Integrate the run's frames in stamp order.

    Those after ``after[radar]`` [s] (a resumed state's last), within the first ``until`` seconds
    of the input. While frame k is added to the maps, frames k + 1 and k + 2 are back-projected,
    each in a thread of its own with half the cores (:data:`PROJECTORS`), and the next frames
    read: the same maps as one frame after another. Two frames apart keep both cores busy where
    one frame's stages, split over both, leave them waiting on each other and on Python.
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
    stages = getattr(mapper, 'stages', None) or StageTimes()

    def prepare(ref):
        """Return the frame's chirp poses and samples (read beside the mapping)."""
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
        with stages.stage('capture_read'):  # the SAR mapper's range FFT reads int16 itself
            return poses, (ref.load_iq or ref.load)() if commit is not None else ref.load()

    commit = getattr(mapper, 'commit', None)  # the baselines integrate a frame at once
    reads: dict = {}  # frame number: its read, in flight

    def projected(k: int):
        """Return the k-th frame back-projected with the maps untouched, or read (a baseline)."""
        poses, frame = reads.pop(k).result()
        if commit is None:
            return frame, poses
        return mapper.project(frames[k].radar, frame, poses, threads)

    ahead = PROJECTORS if commit is not None else 1
    threads = max(1, torch.get_num_threads() // ahead)  # each projection's share of the cores
    start = time.monotonic()
    with ThreadPoolExecutor(1, 'rpm_read') as reader, ThreadPoolExecutor(ahead, 'rpm_sar') as sar:
        # frame k is committed while k + 1 .. k + ahead are back-projected and the next read
        for i in range(min(ahead + 1, len(frames))):
            reads[i] = reader.submit(prepare, frames[i])
        pending = deque(sar.submit(projected, i) for i in range(min(ahead, len(frames))))
        for k, ref in enumerate(frames):
            if k + ahead + 1 < len(frames):
                reads[k + ahead + 1] = reader.submit(prepare, frames[k + ahead + 1])
            current = pending.popleft()
            if k + ahead < len(frames):
                pending.append(sar.submit(projected, k + ahead))
            try:
                if commit is None:
                    mapper.integrate(ref.radar, *current.result())
                else:
                    commit(current.result())
                stats['frames_used'][ref.radar] += 1
                last[ref.radar] = ref.stamp
            except (PoseError, FrameError) as exc:
                stats['frames_dropped'].append(
                    {'radar': ref.radar, 'frame': ref.index, 'stamp': ref.stamp,
                     'reason': str(exc)}
                )
            if progress:
                progress(k + 1, len(frames))
    used = sum(stats['frames_used'].values())
    stats['seconds'] = time.monotonic() - start
    stats['seconds_per_frame'] = stats['seconds'] / max(used, 1)
    times = stages.snapshot()  # where the time went, stage by stage [s] (docs/performance.md)
    stats['stage_seconds'] = {name: sec for name, (sec, _) in times.items()}
    stats['stage_calls'] = {name: calls for name, (_, calls) in times.items()}
    sar = getattr(mapper, 'sar', None)
    if sar is not None:
        stats['kernel'] = sar.kernel  # native (C), grouped, compiled (torch.compile) or eager
    stats['_last_stamps'] = last
    return stats


def _write_results(
    out: Path,
    mapper: Mapper,
    grid: GridMap,
    run: RunInput,
    config: MapperConfig,
    stats: dict,
    input_path,
) -> None:
    map_files.write_map_server(grid, out / 'map.yaml', config.export.occupied, config.export.free)
    amplitude, counts = _sar_window(mapper, grid)
    logodds = np.log(grid.probability / (1.0 - grid.probability))
    map_files.write_npz(
        grid, out / 'map.npz', logodds=logodds, sar_amplitude=amplitude, counts=counts
    )
    _write_pictures(out, grid, amplitude, run, input_path)
    if hasattr(mapper, 'points'):
        from rpm_ros.baselines.cfar_mapper import POINT_FIELDS

        points = mapper.points()
        np.savez_compressed(
            out / 'points.npz', **{f: points[:, i] for i, f in enumerate(POINT_FIELDS)}
        )
        stats['points'] = len(points)
    (out / 'config.yaml').write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
    stats['map'] = {
        'width': grid.shape[1],
        'height': grid.shape[0],
        'origin': list(grid.origin),
        'resolution': grid.resolution,
        'occupied': int(np.sum(grid.probability > config.export.occupied)),
        'free': int(np.sum(grid.probability < config.export.free)),
        'sar_bytes': mapper.sar.sum.nbytes if hasattr(mapper, 'sar') else 0,
    }
    (out / 'stats.json').write_text(json.dumps(stats, indent=2))


def _sar_window(mapper: Mapper, grid: GridMap) -> tuple[np.ndarray, np.ndarray]:
    if not hasattr(mapper, 'sar'):
        return np.zeros(grid.shape), np.zeros(grid.shape)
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
