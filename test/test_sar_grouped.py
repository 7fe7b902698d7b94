"""The accelerated (grouped) back-projection maps a run as well as the exact one."""

from pathlib import Path

import numpy as np
from rpm_ros.cli import main as cli
from rpm_ros.config import REAL_TIME_SAR
from rpm_ros.evaluation.fidelity import fidelity
from rpm_ros.io.map_files import read_map_server, read_npz
import yaml


# the simple scenes (walls along the path, nothing behind them): quick runs of clean geometry
SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes' / 'simple'


def _map(sim: Path, out: Path, backend: str, **sar) -> dict:
    config = {'sar': {'backend': backend, 'group_loops': 16, **sar}}
    (out.parent / f'{out.name}.yaml').write_text(yaml.safe_dump(config))
    assert (
        cli(
            [
                'map',
                str(sim),
                '--out',
                str(out),
                '--config',
                str(out.parent / f'{out.name}.yaml'),
                '--quiet',
            ]
        )
        == 0
    )
    gt = read_npz(sim / 'gt' / 'map.npz')
    return fidelity(gt, read_map_server(out / 'map.yaml'))


def test_grouped_back_projection_maps_within_0_02_fscore_and_0_05_m_chamfer_of_exact(tmp_path):
    # 32 loops: two groups of 16 per frame, so the group bookkeeping is exercised, not one group
    # per frame
    assert (
        cli(
            [
                'simulate',
                str(SCENES / 'corridor.yaml'),
                '--out',
                str(tmp_path / 'sim'),
                '--duration',
                '4',
                '--loops',
                '32',
                '--radars',
                'radar0',
                '--no-bag',
                '--quiet',
            ]
        )
        == 0
    )
    exact = _map(tmp_path / 'sim', tmp_path / 'exact', 'exact')
    fast = _map(tmp_path / 'sim', tmp_path / 'grouped', 'grouped')
    # the comparison is between real maps: 4 s at 1 m/s shows about 4 m of one wall, some 40 cells
    # one row thick
    assert exact['precision'] > 0.8 and exact['n_map'] >= 25
    assert abs(fast['fscore'] - exact['fscore']) <= 0.02, (fast, exact)
    assert abs(fast['chamfer'] - exact['chamfer']) <= 0.05, (fast, exact)
    # cell by cell: the grouped map's walls are the exact map's walls
    same = fidelity(
        read_map_server(tmp_path / 'exact' / 'map.yaml'),
        read_map_server(tmp_path / 'grouped' / 'map.yaml'),
    )
    assert same['fscore'] >= 0.9, same
    # the SAR images themselves agree (the scores could otherwise match by chance)
    with (
        np.load(tmp_path / 'exact' / 'map.npz') as a,
        np.load(tmp_path / 'grouped' / 'map.npz') as b,
    ):
        ea, fa = a['sar_amplitude'], b['sar_amplitude']
    assert ea.shape == fa.shape
    ser = 10 * np.log10(np.sum(ea**2) / np.sum((fa - ea) ** 2))
    assert ser > 25, f'grouped SAR amplitude vs exact: {ser:.1f} dB'
    # the real-time setting (README): whole-frame groups (here 32 loops, by an FFT) on the range
    # spectrum without zero padding, against exact with it
    # (this short run's Chamfer is mostly the unseen far corridor, so it moves with the map's
    # extent by a cell:
    # no worse than exact by 0.05 m, and cell by cell the same walls)
    quick = _map(tmp_path / 'sim', tmp_path / 'grouped_up1', **REAL_TIME_SAR)
    assert abs(quick['fscore'] - exact['fscore']) <= 0.02, (quick, exact)
    assert quick['chamfer'] <= exact['chamfer'] + 0.05, (quick, exact)
    same_quick = fidelity(
        read_map_server(tmp_path / 'exact' / 'map.yaml'),
        read_map_server(tmp_path / 'grouped_up1' / 'map.yaml'),
    )
    assert same_quick['fscore'] >= 0.9, same_quick
    print(
        f'exact {exact}\ngrouped {fast}\ngrouped, upsample 1 {quick}\ngrouped vs exact {same}\n'
        f'SAR amplitude SER {ser:.1f} dB'
    )


