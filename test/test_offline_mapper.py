"""
The offline mapper on a small simulated corridor.

Maps where the walls are, from folders and bags alike.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from rpm_ros.cli import main as cli
from rpm_ros.config import MapperConfig
from rpm_ros.evaluation.fidelity import fidelity
from rpm_ros.io.map_files import read_map_server, read_npz
from rpm_ros.radar.capture import Capture
import yaml


SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes'


@pytest.fixture(scope='module')
def corridor_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('corridor')
    assert (
        cli(
            [
                'simulate',
                str(SCENES / 'corridor.yaml'),
                '--out',
                str(out / 'sim'),
                '--duration',
                '4',
                '--loops',
                '4',
                '--quiet',
            ]
        )
        == 0
    )
    # the default sigma_a: with the noise normalisation one value serves a 4 s run and a whole one
    assert cli(['map', str(out / 'sim'), '--out', str(out / 'map'), '--quiet']) == 0
    return out


def test_map_folder_holds_every_documented_output(corridor_run):
    m = corridor_run / 'map'
    for name in (
        'map.yaml',
        'map.pgm',
        'map.npz',
        'sar.png',
        'occupancy.png',
        'config.yaml',
        'stats.json',
    ):
        assert (m / name).exists(), name
    stats = json.loads((m / 'stats.json').read_text())
    frames = {r: len(Capture(corridor_run / 'sim' / r)) for r in ('radar0', 'radar1')}
    assert frames['radar0'] == 40  # 4 s at 10 Hz, the first frame 50 ms after the start
    assert stats['frames_used'] == frames
    assert stats['frames_dropped'] == []
    # where the time went: every frame passed each stage once, the occupancy update of all but
    # the last two of each radar (the focus delay; the rest run at the end)
    n = sum(frames.values())
    calls = stats['stage_calls']
    for stage in ('capture_read', 'pose_interpolation', 'range_fft', 'kernel', 'sar_map_add'):
        assert calls[stage] == n, stage
    assert calls['occupancy'] == n - 2 * len(frames)
    assert 0 < stats['stage_seconds']['kernel'] < stats['seconds']
    with np.load(m / 'map.npz') as z:
        for key in ('probability', 'logodds', 'sar_amplitude', 'counts', 'origin', 'resolution'):
            assert key in z


def test_walls_come_out_where_the_ground_truth_has_them(corridor_run):
    gt = read_npz(corridor_run / 'sim' / 'gt' / 'map.npz')
    est = read_map_server(corridor_run / 'map' / 'map.yaml')
    metrics = fidelity(gt, est)
    assert metrics['precision'] > 0.8  # what the radar marks occupied is a wall
    assert metrics['n_map'] > 60  # ... and it marks a fair share of the 8 m of walls it passed


def test_space_behind_the_walls_stays_unknown(corridor_run):
    est = read_map_server(corridor_run / 'map' / 'map.yaml')
    rows, cols = np.nonzero(est.probability == 0.0)  # free cells
    y = est.centres(rows, cols)[:, 1]
    behind = np.abs(y) > 1.45  # beyond the walls at |y| = 1.2 (alcoves reach 1.5 and 1.6)
    assert behind.sum() <= 0.02 * len(y), f'{behind.sum()} of {len(y)} free cells lie behind walls'


def test_bag_input_gives_the_same_map_as_the_folder(corridor_run, tmp_path):
    assert (
        cli(
            [
                'map',
                str(corridor_run / 'sim' / 'run'),
                '--params',
                str(corridor_run / 'sim' / 'params.yaml'),
                '--out',
                str(tmp_path / 'bagmap'),
                '--quiet',
            ]
        )
        == 0
    )
    a = read_npz(corridor_run / 'map' / 'map.npz')
    b = read_npz(tmp_path / 'bagmap' / 'map.npz')
    assert a.origin == b.origin
    np.testing.assert_array_equal(np.isnan(a.probability), np.isnan(b.probability))
    np.testing.assert_allclose(a.probability, b.probability, atol=1e-6, equal_nan=True)


def test_evaluate_prints_the_documented_keys(corridor_run, capsys, tmp_path):
    assert (
        cli(
            [
                'evaluate',
                str(corridor_run / 'map' / 'map.yaml'),
                '--gt',
                str(corridor_run / 'sim' / 'gt' / 'map.yaml'),
                '--json',
                str(tmp_path / 'm.json'),
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    for key in ('chamfer', 'hausdorff', 'fscore', 'precision', 'recall'):
        assert key in out
    assert json.loads((tmp_path / 'm.json').read_text()) == out


def test_range_azimuth_baseline_maps_the_same_run(corridor_run, tmp_path):
    assert (
        cli(
            [
                'map',
                str(corridor_run / 'sim'),
                '--out',
                str(tmp_path / 'ra'),
                '--method',
                'ra',
                '--sigma-a',
                '40',
                '--quiet',
            ]
        )
        == 0
    )
    gt = read_npz(corridor_run / 'sim' / 'gt' / 'map.npz')
    metrics = fidelity(gt, read_map_server(tmp_path / 'ra' / 'map.yaml'))
    assert metrics['n_map'] > 30 and metrics['precision'] > 0.5


def test_the_papers_range_azimuth_maps_the_run_with_ras_sigma_estimate(corridor_run, tmp_path):
    out = tmp_path / 'ra-paper'
    args = ['map', str(corridor_run / 'sim'), '--method', 'ra-paper', '--sigma-a', 'auto']
    assert cli([*args, '--out', str(out), '--quiet']) == 0
    stats = json.loads((out / 'stats.json').read_text())
    assert cli([*args[:-2], '--method', 'ra', '--out', str(tmp_path / 'ra'), '--sigma-a', 'auto',
                '--quiet']) == 0
    ra = json.loads((tmp_path / 'ra' / 'stats.json').read_text())
    assert stats['sigma_a_estimate']['sigma_a'] == ra['sigma_a_estimate']['sigma_a']
    used = yaml.safe_load((out / 'config.yaml').read_text())['occupancy']['sigma_a']
    assert used == pytest.approx(stats['sigma_a_estimate']['sigma_a'])
    gt = read_npz(corridor_run / 'sim' / 'gt' / 'map.npz')
    metrics = fidelity(gt, read_map_server(out / 'map.yaml'))
    assert metrics['n_map'] > 10 and metrics['precision'] > 0.5


def test_cfar_baseline_maps_the_same_run_and_writes_its_point_cloud(corridor_run, tmp_path):
    assert (
        cli(
            [
                'map',
                str(corridor_run / 'sim'),
                '--out',
                str(tmp_path / 'cfar'),
                '--method',
                'cfar',
                '--quiet',
            ]
        )
        == 0
    )
    gt = read_npz(corridor_run / 'sim' / 'gt' / 'map.npz')
    metrics = fidelity(gt, read_map_server(tmp_path / 'cfar' / 'map.yaml'))
    assert metrics['n_map'] > 30 and metrics['recall'] > 0.5
    points = np.load(tmp_path / 'cfar' / 'points.npz')
    assert set(points) == {'x', 'y', 'z', 'snr', 'doppler', 'stamp_index'}
    assert (
        len(points['x'])
        == json.loads((tmp_path / 'cfar' / 'stats.json').read_text())['points']
        > 100
    )
    assert np.all(np.abs(points['z']) <= 0.5 + 1e-9)  # the height band


def test_replayed_sweep_gives_exactly_the_maps_of_full_runs(corridor_run, tmp_path):
    gt = str(corridor_run / 'sim' / 'gt' / 'map.yaml')
    assert (
        cli(
            [
                'tune',
                str(corridor_run / 'sim'),
                '--values',
                '5,20',
                '--gt',
                gt,
                '--out',
                str(tmp_path / 't'),
                '--pairs',
                '0',
                '--quiet',
            ]
        )
        == 0
    )
    for value in ('5', '20'):
        assert (
            cli(
                [
                    'map',
                    str(corridor_run / 'sim'),
                    '--out',
                    str(tmp_path / value),
                    '--sigma-a',
                    value,
                    '--quiet',
                ]
            )
            == 0
        )
        full = read_npz(tmp_path / value / 'map.npz')
        replayed = read_npz(tmp_path / 't' / f'occupancy.sigma_a={value}' / 'map.npz')
        assert full.origin == replayed.origin
        np.testing.assert_array_equal(full.probability, replayed.probability)
    summary = json.loads((tmp_path / 't' / 'tune.json').read_text())
    assert summary['sigma_a_estimate']['sigma_a'] > 0


def test_sigma_auto_maps_with_the_estimate_and_equals_a_full_run_at_that_value(
    corridor_run, tmp_path
):
    assert (
        cli(
            [
                'map',
                str(corridor_run / 'sim'),
                '--out',
                str(tmp_path / 'auto'),
                '--sigma-a',
                'auto',
                '--quiet',
            ]
        )
        == 0
    )
    estimate = json.loads((tmp_path / 'auto' / 'stats.json').read_text())['sigma_a_estimate']
    used = yaml.safe_load((tmp_path / 'auto' / 'config.yaml').read_text())['occupancy']['sigma_a']
    assert (
        used == estimate['sigma_a'] > 0 and (tmp_path / 'auto' / 'recorded' / 'sar.png').is_file()
    )
    plain = json.loads((corridor_run / 'map' / 'stats.json').read_text())[
        'sigma_a_estimate'
    ]  # bounded tracker
    assert plain == {**estimate, 'mapped_with': MapperConfig().occupancy.sigma_a}
    assert (
        cli(
            [
                'map',
                str(corridor_run / 'sim'),
                '--out',
                str(tmp_path / 'full'),
                '--sigma-a',
                repr(used),
                '--quiet',
            ]
        )
        == 0
    )
    np.testing.assert_array_equal(
        read_npz(tmp_path / 'auto' / 'map.npz').probability,
        read_npz(tmp_path / 'full' / 'map.npz').probability,
    )
    assert (
        cli(['map', str(corridor_run / 'sim'), '--out', str(tmp_path / 'x'), '--sigma-a', 'loud'])
        == 2
    )


def test_compare_tabulates_every_method_and_draws_each_scene(corridor_run, tmp_path, capsys):
    assert (
        cli(
            [
                'compare',
                str(corridor_run / 'sim'),
                '--out',
                str(tmp_path / 'c'),
                '--pairs',
                '20',
                '--quiet',
            ]
        )
        == 0
    )
    summary = json.loads((tmp_path / 'c' / 'compare.json').read_text())
    assert [(r['scene'], r['method']) for r in summary['rows']] == [
        ('sim', m) for m in ('sar', 'ra', 'ra-paper', 'cfar')
    ]
    assert set(summary['sar_beats_baselines']['sim']) == {
        'chamfer',
        'rol',
        'values',
        'rol_difference',
    }
    text = (tmp_path / 'c' / 'compare.md').read_text()
    assert (
        text.count('| sim | cfar |') == 3 and 'RoL' in text and 'CD [m]' in text
    )  # fidelity, planning, paired
    paired = summary['paired_with_sar']['sim']
    assert set(paired) == {'ra', 'ra-paper', 'cfar'} and paired['ra']['pairs'] == 20
    assert 'on the same pairs' in text
    assert (tmp_path / 'c' / 'sim' / 'compare.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    for method in ('sar', 'ra', 'ra-paper', 'cfar'):
        assert (tmp_path / 'c' / 'sim' / method / 'map.yaml').is_file()
    capsys.readouterr()
    assert (
        cli(
            [
                'compare',
                str(corridor_run / 'sim'),
                '--out',
                str(tmp_path / 'd'),
                '--methods',
                'sar,lidar',
            ]
        )
        == 2
    )
    assert 'sar,lidar' in capsys.readouterr().err
    assert (
        cli(
            [
                'compare',
                str(SCENES / 'corridor.yaml'),
                '--out',
                str(tmp_path / 'e'),
                '--set',
                'sar.upsample=0',
            ]
        )
        == 2
    )
    assert (
        'sar.upsample' in capsys.readouterr().err and not (tmp_path / 'e').exists()
    )  # before simulating


def test_evaluate_reports_planning_metrics(corridor_run, capsys, tmp_path):
    assert (
        cli(
            [
                'evaluate',
                str(corridor_run / 'map' / 'map.yaml'),
                '--gt',
                str(corridor_run / 'sim' / 'gt' / 'map.yaml'),
                '--pairs',
                '40',
                '--png',
                str(tmp_path / 'paths.png'),
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert 0.0 <= out['rol'] <= 1.0 and 0.0 <= out['lor'] <= 1.0 and out['pairs'] == 40
    assert (tmp_path / 'paths.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    gt_yaml = str(corridor_run / 'sim' / 'gt' / 'map.yaml')
    assert (
        cli(
            [
                'evaluate',
                str(corridor_run / 'map' / 'map.yaml'),
                '--gt',
                gt_yaml,
                '--pairs',
                '40',
                '--against',
                gt_yaml,
            ]
        )
        == 0
    )  # the map against the ground truth itself, pair by pair
    paired = json.loads(capsys.readouterr().out)['paired']
    assert paired['b'] == gt_yaml and paired['pairs'] == 40
    assert (
        paired['rol_b'] == paired['lor_b'] == 1.0
        and paired['rol_a_only'] == paired['lor_a_only'] == 0
    )
    for key in ('rol', 'lor'):  # every pair the radar map gets wrong is discordant
        assert paired[f'{key}_b_only'] == round((1.0 - paired[f'{key}_a']) * 40)


def test_tune_sweeps_a_parameter_and_reports_each_value(corridor_run, tmp_path, capsys):
    assert (
        cli(
            [
                'tune',
                str(corridor_run / 'sim'),
                '--param',
                'occupancy.sigma_a',
                '--values',
                '2,40',
                '--gt',
                str(corridor_run / 'sim' / 'gt' / 'map.yaml'),
                '--out',
                str(tmp_path / 't'),
                '--pairs',
                '0',
                '--quiet',
            ]
        )
        == 0
    )
    summary = json.loads((tmp_path / 't' / 'tune.json').read_text())
    rows = summary['rows']
    assert [r['value'] for r in rows] == [2.0, 40.0]
    best = max(rows, key=lambda r: r['fscore'])  # the plateau, by hand
    assert summary['plateau']['best_value'] == best['value']
    assert summary['plateau']['values'] == [
        r['value'] for r in rows if r['fscore'] >= best['fscore'] - 0.02
    ]
    assert 'plateau (F >= ' in (tmp_path / 't' / 'tune.md').read_text()
    assert (
        rows[1]['precision'] > rows[0]['precision']
    )  # a larger sigma_a marks fewer noise cells occupied
    with pytest.raises(SystemExit):
        cli(['tune'])
    assert (
        cli(['tune', str(corridor_run / 'sim'), '--out', str(tmp_path / 'c'), '--method', 'cfar'])
        == 2
    )
    assert (
        cli(['tune', str(corridor_run / 'sim'), '--out', str(tmp_path / 'c'), '--values', '1,2'])
        == 2
    )  # no --gt
    capsys.readouterr()
    assert (
        cli(
            [
                'tune',
                str(corridor_run / 'sim'),
                '--out',
                str(tmp_path / 'c'),
                '--set',
                'sar.upsample=x',
            ]
        )
        == 2
    )
    assert "--set sar.upsample: expected int, found 'x'" in capsys.readouterr().err
    assert (
        cli(
            [
                'tune',
                str(corridor_run / 'sim'),
                '--out',
                str(tmp_path / 'v'),
                '--values',
                '5,loud',
                '--gt',
                str(corridor_run / 'sim' / 'gt' / 'map.yaml'),
            ]
        )
        == 2
    )
    assert "--values occupancy.sigma_a: expected float, found 'loud'" in capsys.readouterr().err
    assert not (tmp_path / 'v').exists()  # refused before anything was mapped
    assert (
        cli(
            [
                'tune',
                str(corridor_run / 'sim'),
                '--out',
                str(tmp_path / 's'),
                '--set',
                'occupancy.delay_frames=3',
                '--quiet',
            ]
        )
        == 0
    )  # estimate only, mapped with the override
    recorded = yaml.safe_load((tmp_path / 's' / 'recorded' / 'config.yaml').read_text())
    assert recorded['occupancy']['delay_frames'] == 3 != MapperConfig().occupancy.delay_frames


def test_walls_stay_opaque_over_a_long_run(tmp_path):
    """
    Over a long run every oblique frame counts a wall cell.

    Most without its echo (with the paper's mean normalisation they dilute it); the default sigma_a
    must still stop the rays there (the failure the fidelity metrics do not see).
    """
    assert (
        cli(
            [
                'simulate',
                str(SCENES / 'corridor.yaml'),
                '--out',
                str(tmp_path / 'sim'),
                '--duration',
                '12',
                '--loops',
                '2',
                '--radars',
                'radar0',
                '--no-bag',
                '--quiet',
            ]
        )
        == 0
    )
    assert cli(['map', str(tmp_path / 'sim'), '--out', str(tmp_path / 'map'), '--quiet']) == 0
    est = read_map_server(tmp_path / 'map' / 'map.yaml')
    rows, cols = np.nonzero(est.probability == 0.0)
    y = est.centres(rows, cols)[:, 1]
    assert len(y) > 1000  # radar0 sees the corridor's left half as free
    assert np.mean(np.abs(y) > 1.65) <= 0.02, (
        f'{np.sum(np.abs(y) > 1.65)} of {len(y)} free cells behind walls'
    )


def test_compare_reuses_a_run_only_when_it_was_made_as_asked(corridor_run, tmp_path, capsys):
    """
    Chirp loops, duration and the scene itself must match before a run is mapped again.

    Here the scene differs by its seed.
    """
    (tmp_path / 'corridor').mkdir()
    (tmp_path / 'corridor' / 'sim').symlink_to(corridor_run / 'sim')  # 4 s at 4 loops, seed 1
    args = ['--out', str(tmp_path), '--methods', 'sar,ra', '--pairs', '10', '--quiet']
    corridor = str(SCENES / 'corridor.yaml')
    assert cli(['compare', corridor, *args, '--loops', '8', '--duration', '4']) == 2
    assert 'at 4 chirp loops, --loops asks for 8' in capsys.readouterr().err
    assert cli(['compare', corridor, *args, '--loops', '4']) == 2
    assert 'of --duration 4.0 s, this call asks for None' in capsys.readouterr().err
    reseeded = tmp_path / 'corridor.yaml'
    reseeded.write_text((SCENES / 'corridor.yaml').read_text().replace('seed: 1\n', 'seed: 2\n'))
    assert cli(['compare', str(reseeded), *args, '--loops', '4', '--duration', '4']) == 2
    assert "simulated with seed 1; this call's scene, from" in capsys.readouterr().err
    assert cli(['compare', corridor, *args, '--loops', '4', '--duration', '4']) == 0
    assert 'corridor: reusing the run in' in capsys.readouterr().err


def test_compare_across_seeds_simulates_each_seed_and_summarises_them(tmp_path, capsys):
    out = tmp_path / 'c'
    assert (
        cli(
            [
                'compare',
                str(SCENES / 'corridor.yaml'),
                '--seeds',
                '5,6',
                '--duration',
                '2',
                '--loops',
                '2',
                '--out',
                str(out),
                '--methods',
                'sar,ra,cfar',
                '--pairs',
                '10',
                '--quiet',
            ]
        )
        == 0
    )
    summary = json.loads((out / 'compare.json').read_text())
    assert [(r['scene'], r['method']) for r in summary['rows']] == [
        (f'corridor_s{s}', m) for s in (5, 6) for m in ('sar', 'ra', 'cfar')
    ]
    for seed in (5, 6):
        assert (
            json.loads((out / f'corridor_s{seed}' / 'sim' / 'simulated.json').read_text())['seed']
            == seed
        )
    frames = [Capture(out / f'corridor_s{s}' / 'sim' / 'radar0').frame(3) for s in (5, 6)]
    assert not np.array_equal(*frames)  # the seed reached the noise
    spread = {e['method']: e for e in summary['across_seeds']}
    assert set(spread) == {'sar', 'ra', 'cfar'} and spread['sar']['seeds'] == [5, 6]
    for method, e in spread.items():
        cd = [r['chamfer'] for r in summary['rows'] if r['method'] == method]
        assert e['chamfer']['mean'] == pytest.approx((cd[0] + cd[1]) / 2)
        assert e['chamfer']['std'] == pytest.approx(
            abs(cd[0] - cd[1]) / np.sqrt(2)
        )  # sample std of two values
    wins = summary['sar_beats_baselines']
    assert spread['sar']['sar_best_chamfer'] == sum(
        wins[f'corridor_s{s}']['chamfer'] for s in (5, 6)
    )
    assert 'Across seeds' in (out / 'compare.md').read_text()
    capsys.readouterr()
    for bad in ('5,5', 'five'):
        assert (
            cli(['compare', str(SCENES / 'corridor.yaml'), '--seeds', bad, '--out', str(out)]) == 2
        )
        assert '--seeds must' in capsys.readouterr().err
    assert (
        cli(['compare', str(out / 'corridor_s5' / 'sim'), '--seeds', '5', '--out', str(out)]) == 2
    )
    assert 'not run folders' in capsys.readouterr().err


def test_compare_verdict_beats_strictly_and_names_a_tie():
    """
    SAR 'best' means below both baselines' Chamfer and above both RoL.

    Equal to the best is a tie, not a win.
    """
    from rpm_ros.cli.compare import _verdict_line, _verdicts

    rows = [
        {'scene': 's', 'method': m, 'chamfer': cd, 'rol': rol, 'rol_ok': ok, 'pairs': 200}
        for m, cd, rol, ok in (
            ('sar', 0.30, 1.0, 200), ('ra', 0.25, 1.0, 200), ('cfar', 0.90, 0.1, 20)
        )
    ]
    v = _verdicts(rows)['s']
    assert (v['chamfer'], v['rol']) == (False, False)
    assert 'on CD: no (' in _verdict_line('s', v) and 'on RoL: no, tied (' in _verdict_line('s', v)
    assert 'ra +0.000 (95 %: -0.019 to +0.019, not distinguishable)' in _verdict_line('s', v)
    assert 'cfar +0.900 (95 %: +0.847 to +0.934)' in _verdict_line(
        's', v
    )  # by hand; far apart: no remark
    rows[1].update(chamfer=0.35, rol=0.995, rol_ok=199)
    v = _verdicts(rows)['s']
    assert (v['chamfer'], v['rol']) == (True, True) and 'on CD: yes' in _verdict_line('s', v)
    assert 'ra +0.005 (95 %: -0.014 to +0.028, not distinguishable)' in _verdict_line(
        's', v
    )  # one pair in 200
    with pytest.raises(ValueError, match='a verdict needs SAR and a baseline'):
        _verdicts(rows[:1])  # SAR alone beats nobody


def test_a_run_mapped_in_two_halves_with_a_restart_between_equals_the_run_mapped_at_once(
    corridor_run, tmp_path
):
    sim, state = str(corridor_run / 'sim'), str(tmp_path / 'state.npz')
    assert (
        cli(
            [
                'map',
                sim,
                '--out',
                str(tmp_path / 'first'),
                '--until',
                '2',
                '--save-state',
                state,
                '--quiet',
            ]
        )
        == 0
    )
    first = json.loads((tmp_path / 'first' / 'stats.json').read_text())['frames_used']
    assert cli(['map', sim, '--out', str(tmp_path / 'second'), '--resume', state, '--quiet']) == 0
    second = json.loads((tmp_path / 'second' / 'stats.json').read_text())['frames_used']
    whole = json.loads((corridor_run / 'map' / 'stats.json').read_text())['frames_used']
    assert all(
        first[r] > 0 and first[r] + second[r] == whole[r] for r in whole
    )  # every frame once
    resumed, at_once = (
        read_npz(tmp_path / 'second' / 'map.npz'),
        read_npz(corridor_run / 'map' / 'map.npz'),
    )
    np.testing.assert_array_equal(resumed.probability, at_once.probability)
    with (
        np.load(tmp_path / 'second' / 'map.npz') as a,
        np.load(corridor_run / 'map' / 'map.npz') as b,
    ):
        np.testing.assert_array_equal(a['sar_amplitude'], b['sar_amplitude'])


def test_a_state_is_resumed_only_with_the_settings_it_was_made_with(
    corridor_run, tmp_path, capsys
):
    import yaml as _yaml

    sim, state = str(corridor_run / 'sim'), str(tmp_path / 'state.npz')
    assert (
        cli(
            [
                'map',
                sim,
                '--out',
                str(tmp_path / 'a'),
                '--until',
                '1',
                '--save-state',
                state,
                '--quiet',
            ]
        )
        == 0
    )
    config = tmp_path / 'c.yaml'
    doc = _yaml.safe_load((tmp_path / 'a' / 'config.yaml').read_text())
    doc['occupancy']['fov_deg'] = 20.0
    config.write_text(_yaml.safe_dump(doc))
    capsys.readouterr()
    assert (
        cli(['map', sim, '--out', str(tmp_path / 'b'), '--resume', state, '--config', str(config)])
        == 2
    )
    assert 'occupancy.fov_deg: state 15.0, now 20.0' in capsys.readouterr().err
    assert (
        cli(['map', sim, '--out', str(tmp_path / 'b'), '--resume', str(tmp_path / 'none.npz')])
        == 2
    )
    assert 'no mapper state file' in capsys.readouterr().err
    assert (
        cli(['map', sim, '--out', str(tmp_path / 'b'), '--resume', state, '--sigma-a', 'auto'])
        == 2
    )
