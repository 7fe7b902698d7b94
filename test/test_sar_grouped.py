"""The accelerated (grouped) back-projection maps a run as well as the exact one."""

from pathlib import Path

import numpy as np
from rpm_ros.cli import main as cli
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
                '3',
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
    # the comparison is between real maps: 3 s at 1 m/s shows about 3 m of one wall, some 30 cells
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
    # the real-time setting (README): grouped on the range spectrum without zero padding, against
    # exact with it
    # (this short run's Chamfer is mostly the unseen far corridor, so it moves with the map's
    # extent by a cell:
    # no worse than exact by 0.05 m, and cell by cell the same walls)
    quick = _map(tmp_path / 'sim', tmp_path / 'grouped_up1', 'grouped', upsample=1)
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


def _moving_frame(speed: float, loops: int):
    """
    Return a simulated frame.

    Of three point targets seen by a radar moving at ``speed`` [m/s] along x.
    """
    from rpm_ros.poses.se3 import apply, rot_z, transform
    from rpm_ros.radar.antenna import rx_positions, tx_positions
    from rpm_ros.radar.profile import ChirpProfile
    from rpm_ros.radar.range_fft import range_spectrum
    from rpm_ros.sim.fmcw import synthesize

    profile = ChirpProfile(num_loops=loops)
    t = profile.chirp_start_times()
    poses = transform(rot_z(np.full(t.shape, np.pi / 2)), np.stack([speed * t, 0 * t, 0 * t], -1))
    targets = np.array(
        [[0.4, 1.0, 0.0], [-1.5, 3.0, 0.0], [2.2, 0.8, 0.0]]
    )  # the last one near the motion axis
    tx, rx = apply(poses, tx_positions()), apply(poses[:, :, None], rx_positions())
    raw = synthesize(profile, tx, rx, targets, targets, np.array([20.0, 20.0, 40.0]))
    spec = range_spectrum(raw, upsample=2).reshape(-1, profile.num_samples * 2)
    n = spec.shape[0]
    origin = poses[loops // 2, 6][:3, 3]
    tx = (np.broadcast_to(tx[:, :, None], rx.shape).reshape(n, 3) - origin).astype(np.float32)
    rx = (rx.reshape(n, 3) - origin).astype(np.float32)
    g = np.mgrid[-2.5:2.5:0.1, 0.5:6.5:0.1].reshape(2, -1).T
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
    from rpm_ros.sar import native

    for speed in (1.0, 3.0):
        profile, spec, tx, rx, cells = _moving_frame(speed, 20)
        inv_bin = 1 / profile.range_bin_spacing(2)
        turns = 2 * profile.centre_sample_freq / SPEED_OF_LIGHT
        exact = native.backproject(spec, tx, rx, cells, inv_bin, turns, threads=2)
        fast = native.backproject_grouped(
            spec, tx, rx, cells, inv_bin, turns, loops=20, group=8, oversample=4, threads=2
        )
        ser = 10 * np.log10(np.sum(np.abs(exact) ** 2) / np.sum(np.abs(fast - exact) ** 2))
        assert ser > 25, f'{c_kernel_target}, {speed} m/s: grouped against exact {ser:.1f} dB'
        # each antenna's legs shared over its slots and RX: the same sums to float32 rounding
        shared = native.backproject_grouped(
            spec, tx, rx, cells, inv_bin, turns, 20, 8, 4, threads=2, layout=(12, 16)
        )
        same = 10 * np.log10(np.sum(np.abs(fast) ** 2) / np.sum(np.abs(shared - fast) ** 2))
        assert same > 70, f'{c_kernel_target}, {speed} m/s: shared legs {same:.1f} dB apart'
