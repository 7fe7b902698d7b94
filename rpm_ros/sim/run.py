"""
``simulate()``: a scene becomes a run folder, as a robot would have recorded it.

Output (``DIR``):
- ``<radar>/``: an MMWCAS capture per radar (+ ``calib.mat`` with channel mismatch on),
- ``run/``: rosbag2 (MCAP) with ``/Odometry`` and the raw radar topics,
- ``params.yaml``: radar extrinsics etc., a ROS 2 parameter file the nodes and the mapper read,
- ``gt/``: LiDAR ground truth (``map.yaml`` + ``map.pgm``, ``map.npz``, ``trajectory.csv``),
- ``scene.png``: ground truth with walls and the trajectory,
- ``simulated.json``: the scene's name, seed and fingerprint, the duration and chirp loops
  (written last).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import hashlib
import heapq
import json
from pathlib import Path

import numpy as np
from rpm_ros.errors import ConfigError, SceneError
from rpm_ros.io import figures, map_files
from rpm_ros.io.bag import RunBagWriter
from rpm_ros.io.radar_frames import chirp_config_json
from rpm_ros.poses.chirp_poses import mid_frame_pose
from rpm_ros.poses.se3 import apply, invert, matrix_to_quaternion, rot_z, rpy_to_matrix, transform
from rpm_ros.radar.antenna import rx_positions, tx_id_of_slot, tx_positions
from rpm_ros.radar.calibration import calibration_for_errors, write_calibration
from rpm_ros.radar.capture_writer import CaptureWriter
from rpm_ros.radar.profile import ChirpProfile
from rpm_ros.sim import effects as fx
from rpm_ros.sim.ceiling import ceiling_scatterers
from rpm_ros.sim.fmcw import synthesize
from rpm_ros.sim.ground_truth import build_ground_truth
from rpm_ros.sim.returns import radar_returns
from rpm_ros.sim.scene import Ceiling, RadarMount, Scene
from rpm_ros.sim.surfaces import first_hit, scene_segments, Segments, surface_scatterers
from rpm_ros.sim.trajectory import body_poses, Path2D
from rpm_ros.topics import DEFAULT_ODOMETRY_TOPIC
import yaml


RADAR_START_DELAY = 0.05  # first radar frame after the first odometry sample [s]
# what a run folder holds besides one folder per radar (the module docstring describes each)
PARAMS_FILE, ODOMETRY_FILE, GT_FOLDER, BAG_FOLDER = 'params.yaml', 'odometry.csv', 'gt', 'run'
# what was simulated: scene name, seed, fingerprint, duration, loops
RECORD_FILE = 'simulated.json'
BOARD_T0_US = 3_600_000_000  # board clock at the first frame: an hour of uptime [us]


@dataclass(frozen=True)
class Plan:
    """What to simulate: profile, path, time span, radars."""

    profile: ChirpProfile
    path: Path2D
    t0: float
    t_end: float
    speed: float
    radars: tuple[RadarMount, ...]

    def arc_length(self, t: np.ndarray) -> np.ndarray:
        """Distance along the path at times ``t`` [s] (the body rests before and after) [m]."""
        return np.clip((np.asarray(t) - self.t0) * self.speed, 0.0, self.path.length)


def radar_extrinsic(mount: RadarMount) -> np.ndarray:
    """body_T_radar (4, 4) from the scene's xyz [m] and rpy [deg]."""
    return transform(rpy_to_matrix(*np.radians(mount.rpy_deg)), mount.xyz)


def load_profile(scene: Scene, loops: int | None) -> ChirpProfile:
    """Return the scene's chirp profile (default or its *.mmwave.json), with ``loops`` if given."""
    try:
        profile = (
            ChirpProfile()
            if scene.radar_config == 'default'
            else ChirpProfile.from_mmwave_json(scene.radar_config)
        )
        return profile.with_loops(loops) if loops else profile
    except ConfigError as exc:
        raise SceneError(f'{scene.source}: radar_config: {exc}') from None


