import numpy as np
import pytest

from rpm_ros.io.map_files import read_map_server, read_npz, read_pgm, write_map_server, write_npz
from rpm_ros.occupancy.grid_map import GridMap


def _grid():
    p = np.full((3, 4), np.nan)
    p[0, 0], p[0, 1], p[2, 3], p[1, 2] = 0.9, 0.1, 0.5, 0.7
    return GridMap(p, (-1.0, 2.0), 0.1)


def test_map_server_round_trip_follows_the_trinary_rules(tmp_path):
    path = write_map_server(_grid(), tmp_path / "m.yaml")
    back = read_map_server(path)
    assert back.origin == (-1.0, 2.0) and back.resolution == 0.1
    assert back.probability[0, 0] == 1.0 and back.probability[0, 1] == 0.0 and back.probability[1, 2] == 1.0
    assert np.isnan(back.probability[2, 3]) and np.isnan(back.probability[1, 0])  # 0.5 and unknown -> 205 -> unknown


def test_pgm_first_row_is_the_top_of_the_map(tmp_path):
    write_map_server(_grid(), tmp_path / "m.yaml")
    pixels = read_pgm(tmp_path / "m.pgm")
    assert pixels[-1, 0] == 0 and pixels[-1, 1] == 254 and pixels[0, 3] == 205


def test_npz_round_trip(tmp_path):
    g = _grid()
    back = read_npz(write_npz(g, tmp_path / "m.npz"))
    np.testing.assert_array_equal(back.probability, g.probability)
    assert back.origin == g.origin


def test_cell_centres_are_exact():
    g = GridMap(np.zeros((400, 400)), (-20.0, -20.0), 0.1)
    c = g.centres(np.array([399]), np.array([399]))
    np.testing.assert_allclose(c, [[19.95, 19.95]], atol=1e-12)


def test_evaluating_an_empty_map_writes_strict_json_with_null_distances(tmp_path, capsys):
    """A map with no occupied cell has no Chamfer distance: ``null`` in JSON, not ``Infinity`` (RFC 8259)."""
    import json

    from rpm_ros.cli import main as cli

    gt = np.zeros((20, 30))
    gt[:, 15] = 1.0
    write_map_server(GridMap(gt, (0.0, 0.0), 0.1), tmp_path / "gt.yaml")
    write_map_server(GridMap(np.zeros((20, 30)), (0.0, 0.0), 0.1), tmp_path / "empty.yaml")
    assert cli(["evaluate", str(tmp_path / "empty.yaml"), "--gt", str(tmp_path / "gt.yaml"), "--pairs", "5",
                "--json", str(tmp_path / "m.json")]) == 0
    refuse = {"parse_constant": lambda name: pytest.fail(f"non-standard JSON constant {name}")}
    printed = json.loads(capsys.readouterr().out, **refuse)
    written = json.loads((tmp_path / "m.json").read_text(), **refuse)
    assert printed == written
    assert written["chamfer"] is None and written["hausdorff"] is None
    assert (written["n_map"], written["n_gt"], written["fscore"]) == (0, 20, 0.0)
