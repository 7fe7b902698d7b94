"""
The offline tools on a small simulated corridor: evaluate, compare and tune.

Their tables and files hold what they say, from the runs they were given.
"""

import json
from pathlib import Path

import numpy as np
import pytest
from rpm_ros.cli import main as cli
from rpm_ros.config import MapperConfig
from rpm_ros.methods import COMPARED
from rpm_ros.radar.capture import Capture
import yaml


# the simple scenes (walls along the path, nothing behind them): quick runs of clean geometry
SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes' / 'simple'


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
    name = corridor_run.name  # a comparison's OUT/<name>/sim goes by <name>
    assert [(r['scene'], r['method']) for r in summary['rows']] == [
        (name, m) for m in COMPARED
    ]
    assert set(summary['sar_beats_baselines'][name]) == {
        'chamfer',
        'rol',
        'values',
        'rol_difference',
    }
    text = (tmp_path / 'c' / 'compare.md').read_text()
    assert (
        text.count(f'| {name} | cfar |') == 3 and 'RoL' in text and 'CD [m]' in text
    )  # fidelity, planning, paired
    paired = summary['paired_with_sar'][name]
    assert set(paired) == set(COMPARED) - {'sar'} and paired['ra']['pairs'] == 20
    assert 'on the same pairs' in text
    assert (tmp_path / 'c' / name / 'compare.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    for method in COMPARED:
        assert (tmp_path / 'c' / name / method / 'map.yaml').is_file()
    capsys.readouterr()
    run = str(corridor_run / 'sim')
    assert cli(['compare', run, run, '--out', str(tmp_path / 'twice'), '--quiet']) == 2
    assert f"would both be named '{name}'" in capsys.readouterr().err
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


def test_a_seen_sigma_a_sweep_reports_the_recent_images_echoes(corridor_run, tmp_path):
    gt = corridor_run / 'sim' / 'gt' / 'map.yaml'
    args = ['tune', str(corridor_run / 'sim'), '--param', 'occupancy.seen_sigma_a']
    args += ['--values', '30,120', '--gt', str(gt), '--out', str(tmp_path / 't')]
    assert cli(args + ['--pairs', '0', '--quiet']) == 0
    summary = json.loads((tmp_path / 't' / 'tune.json').read_text())
    seen = summary['seen_echoes']
    assert seen['rays'] > 50 and seen['median_ray_peak'] > seen['median_blur'] > 0
    md = (tmp_path / 't' / 'tune.md').read_text()
    assert f"median ray peak {seen['median_ray_peak']:.3g}" in md
    assert [r['value'] for r in summary['rows']] == [30.0, 120.0]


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
    sweep = ['--param', 'occupancy.p_hit', '--values', '0.9', '--method', 'ra-paper']
    gt = ['--gt', str(corridor_run / 'sim' / 'gt' / 'map.yaml')]
    assert cli(['tune', str(corridor_run / 'sim'), '--out', str(tmp_path / 'v'), *sweep, *gt]) == 2
    assert "ra-paper method maps with its reference's occupancy.p_hit" in capsys.readouterr().err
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
    from rpm_ros.evaluation.comparison import verdict_line, verdicts

    rows = [
        {'scene': 's', 'method': m, 'chamfer': cd, 'rol': rol, 'rol_ok': ok, 'pairs': 200}
        for m, cd, rol, ok in (
            ('sar', 0.30, 1.0, 200), ('ra', 0.25, 1.0, 200), ('cfar', 0.90, 0.1, 20)
        )
    ]
    v = verdicts(rows)['s']
    assert (v['chamfer'], v['rol']) == (False, False)
    assert 'on CD: no (' in verdict_line('s', v) and 'on RoL: no, tied (' in verdict_line('s', v)
    assert 'ra +0.000 (95 %: -0.019 to +0.019, not distinguishable)' in verdict_line('s', v)
    assert 'cfar +0.900 (95 %: +0.847 to +0.934)' in verdict_line(
        's', v
    )  # by hand; far apart: no remark
    rows[1].update(chamfer=0.35, rol=0.995, rol_ok=199)
    v = verdicts(rows)['s']
    assert (v['chamfer'], v['rol']) == (True, True) and 'on CD: yes' in verdict_line('s', v)
    assert 'ra +0.005 (95 %: -0.014 to +0.028, not distinguishable)' in verdict_line(
        's', v
    )  # one pair in 200
    with pytest.raises(ValueError, match='a verdict needs SAR and a baseline'):
        verdicts(rows[:1])  # SAR alone beats nobody


def test_the_mean_over_scenes_is_each_methods_average_beside_which_the_papers_table_stands():
    from rpm_ros.evaluation.comparison import mean_table, scene_means

    def row(scene, method, cd, f, rol):
        return {'scene': scene, 'method': method, 'chamfer': cd, 'fscore': f, 'rol': rol,
                'lor': 0.5, 'false_free': 0.01}

    rows = [row('a', 'sar', 0.4, 0.7, 0.9), row('a', 'ra', 1.0, 0.5, 0.6),
            row('b', 'sar', 0.6, 0.5, 1.0), row('b', 'ra', 2.0, 0.3, 0.4)]
    means = scene_means(rows)
    assert [m['method'] for m in means] == ['sar', 'ra'] and means[0]['scenes'] == 2
    assert means[0]['chamfer'] == pytest.approx(0.5) and means[1]['fscore'] == pytest.approx(0.4)
    assert means[1]['rol'] == pytest.approx(0.5)
    assert '| ra | 2 | 1.500 | 0.400 | 0.500 | 0.500 | 0.010 |' in mean_table(means)
