"""
Real-time factor and peak memory of the whole mapper.

offline, and through the ROS node graph.

Simulates a run of a shipped scene (default: 4 s of the corridor at the paper's 64 loops, both
radars), then maps it with one radar and with two, each in a fresh child process: the offline
mapper (`rpm_ros.offline.map_run`) and, where rclpy is installed, the four nodes fed by `rpm-ros
play` with a queue deep enough that no frame is dropped: in one process (`rpm-ros run`, raw frames
handed over in process) and one process per node as the launch file starts them (raw frames, 12.6
MB at 64 loops, cross DDS). Prints, per configuration, the seconds of processing, the real-time
factor (processing time / recorded time: below 1 keeps up) and the peak resident memory of what
mapped (the sum over the processes; the real-time factor is the steady state: the clock starts
after the first two frames, which carry torch.compile's one-off compilation); the ratio of each
against the offline one-radar run of the first backend (the reference, in this same invocation).
Each ``--backends`` value (sar.backend: exact, grouped, ...) runs every kind; a value may add other
``sar`` settings after ``+`` (``grouped+upsample=1``: the real-time setting). Last line: key=value
figures.

    .venv/bin/python bench/pipeline.py [--duration 4] [--loops 64]
        [--backends exact,grouped,grouped+upsample=1] [--kinds offline,graph,processes] [--out DIR]
        [--no-graph]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
from pathlib import Path
import resource
import shutil
import signal
import sys
import tempfile
import time


REPO = Path(__file__).resolve().parents[1]
WARM = 2  # frames before the steady-state clock starts (torch.compile, first allocations)


def sar_settings(spec: str) -> dict:
    """
    ``grouped+upsample=1`` -> {"backend": "grouped", "upsample": 1}.

    Typed like SarConfig's fields.
    """
    from dataclasses import fields

    from rpm_ros.config import SarConfig, typed_value

    backend, *extra = spec.split('+')
    defaults = {f.name: f.default for f in fields(SarConfig)}
    settings = {'backend': backend}
    for item in extra:
        key, _, value = item.partition('=')
        if key not in defaults or not value:
            raise SystemExit(
                f'--backends: {item!r} is not KEY=VALUE with KEY a sar setting '
                f'({", ".join(defaults)})'
            )
        settings[key] = typed_value(defaults[key], value, f'--backends {spec}: sar.{key}')
    return settings


def _offline_child(sim: str, out: str, radars: list[str], backend: str, queue) -> None:
    from dataclasses import replace

    from rpm_ros.io.run_input import open_input
    from rpm_ros.offline import map_run

    start = time.monotonic()
    marks = {}

    def progress(done: int, total: int) -> None:
        marks.setdefault(done, time.monotonic())

    config = open_input(sim, None, radars).params.config
    config = replace(config, sar=replace(config.sar, **sar_settings(backend)))
    stats = map_run(sim, out, config=config, radars=radars, progress=progress)
    end = time.monotonic()
    frames = sum(stats['frames_used'].values())
    queue.put(
        {
            'seconds': end - start,
            'frames': frames,
            'steady_per_frame': (end - marks[WARM]) / (frames - WARM),
            'peak_rss_mb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        }
    )


def offline(sim: Path, out: Path, radars: list[str], backend: str) -> dict:
    """
    Return the offline mapper on ``radars`` in a fresh process.

    seconds, frames, peak RSS [MB].
    """
    ctx = multiprocessing.get_context('spawn')
    queue = ctx.Queue()
    proc = ctx.Process(target=_offline_child, args=(str(sim), str(out), radars, backend, queue))
    proc.start()
    result = queue.get()
    proc.join()
    return result


def graph(
    sim: Path, out: Path, radars: list[str], backend: str, processes: bool = False
) -> dict | None:
    """
    Return the four nodes fed by ``rpm-ros play`` (sim time).

    In one process (``rpm-ros run``), or with ``processes`` each in its own as the launch file
    starts them (raw frames over DDS; peak memory is then the sum of the processes'); None without
    rclpy.
    """
    try:
        from rpm_ros.nodes.probe import BIN, GraphProbe, private_domain, start, stop
    except ImportError:
        return None
    from rpm_ros.io.launch_plan import command_line, node_specs
    from rpm_ros.radar.capture import Capture

    frames = sum(len(Capture(sim / r)) for r in radars)
    private_domain()
    out.mkdir(parents=True, exist_ok=True)
    params = ['-p', f'queue_depth:={frames + 10}', '-p', f'save_dir:={out}']
    for key, value in sar_settings(backend).items():
        params += ['-p', f'sar.{key}:={value}']
    if processes:
        procs = [
            start(
                command_line(spec, BIN, params),
                out / f'{spec["namespace"].strip("/")}_{spec["name"]}.log',
                out,
            )
            for spec in node_specs(_params_for(sim, radars), use_sim_time=True)
        ]
    else:
        procs = [
            start(
                [
                    str(BIN / 'rpm-ros'),
                    'run',
                    '--params',
                    str(_params_for(sim, radars)),
                    '--use-sim-time',
                    '--ros-args',
                    *params,
                ],
                out / 'graph.log',
                out,
            )
        ]
    probe = GraphProbe()
    try:
        if not probe.wait_for_graph(radars, raw_over_dds=processes):
            raise RuntimeError(f'the nodes did not come up; see the logs in {out}')
        started = time.monotonic()
        warm = None
        player = start(
            [
                str(BIN / 'rpm-ros'),
                'play',
                str(sim / 'run'),
                '--clock',
                '--wait-subscribers',
                '60',
                '--topics',
                '/Odometry',
            ],
            out / 'play.log',
            out,
        )
        if not probe.spin_until(
            lambda: probe.count('/sar_backprojection', 'processed') >= WARM, 3600
        ):
            raise RuntimeError(f'the graph processed no frames; see the logs in {out}')
        warm = time.monotonic()

        def dropped() -> int:
            sar = probe.counts.get('/sar_backprojection', {})
            return sum(int(float(v)) for k, v in sar.items() if k.startswith('dropped'))

        def processed() -> int:
            return probe.count('/sar_backprojection', 'processed')

        last, since = -1, time.monotonic()
        while processed() + dropped() < frames:   # every frame mapped or dropped (and counted)
            probe.spin_until(lambda: False, 1.0)
            if processed() + dropped() != last:
                last, since = processed() + dropped(), time.monotonic()
            elif time.monotonic() - since > 120:
                raise RuntimeError(f'the graph stopped at {processed()} mapped and {dropped()} '
                                   f'dropped of {frames} frames; see the logs in {out}')
        seconds = time.monotonic() - started
        whole = not (time.monotonic() - warm > 2.5 and processed() > WARM)
        if not whole:
            steady = (time.monotonic() - warm) / (processed() - WARM)
        else:  # all done within one /diagnostics period (2 s): only the whole run's figure
            steady = seconds / max(processed(), 1)
        player.wait(60)
        peak = sum(status_mb(p.pid) for p in procs)
        return {
            'seconds': seconds,
            'frames': frames,
            'steady_per_frame': steady,
            'peak_rss_mb': peak,
            'dropped': dropped(),
            'whole_run': whole,
        }
    finally:
        probe.close()
        for p in procs:
            stop(p, signal.SIGINT)


def _params_for(sim: Path, radars: list[str]) -> Path:
    """
    Return a copy of the run's parameter file naming only ``radars``.

    (beside it: its paths are relative).
    """
    import yaml

    doc = yaml.safe_load((sim / 'params.yaml').read_text())
    section = doc['/**']['ros__parameters']
    for name in set(section['radars']) - set(radars):
        section.pop(name, None)
    section['radars'] = list(radars)
    path = sim / f'params_{"_".join(radars)}.yaml'
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def status_mb(pid: int, field: str = 'VmHWM') -> float:
    """
    Return a memory figure of a running process [MB] (Linux).

    VmHWM (peak resident) or VmRSS (resident now); NaN once the process has gone.
    """
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith(f'{field}:'):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float('nan')


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--scene', default=str(REPO / 'rpm_ros' / 'data' / 'scenes' / 'corridor.yaml'))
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
        default='exact,grouped',
        help='sar.backend values to run (the first is the reference)',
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
                    res = offline(sim, folder, radars, backend)
                else:
                    res = graph(sim, folder, radars, backend, processes=kind == 'processes')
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
                rows.append(res)
                span = 'over the whole run' if res.get('whole_run') else f'after the first {WARM}'
                print(
                    f'{backend:8s} {kind:9s} {len(radars)} radar(s): {res["frames"]} frames in '
                    f'{res["seconds"]:.1f} s '
                    f'({res["steady_per_frame"]:.3f} s/frame {span}) for '
                    f'{recorded:.1f} s recorded: '
                    f'real-time factor {res["rtf"]:.2f}, peak RSS {res["peak_rss_mb"]:.0f} MB'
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
    print(f'loops={args.loops} cpus={os.cpu_count()} {figures}')
    return 0


def scene_frame_period(sim: Path, radar: str) -> float:
    """Frame period [s] of a simulated radar's capture."""
    from rpm_ros.radar.capture import Capture

    return Capture(sim / radar).profile.frame_period


if __name__ == '__main__':
    sys.exit(main())
