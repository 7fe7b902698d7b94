"""
The live graph timed: the four nodes fed by ``rpm-ros play``, their busy time and peak memory.

bench/pipeline.py and bench/long_run.py run it. A frame's cost in the graph is the slower of its
two nodes' busy time (the SAR node's ``stage_busy_s``: the wall time in which any of its
projectors worked; the occupancy node's ``stage_update_s`` on /diagnostics), after the first
``WARM`` frames.
"""

from __future__ import annotations

from pathlib import Path
import signal
import time

WARM = 2  # frames before the steady-state clock starts (torch.compile, first allocations)


def graph(
    sim: Path, out: Path, radars: list[str], sar: dict, processes: bool = False
) -> dict | None:
    """
    Time the four nodes fed by ``rpm-ros play`` (sim time); return the figures, or None.

    Keys ``seconds``, ``frames``, ``steady_per_frame``, ``peak_rss_mb``, ``dropped``, ``stages``,
    ``map_latency_p95_s`` (the occupancy node's, from a frame's stamp to the first /map that
    holds it, sim time) and ``cpu_s`` and ``cpu_frames``: the user + system seconds every graph
    process spent while the SAR node mapped its ``cpu_frames`` frames after the first ``WARM``
    per radar (the
    player's are not the graph's; both 0 where /diagnostics said nothing between the warm-up
    and the end, as in a run shorter than its period); None without rclpy. ``sar``: the
    ``sar.*`` parameters to set ({"backend": "grouped", ...}). In one process (``rpm-ros run``),
    or with ``processes`` each in its own as the launch file starts them (raw frames over DDS;
    peak memory is then the sum of the processes').
    """
    try:
        from rpm_ros.nodes.probe import BIN, GraphProbe, private_domain, start, stop
    except ImportError:
        return None
    from rpm_ros.io.launch_plan import command_line, node_specs
    from rpm_ros.radar.capture import Capture
    from rpm_ros.topics import DEFAULT_ODOMETRY_TOPIC

    frames = sum(len(Capture(sim / r)) for r in radars)
    private_domain()
    out.mkdir(parents=True, exist_ok=True)
    params = ['-p', f'queue_seconds:={frames + 10}.0', '-p', f'save_dir:={out}']
    for key, value in sar.items():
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
        player = start(
            [
                str(BIN / 'rpm-ros'),
                'play',
                str(sim / 'run'),
                '--clock',
                '--wait-subscribers',
                '60',
                '--topics',
                DEFAULT_ODOMETRY_TOPIC,
            ],
            out / 'play.log',
            out,
        )
        busy = BusyClock(probe)

        def dropped() -> int:
            sar = probe.counts.get('/sar_backprojection', {})
            return sum(int(float(v)) for k, v in sar.items() if k.startswith('dropped'))

        def processed() -> int:
            return probe.count('/sar_backprojection', 'processed')

        def updated() -> int:
            return probe.count('/occupancy_mapper', 'stage_update_calls')

        last, since = -1, time.monotonic()
        cpu_from = None  # (CPU seconds of the graph, frames mapped) once the warm-up is over
        # every frame mapped or dropped (and counted), every mapped frame's occupancy update in
        while processed() + dropped() < frames or updated() < processed():
            probe.spin_until(busy.sample, 0.25)
            if cpu_from is None and processed() >= WARM * len(radars):
                cpu_from = (
                    sum(cpu_seconds(p.pid) for p in procs), processed(),
                    sum(cpu_seconds(p.pid, p.pid) for p in procs),
                )
            if (processed() + dropped(), updated()) != last:
                last, since = (processed() + dropped(), updated()), time.monotonic()
            elif time.monotonic() - since > 120:
                raise RuntimeError(f'the graph stopped at {processed()} mapped and {dropped()} '
                                   f'dropped of {frames} frames; see the logs in {out}')
        seconds = time.monotonic() - started
        cpu_to = (
            sum(cpu_seconds(p.pid) for p in procs), processed(),
            sum(cpu_seconds(p.pid, p.pid) for p in procs),
        )
        probe.spin_until(lambda: False, 2.5)  # one more /diagnostics: the last frames' latency
        cpu_from = cpu_from or cpu_to  # no /diagnostics past the warm-up: no steady state
        player.wait(60)
        peak = sum(status_mb(p.pid) for p in procs)
        return {
            'seconds': seconds,
            'frames': frames,
            'steady_per_frame': busy.per_frame(),
            'peak_rss_mb': peak,
            'dropped': dropped(),
            'stages': graph_stages(probe.counts),
            'cpu_s': cpu_to[0] - cpu_from[0],
            'cpu_frames': cpu_to[1] - cpu_from[1],
            'executor_cpu_s': cpu_to[2] - cpu_from[2],
            'map_latency_p95_s': float(
                probe.counts.get('/occupancy_mapper', {}).get('map_latency_p95_s', 'nan')
            ),
        }
    finally:
        probe.close()
        for p in procs:
            stop(p, signal.SIGINT)


