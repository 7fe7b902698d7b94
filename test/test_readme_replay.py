"""
The README's "On a bag", run as written, at the defaults.

A two-radar bag at the paper's 64 loops, replayed in real time with ``--clock`` through the
graph on these cores: no frame dropped anywhere, and the map saved on SIGINT agrees with
``rpm-ros map BAG`` in at least 98 % of the cells both know.
"""

import json
from pathlib import Path
import re
import shlex
import signal

import numpy as np
import pytest
from ros_helpers import BIN, GraphProbe, start, stop
from rpm_ros.cli import main as cli
from rpm_ros.io.map_files import read_npz
from rpm_ros.nodes.probe import another_domain


ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / 'rpm_ros' / 'data' / 'scenes' / 'simple' / 'corridor.yaml'
SECONDS = 3


def readme_commands(section: str) -> list[str]:
    """Return the indented ``.venv/bin/rpm-ros`` commands of a README section, in order."""
    text = (ROOT / 'README.md').read_text()
    body = text.split(f'## {section}\n', 1)[1].split('\n## ', 1)[0]
    return [m.strip() for m in re.findall(r'^    (\.venv/bin/rpm-ros .*)$', body, re.M)]


def _argv(command: str, bag: Path) -> list[str]:
    """Return a README command as argv: this environment's rpm-ros, ``BAG`` the bag."""
    words = shlex.split(command.replace('BAG', str(bag)).rstrip('&').strip())
    return [str(BIN / 'rpm-ros'), *words[1:]]


def agreement(a, b) -> tuple[float, int]:
    """Return the share of cells known in both maps with one trinary value, and their count."""
    assert a.resolution == b.resolution
    ox = round((b.origin[0] - a.origin[0]) / a.resolution)
    oy = round((b.origin[1] - a.origin[1]) / a.resolution)
    ta, tb = a.trinary(0.65, 0.25), b.trinary(0.65, 0.25)
    y0, x0 = max(0, oy), max(0, ox)
    y1, x1 = min(ta.shape[0], oy + tb.shape[0]), min(ta.shape[1], ox + tb.shape[1])
    pa, pb = ta[y0:y1, x0:x1], tb[y0 - oy: y1 - oy, x0 - ox: x1 - ox]
    known = (pa != -1) & (pb != -1)
    return float(np.mean(pa[known] == pb[known])), int(known.sum())


@pytest.mark.slow
def test_the_readme_replay_at_the_defaults_maps_every_frame_as_offline_does(
    tmp_path, monkeypatch
):
    run, play = readme_commands('On a bag')[1:3]
    assert run.startswith('.venv/bin/rpm-ros run') and play.startswith('.venv/bin/rpm-ros play')
    sim = tmp_path / 'sim'
    assert cli(['simulate', str(SCENE), '--out', str(sim), '--duration', str(SECONDS),
                '--loops', '64', '--quiet']) == 0
    bag = sim / 'run'
    frames = 2 * SECONDS * 10
    assert cli(['map', str(bag), '--out', str(tmp_path / 'offline'), '--quiet']) == 0
    monkeypatch.setenv('HOME', str(tmp_path / 'home'))  # the default save_dir, ~/.ros/...
    monkeypatch.setenv('ROS_DOMAIN_ID', str(another_domain(1)))  # no earlier test's graph
    graph = start(_argv(run, bag), tmp_path / 'graph.log', tmp_path)
    probe = GraphProbe()
    try:
        player = start(_argv(play, bag), tmp_path / 'play.log', tmp_path)
        assert player.wait(300) == 0, (tmp_path / 'play.log').read_text()[-2000:]
        assert probe.spin_until(
            lambda: probe.count('/occupancy_mapper', 'updates') >= frames, 120
        ), json.dumps(probe.counts)
    finally:
        probe.close()
        stop(graph, signal.SIGINT)
    log = (tmp_path / 'graph.log').read_text()
    counters = dict(re.findall(r'(\w+)=(\d+)', ' '.join(
        line for line in log.splitlines() if line.startswith('[/')
    )))
    dropped = {k: v for k, v in counters.items() if k.startswith('dropped') and int(v) > 0}
    assert dropped == {} and 'frames_missing' not in counters, log[-3000:]
    assert int(counters['processed']) == frames, counters
    saved = read_npz(tmp_path / 'home' / '.ros' / 'rpm_ros' / 'maps' / 'map.npz')
    share, cells = agreement(saved, read_npz(tmp_path / 'offline' / 'map.npz'))
    assert cells > 500 and share >= 0.98, (share, cells)
