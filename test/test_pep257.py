"""The package passes ament_pep257, the docstring lint test ROS 2 packages ship."""

from pathlib import Path

from ament_pep257.main import main
import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECKED = ['rpm_ros', 'test', 'bench', 'launch', 'setup.py']


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = main(argv=[str(ROOT / p) for p in CHECKED])
    assert rc == 0, 'Found code style errors / warnings'
