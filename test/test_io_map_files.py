import re

import numpy as np
import pytest
from rpm_ros.io.map_files import read_map_server, read_npz, read_pgm, write_map_server, write_npz
from rpm_ros.occupancy.grid_map import GridMap


def _grid():
    p = np.full((3, 4), np.nan)
    p[0, 0], p[0, 1], p[2, 3], p[1, 2] = 0.9, 0.1, 0.5, 0.7
    return GridMap(p, (-1.0, 2.0), 0.1)


def test_map_server_round_trip_follows_the_trinary_rules(tmp_path):
    path = write_map_server(_grid(), tmp_path / 'm.yaml')
    back = read_map_server(path)
    assert back.origin == (-1.0, 2.0) and back.resolution == 0.1
    assert (
        back.probability[0, 0] == 1.0
        and back.probability[0, 1] == 0.0
        and back.probability[1, 2] == 1.0
    )
    assert np.isnan(back.probability[2, 3]) and np.isnan(
        back.probability[1, 0]
    )  # 0.5 and unknown -> 205 -> unknown


def test_pgm_first_row_is_the_top_of_the_map(tmp_path):
    write_map_server(_grid(), tmp_path / 'm.yaml')
    pixels = read_pgm(tmp_path / 'm.pgm')
    assert pixels[-1, 0] == 0 and pixels[-1, 1] == 254 and pixels[0, 3] == 205


def test_npz_round_trip(tmp_path):
    g = _grid()
    back = read_npz(write_npz(g, tmp_path / 'm.npz'))
    np.testing.assert_array_equal(back.probability, g.probability)
    assert back.origin == g.origin


def test_cell_centres_are_exact():
    g = GridMap(np.zeros((400, 400)), (-20.0, -20.0), 0.1)
    c = g.centres(np.array([399]), np.array([399]))
    np.testing.assert_allclose(c, [[19.95, 19.95]], atol=1e-12)


def test_evaluating_an_empty_map_writes_strict_json_with_null_distances(tmp_path, capsys):
    """
    A map with no occupied cell has no Chamfer distance.

    ``null`` in JSON, not ``Infinity`` (RFC 8259).
    """
    import json

    from rpm_ros.cli import main as cli

    gt = np.zeros((20, 30))
    gt[:, 15] = 1.0
    write_map_server(GridMap(gt, (0.0, 0.0), 0.1), tmp_path / 'gt.yaml')
    write_map_server(GridMap(np.zeros((20, 30)), (0.0, 0.0), 0.1), tmp_path / 'empty.yaml')
    assert (
        cli(
            [
                'evaluate',
                str(tmp_path / 'empty.yaml'),
                '--gt',
                str(tmp_path / 'gt.yaml'),
                '--pairs',
                '5',
                '--json',
                str(tmp_path / 'm.json'),
            ]
        )
        == 0
    )
    refuse = {'parse_constant': lambda name: pytest.fail(f'non-standard JSON constant {name}')}
    printed = json.loads(capsys.readouterr().out, **refuse)
    written = json.loads((tmp_path / 'm.json').read_text(), **refuse)
    assert printed == written
    assert written['chamfer'] is None and written['hausdorff'] is None
    assert (written['n_map'], written['n_gt'], written['fscore']) == (0, 20, 0.0)


def test_evaluate_without_planning_pairs_still_reports_leaks_and_refuses_what_needs_pairs(
    tmp_path, capsys
):
    import json

    from rpm_ros.cli import main as cli

    gt = np.full((20, 30), 0.1)
    gt[:, 15] = 0.9  # a wall
    est = gt.copy()
    est[:10, 15] = 0.1  # half of it free on the radar map: 10 of the map's 590 free cells leak
    write_map_server(GridMap(gt, (0.0, 0.0), 0.1), tmp_path / 'gt.yaml')
    write_map_server(GridMap(est, (0.0, 0.0), 0.1), tmp_path / 'est.yaml')
    common = [str(tmp_path / 'est.yaml'), '--gt', str(tmp_path / 'gt.yaml'), '--pairs', '0']
    assert cli(['evaluate', *common]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['false_free'] == pytest.approx(10 / 590) and 'rol' not in report
    assert cli(['evaluate', *common, '--png', str(tmp_path / 'paths.png')]) == 2
    assert '--png and --against' in capsys.readouterr().err
    assert not (tmp_path / 'paths.png').exists()


def _read_soon(fn, *args):
    """
    ``fn(*args)``'s result or exception.

    Within 10 s (a reader that loops forever fails, not hangs).
    """
    import threading

    out = {}

    def call():
        try:
            out['value'] = fn(*args)
        except Exception as exc:
            out['error'] = exc

    worker = threading.Thread(target=call, daemon=True)
    worker.start()
    worker.join(10)
    assert not worker.is_alive(), f'{fn.__name__} did not return within 10 s'
    return out


@pytest.mark.parametrize(
    'content, says',
    [
        (b'P5\n4 3\n', 'PGM header cut short'),
        (b'P5 # a comment to the end', 'PGM header cut short'),
        (b'P5\n4 3\n255\n' + bytes(5), 'PGM truncated: 4 x 3 needs 12 bytes of pixels, found 5'),
        (b'P5\nfour 3\n255\n' + bytes(12), 'width and height must be integers'),
        (b'P2\n4 3\n255\n' + bytes(12), 'expected a binary 8-bit PGM'),
    ],
)
def test_a_bad_pgm_is_refused_by_name_and_never_hangs(tmp_path, content, says):
    from rpm_ros.errors import ConfigError

    path = tmp_path / 'bad.pgm'
    path.write_bytes(content)
    out = _read_soon(read_pgm, path)
    assert (
        isinstance(out.get('error'), ConfigError)
        and says in str(out['error'])
        and str(path) in str(out['error'])
    )


@pytest.mark.parametrize(
    'key, value, says',
    [
        ('resolution', 'abc', "resolution must be a number, found 'abc'"),
        ('resolution', 0, 'resolution must be a positive number'),
        ('origin', [0.0, 'x', 0.0], 'origin[1] must be a number'),
        ('origin', 3, 'origin must be [x, y, yaw]'),
        ('free_thresh', 'low', 'free_thresh must be a number'),
    ],
)
def test_bad_map_yaml_values_are_refused_by_key(tmp_path, key, value, says):
    from rpm_ros.errors import ConfigError
    import yaml

    path = write_map_server(_grid(), tmp_path / 'm.yaml')
    doc = yaml.safe_load(path.read_text())
    doc[key] = value
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match=re.escape(says)):
        read_map_server(path)


def test_a_png_map_reads_as_map_server_reads_it(tmp_path):
    from PIL import Image
    import yaml

    grid = _grid()
    pgm_yaml = write_map_server(grid, tmp_path / 'm.yaml')
    pixels = read_pgm(tmp_path / 'm.pgm')
    Image.fromarray(np.stack([pixels] * 3 + [np.full_like(pixels, 128)], axis=-1), 'RGBA').save(
        tmp_path / 'm.png'
    )
    doc = yaml.safe_load(pgm_yaml.read_text())
    doc['image'] = 'm.png'
    (tmp_path / 'png.yaml').write_text(yaml.safe_dump(doc))
    a, b = read_map_server(pgm_yaml), read_map_server(tmp_path / 'png.yaml')
    np.testing.assert_array_equal(a.probability, b.probability)
    assert (
        np.isnan(b.probability[2, 3]) and b.probability[0, 0] == 1.0 and b.probability[0, 1] == 0.0
    )