def cpu_seconds(pid: int, thread: int | None = None) -> float:
    """
    Return the user + system CPU seconds process ``pid`` has used, all its threads [s].

    Of one ``thread`` where given (the process's id: its main thread, the nodes' executor).
    """
    import os

    stat = f'/proc/{pid}/stat' if thread is None else f'/proc/{pid}/task/{thread}/stat'
    fields = Path(stat).read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')  # utime, stime


class BusyClock:
    """
    The graph's steady-state seconds per frame, from the nodes' own busy time.

    The SAR node sums the wall time in which any of its projectors worked (``stage_busy_s`` over
    ``stage_busy_calls``, one call per mapped frame, on /diagnostics), the occupancy node's worker
    each update's (``stage_update_s``); both share the cores with everything else in the graph,
    so their time is what the frames cost there. A frame's cost is the slower node's (they run
    side by side), counted from the first /diagnostics message past ``WARM`` frames to the
    last.
    """

    WORKERS = {'/sar_backprojection': 'busy', '/occupancy_mapper': 'update'}

    def __init__(self, probe) -> None:
        self.probe = probe
        self.first: dict[str, tuple[float, int]] = {}
        self.last: dict[str, tuple[float, int]] = {}

    def sample(self) -> bool:
        """Keep each worker's (seconds, calls) as /diagnostics says them; never done."""
        for node, stage in self.WORKERS.items():
            values = self.probe.counts.get(node, {})
            if f'stage_{stage}_calls' not in values:
                continue
            now = (float(values[f'stage_{stage}_s']), int(float(values[f'stage_{stage}_calls'])))
            if node not in self.first and now[1] >= WARM:
                self.first[node] = now
            self.last[node] = now
        return False

    def per_frame(self) -> float:
        """Return the slower worker's seconds per frame after warm-up (over all, if too short)."""
        self.sample()
        out = 0.0
        for node in self.WORKERS:
            (s0, n0), (s1, n1) = self.first.get(node, (0.0, 0)), self.last.get(node, (0.0, 0))
            if n1 - n0 < 2:  # warm-up and the end in the same /diagnostics message
                s0, n0 = 0.0, 0
            out = max(out, (s1 - s0) / max(n1 - n0, 1))
        return out


def graph_stages(counts: dict) -> dict[str, tuple[float, int]]:
    """Return {stage: (seconds, calls)} summed over the graph's nodes, from /diagnostics."""
    out: dict[str, tuple[float, int]] = {}
    for values in counts.values():
        for key, value in values.items():
            if key.startswith('stage_') and key.endswith('_s'):
                name = key[len('stage_'): -len('_s')]
                calls = int(float(values.get(f'stage_{name}_calls', 0)))
                s0, n0 = out.get(name, (0.0, 0))
                out[name] = (s0 + float(value), n0 + calls)
    return out


def _params_for(sim: Path, radars: list[str]) -> Path:
    """
    Write a copy of the run's parameter file naming only ``radars``; return its path.

    The copy sits beside the original, since its paths are relative.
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
