"""
The offline mapper on a small simulated corridor.

Maps where the walls are, from folders and bags alike.
"""

from dataclasses import replace
import json
from pathlib import Path

import numpy as np
import pytest
from rpm_ros.baselines.ra_paper import REFERENCE_OCCUPANCY, reference_sigma
from rpm_ros.cli import main as cli
from rpm_ros.config import MapperConfig
from rpm_ros.evaluation.fidelity import fidelity
from rpm_ros.io.map_files import read_map_server, read_npz
from rpm_ros.io.run_input import open_input
from rpm_ros.offline import PROJECTORS
from rpm_ros.radar.capture import Capture
import yaml


# the simple scenes (walls along the path, nothing behind them): quick runs of clean geometry
SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes' / 'simple'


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
    # the kernel's time summed over the frames, which PROJECTORS threads project side by side
    assert 0 < stats['stage_seconds']['kernel'] < PROJECTORS * stats['seconds']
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
    # the poses from the bag's doubles against the CSV's nanometres: float32 sums may round apart
    np.testing.assert_allclose(a.probability, b.probability, atol=1e-5, equal_nan=True)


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


def _chance_precision(gt, radar_map, n: int, trials: int = 20) -> float:
    """Return the mean precision of ``n`` occupied cells drawn at random where the map is known."""
    known = np.flatnonzero(~np.isnan(radar_map.probability.ravel()))
    rng = np.random.default_rng(0)
    out = []
    for _ in range(trials):
        p = np.where(np.isnan(radar_map.probability), np.nan, 0.1).ravel()
        p[rng.choice(known, n, replace=False)] = 0.9
        drawn = replace(radar_map, probability=p.reshape(radar_map.probability.shape))
        out.append(fidelity(gt, drawn)['precision'])
    return float(np.mean(out))


def test_the_papers_range_azimuth_maps_the_run_with_its_references_sigma_and_settings(
    corridor_run, tmp_path
):
    out = tmp_path / 'ra-paper'
    args = ['map', str(corridor_run / 'sim'), '--method', 'ra-paper', '--sigma-a', 'auto']
    assert cli([*args, '--out', str(out), '--quiet']) == 0
    stats = json.loads((out / 'stats.json').read_text())
    samples = open_input(corridor_run / 'sim').setups[0].profile.num_samples
    assert stats['sigma_a_estimate'] == {'sigma_a': reference_sigma(samples), 'rule': 'reference'}
    config = yaml.safe_load((out / 'config.yaml').read_text())['occupancy']
    assert config['sigma_a'] == pytest.approx(reference_sigma(samples))
    assert {k: config[k] for k in REFERENCE_OCCUPANCY} == REFERENCE_OCCUPANCY
    assert stats['dropped_last'] == 2 and set(stats['skipped_before_moving']) == {
        'radar0', 'radar1'
    }
    gt = read_npz(corridor_run / 'sim' / 'gt' / 'map.npz')
    radar_map = read_map_server(out / 'map.yaml')
    metrics = fidelity(gt, radar_map)
    assert metrics['n_map'] > 10
    assert metrics['precision'] > _chance_precision(gt, radar_map, metrics['n_map']) + 0.1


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
    radar_map = read_map_server(tmp_path / 'cfar' / 'map.yaml')
    metrics = fidelity(gt, radar_map)
    assert metrics['n_map'] > 30
    assert metrics['precision'] > _chance_precision(gt, radar_map, metrics['n_map']) + 0.05
    points = np.load(tmp_path / 'cfar' / 'points.npz')
    assert set(points) == {'x', 'y', 'z', 'snr', 'doppler', 'stamp_index'}
    assert (
        len(points['x'])
        == json.loads((tmp_path / 'cfar' / 'stats.json').read_text())['points']
        > 100
    )
    assert np.all(np.abs(points['z']) <= 0.5 + 1e-9)  # the height band


