"""The package passes ament_flake8, the lint test ROS 2 packages ship (ROS's own configuration)."""

import configparser
import os
from pathlib import Path

import ament_flake8.main
from ament_flake8.main import main_with_errors
import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECKED = ['rpm_ros', 'test', 'bench', 'launch', 'setup.py']


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(tmp_path):
    # ROS's configuration, checked in this process: flake8's pool of worker processes would be
    # forked from a process whose earlier tests left rclpy and DDS threads running
    config = configparser.ConfigParser()
    config.read(
        os.path.join(os.path.dirname(ament_flake8.main.__file__), 'configuration',
                     'ament_flake8.ini')
    )
    config['flake8']['jobs'] = '1'
    one_process = tmp_path / 'ament_flake8.ini'
    with one_process.open('w') as f:
        config.write(f)
    rc, errors = main_with_errors(
        argv=['--config', str(one_process)] + [str(ROOT / p) for p in CHECKED]
    )
    assert rc == 0, f'Found {len(errors)} code style errors / warnings:\n' + '\n'.join(errors)
