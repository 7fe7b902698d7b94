"""What the offline mapper reads: a folder from ``rpm-ros simulate``, or a rosbag2 plus a params file.

Either way it becomes radar setups, a pose track and a stream of frames in
stamp order, so the mapper sees one kind of input.
"""
from __future__ import annotations

import heapq
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from rpm_ros.errors import BagError, ConfigError
from rpm_ros.io.params import RunParams, load_params
from rpm_ros.io.radar_frames import ADC_TOPIC, CONFIG_TOPIC, frame_from_image, parse_chirp_config
from rpm_ros.io.trajectory_csv import read_poses_csv
from rpm_ros.pipeline import RadarSetup
from rpm_ros.poses.interpolation import PoseTrack
from rpm_ros.radar.calibration import load_calibration
from rpm_ros.radar.capture import Capture


@dataclass(frozen=True)
class FrameRef:
    """A frame to map: its radar, stamp [s] and a loader for its samples."""

    stamp: float
    radar: str
    index: int
    load: Callable[[], np.ndarray]


@dataclass
class RunInput:
    setups: list[RadarSetup]
    track: PoseTrack
    frames: Callable[[], Iterator[FrameRef]]
    params: RunParams
    problems: list[str]


def open_input(path: str | Path, params_path: str | Path | None = None, radars: list[str] | None = None) -> RunInput:
    """A simulate folder (``params.yaml`` and capture folders inside) or a rosbag2 folder/file."""
    path = Path(path)
    if (path / "params.yaml").exists() and params_path is None and not _is_bag(path):
        return _open_sim_folder(path, radars)
    if _is_bag(path):
        params_path = params_path or _sibling_params(path)
        return _open_bag(path, load_params(params_path), radars)
    raise ConfigError(f"{path}: neither a folder from 'rpm-ros simulate' (params.yaml, radar captures) nor a "
                      "rosbag2 (metadata.yaml, *.mcap or *.db3)")


def _is_bag(path: Path) -> bool:
    return (path / "metadata.yaml").exists() or path.suffix in (".mcap", ".db3")


def _sibling_params(bag: Path) -> Path:
    for candidate in (bag / "params.yaml", bag.parent / "params.yaml"):
        if candidate.exists():
            return candidate
    raise ConfigError(f"{bag}: no params.yaml beside the bag; pass --params FILE (radar extrinsics)")


def _chosen(params: RunParams, radars: list[str] | None) -> list:
    return [params.radar(n) for n in radars] if radars else list(params.radars)


def _open_sim_folder(folder: Path, radars: list[str] | None) -> RunInput:
    params = load_params(folder / "params.yaml")
    setups, captures, problems = [], {}, []
    for rp in _chosen(params, radars):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cap = Capture(rp.capture or folder / rp.name)
        problems += cap.problems
        calib = load_calibration(rp.calibration) if rp.calibration else None
        setups.append(RadarSetup(rp.name, cap.profile, rp.body_T_radar, cap.chips, calib))
        captures[rp.name] = cap
    odometry = folder / "odometry.csv"
    track = read_poses_csv(odometry) if odometry.exists() else _odometry_from_bag(folder / "run", params.odometry_topic)

    def frames() -> Iterator[FrameRef]:
        streams = [[FrameRef(float(c.timestamps[i]), name, i, (lambda c=c, i=i: c.frame(i))) for i in range(len(c))]
                   for name, c in captures.items()]
        yield from heapq.merge(*streams, key=lambda f: (f.stamp, f.radar))

    return RunInput(setups, track, frames, params, problems)


def _odometry_from_bag(bag: Path, topic: str) -> PoseTrack:
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            raise BagError(f"{bag}: no odometry topic {topic} (topics: {sorted({c.topic for c in reader.connections})})")
        rows = []
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            rows.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, p.x, p.y, p.z, q.x, q.y, q.z, q.w))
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
            topic = f"/{rp.name}/{CONFIG_TOPIC}"
            conns = [c for c in reader.connections if c.topic == topic]
            if not conns:
                raise BagError(f"{bag}: no chirp configuration topic {topic} (topics: {sorted(topics)})")
            conn, _, raw = next(iter(reader.messages(connections=conns)))
            profile, chips = parse_chirp_config(reader.deserialize(raw, conn.msgtype).data, f"{bag}:{topic}")
            calib = load_calibration(rp.calibration) if rp.calibration else None
            setups.append(RadarSetup(rp.name, profile, rp.body_T_radar, chips, calib))
    track = _odometry_from_bag(bag, params.odometry_topic)
    by_name = {s.name: s for s in setups}

    def frames() -> Iterator[FrameRef]:
        with AnyReader([bag]) as reader:
            conns = [c for c in reader.connections if c.topic in {f"/{n}/{ADC_TOPIC}" for n in by_name}]
            counters = {n: 0 for n in by_name}
            for conn, _, raw in reader.messages(connections=conns):
                name = conn.topic.split("/")[1]
                msg = reader.deserialize(raw, conn.msgtype)
                setup = by_name[name]
                stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
                where = f"{bag}:{conn.topic} frame {counters[name]}"
                counters[name] += 1

                def load(msg=msg, setup=setup, where=where):
                    return frame_from_image(msg.height, msg.width, msg.encoding, msg.step, msg.data, setup.profile,
                                            setup.n_rx, where)
                yield FrameRef(stamp, name, counters[name] - 1, load)

    return RunInput(setups, track, frames, params, problems)
