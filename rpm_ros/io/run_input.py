"""
What the offline mapper reads: a simulated run, a dataset sequence or a rosbag2.

A folder from ``rpm-ros simulate``, a dataset sequence folder, or a rosbag2 plus a params file:
each becomes radar setups, a pose track and a stream of frames in stamp order, so the mapper
sees one kind of input.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import heapq
from pathlib import Path
from typing import Callable, Iterator
import warnings

import numpy as np
from rpm_ros.errors import BagError, ConfigError
from rpm_ros.io.dataset import (
    is_sequence,
    open_sequence_radars,
    read_lio_trajectory,
    read_pose_pickle,
)
from rpm_ros.io.params import load_params, RadarParams, RunParams
from rpm_ros.io.radar_frames import frame_from_image, parse_chirp_config
from rpm_ros.io.trajectory_csv import read_poses_csv
from rpm_ros.poses.interpolation import PoseTrack
from rpm_ros.radar.calibration import load_calibration
from rpm_ros.radar.capture import Capture
from rpm_ros.radar.setup import RadarSetup
from rpm_ros.topics import ADC_TOPIC, CONFIG_TOPIC


@dataclass(frozen=True)
class FrameRef:
    """
    A frame to map: its radar, stamp [s] and loaders for its samples.

    ``load``: complex64 (loops, slots, rx, samples); ``load_iq``: the int16 I/Q pairs as recorded
    (loops, slots, rx, samples, 2), or a :class:`~rpm_ros.radar.chip_frame.ChipFrame` standing
    for them, which the SAR mapper's range FFT reads directly.
    """

    stamp: float
    radar: str
    index: int
    load: Callable[[], np.ndarray]
    load_iq: Callable[[], np.ndarray] | None = None


@dataclass
class RunInput:
    setups: list[RadarSetup]
    track: PoseTrack
    frames: Callable[[], Iterator[FrameRef]]
    params: RunParams
    problems: list[str]
    # per-chirp world_T_radar, when given directly
    frame_poses: Callable[[FrameRef], np.ndarray] | None = None


def open_input(
    path: str | Path,
    params_path: str | Path | None = None,
    radars: list[str] | None = None,
    poses: str = 'lio',
    allow_pickle: bool = False,
) -> RunInput:
    """
    Open a simulate folder, a dataset sequence folder or a rosbag2 as a :class:`RunInput`.

    A rosbag2 (folder or file) takes ``params_path``, else the params file beside it. Refuses
    anything else, naming what each kind of input holds.
    """
    path = Path(path)
    if is_sequence(path):
        return _open_sequence(path, radars, poses, allow_pickle)
    if (path / 'params.yaml').exists() and params_path is None and not _is_bag(path):
        return _open_sim_folder(path, radars)
    if _is_bag(path):
        params_path = params_path or _sibling_params(path)
        return _open_bag(path, load_params(params_path), radars)
    raise ConfigError(
        f"{path}: neither a folder from 'rpm-ros simulate' (params.yaml, radar captures), nor a "
        'dataset '
        'sequence (radar0/, stamp/radar_start.txt), nor a rosbag2 (metadata.yaml, *.mcap or *.db3)'
    )


def _is_bag(path: Path) -> bool:
    return (path / 'metadata.yaml').exists() or path.suffix in ('.mcap', '.db3')


def _sibling_params(bag: Path) -> Path:
    for candidate in (bag / 'params.yaml', bag.parent / 'params.yaml'):
        if candidate.exists():
            return candidate
    raise ConfigError(
        f'{bag}: no params.yaml beside the bag; pass --params FILE (radar extrinsics)'
    )


def _chosen(params: RunParams, radars: list[str] | None) -> list:
    return [params.radar(n) for n in radars] if radars else list(params.radars)


def _open_sim_folder(folder: Path, radars: list[str] | None) -> RunInput:
    params = load_params(folder / 'params.yaml')
    setups, captures, problems = [], {}, []
    for rp in _chosen(params, radars):
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            cap = Capture(rp.capture or folder / rp.name)
        problems += cap.problems
        calib = load_calibration(rp.calibration) if rp.calibration else None
        setups.append(RadarSetup(rp.name, cap.profile, rp.body_T_radar, cap.chips, calib))
        captures[rp.name] = cap
    odometry = folder / 'odometry.csv'
    track = (
        read_poses_csv(odometry)
        if odometry.exists()
        else _odometry_from_bag(folder / 'run', params.odometry_topic)
    )
    return RunInput(setups, track, _merged(captures), params, problems)


def _merged(captures: dict) -> Callable[[], Iterator[FrameRef]]:
    def frames() -> Iterator[FrameRef]:
        streams = [
            [
                FrameRef(
                    float(c.timestamps[i]),
                    name,
                    i,
                    (lambda c=c, i=i: c.frame(i)),
                    (lambda c=c, i=i: c.frame_chips(i)),
                )
                for i in range(len(c))
            ]
            for name, c in captures.items()
        ]
        yield from heapq.merge(*streams, key=lambda f: (f.stamp, f.radar))

    return frames


def _open_sequence(
    folder: Path, radars: list[str] | None, poses: str, allow_pickle: bool
) -> RunInput:
    if poses not in ('lio', 'pickle'):
        raise ConfigError(f"poses must be 'lio' or 'pickle', found {poses!r}")
    seq = open_sequence_radars(folder, radars)
    setups = [
        RadarSetup(r.name, r.capture.profile, r.body_T_radar, r.capture.chips, r.calibration)
        for r in seq
    ]
    params = RunParams(
        tuple(RadarParams(r.name, r.body_T_radar, r.name, folder / r.name, None) for r in seq),
        source=str(folder),
    )
    problems = [p for r in seq for p in r.capture.problems]
    track = read_lio_trajectory(folder / 'pose' / 'pose_imu_lio.txt') if poses == 'lio' else None
    frame_poses = None
    if poses == 'pickle':
        tables = {
            r.name: read_pose_pickle(
                folder / 'pose' / f'pose_{r.name}.pkl', len(r.capture), allow_pickle
            )[0]
            for r in seq
        }
        frame_poses = lambda ref: tables[ref.radar][ref.index]  # noqa: E731
        origin = np.concatenate([t[:, 0, 0, :3, 3] for t in tables.values()])
        track = PoseTrack(
            np.arange(len(origin), dtype=float),
            origin,
            np.tile([0.0, 0.0, 0.0, 1.0], (len(origin), 1)),
        )
    return RunInput(
        setups, track, _merged({r.name: r.capture for r in seq}), params, problems, frame_poses
    )


def _odometry_from_bag(bag: Path, topic: str) -> PoseTrack:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            raise BagError(
                f'{bag}: no odometry topic {topic} (topics: '
                f'{sorted({c.topic for c in reader.connections})})'
            )
        rows = []
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            rows.append(
                (
                    msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                    p.x,
                    p.y,
                    p.z,
                    q.x,
                    q.y,
                    q.z,
                    q.w,
                )
            )
    rows.sort()
    data = np.array(rows)
    keep = np.concatenate([[True], np.diff(data[:, 0]) > 0])
    return PoseTrack(data[keep, 0], data[keep, 1:4], data[keep, 4:8])


def _open_bag(bag: Path, params: RunParams, radars: list[str] | None) -> RunInput:
    from rosbags.highlevel import AnyReader

    chosen = _chosen(params, radars)
    setups, problems = [], []
    with AnyReader([bag]) as reader:
        topics = {c.topic for c in reader.connections}
        for rp in chosen:
            topic = f'/{rp.name}/{CONFIG_TOPIC}'
            conns = [c for c in reader.connections if c.topic == topic]
            if not conns:
                raise BagError(
                    f'{bag}: no chirp configuration topic {topic} (topics: {sorted(topics)})'
                )
            conn, _, raw = next(iter(reader.messages(connections=conns)))
            profile, chips = parse_chirp_config(
                reader.deserialize(raw, conn.msgtype).data, f'{bag}:{topic}'
            )
            calib = load_calibration(rp.calibration) if rp.calibration else None
            setups.append(RadarSetup(rp.name, profile, rp.body_T_radar, chips, calib))
    track = _odometry_from_bag(bag, params.odometry_topic)
    by_name = {s.name: s for s in setups}

    def frames() -> Iterator[FrameRef]:
        with AnyReader([bag]) as reader:
            conns = [
                c for c in reader.connections if c.topic in {f'/{n}/{ADC_TOPIC}' for n in by_name}
            ]
            counters = dict.fromkeys(by_name, 0)
            for conn, _, raw in reader.messages(connections=conns):
                name = conn.topic.split('/')[1]
                msg = reader.deserialize(raw, conn.msgtype)
                setup = by_name[name]
                stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                where = f'{bag}:{conn.topic} frame {counters[name]}'
                counters[name] += 1

                def load(msg=msg, setup=setup, where=where, as_iq=False):
                    return frame_from_image(
                        msg.height,
                        msg.width,
                        msg.encoding,
                        msg.step,
                        msg.data,
                        setup.profile,
                        setup.n_rx,
                        where,
                        as_iq=as_iq,
                    )

                yield FrameRef(
                    stamp, name, counters[name] - 1, load, functools.partial(load, as_iq=True)
                )

    return RunInput(setups, track, frames, params, problems)
