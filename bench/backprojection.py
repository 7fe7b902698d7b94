"""
Back-projection speed and accuracy on one frame at the paper's 64 loops x 12 TX x 16 RX.

Times every implementation rpm_ros has against a plain eager torch run of the same arithmetic in
this process, on the cells of the forward half disc (0.2-10 m, 0.1 m cells), and reports the
signal-to-error of each against a float64 exact computation (numpy, on a subset of cells).

    .venv/bin/python bench/backprojection.py [--loops 64] [--device cpu|cuda]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from rpm_ros.config import REAL_TIME_SAR, SarConfig
from rpm_ros.poses.se3 import apply, rot_z, transform
from rpm_ros.radar.antenna import rx_positions, tx_positions
from rpm_ros.radar.profile import ChirpProfile, SPEED_OF_LIGHT
from rpm_ros.radar.range_fft import range_spectrum
from rpm_ros.sar.cells import cell_centres, cells_in_fov
from rpm_ros.sar.sar_map import SarMap
from rpm_ros.sim.fmcw import synthesize
import torch


def frame(profile: ChirpProfile, seed: int = 0):
    """Return a simulated frame: 300 scatterers in front of a radar moving at 1 m/s."""
    rng = np.random.default_rng(seed)
    t = profile.chirp_start_times()
    poses = transform(
        rot_z(np.full(t.shape, np.pi / 2)), np.stack([t, np.zeros_like(t), np.zeros_like(t)], -1)
    )
    q = np.c_[rng.uniform(-6, 6, 300), rng.uniform(0.5, 9, 300), np.zeros(300)]
    amp = rng.uniform(5, 50, 300) * np.exp(1j * rng.uniform(-np.pi, np.pi, 300))
    tx, rx = apply(poses, tx_positions()), apply(poses[:, :, None], rx_positions())
    raw = synthesize(profile, tx, rx, q, q, amp)
    raw += 3 * (rng.standard_normal(raw.shape) + 1j * rng.standard_normal(raw.shape))
    return raw, tx, rx, poses[profile.num_loops // 2, 6]


def exact_float64(spec, tx, rx, cells, profile, upsample):
    """Float64 numpy back-projection of ``cells`` (reference for the signal-to-error)."""
    d = 0.5 * (
        np.linalg.norm(tx[:, None] - cells[None], axis=-1)
        + np.linalg.norm(rx[:, None] - cells[None], axis=-1)
    )
    k = d / profile.range_bin_spacing(upsample)
    k0 = np.floor(k).astype(int)
    f = k - k0
    rows = np.arange(spec.shape[0])[:, None]
    s = spec[rows, k0] * (1 - f) + spec[rows, k0 + 1] * f
    return (s * np.exp(-4j * np.pi * profile.centre_sample_freq * d / SPEED_OF_LIGHT)).sum(0)


# float operations of one exact cell update (rpm_ros/native/backproject.c, an FMA counted as two):
# pass 1, the bistatic range (3), its bin and fraction (2), the two legs' rotation product and the
# RX rotation's step (12); pass 2, the interpolation (6), the rotation and accumulation (8)
EXACT_FLOPS_PER_UPDATE = 31


def cpu_peak_flops(threads: int, seconds: float = 0.5) -> float:
    """
    Return the cores' float32 FMA throughput [flop/s]: ``threads`` independent FMA loops in C.

    The C kernels' own build (``rpm_fma_peak``: twelve chains of vector FMAs), each thread's
    count over the wall time of all; ctypes lets the threads run at once.
    """
    import ctypes
    from concurrent.futures import ThreadPoolExecutor

    from rpm_ros.native.build import loaded

    dll = loaded()
    sink = (ctypes.c_float * 16)()
    dll.rpm_fma_peak(1_000_000, sink)  # warm the core up
    start = time.perf_counter()
    dll.rpm_fma_peak(10_000_000, sink)  # the time of 1e7 rounds sets the rounds for ``seconds``
    iterations = int(10_000_000 * seconds / max(time.perf_counter() - start, 1e-6))
    with ThreadPoolExecutor(threads) as pool:
        start = time.perf_counter()
        flops = sum(pool.map(lambda _: dll.rpm_fma_peak(iterations, sink), range(threads)))
        return flops / (time.perf_counter() - start)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--loops', type=int, default=64)
    ap.add_argument('--device', default='cpu')
    ap.add_argument('--repeat', type=int, default=2)
    ap.add_argument(
        '--kernels',
        default='eager,torch,exact,grouped,realtime',
        help='comma-separated sar.backend values to time; realtime: the real-time setting '
        '(grouped, whole frames, on the spectrum without padding)',
    )
    ap.add_argument('--group-loops', type=int, default=SarConfig().group_loops)
    ap.add_argument('--doppler-oversample', type=int, default=SarConfig().doppler_oversample)
    args = ap.parse_args()
    profile = ChirpProfile(num_loops=args.loops)
    raw, tx, rx, mid = frame(profile)
    n = raw.shape[0] * raw.shape[1] * raw.shape[2]
    txf = np.broadcast_to(tx[:, :, None], rx.shape).reshape(n, 3)
    rxf = rx.reshape(n, 3)
    ix, iy = cells_in_fov(mid[:2, 3], np.pi / 2, 0.2, 10.0, 90.0, 0.1)
    updates = n * len(ix)
    print(
        f'frame: {n} chirp-channels x {len(ix)} cells = {updates:.3g} cell updates; torch threads '
        f'{torch.get_num_threads()}; device {args.device}'
    )
    sub = np.random.default_rng(1).choice(len(ix), 400, replace=False)
    spectra, references = {}, {}
    for upsample in (2, REAL_TIME_SAR['upsample']):  # 2: every kernel but the real-time setting's
        spectra[upsample] = spec = range_spectrum(raw, upsample=upsample).reshape(n, -1)
        references[upsample] = exact_float64(
            spec.astype(np.complex128),
            txf,
            rxf,
            np.c_[cell_centres(ix[sub], iy[sub], 0.1), np.zeros(400)],
            profile,
            upsample,
        )
    results = {}
    kernels = ['eager'] + [
        k for k in args.kernels.split(',') if k != 'eager'
    ]  # eager: the reference
    if args.device != 'cpu':
        kernels = [k for k in kernels if k not in ('grouped', 'realtime')]  # grouped: CPU only
    for name in kernels:
        settings = {
            'backend': name,
            'group_loops': args.group_loops,
            'doppler_oversample': args.doppler_oversample,
            'upsample': 2,
        }
        if name == 'realtime':  # the real-time setting (rpm_ros.config.REAL_TIME_SAR)
            settings = dict(REAL_TIME_SAR)
        sar = SarMap(
            SarConfig(
                compile=name != 'eager', device=args.device, antenna_pattern=False, **settings
            )
        )
        spec, reference = spectra[sar.config.upsample], references[sar.config.upsample]
        sar.integrate(spec, txf, rxf, mid, profile, layout=rx.shape[1:3])  # warm-up (and compile)
        times = []
        for _ in range(args.repeat):
            sar.sum.clear(), sar.count.clear()
            if args.device == 'cuda':
                torch.cuda.synchronize()
            t0 = time.perf_counter()
            sar.integrate(spec, txf, rxf, mid, profile, layout=rx.shape[1:3])
            if args.device == 'cuda':
                torch.cuda.synchronize()
            times.append(time.perf_counter() - t0)
        got = sar.sum.get(ix[sub], iy[sub])
        ser = 10 * np.log10(np.sum(np.abs(reference) ** 2) / np.sum(np.abs(got - reference) ** 2))
        results[name] = (min(times), ser)
        print(
            f'{name:>6} ({sar.kernel}): {min(times):7.3f} s/frame  '
            f'{updates / min(times) / 1e6:8.1f} M updates/s  '
            f'{1 / min(times):6.2f} frames/s  SER {ser:5.1f} dB'
        )
    eager_t = results['eager'][0]
    exact_t, exact_ser = results.get('exact', (float('nan'), float('nan')))
    for name, (t, _) in results.items():
        print(f'ratio {name}/eager: {eager_t / t:.1f}x')

    def fps_ser(name):
        got = results.get(name)
        return (f'{1 / got[0]:.2f}', f'{got[1]:.1f}') if got else ('none', 'none')

    (fast_fps, fast_ser), (rt_fps, rt_ser) = fps_ser('grouped'), fps_ser('realtime')
    roofline = ''
    if args.device == 'cpu' and 'exact' in results:
        from rpm_ros.native.build import available

        if available():  # the exact kernel's flops against the cores' FMA peak, same process
            peak = cpu_peak_flops(torch.get_num_threads())
            flops = updates / exact_t * EXACT_FLOPS_PER_UPDATE
            roofline = (
                f' cpu_peak_gflops={peak / 1e9:.1f} exact_gflops={flops / 1e9:.1f} '
                f'exact_share_of_peak={flops / peak:.3f}'
            )
    print(
        f'exact_cpu_updates_per_s={updates / exact_t:.3g} ratio_vs_eager={eager_t / exact_t:.2f} '
        f'fast_fps={fast_fps} fast_ser_db={fast_ser} exact_ser_db={exact_ser:.1f} '
        f'realtime_fps={rt_fps} realtime_ser_db={rt_ser}' + roofline
    )


if __name__ == '__main__':
    main()