def plan(
    scene: Scene,
    duration: float | None = None,
    loops: int | None = None,
    radars: list[str] | None = None,
) -> Plan:
    """Resolve options against the scene; raises :class:`SceneError` naming a bad option."""
    path = Path2D(
        scene.trajectory.waypoints, scene.trajectory.turn_radius, f'{scene.source}: trajectory'
    )
    full = path.length / scene.trajectory.speed
    if duration is not None and duration <= 0:
        raise SceneError(f'--duration must be > 0 s, found {duration}')
    span = min(full, duration) if duration else full
    chosen = tuple(scene.radar(n) for n in radars) if radars else scene.radars
    t0 = scene.trajectory.start_time
    return Plan(load_profile(scene, loops), path, t0, t0 + span, scene.trajectory.speed, chosen)


def check_path_clear(path: Path2D, segments: Segments, source: str) -> None:
    """Raise :class:`SceneError` if the trajectory crosses a surface."""
    s = np.linspace(0.0, path.length, max(2, int(path.length / 0.02)))
    xy, _ = path.at(s)
    t = first_hit(xy[:-1], xy[1:], segments)
    crossing = np.flatnonzero(t <= 1.0)
    if crossing.size:
        i = int(crossing[0])
        hit = xy[i] + t[i] * (xy[i + 1] - xy[i])
        which = _crossed_segment(xy[i], xy[i + 1], segments)
        raise SceneError(
            f'{source}: trajectory passes through {segments.label[which]} at '
            f'({hit[0]:.2f}, {hit[1]:.2f}) m'
        )


def _crossed_segment(p: np.ndarray, q: np.ndarray, segments: Segments) -> int:
    for k in range(len(segments)):
        single = Segments(
            segments.a[k: k + 1],
            segments.b[k: k + 1],
            segments.normal[k: k + 1],
            segments.two_sided[k: k + 1],
            segments.material[k: k + 1],
            segments.is_wall[k: k + 1],
        )
        if first_hit(p[None], q[None], single)[0] <= 1.0:
            return k
    return 0


def simulate(
    scene: Scene,
    out: str | Path,
    duration: float | None = None,
    loops: int | None = None,
    radars: list[str] | None = None,
    write_bag: bool = True,
    progress=None,
    synthesis: str = 'auto',
) -> Path:
    """
    Write the run folder for ``scene`` into ``out``; returns ``out``.

    Refuses (before any work) a folder that already holds a run: its files
    would be overwritten piecemeal, and a radar or bag left from the older
    run would read as part of the new one. ``synthesis``: the FMCW synthesis
    backend (:func:`rpm_ros.sim.fmcw.synthesize`: auto, native or torch).
    """
    out = Path(out)
    p = plan(scene, duration, loops, radars)
    left = [
        name
        for name in (
            PARAMS_FILE,
            ODOMETRY_FILE,
            GT_FOLDER,
            BAG_FOLDER,
            RECORD_FILE,
            *(m.name for m in scene.radars),
        )
        if (out / name).exists()
    ]
    if left:
        raise ConfigError(
            f'{out} already holds a run ({", ".join(left)}): simulate into a new folder, '
            'or remove that one first'
        )
    segments = scene_segments(scene)
    check_path_clear(p.path, segments, scene.source)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng([scene.seed, 1])
    path_xy, _ = p.path.at(np.linspace(0, p.path.length, max(2, int(p.path.length / 0.05))))
    scatterers = surface_scatterers(segments, rng, legacy=not scene.effects.fresnel).concat(
        fx.clutter_scatterers(segments, path_xy, scene.effects, rng)
    )
    above = None
    if scene.ceiling is not None and scene.effects.ceiling:
        above = ceiling_scatterers(
            scene.ceiling, segments, path_xy, scene.effects.floor_height,
            np.random.default_rng([scene.seed, 7]),
        )
    odom = _odometry(scene, p)
    _write_odometry_csv(out / ODOMETRY_FILE, odom)
    _write_trajectory(out / GT_FOLDER, p, scene)
    bag = RunBagWriter(out / BAG_FOLDER) if write_bag else None
    try:
        _record(scene, p, segments, (scatterers, above), odom, out, bag, progress, synthesis)
    finally:
        if bag is not None:
            bag.close()
    _write_params(out, scene, p)
    if write_bag:  # the bag carries its own: rpm-ros run --params BAG/params.yaml
        _write_params(out / BAG_FOLDER, scene, p, '../')
    _write_ground_truth(out / GT_FOLDER, scene, p, segments, odom)
    (out / RECORD_FILE).write_text(json.dumps(run_record(scene, duration, p), indent=1) + '\n')
    return out


