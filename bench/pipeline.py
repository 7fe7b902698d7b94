"""
Real-time factor, peak memory and where the time goes: the whole mapper, offline and in the graph.

Simulates a run of a shipped scene (default: 4 s of the corridor at the paper's 64 loops, both
radars), then maps it with one radar and with two, each in a fresh child process: the offline
mapper (`rpm_ros.offline.map_run`) and, where rclpy is installed, the four nodes fed by `rpm-ros
play` at the recorded rate with a queue deep enough that no frame is dropped: in one process
(`rpm-ros run`, raw frames handed over in process) and one process per node as the launch file
starts them (raw frames, 12.6 MB at 64 loops, cross DDS).

The real-time factor is processing time / recorded time (below 1 keeps up), in the steady state
after the first two frames (torch.compile's one-off compilation, first allocations). Offline:
from the end of the second frame to the end of the last (the pictures written afterwards are not
counted). In the graph: the slower of the two nodes' busy time per frame, as the SAR node
(``stage_busy_s``: the wall time in which any of its projectors worked) and the occupancy node
(``stage_update_s``) publish it on /diagnostics; both share the cores with the rest of the
graph. Peak resident memory is that of what mapped
(the sum over the processes).

Prints a line per run, each run's ratio against the offline one-radar run of the first backend
(the reference, in this same invocation), a table of each stage's milliseconds per call (capture
read, messages, pose interpolation, range FFT, slow-time DFT, kernel, occupancy update; the
stage times the mapper and the nodes keep), and the real-time setting's map against the first
backend's (exact back-projection with 2x padding: F-score and Chamfer distance against the
ground truth, offline, two radars). Each ``--backends`` value (sar.backend: exact, grouped, ...)
runs every kind; a value may add other ``sar`` settings after ``+``
(``grouped+upsample=1``); ``realtime`` is the real-time setting
(``rpm_ros.config.REAL_TIME_SAR``). Last line: key=value figures, ending ``graph_two_radar_rtf=...
graph_two_radar_cpu_cores=... graph_latency_p95_s=... offline_two_radar_rtf=... map_delta_f=...
map_delta_cd_m=...``; ``graph_two_radar_cpu_cores`` is the graph processes' user + system CPU
time per recorded second after the warm-up (the player's not counted),
``graph_two_radar_executor_cores`` that of the thread spinning the nodes' executor (each
process's main thread); ``graph_latency_p95_s``
the 95th percentile, over the run, of the time from a frame's stamp to the first ``/map`` that
holds its update (the occupancy node's ``map_latency_p95_s``, sim time);
``offline_two_radar_system_ms`` and ``_faults`` the offline mapper's system time and minor page
faults per frame (``--glibc-defaults``: without :mod:`rpm_ros.native.allocator`).

    .venv/bin/python bench/pipeline.py [--duration 4] [--loops 64]
        [--backends exact,realtime] [--realtime realtime]
        [--kinds offline,graph,processes] [--out DIR] [--no-graph] [--glibc-defaults]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
from pathlib import Path
import resource
import shutil
import sys
import tempfile
import time

from graph_timing import graph, WARM  # the bench folder's own module


REPO = Path(__file__).resolve().parents[1]


def sar_settings(spec: str) -> dict:
    """
    Return the sar settings a ``--backends`` item names: ``grouped+upsample=1`` -> {...}.

    ``{"backend": "grouped", "upsample": 1}``, typed and checked as ``rpm-ros map --set`` checks
    them (:func:`rpm_ros.config.with_overrides`); ``realtime`` stands for the real-time setting
    (``rpm_ros.config.REAL_TIME_SAR``).
    """
    from dataclasses import replace

    from rpm_ros.config import MapperConfig, REAL_TIME_SAR, with_overrides
    from rpm_ros.errors import ConfigError

    backend, *extra = spec.split('+')
    settings = dict(REAL_TIME_SAR) if backend == 'realtime' else {'backend': backend}
    try:
        base = MapperConfig()
        base = replace(base, sar=replace(base.sar, **settings))
        tuned = with_overrides(base, [f'sar.{item}' for item in extra], f'--backends {spec}')
    except (ConfigError, TypeError) as exc:
        raise SystemExit(f'--backends {spec!r}: {exc}') from None
    return {**settings, **{k: getattr(tuned.sar, k) for k in (i.partition('=')[0] for i in extra)}}


def _offline_child(
    sim: str, out: str, radars: list[str], backend: str, keep_memory: bool, queue
) -> None:
    from dataclasses import replace

    from rpm_ros.io.run_input import open_input
    from rpm_ros.native.allocator import keep_freed_memory
    from rpm_ros.offline import map_run

    if keep_memory:
        keep_freed_memory()  # as `rpm-ros map` does
    start = time.monotonic()
    marks, use = {}, {}

    def progress(done: int, total: int) -> None:
        marks.setdefault(done, time.monotonic())
        use.setdefault(done, resource.getrusage(resource.RUSAGE_SELF))

    config = open_input(sim, None, radars).params.config
    config = replace(config, sar=replace(config.sar, **sar_settings(backend)))
    stats = map_run(sim, out, config=config, radars=radars, progress=progress)
    end = time.monotonic()
    frames = sum(stats['frames_used'].values())
    a, b = use[WARM], use[frames]
    queue.put(
        {
            'seconds': end - start,
            'frames': frames,
            # from the end of frame WARM to the end of the last: the frames, not the pictures
            'steady_per_frame': (marks[frames] - marks[WARM]) / (frames - WARM),
            'cpu_per_frame': (b.ru_utime + b.ru_stime - a.ru_utime - a.ru_stime) / (frames - WARM),
            'system_per_frame': (b.ru_stime - a.ru_stime) / (frames - WARM),
            'faults_per_frame': (b.ru_minflt - a.ru_minflt) / (frames - WARM),
            'peak_rss_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            'stages': {
                k: (v, stats['stage_calls'][k]) for k, v in stats['stage_seconds'].items()
            },
        }
    )


def offline(
    sim: Path, out: Path, radars: list[str], backend: str, keep_memory: bool = True
) -> dict:
    """
    Run the offline mapper on ``radars`` in a fresh process; return its figures.

    Seconds, frames, peak RSS [MB], CPU and system time [s] and minor page faults per frame
    after the warm-up. ``keep_memory``: the C allocator keeps freed memory, as in ``rpm-ros``
    (:func:`rpm_ros.native.allocator.keep_freed_memory`); False: glibc's defaults.
    """
    ctx = multiprocessing.get_context('spawn')
    queue = ctx.Queue()
    proc = ctx.Process(
        target=_offline_child, args=(str(sim), str(out), radars, backend, keep_memory, queue)
    )
    proc.start()
    result = queue.get()
    proc.join()
    return result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument(
        '--scene', default=str(REPO / 'rpm_ros' / 'data' / 'scenes' / 'simple' / 'corridor.yaml')
    )
    ap.add_argument('--duration', type=float, default=4.0, help='recorded seconds to simulate')
    ap.add_argument('--loops', type=int, default=64, help='chirp loops per frame (paper: 64)')
    ap.add_argument('--out', help='work folder (default: a temporary one, removed afterwards)')
    ap.add_argument(
        '--kinds',
        default='offline,graph,processes',
        help='what maps: offline (the mapper), graph (the four nodes in one process, rpm-ros '
        'run), processes (one process per node as the launch file starts them: raw frames over '
        'DDS)',
    )
    ap.add_argument(
        '--no-graph', action='store_true', help='only the offline mapper (--kinds offline)'
    )
    ap.add_argument(
        '--backends',
        default='exact,realtime',
        help='sar.backend values to run, with sar settings after +; realtime: the real-time '
        'setting (the first is the reference)',
    )
    ap.add_argument(
        '--realtime',
        default='realtime',
        help='the --backends value whose two-radar figures end the last line (the real-time '
        'setting); its map is compared with that of the first backend (exact, 2x padding)',
    )
    ap.add_argument(
        '--glibc-defaults',
        action='store_true',
        help="offline: glibc's allocator defaults, which return a frame's freed memory to the "
        'kernel (rpm-ros keeps it for the next frame)',
    )
    args = ap.parse_args()

    from rpm_ros.sim.run import simulate
    from rpm_ros.sim.scene import load_scene

    work = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix='rpm_bench_'))
    sim = work / 'sim'
    if not (sim / 'params.yaml').is_file():
        print(
            f'simulating {args.duration:g} s of {Path(args.scene).stem} at {args.loops} loops '
            f'into {sim} ...',
            file=sys.stderr,
            flush=True,
        )
        simulate(load_scene(args.scene), sim, duration=args.duration, loops=args.loops)
    scene = load_scene(args.scene)
    names = [r.name for r in scene.radars]
    kinds = ['offline'] if args.no_graph else args.kinds.split(',')
    if set(kinds) - {'offline', 'graph', 'processes'}:
        raise SystemExit(
            f'--kinds: expected offline, graph and/or processes, found {args.kinds!r}'
        )
    rows = []
    for backend in args.backends.split(','):
        sar_settings(backend)  # a bad value fails before any run
        for radars in ([names[0]], names[:2]):
            for kind in kinds:
                folder = work / f'{backend}_{kind}_{len(radars)}'
                shutil.rmtree(folder, ignore_errors=True)
                if kind == 'offline':
                    res = offline(sim, folder, radars, backend, not args.glibc_defaults)
                else:
                    res = graph(
                        sim, folder, radars, sar_settings(backend),
                        processes=kind == 'processes',
                    )
                if res is None:
                    print('graph: rclpy is not installed; skipped', file=sys.stderr)
                    continue
                recorded = res['frames'] / len(radars) * scene_frame_period(sim, radars[0])
                res.update(
                    kind=kind,
                    backend=backend,
                    radars=len(radars),
                    recorded_s=recorded,
                    rtf=res['steady_per_frame'] * res['frames'] / recorded,
                )
                if 'cpu_s' in res:  # cores of CPU time per recorded second, steady state
                    span = res['cpu_frames'] / len(radars) * scene_frame_period(sim, radars[0])
                    res['cpu_cores'] = res['cpu_s'] / span if span > 0 else float('nan')
                    res['executor_cores'] = (
                        res['executor_cpu_s'] / span if span > 0 else float('nan')
                    )
                res['folder'] = folder
                rows.append(res)
                print(
                    f'{backend:8s} {kind:9s} {len(radars)} radar(s): {res["frames"]} frames in '
                    f'{res["seconds"]:.1f} s '
                    f'({res["steady_per_frame"]:.3f} s/frame after the first {WARM}) for '
                    f'{recorded:.1f} s recorded: '
                    f'real-time factor {res["rtf"]:.2f}, peak RSS {res["peak_rss_mb"]:.0f} MB'
                    + (
                        f', {res["cpu_cores"]:.2f} cores ({res["executor_cores"]:.2f} in the '
                        'executor thread)' if 'cpu_cores' in res else ''
                    )
                    + (
                        f', CPU {1e3 * res["cpu_per_frame"]:.1f} ms/frame (system '
                        f'{1e3 * res["system_per_frame"]:.1f}), '
                        f'{res["faults_per_frame"]:.0f} page faults/frame'
                        if 'cpu_per_frame' in res else ''
                    )
                    + (f', {res["dropped"]} frames dropped' if res.get('dropped') else ''),
                    flush=True,
                )
    ref = rows[0]
    for r in rows:
        print(
            f"  {r['backend']} {r['kind']} x{r['radars']}: {r['rtf'] / ref['rtf']:.2f}x the "
            "reference's real-time factor, "
            f'{r["peak_rss_mb"] / ref["peak_rss_mb"]:.2f}x its memory'
        )
    print_stages(rows)
    delta_f, delta_cd = map_delta(sim, rows, args.backends.split(',')[0], args.realtime)
    if not args.out:
        shutil.rmtree(work, ignore_errors=True)

    def name(r):
        return r['backend'].replace('+', '_').replace('=', '')  # key=value safe

    figures = ' '.join(
        f'{name(r)}_{r["kind"]}{r["radars"]}_dropped={r.get("dropped", 0)} '
        f'{name(r)}_{r["kind"]}{r["radars"]}_rtf={r["rtf"]:.3f} '
        f'{name(r)}_{r["kind"]}{r["radars"]}_peak_mb={r["peak_rss_mb"]:.0f}'
        for r in rows
    )
    graph2 = find_row(rows, args.realtime, 'graph', 2) or {}
    offline2 = find_row(rows, args.realtime, 'offline', 2) or {}
    print(
        f'loops={args.loops} cpus={os.cpu_count()} {figures} '
        f'graph_two_radar_peak_mb={graph2.get("peak_rss_mb", float("nan")):.0f} '
        f'graph_two_radar_rtf={graph2.get("rtf", float("nan")):.3f} '
        f'graph_two_radar_cpu_cores={graph2.get("cpu_cores", float("nan")):.3f} '
        f'graph_two_radar_executor_cores={graph2.get("executor_cores", float("nan")):.3f} '
        f'graph_latency_p95_s={graph2.get("map_latency_p95_s", float("nan")):.3f} '
        f'offline_two_radar_rtf={offline2.get("rtf", float("nan")):.3f} '
        f'offline_two_radar_system_ms={1e3 * offline2.get("system_per_frame", float("nan")):.2f} '
        f'offline_two_radar_faults={offline2.get("faults_per_frame", float("nan")):.0f} '
        f'map_delta_f={delta_f:.4f} map_delta_cd_m={delta_cd:.4f}'
    )
    return 0


def find_row(rows: list[dict], backend: str, kind: str, radars: int) -> dict | None:
    """Return the run of ``backend`` and ``kind`` with ``radars`` radars, or None."""
    return next(
        (r for r in rows if (r['backend'], r['kind'], r['radars']) == (backend, kind, radars)),
        None,
    )


STAGE_ORDER = (
    'capture_read',
    'frame_message',
    'frame_read',
    'pose_interpolation',
    'poses_message',
    'poses_read',
    'calibration',
    'range_fft',
    'antenna_positions',
    'cells_in_view',
    'group_dft',
    'kernel',
    'sar_map_add',
    'sar_update_message',
    'sar_update_read',
    'occupancy',
    'map_message',
    'frame',
    'busy',
    'update',
)


def print_stages(rows: list[dict]) -> None:
    """Print each stage's milliseconds per call, one column per run (where the time goes)."""
    rows = [r for r in rows if r.get('stages')]
    if not rows:
        return
    names = [n for n in STAGE_ORDER if any(n in r['stages'] for r in rows)]
    names += sorted({n for r in rows for n in r['stages']} - set(names))
    heads = [f'{r["backend"]} {r["kind"]} x{r["radars"]}' for r in rows]
    print('ms per call (calls per frame and radar: 1, map_message: per publication)')
    print(f'{"stage":20s}' + ''.join(f'{h:>32s}' for h in heads))
    for n in names:
        cells = []
        for r in rows:
            sec, calls = r['stages'].get(n, (0.0, 0))
            cells.append(f'{1e3 * sec / calls:8.2f} ms x{calls:<5d}' if calls else '-')
        print(f'{n:20s}' + ''.join(f'{c:>32s}' for c in cells))


