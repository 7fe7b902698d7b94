"""
The node executables, as launch starts them.

A configuration error exits non-zero with one line naming it.
"""

from pathlib import Path
import subprocess
import sys

import pytest


pytest.importorskip('rclpy')
BIN = Path(sys.executable).parent


@pytest.mark.parametrize(
    'exe, args, says',
    [
        (
            'occupancy_mapper',
            ['-p', 'occupancy.sigma_a:=-1.0'],
            'occupancy.sigma_a: expected a value in [1e-06, 1000000.0] ADC counts, found -1.0',
        ),
        ('sar_backprojection', ['-p', 'projectors:=9'], 'projectors: expected a value in [1, 8]'),
        ('pose_interpolator', ['-p', 'pose.max_gapp:=1.0'], 'unknown parameter(s) pose.max_gapp'),
        ('sar_backprojection', ['-p', 'sar.backend:=fast'], 'sar.backend'),
        ('mmwcas_ingest', ['-p', 'capture_dir:=/nonexistent/capture'], '/nonexistent/capture'),
    ],
)
def test_a_node_with_a_bad_parameter_exits_2_and_names_it(exe, args, says):
    done = subprocess.run(
        [str(BIN / exe), '--ros-args', *args], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2, done.stderr[-2000:]
    assert says in done.stderr and 'Traceback' not in done.stderr


def test_play_refuses_a_missing_or_unreadable_bag_in_one_line(tmp_path, capsys):
    from rpm_ros.cli import main as cli

    assert cli(['play', str(tmp_path / 'missing')]) == 2
    assert f'{tmp_path / "missing"}: no such bag' in capsys.readouterr().err
    (tmp_path / 'empty').mkdir()
    assert cli(['play', str(tmp_path / 'empty')]) == 2
    assert 'not a readable rosbag2' in capsys.readouterr().err


@pytest.mark.parametrize('content', [None, 'radars: [radar0\n', '{}'])
def test_run_refuses_a_missing_or_unreadable_parameter_file_in_one_line(tmp_path, content):
    params = tmp_path / 'params.yaml'
    if content is not None:
        params.write_text(content)
    done = subprocess.run(
        [str(BIN / 'rpm-ros'), 'run', '--params', str(params), '--no-ingest'],
        capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 2, done.stderr[-2000:]
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f'rpm-ros run: error: {params}'), lines
