import hashlib
from pathlib import Path

from rpm_ros.cli import main as cli


# the simple scenes (walls along the path, nothing behind them): quick runs of clean geometry
SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes' / 'simple'


def _digest(folder: Path) -> dict:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob('*'))
        if p.is_file()
    }


def test_same_scene_and_seed_give_byte_identical_output(tmp_path):
    for name in ('a', 'b'):
        assert (
            cli(
                [
                    'simulate',
                    str(SCENES / 'hall.yaml'),
                    '--out',
                    str(tmp_path / name),
                    '--duration',
                    '0.6',
                    '--loops',
                    '2',
                    '--radars',
                    'radar1',
                    '--quiet',
                ]
            )
            == 0
        )
    a, b = _digest(tmp_path / 'a'), _digest(tmp_path / 'b')
    assert a.keys() == b.keys() and len(a) > 10
    assert a == b