def scene_fingerprint(scene: Scene) -> str:
    """
    SHA-256 of everything the scene describes (not the file it came from).

    Equal scenes, equal runs.
    """
    return hashlib.sha256(repr(replace(scene, source='')).encode()).hexdigest()


def run_record(scene: Scene, duration: float | None, p: Plan) -> dict:
    """
    Return what a run folder was simulated from (``simulated.json``).

    So that reusing it can be checked.
    """
    return {
        'scene': scene.name,
        'seed': scene.seed,
        'scene_fingerprint': scene_fingerprint(scene),
        'duration': duration,
        'loops': p.profile.num_loops,
        'radars': [m.name for m in p.radars],
    }


def read_run_record(folder: Path) -> dict | None:
    """Return the ``simulated.json`` of a run folder (:func:`run_record`), or None without one."""
    path = Path(folder) / RECORD_FILE
    return json.loads(path.read_text()) if path.is_file() else None


def _odometry(scene: Scene, p: Plan) -> list[tuple[float, np.ndarray]]:
    """
    Return FAST-LIO-style odometry, with the scene's drift and jitter if any.

    ``(stamp, camera_init_T_body)`` at the scan ends.
    """
    rate = scene.odometry.rate
    n = int(np.ceil((p.t_end - p.t0) * rate)) + 2
    stamps = p.t0 + np.arange(n) / rate
    s = p.arc_length(stamps)
    world = body_poses(p.path, s)
    rel = invert(world[0])[None] @ world
    drift_yaw = np.radians(scene.odometry.drift_yaw_deg_per_m) * s
    direction = np.random.default_rng([scene.seed, 2]).normal(size=2)
    direction /= np.linalg.norm(direction)
    err = transform(
        rot_z(drift_yaw),
        np.c_[scene.odometry.drift_xy_per_m * s[:, None] * direction, np.zeros(n)],
    )
    poses = err @ rel
    odo = scene.odometry
    if odo.jitter_xy > 0 or odo.jitter_yaw_deg > 0:  # white, in the body frame
        rng = np.random.default_rng([scene.seed, 6])
        dyaw = np.radians(odo.jitter_yaw_deg) * rng.standard_normal(n)
        dxy = odo.jitter_xy * rng.standard_normal((n, 2))
        poses = poses @ transform(rot_z(dyaw), np.c_[dxy, np.zeros(n)])
    return list(zip(stamps.tolist(), poses))


def _record(
    scene, p: Plan, segments, scatterers, odom, out: Path, bag, progress, synthesis='auto'
) -> None:
    profile = p.profile
    period = profile.frame_period
    n_frames = (
        int(np.floor((p.t_end - p.t0 - RADAR_START_DELAY - profile.frame_active_time) / period))
        + 1
    )
    n_frames = max(n_frames, 0)
    events = [(t, 0, i, None) for i, (t, _) in enumerate(odom)]
    writers, states = {}, {}
    for k, mount in enumerate(p.radars):
        stamp_rng = np.random.default_rng([scene.seed, 3, k])
        true_starts = p.t0 + RADAR_START_DELAY + np.arange(n_frames) * period
        stamps = true_starts + fx.frame_stamp_errors(n_frames, scene.effects, stamp_rng)
        states[mount.name] = (
            k,
            mount,
            true_starts,
            stamps,
            _mismatch(scene, k, out / mount.name, profile),
        )
        writers[mount.name] = CaptureWriter(
            out / mount.name,
            profile,
            n_chips=4,
            start_time=float(stamps[0]) if n_frames else p.t0,
            board_t0_us=BOARD_T0_US,
        )
        if bag is not None:
            bag.chirp_config(mount.name, p.t0, chirp_config_json(profile, (0, 1, 2, 3)))
        events += [(float(stamps[i]), 1, i, mount.name) for i in range(n_frames)]
    heapq.heapify(events)
    total, done = n_frames * len(p.radars), 0
    try:
        while events:
            t, kind, i, name = heapq.heappop(events)
            if kind == 0:
                if bag is not None:
                    T = odom[i][1]
                    bag.odometry(t, T[:3, 3], matrix_to_quaternion(T[:3, :3]))
                continue
            k, mount, true_starts, stamps, mismatch = states[name]
            frame = _frame(
                scene, p, mount, k, i, float(true_starts[i]), segments, scatterers, mismatch,
                synthesis,
            )
            board_us = BOARD_T0_US + int(round((stamps[i] - stamps[0]) * 1e6))
            iq = writers[name].write(frame, board_time_us=board_us)
            if bag is not None:
                bag.radar_frame(name, float(stamps[i]), iq)
            done += 1
            if progress:
                progress(done, total)
    finally:
        for w in writers.values():
            w.close()