@pytest.mark.parametrize('method', ['sar', 'sar-paper'])
def test_replayed_sweep_gives_exactly_the_maps_of_full_runs(corridor_run, tmp_path, method):
    """Each value's replayed map is the full run's at that value, with the method's own rules."""
    gt = str(corridor_run / 'sim' / 'gt' / 'map.yaml')
    values = ('5', '20') if method == 'sar' else ('0.5', '2')
    assert (
        cli(
            [
                'tune',
                str(corridor_run / 'sim'),
                '--method',
                method,
                '--values',
                ','.join(values),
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
    for value in values:
        assert (
            cli(
                [
                    'map',
                    str(corridor_run / 'sim'),
                    '--method',
                    method,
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


def test_map_set_overrides_a_parameter_and_names_a_bad_one(corridor_run, tmp_path, capsys):
    out = tmp_path / 'set'
    args = ['map', str(corridor_run / 'sim'), '--out', str(out), '--quiet']
    assert cli([*args, '--set', 'occupancy.seen_sigma_a=90', '--sigma-a', '12']) == 0
    used = yaml.safe_load((out / 'config.yaml').read_text())['occupancy']
    assert used['seen_sigma_a'] == 90.0 and used['sigma_a'] == 12.0
    assert MapperConfig().occupancy.seen_sigma_a != 90.0  # so the override is what set it
    assert cli([*args, '--set', 'occupancy.seen_sigma=60']) == 2
    assert "--set 'occupancy.seen_sigma=60': expected PARAM=VALUE" in capsys.readouterr().err


def test_the_offline_mapper_overlapping_frames_maps_exactly_as_one_frame_after_another(
    corridor_run, tmp_path
):
    """
    ``map`` back-projects two frames at once while one is added: the same map bit for bit.

    Against :meth:`SarMethod.integrate` frame by frame in stamp order, with a frame whose poses
    fail in the middle (dropped by both, the rest mapped). ``map`` hands the range FFT the
    recorded int16 I/Q, the reference complex64 frames.
    """
    from rpm_ros.errors import PoseError
    from rpm_ros.io.run_input import open_input
    from rpm_ros.offline import map_run
    from rpm_ros.methods.sar import SarMethod
    from rpm_ros.poses.chirp_poses import chirp_radar_poses

    sim = corridor_run / 'sim'
    run = open_input(sim, None, None)
    config = replace(run.params.config, sar=replace(run.params.config.sar, backend='grouped'))
    every = list(run.frames())
    frames = [f for f in every if f.stamp <= every[0].stamp + 0.9]
    bad, track = frames[9], run.track  # odometry missing for 0.6 s around one frame
    keep = np.abs(track.stamps - bad.stamp) > 0.3
    holed = type(track)(track.stamps[keep], track.positions[keep], track.quaternions[keep])
    setups = {s.name: s for s in run.setups}
    reference = SarMethod(config, run.setups)
    dropped = 0
    for ref in frames:
        s = setups[ref.radar]
        try:
            poses = chirp_radar_poses(
                holed, ref.stamp, s.profile, s.body_T_radar, config.pose.max_gap,
                config.pose.time_offset, config.pose.interpolation,
            )
        except PoseError:
            dropped += 1
            continue
        reference.integrate(ref.radar, ref.load(), poses)
    reference.flush()
    assert dropped >= 1

    from rpm_ros import offline

    def holed_input(*args, **kwargs):
        opened = open_input(*args, **kwargs)
        opened.track = holed
        return opened

    mp = pytest.MonkeyPatch()
    mp.setattr(offline, 'open_input', holed_input)
    try:
        stats = map_run(sim, tmp_path / 'map', config=config, until=0.9)
    finally:
        mp.undo()
    assert len(stats['frames_dropped']) == dropped
    got = read_npz(tmp_path / 'map' / 'map.npz')
    want = reference.grid()
    np.testing.assert_array_equal(got.probability, want.probability)


def test_sar_paper_maps_as_sar_with_the_papers_update_and_says_so_in_its_config(
    corridor_run, tmp_path
):
    """``--method sar-paper`` is ``sar`` with the paper's five occupancy settings, bit for bit."""
    from rpm_ros.methods.sar import PAPER_OCCUPANCY

    sim = str(corridor_run / 'sim')
    common = ['--until', '1.5', '--quiet']
    paper_run = ['map', sim, '--out', str(tmp_path / 'paper'), '--method', 'sar-paper']
    assert cli([*paper_run, *common]) == 0
    by_hand = [f'--set=occupancy.{k}={str(v).lower()}' for k, v in PAPER_OCCUPANCY.items()]
    assert cli(['map', sim, '--out', str(tmp_path / 'hand'), *by_hand, *common]) == 0
    assert cli(['map', sim, '--out', str(tmp_path / 'sar'), *common]) == 0
    paper, hand, sar = (np.load(tmp_path / m / 'map.npz') for m in ('paper', 'hand', 'sar'))
    for key in ('logodds', 'counts', 'sar_amplitude'):
        np.testing.assert_array_equal(paper[key], hand[key])
    stats = {m: json.loads((tmp_path / m / 'stats.json').read_text()) for m in ('paper', 'sar')}
    assert stats['paper']['frames_used'] == stats['sar']['frames_used']  # the same frames into M
    assert stats['paper']['map']['sar_bytes'] == stats['sar']['map']['sar_bytes']
    assert paper['logodds'].shape != sar['logodds'].shape or not np.array_equal(
        paper['logodds'], sar['logodds'], equal_nan=True
    )  # another occupancy update
    written = yaml.safe_load((tmp_path / 'paper' / 'config.yaml').read_text())['occupancy']
    assert {k: written[k] for k in PAPER_OCCUPANCY} == PAPER_OCCUPANCY
