"""The core (everything outside rpm_ros/nodes) must import and run with ROS absent."""

from pathlib import Path
import subprocess
import sys


ROOT = Path(__file__).resolve().parents[1]

BLOCKER = r"""
import importlib.abc, sys
BLOCKED = ("rclpy", "std_msgs", "std_srvs", "nav_msgs", "sensor_msgs", "geometry_msgs",
           "diagnostic_msgs", "builtin_interfaces", "rosidl_runtime_py", "map_msgs", "tf2_ros")
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"blocked for this test: {name}")
        return None
sys.meta_path.insert(0, Block())
"""


def _core_modules():
    for path in sorted((ROOT / 'rpm_ros').rglob('*.py')):
        rel = path.relative_to(ROOT).with_suffix('')
        if rel.parts[1] == 'nodes':
            continue
        yield '.'.join(rel.parts[:-1] if rel.name == '__init__' else rel.parts)


def test_every_core_module_imports_with_rclpy_blocked():
    modules = list(_core_modules())
    assert len(modules) > 10
    code = (
        BLOCKER
        + 'import importlib\n'
        + ''.join(f'importlib.import_module({m!r})\n' for m in modules)
    )
    code += "import rpm_ros.cli as c; c.build_parser()\nprint('ok')\n"
    out = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'ok'


def test_blocker_really_blocks_rclpy():
    code = BLOCKER + 'import rclpy\n'
    out = subprocess.run([sys.executable, '-c', code], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode != 0 and 'blocked for this test: rclpy' in out.stderr
