"""
compare, tune and batch fanned out over Dask.

The serial results to the last digit, failures named, reruns that redo only what is missing.
"""

import json
import math
import operator
from pathlib import Path

import numpy as np
import pytest
from rpm_ros.cli import main as cli
from rpm_ros.fanout import Fanout, once, TaskFailure
from rpm_ros.io.map_files import read_npz
from rpm_ros.methods import COMPARED


pytestmark = pytest.mark.slow  # graphs, benches and Dask: pytest -m 'not slow' leaves them out


# the simple scenes (walls along the path, nothing behind them): quick runs of clean geometry
SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes' / 'simple'
SMALL = ['--duration', '2', '--loops', '2', '--pairs', '10', '--quiet']


def _without_timing(summary: dict) -> dict:
    for row in summary['rows']:
        row.pop('seconds_per_frame')
    return summary


@pytest.mark.parametrize('workers', [1, 2])
def test_a_failing_task_is_named_and_the_tasks_that_do_not_need_it_keep_their_results(workers):
    fan = Fanout(workers=workers, progress=False)
    a = fan.submit('a', operator.add, 1, 2)
    b = fan.submit('b', math.sqrt, -1.0)  # ValueError: math domain error
    c = fan.submit('c', operator.neg, b)
    d = fan.submit('d', operator.mul, a, 10)
    results = fan.run()
    assert list(results) == ['a', 'b', 'c', 'd']
    assert results['a'] == 3 and results['d'] == 30
    assert (
        isinstance(results['b'], TaskFailure)
        and results['b'].error == 'ValueError: math domain error'
    )
    assert (
        isinstance(results['c'], TaskFailure)
        and results['c'].error == 'not run: it needs b, which failed'
    )
    assert (a.name, c.name, d.name) == ('a', 'c', 'd')


def test_once_reuses_a_record_only_for_the_same_key(tmp_path):
    calls = []

    def make():
        calls.append(1)
        return {'x': 0.1 + 0.2, 'inf': float('inf')}

    first = once(tmp_path, {'k': 1, 't': (1, 2)}, make)
    again = once(
        tmp_path, {'k': 1, 't': [1, 2]}, make
    )  # a tuple reads back as a list: the same key
    assert len(calls) == 1 and first == again == {'x': 0.1 + 0.2, 'inf': float('inf')}
    once(tmp_path, {'k': 2, 't': [1, 2]}, make)
    assert len(calls) == 2
    (tmp_path / 'task.json').write_text('{trunc')  # a record cut short is no record
    once(tmp_path, {'k': 2, 't': [1, 2]}, make)
    assert len(calls) == 3


def test_compare_on_two_local_workers_gives_the_serial_tables_to_the_last_digit(tmp_path):
    scene = str(SCENES / 'corridor.yaml')
    for workers in ('1', '2'):
        assert (
            cli(['compare', scene, '--out', str(tmp_path / workers), '--workers', workers, *SMALL])
            == 0
        )
    serial, fanned = (json.loads((tmp_path / w / 'compare.json').read_text()) for w in ('1', '2'))
    assert serial['failed'] == [] and [r['method'] for r in serial['rows']] == list(COMPARED)
    assert _without_timing(serial) == _without_timing(fanned)
    assert (tmp_path / '1' / 'compare.md').read_text() == (
        tmp_path / '2' / 'compare.md'
    ).read_text()
    for method in COMPARED:
        a, b = (read_npz(tmp_path / w / 'corridor' / method / 'map.npz') for w in ('1', '2'))
        np.testing.assert_array_equal(a.probability, b.probability)


def test_tune_on_two_local_workers_gives_the_serial_sweep(tmp_path):
    assert (
        cli(
            [
                'simulate',
                str(SCENES / 'corridor.yaml'),
                '--out',
                str(tmp_path / 'sim'),
                '--duration',
                '2',
                '--loops',
                '2',
                '--no-bag',
                '--quiet',
            ]
        )
        == 0
    )
    gt = str(tmp_path / 'sim' / 'gt' / 'map.yaml')
    for param, values in (
        ('occupancy.sigma_a', '20,60'),
        ('sar.fov_deg', '60,90'),
    ):  # replayed; remapped
        for workers in ('1', '2'):
            assert (
                cli(
                    [
                        'tune',
                        str(tmp_path / 'sim'),
                        '--param',
                        param,
                        '--values',
                        values,
                        '--gt',
                        gt,
                        '--out',
                        str(tmp_path / f'{param}{workers}'),
                        '--pairs',
                        '10',
                        '--workers',
                        workers,
                        '--quiet',
                    ]
                )
                == 0
            )
        serial, fanned = (
            json.loads((tmp_path / f'{param}{w}' / 'tune.json').read_text()) for w in ('1', '2')
        )
        assert len(serial['rows']) == 2 and serial == fanned


