"""
The range FFT of one frame at the paper's 64 loops x 12 TX x 16 RX, as the SAR node runs it.

From the int16 I/Q as recorded, on one thread: every bin of the padded FFT (the reference, same
process) against only the bins a back-projection out to ``--range-max`` reads
(:meth:`rpm_ros.sar.sar_map.SarMap.bins_needed`), with 2x padding (exact back-projection) and
without (the real-time setting). Runs alternate; each figure is the fastest of ``--repeat``.

    .venv/bin/python bench/range_fft.py [--repeat 40] [--range-max 10] [--loops 64]

Last line: ``range_fft_ms_upsample<u>=`` (every bin), ``range_fft_cut_ms_upsample<u>=`` and
``range_fft_cut_ratio_upsample<u>=`` (every bin's time over the cut one's).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from rpm_ros.config import SarConfig
from rpm_ros.poses.se3 import apply
from rpm_ros.radar.antenna import rx_positions, tx_positions
from rpm_ros.radar.profile import ChirpProfile
from rpm_ros.radar.range_fft import range_spectrum
from rpm_ros.sar.sar_map import SarMap


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--repeat', type=int, default=40, help='runs of each, alternating')
    ap.add_argument('--range-max', type=float, default=10.0, help='the map range [m]')
    ap.add_argument('--loops', type=int, default=64, help='chirp loops per frame')
    args = ap.parse_args()
    profile = ChirpProfile(num_loops=args.loops)
    rng = np.random.default_rng(0)
    shape = (profile.num_loops, profile.n_tx_slots, 16, profile.num_samples, 2)
    iq = rng.integers(-2048, 2048, shape).astype(np.int16)
    pose = np.eye(4)
    tx = apply(pose, tx_positions())
    rx = apply(pose, rx_positions())
    figures = []
    for upsample in (2, 1):
        sar = SarMap(SarConfig(range_max=args.range_max, upsample=upsample, backend='exact'))
        cut = sar.bins_needed(profile, tx, rx, pose, upsample)
        every = profile.num_samples * upsample
        out = {b: range_spectrum(iq, upsample, workers=1, bins=b) for b in (every, cut)}
        times = {b: [] for b in out}
        for _ in range(args.repeat):
            for b in out:
                t0 = time.perf_counter()
                range_spectrum(iq, upsample, workers=1, out=out[b], bins=b)
                times[b].append(time.perf_counter() - t0)
        a, c = (1e3 * min(times[b]) for b in (every, cut))
        assert np.array_equal(out[cut], out[every][..., :cut])
        print(
            f'upsample {upsample}: every bin ({every}) {a:.2f} ms, the {cut} read out to '
            f'{args.range_max:g} m {c:.2f} ms: {a / c:.2f}x'
        )
        figures += [
            f'range_fft_ms_upsample{upsample}={a:.4g}',
            f'range_fft_cut_ms_upsample{upsample}={c:.4g}',
            f'range_fft_cut_ratio_upsample{upsample}={a / c:.2f}',
        ]
    print(' '.join(figures))


if __name__ == '__main__':
    main()