def _moving_frame(speed: float, loops: int, targets=None, grid=(-2.5, 2.5, 0.5, 6.5, 0.1)):
    """
    Return a simulated frame.

    Of point targets (default three) seen by a radar moving at ``speed`` [m/s] along x, and the
    cells of ``grid`` (x from, x to, y from, y to, step [m]).
    """
    from rpm_ros.poses.se3 import apply, rot_z, transform
    from rpm_ros.radar.antenna import rx_positions, tx_positions
    from rpm_ros.radar.profile import ChirpProfile
    from rpm_ros.radar.range_fft import range_spectrum
    from rpm_ros.sim.fmcw import synthesize

    profile = ChirpProfile(num_loops=loops)
    t = profile.chirp_start_times()
    poses = transform(rot_z(np.full(t.shape, np.pi / 2)), np.stack([speed * t, 0 * t, 0 * t], -1))
    if targets is None:
        targets = np.array(
            [[0.4, 1.0, 0.0], [-1.5, 3.0, 0.0], [2.2, 0.8, 0.0]]
        )  # the last one near the motion axis
    tx, rx = apply(poses, tx_positions()), apply(poses[:, :, None], rx_positions())
    raw = synthesize(profile, tx, rx, targets, targets, np.linspace(20.0, 40.0, len(targets)))
    spec = range_spectrum(raw, upsample=2).reshape(-1, profile.num_samples * 2)
    n = spec.shape[0]
    origin = poses[loops // 2, 6][:3, 3]
    tx = (np.broadcast_to(tx[:, :, None], rx.shape).reshape(n, 3) - origin).astype(np.float32)
    rx = (rx.reshape(n, 3) - origin).astype(np.float32)
    x0, x1, y0, y1, step = grid
    g = np.mgrid[x0:x1:step, y0:y1:step].reshape(2, -1).T
    cells = np.c_[g, np.zeros(len(g))].astype(np.float32) - origin.astype(np.float32)
    return profile, spec, tx, rx, cells


def test_grouped_kernel_matches_exact_for_uneven_groups_and_fast_motion(c_kernel_target):
    """
    20 loops in groups of 8 (8, 8, 4).

    At 3 m/s the per-loop phase step of the target near the motion axis passes half a turn (0.8
    turns per loop), where a Doppler axis folded modulo one turn would flip the sign of even
    groups.
    """
    from rpm_ros.radar.profile import SPEED_OF_LIGHT
    from rpm_ros.sar import exact as exact_kernel, grouped

    for speed in (1.0, 3.0):
        profile, spec, tx, rx, cells = _moving_frame(speed, 20)
        inv_bin = 1 / profile.range_bin_spacing(2)
        turns = 2 * profile.centre_sample_freq / SPEED_OF_LIGHT
        exact = exact_kernel.backproject(spec, tx, rx, cells, inv_bin, turns, threads=2)
        fast = grouped.backproject_grouped(
            spec, tx, rx, cells, inv_bin, turns, loops=20, group=8, oversample=4, threads=2
        )
        ser = 10 * np.log10(np.sum(np.abs(exact) ** 2) / np.sum(np.abs(fast - exact) ** 2))
        assert ser > 25, f'{c_kernel_target}, {speed} m/s: grouped against exact {ser:.1f} dB'
        # each antenna's legs shared over its slots and RX: the same sums to float32 rounding
        shared = grouped.backproject_grouped(
            spec, tx, rx, cells, inv_bin, turns, 20, 8, 4, threads=2, layout=(12, 16)
        )
        same = 10 * np.log10(np.sum(np.abs(fast) ** 2) / np.sum(np.abs(shared - fast) ** 2))
        assert same > 70, f'{c_kernel_target}, {speed} m/s: shared legs {same:.1f} dB apart'


def test_slow_time_fft_tabulates_the_direct_sums_table(c_kernel_target):
    """
    40 loops in groups of 32 (32, 8): the FFT of 128 points and the direct sums agree.

    Where the build has no FFT (no AVX2), asking for it is an error that says so and ``auto``
    takes the sums.
    """
    from rpm_ros.radar.profile import SPEED_OF_LIGHT
    from rpm_ros.sar import grouped

    profile, spec, tx, rx, cells = _moving_frame(1.0, 40)
    inv_bin = 1 / profile.range_bin_spacing(2)
    turns = 2 * profile.centre_sample_freq / SPEED_OF_LIGHT

    def project(dft):
        return grouped.backproject_grouped(
            spec, tx, rx, cells, inv_bin, turns, 40, 32, 4, threads=2, layout=(12, 16), dft=dft
        )

    def agreement(a, b):  # [dB], infinite where equal
        with np.errstate(divide='ignore'):
            return 10 * np.log10(np.sum(np.abs(a) ** 2) / np.sum(np.abs(b - a) ** 2))

    direct = project('direct')
    assert np.abs(direct).max() > 100  # the targets are there
    try:
        fft = project('fft')
    except ValueError as exc:
        assert c_kernel_target != 'avx2' and 'no slow-time FFT of 128 points' in str(exc)
    else:
        assert c_kernel_target not in ('scalar', 'avx2-without-fma')
        assert agreement(direct, fft) > 100, f'{c_kernel_target}: FFT against direct sums'
    assert agreement(direct, project('auto')) > 100


def test_groups_shorten_near_the_radar_where_the_chord_bound_says():
    """
    On a straight, even path the departure is the chord's ``D^2 / (8 d)`` alone.

    Each group's displacement ``D = v (g - 1) T`` (T the loop period), its phase error
    ``turns D^2 / (8 d)``: the longest group within 1/16 turn, computed by hand.
    """
    from rpm_ros.radar.profile import ChirpProfile, SPEED_OF_LIGHT
    from rpm_ros.sar import grouped

    profile = ChirpProfile(num_loops=64)
    period = profile.chirp_start_times()[1, 0] - profile.chirp_start_times()[0, 0]
    turns = 2 * profile.centre_sample_freq / SPEED_OF_LIGHT
    speed = 1.0
    loop_x = speed * period * np.arange(64)
    antennas = np.array([[0.0, 0.03, 0.0], [0.0, -0.04, -0.066]])  # (2, 3): a TX and an RX
    p = antennas[None] + np.c_[loop_x, 0 * loop_x, 0 * loop_x][:, None]
    nearest = np.array([0.05, 0.2, 0.35, 0.8, 1.5, 3.0, 8.0])
    got = grouped.group_sizes(p[:, :1], p[:, 1:], 64, nearest, turns)
    expected = []
    for d in nearest:
        size = 64
        while size > 1 and turns * (speed * (size - 1) * period) ** 2 / (8 * d) > 1 / 16:
            size //= 2
        expected.append(size)
    assert got.tolist() == expected
    assert got[-1] == 64 and got[0] < 16  # whole frames far out, short groups close in
    # a path that bends (a turn of 1 m radius) departs from the chord: shorter groups
    yaw = speed * period * np.arange(64) / 1.0
    bent = np.stack([np.sin(yaw), 1.0 - np.cos(yaw), 0 * yaw], -1)[:, None] + antennas[None]
    assert (grouped.group_sizes(bent[:, :1], bent[:, 1:], 64, nearest, turns) <= got).all()
    assert grouped.group_sizes(bent[:, :1], bent[:, 1:], 64, nearest, turns)[-1] < 64


def test_whole_frame_groups_keep_cells_near_the_radar_in_focus():
    """
    Targets 0.3-0.6 m from a radar at 1 m/s: one group of 64 loops defocuses them.

    Over a frame (34.5 mm of travel) a leg's length at 0.3 m leaves the straight line by 0.5 mm,
    a third of a turn. The shortened groups near the radar keep the image's signal-to-error
    against exact back-projection above 15 dB there (2 Doppler points per unit, as the real-time
    setting); whole frames everywhere (no shortening) fall below 10 dB.
    """
    from rpm_ros.radar.profile import SPEED_OF_LIGHT
    from rpm_ros.sar import exact as exact_kernel, grouped

    targets = np.array([[0.1, 0.3, 0.0], [-0.25, 0.45, 0.0], [0.3, 0.6, 0.0]])
    profile, spec, tx, rx, cells = _moving_frame(
        1.0, 64, targets, grid=(-0.7, 0.7, 0.22, 0.8, 0.02)
    )
    inv_bin = 1 / profile.range_bin_spacing(2)
    turns = 2 * profile.centre_sample_freq / SPEED_OF_LIGHT
    exact = exact_kernel.backproject(
        spec, tx, rx, cells, inv_bin, turns, threads=2, layout=(12, 16)
    )

    def ser(tolerance):
        grouped.GROUP_TOLERANCE_TURNS, kept = tolerance, grouped.GROUP_TOLERANCE_TURNS
        try:
            got = grouped.backproject_grouped(
                spec, tx, rx, cells, inv_bin, turns, 64, 64, 2, threads=2, layout=(12, 16)
            )
        finally:
            grouped.GROUP_TOLERANCE_TURNS = kept
        return 10 * np.log10(np.sum(np.abs(exact) ** 2) / np.sum(np.abs(got - exact) ** 2))

    shortened, whole = ser(grouped.GROUP_TOLERANCE_TURNS), ser(1e9)
    assert shortened > 15 and whole < 10, (shortened, whole)
    # several group lengths in one frame, timed as one call of each stage
    from rpm_ros.stage_times import StageTimes

    stages = StageTimes()
    grouped.backproject_grouped(
        spec, tx, rx, cells, inv_bin, turns, 64, 64, 2, threads=2, layout=(12, 16), stages=stages
    )
    sizes = grouped.group_sizes(
        tx.reshape(64, -1, 3).astype(np.float64), rx.reshape(64, -1, 3).astype(np.float64), 64,
        np.linalg.norm(cells, axis=1) - 0.2, turns,
    )
    assert len(set(sizes.tolist())) > 1
    assert {k: c for k, (_, c) in stages.snapshot().items()} == {'group_dft': 1, 'kernel': 1}


def test_cells_needing_shorter_groups_share_one_table_at_the_shortest_length_they_need():
    """
    A frame at 1 m/s: 247 cells near the radar need 8, 16 or 32 loops, the rest whole frames.

    Three tables for those few cells cost more than one at 8 loops (their lookups are few), so
    they share one: no cell's group is longer than its own bound, and their image against exact
    back-projection is no worse than through a table per length.
    """
    from rpm_ros.radar.profile import SPEED_OF_LIGHT
    from rpm_ros.sar import exact as exact_kernel, grouped

    targets = np.array([[0.1, 0.3, 0.0], [-0.25, 0.45, 0.0], [0.4, 1.0, 0.0], [-1.0, 2.0, 0.0]])
    profile, spec, tx, rx, cells = _moving_frame(1.0, 64, targets, grid=(-2.5, 2.5, 0.2, 6.5, 0.1))
    inv_bin = 1 / profile.range_bin_spacing(2)
    turns = 2 * profile.centre_sample_freq / SPEED_OF_LIGHT
    txv, rxv = (a.reshape(64, -1, 3).astype(np.float64) for a in (tx, rx))
    r, bound = exact_kernel.cell_ranges(cells), exact_kernel.reach(txv, rxv)
    sizes = grouped.group_sizes(txv, rxv, 64, r - bound, turns)

    def plan(size, sel):
        return grouped._plan(
            txv, rxv, r[sel].min(), r[sel].max(), bound, inv_bin, turns, size, 2, spec.shape[1]
        )

    merged = grouped.merge_short_groups(sizes, plan, 192, 'auto')
    assert sorted(set(sizes.tolist())) == [8, 16, 32, 64]
    assert sorted(set(merged.tolist())) == [8, 64] and (merged <= sizes).all()
    assert (merged[sizes == 64] == 64).all()
    apart = sum(
        grouped.work(plan(s, np.flatnonzero(sizes == s)), int((sizes == s).sum()), 192, 'auto')
        for s in (8, 16, 32)
    )
    short = np.flatnonzero(sizes < 64)
    assert grouped.work(plan(8, short), len(short), 192, 'auto') < apart

    exact = exact_kernel.backproject(
        spec, tx, rx, cells, inv_bin, turns, threads=2, layout=(12, 16)
    )

    def near_ser(merge):  # [dB] over the cells that need shorter groups
        kept, grouped.merge_short_groups = grouped.merge_short_groups, merge
        try:
            got = grouped.backproject_grouped(
                spec, tx, rx, cells, inv_bin, turns, 64, 64, 2, threads=2, layout=(12, 16)
            )[short]
        finally:
            grouped.merge_short_groups = kept
        return 10 * np.log10(
            np.sum(np.abs(exact[short]) ** 2) / np.sum(np.abs(got - exact[short]) ** 2)
        )

    shared, per_length = near_ser(grouped.merge_short_groups), near_ser(lambda s, *_: s)
    assert shared >= per_length - 0.1, (shared, per_length)