def test_a_failed_map_is_reported_and_a_rerun_redoes_only_it(tmp_path, monkeypatch, capsys):
    import rpm_ros.offline as offline

    out = tmp_path / 'c'
    args = ['compare', str(SCENES / 'corridor.yaml'), '--out', str(out), '--workers', '1', *SMALL]
    real_map_run = offline.map_run
    mapped = []

    def cfar_breaks(source, folder, config=None, method='sar', **kwargs):
        mapped.append(method)
        if method == 'cfar':
            raise RuntimeError('disk full')
        return real_map_run(source, folder, config, method=method, **kwargs)

    monkeypatch.setattr(offline, 'map_run', cfar_breaks)
    assert cli(args) == 1
    summary = json.loads((out / 'compare.json').read_text())
    assert [r['method'] for r in summary['rows']] == [m for m in COMPARED if m != 'cfar']
    assert summary['failed'] == [
        {'task': 'corridor cfar', 'error': 'RuntimeError: disk full'},
        {
            'task': 'corridor cfar evaluate',
            'error': 'not run: it needs corridor cfar, which failed',
        },
        {
            'task': 'corridor sar against cfar',
            'error': 'not run: it needs corridor cfar evaluate, which failed',
        },
    ]
    assert '| corridor cfar | RuntimeError: disk full |' in (out / 'compare.md').read_text()
    assert 'task corridor cfar failed: RuntimeError: disk full' in capsys.readouterr().err
    first = {m: (out / 'corridor' / m / 'map.npz').stat().st_mtime_ns for m in ('sar', 'ra')}

    mapped.clear()
    monkeypatch.setattr(
        offline, 'map_run', lambda *a, **k: mapped.append(k.get('method')) or real_map_run(*a, **k)
    )
    assert cli(args) == 0
    assert mapped == ['cfar']  # the run and SAR and RA's maps were reused
    assert {
        m: (out / 'corridor' / m / 'map.npz').stat().st_mtime_ns for m in ('sar', 'ra')
    } == first
    summary = json.loads((out / 'compare.json').read_text())
    assert [r['method'] for r in summary['rows']] == list(COMPARED) and summary[
        'failed'
    ] == []
    assert 'corridor' in summary['sar_beats_baselines']

    mapped.clear()  # another --set: every map is made again
    assert cli([*args, '--set', 'occupancy.delay_frames=3']) == 0
    assert sorted(mapped) == sorted(COMPARED)  # ra-paper with its reference's sigma: one map


def test_batch_maps_every_input_of_a_list_and_a_glob_once_and_evaluates_those_with_ground_truth(
    tmp_path,
):
    for name in ('runa', 'runb'):
        assert (
            cli(
                [
                    'simulate',
                    str(SCENES / 'corridor.yaml'),
                    '--out',
                    str(tmp_path / 'runs' / name),
                    '--duration',
                    '1',
                    '--loops',
                    '2',
                    '--no-bag',
                    '--quiet',
                ]
            )
            == 0
        )
    listing = tmp_path / 'inputs.txt'
    listing.write_text('# the runs\nruns/runa\n\nruns/runb  # again below, by the glob\n')
    out = tmp_path / 'b'
    assert (
        cli(
            [
                'batch',
                f'@{listing}',
                str(tmp_path / 'runs' / 'run*'),
                '--out',
                str(out),
                '--methods',
                'sar,ra',
                '--sigma-a',
                '40',
                '--pairs',
                '10',
                '--workers',
                '1',
                '--quiet',
            ]
        )
        == 0
    )
    summary = json.loads((out / 'batch.json').read_text())
    assert [(r['input'], r['method']) for r in summary['rows']] == [
        ('runa', 'sar'),
        ('runa', 'ra'),
        ('runb', 'sar'),
        ('runb', 'ra'),
    ]
    for r in summary['rows']:
        assert r['sigma_a'] == 40.0 and 0.0 <= r['rol'] <= 1.0 and np.isfinite(r['chamfer'])
        assert (out / r['input'] / r['method'] / 'map.yaml').is_file()
    text = (out / 'batch.md').read_text()
    assert text.count('| runa |') == 2 and text.count('| runb |') == 2


def test_batch_refuses_inputs_it_cannot_name_apart_or_find(tmp_path, capsys):
    (tmp_path / 'x' / 'run').mkdir(parents=True)
    (tmp_path / 'y' / 'run').mkdir(parents=True)
    for bad, says in (
        (str(tmp_path / '*' / 'run'), "have the same name 'run'"),
        (str(tmp_path / 'nothing*'), 'the pattern matches no file or folder'),
        (str(tmp_path / 'missing'), 'no such file or folder'),
        (f'@{tmp_path / "list.txt"}', 'no list file'),
    ):
        assert cli(['batch', bad, '--out', str(tmp_path / 'o'), '--workers', '1']) == 2
        assert says in capsys.readouterr().err
    assert cli(['batch', str(tmp_path / 'x'), '--out', str(tmp_path / 'o'), '--workers', '0']) == 2
    assert '--workers must be at least 1, found 0' in capsys.readouterr().err