def _mismatch(scene: Scene, k: int, folder: Path, profile: ChirpProfile):
    """
    Return radar ``k``'s channel errors (complex gain, delay) by TX slot and raw RX, or None.

    The mismatch ``calib.mat`` removes (written here) and what calibration leaves of it.
    """
    residue = fx.calibration_residue(
        scene.effects, profile.centre_sample_freq, np.random.default_rng([scene.seed, 8, k])
    )
    slots = profile.n_tx_slots
    if residue is not None:
        residue = residue[:slots]
    if not scene.effects.channel_mismatch:
        return None if residue is None else (residue, np.zeros(residue.shape))
    gain, phase, delay = fx.channel_mismatch(np.random.default_rng([scene.seed, 4, k]))
    folder.mkdir(parents=True, exist_ok=True)
    write_calibration(folder / 'calib.mat', calibration_for_errors(profile, gain, phase, delay))
    rows = [tx_id_of_slot(s) for s in range(slots)]
    error = (gain * np.exp(1j * phase))[rows]
    return (error if residue is None else error * residue), delay[rows]


def _frame(
    scene, p: Plan, mount, k: int, i: int, t_start: float, segments, scatterers, mismatch,
    synthesis: str = 'auto',
) -> np.ndarray:
    """
    One frame of raw ADC for radar ``mount`` starting at true time ``t_start``.

    ``scatterers``: the scene's (surfaces and clutter, what is above the scan plane or None).
    """
    surface, above = scatterers
    profile = p.profile
    chirp_t = t_start + profile.chirp_start_times()  # (L, S)
    radar_T = body_poses(p.path, p.arc_length(chirp_t)) @ radar_extrinsic(mount)
    tx = apply(radar_T, tx_positions()[: profile.n_tx_slots])  # (L, S, 3)
    rx = apply(radar_T[:, :, None], rx_positions())  # (L, S, 16, 3)
    mid = mid_frame_pose(radar_T)
    ret = radar_returns(
        mid[:3, 3],
        mid[:2, 0] / np.linalg.norm(mid[:2, 0]),
        surface,
        segments,
        scene.effects,
        profile.max_range,
        profile.centre_sample_freq,
        above,
        (scene.ceiling or Ceiling()).height,
    )
    a, b, amplitude = ret.a, ret.b, ret.amplitude
    if not scene.effects.faint_paths and scene.effects.noise_std > 0:
        samples = rx.size // 3 * profile.num_samples  # chirp-channels x ADC samples
        loud = np.abs(amplitude) >= faint_amplitude(scene.effects.noise_std, samples)
        a, b, amplitude = a[loud], b[loud], amplitude[loud]
    gain, delay = mismatch if mismatch is not None else (None, None)
    frame = synthesize(profile, tx, rx, a, b, amplitude, gain, delay, backend=synthesis)
    return fx.add_noise(frame, scene.effects, np.random.default_rng([scene.seed, 5, k, i]))


FAINT_DB = -30.0  # a path this far below the noise after a whole frame's coherent gain