def map_delta(sim: Path, rows: list[dict], reference: str, realtime: str) -> tuple[float, float]:
    """
    Return F-score and Chamfer distance [m] of the real-time setting's map less the reference's.

    Both offline with two radars, each against the run's ground truth; NaN without both maps.
    """
    from rpm_ros.evaluation.fidelity import fidelity
    from rpm_ros.io.map_files import read_map_server, read_npz

    def scores(backend: str) -> dict | None:
        r = find_row(rows, backend, 'offline', 2)
        if r is None:
            return None
        gt = read_map_server(sim / 'gt' / 'map.yaml')
        return fidelity(gt, read_npz(r['folder'] / 'map.npz'))

    ref, rt = scores(reference), scores(realtime)
    if ref is None or rt is None or reference == realtime:
        return float('nan'), float('nan')
    print(
        f'map of {realtime} against {reference} (offline, two radars, each against the ground '
        f'truth): F {rt["fscore"]:.3f} / {ref["fscore"]:.3f}, Chamfer distance '
        f'{rt["chamfer"]:.3f} / {ref["chamfer"]:.3f} m'
    )
    return rt['fscore'] - ref['fscore'], rt['chamfer'] - ref['chamfer']


def scene_frame_period(sim: Path, radar: str) -> float:
    """Frame period [s] of a simulated radar's capture."""
    from rpm_ros.radar.capture import Capture

    return Capture(sim / radar).profile.frame_period


if __name__ == '__main__':
    sys.exit(main())