def faint_amplitude(noise_std: float, samples: int) -> float:
    """
    Return the path amplitude [ADC counts] below which a frame need not synthesise it.

    A path of amplitude ``A`` summed coherently over all ``samples`` of a frame (every chirp,
    channel and ADC sample) stands ``A sqrt(samples) / (sqrt(2) noise_std)`` above the summed
    complex noise of ``noise_std`` per I and Q; below ``FAINT_DB`` the back-projection of tens
    of frames still leaves it under the noise, and under the sidelobes of every wall.
    """
    return 10 ** (FAINT_DB / 20) * np.sqrt(2.0) * noise_std / np.sqrt(samples)


def _write_odometry_csv(path: Path, odom) -> None:
    """Write the odometry the robot published (what the mapper uses) to ``path`` as CSV."""
    from rpm_ros.io.trajectory_csv import write_poses_csv

    stamps = np.array([t for t, _ in odom])
    poses = np.array([T for _, T in odom])
    write_poses_csv(path, stamps, poses)


def _write_trajectory(folder: Path, p: Plan, scene: Scene) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    from rpm_ros.io.trajectory_csv import write_poses_csv

    t = np.arange(p.t0, p.t_end + 1e-9, 0.01)
    world = body_poses(p.path, p.arc_length(t))
    write_poses_csv(folder / 'trajectory.csv', t, invert(world[0])[None] @ world)


def _write_params(out: Path, scene: Scene, p: Plan, up: str = '') -> None:
    """Write ``out/params.yaml``; ``up``: the way from ``out`` to the captures' folder."""
    params = {
        'radars': [m.name for m in p.radars],
        'odometry_topic': DEFAULT_ODOMETRY_TOPIC,
        'export': {'frame_id': 'camera_init'},
    }
    for m in p.radars:
        T = radar_extrinsic(m)
        calib = out / up / m.name / 'calib.mat'
        params[m.name] = {
            'extrinsic_T': [float(v) for v in T[:3, 3]],
            'extrinsic_R': [float(v) for v in T[:3, :3].reshape(-1)],
            'frame_id': m.name,
            'capture': f'{up}{m.name}',
            'calibration': f'{up}{m.name}/calib.mat' if calib.exists() else '',
        }
    doc = {'/**': {'ros__parameters': params}}
    (out / PARAMS_FILE).write_text(
        '# Written by rpm-ros simulate: a ROS 2 parameter file for the rpm_ros nodes\n'
        '# and the offline mapper. Paths are relative to this file.\n'
        + yaml.safe_dump(doc, sort_keys=False)
    )


def _write_ground_truth(folder: Path, scene: Scene, p: Plan, segments: Segments, odom) -> None:
    """
    Write the LiDAR ground truth (:func:`~rpm_ros.sim.ground_truth.build_ground_truth`).

    Its scans, made from the true path, placed at the odometry's poses ``odom`` (``(stamp,
    camera_init_T_body)`` pairs, as :func:`_odometry`) at each scan's time.
    """
    from rpm_ros.poses.interpolation import PoseTrack

    t = np.arange(p.t0, p.t_end + 1e-9, 1.0 / scene.lidar.rate)
    world = body_poses(p.path, p.arc_length(t))
    placed = PoseTrack.from_matrices([s for s, _ in odom], [T for _, T in odom]).at(
        t, interpolation='linear'
    )
    grid = build_ground_truth(
        world, segments, scene.lidar.beams, scene.lidar.range, odometry_poses=placed
    )
    map_files.write_map_server(grid, folder / 'map.yaml')
    map_files.write_npz(grid, folder / 'map.npz', hit=0.7, miss=0.4, clamp=np.array([0.12, 0.97]))
    to_odom = invert(world[0])
    walls = [
        apply(to_odom, np.c_[np.stack([segments.a[k], segments.b[k]]), np.zeros(2)])[:, :2]
        for k in range(len(segments))
    ]
    traj = apply(to_odom, world[:, :3, 3])[:, :2]
    figures.scene_figure(
        folder.parent / 'scene.png', grid, walls, traj, f'Scene {scene.name}: LiDAR ground truth'
    )
