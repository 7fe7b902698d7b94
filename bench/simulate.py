"""
Simulator speed.

The example corridor, 10 s, radar0 only, at 64 and 8 chirp loops (targets: under 5 minutes and
under 1 minute on 2 cores), in the realistic physics and in the ``clean`` preset, the latter also
with the torch synthesis (the reference: the simulator the ``clean`` preset reproduces; the
realistic physics may cost at most 1.5x its time), plus the factorised FMCW synthesis (the C
kernel and the torch products) against a direct evaluation of the signal model in this process.

    .venv/bin/python bench/simulate.py [--loops 64 8] [--duration 10] [--scene office]

``--scene`` takes another example scene (the targets are the corridor's).
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
import shutil
import tempfile
import time

import numpy as np
from rpm_ros.radar.profile import ChirpProfile, SPEED_OF_LIGHT
from rpm_ros.sim.fmcw import synthesize
from rpm_ros.sim.run import simulate
from rpm_ros.sim.scene import load_scene, PRESETS


SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes'
TARGETS = {64: 300.0, 8: 60.0}


def direct(profile, tx, rx, q, amp):
    """Evaluate the signal model sample by sample (numpy, complex128): the reference."""
    m = np.arange(profile.num_samples)
    f = profile.first_sample_freq + profile.slope * m / profile.sample_rate
    out = np.zeros(rx.shape[:3] + (profile.num_samples,), complex)
    for k in range(rx.shape[0]):
        L = np.linalg.norm(tx[k][:, None, None] - q, axis=-1) + np.linalg.norm(
            rx[k][:, :, None] - q, axis=-1
        )
        out[k] = np.einsum(
            'p,srpm->srm', amp, np.exp(2j * np.pi * f * L[..., None] / SPEED_OF_LIGHT)
        )
    return out


def synthesis_ratio() -> None:
    p = ChirpProfile(num_loops=2)
    rng = np.random.default_rng(0)
    q = np.c_[rng.uniform(1, 8, (800, 2)), np.zeros(800)]
    amp = rng.normal(size=800) + 1j * rng.normal(size=800)
    tx, rx = rng.normal(size=(2, 12, 3)) * 0.05, rng.normal(size=(2, 12, 16, 3)) * 0.05
    t0 = time.perf_counter()
    ref = direct(p, tx, rx, q, amp)
    t_ref = time.perf_counter() - t0
    figures = {}
    for backend in ('torch', 'native'):
        synthesize(p, tx, rx, q[:8], q[:8], amp[:8], backend=backend)  # builds, warms up
        t0 = time.perf_counter()
        fast = synthesize(p, tx, rx, q, q, amp, backend=backend)
        figures[backend] = t_fast = time.perf_counter() - t0
        err = np.abs(fast - ref).max() / np.abs(ref).max()
        print(
            f'synthesis, 2 loops x 800 scatterers: direct {t_ref:.2f} s, factorised '
            f'({backend}) {t_fast:.3f} s, ratio {t_ref / t_fast:.1f}x, max error {err:.1e} of peak'
        )
    print(f'  the C kernel: {figures["torch"] / figures["native"]:.1f}x the torch products')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--loops', type=int, nargs='+', default=[64, 8])
    ap.add_argument('--duration', type=float, default=10.0)
    ap.add_argument('--scene', default='corridor', help='an example scene: corridor, hall, ...')
    args = ap.parse_args()
    synthesis_ratio()
    realistic = load_scene(SCENES / f'{args.scene}.yaml')
    clean = replace(realistic, effects=replace(realistic.effects, **PRESETS['clean']))
    figures = []
    runs = (('clean, torch synthesis', clean, 'torch'), ('clean', clean, 'auto'),
            ('realistic', realistic, 'auto'))
    for loops in args.loops:
        seconds = {}
        for name, scene, synthesis in runs:
            out = Path(tempfile.mkdtemp(prefix=f'rpm_sim_{loops}_'))
            t0 = time.perf_counter()
            simulate(
                scene, out, duration=args.duration, loops=loops, radars=['radar0'],
                synthesis=synthesis,
            )
            seconds[name] = elapsed = time.perf_counter() - t0
            shutil.rmtree(out)
            timed = (args.scene, name) == ('corridor', 'realistic')
            target = TARGETS.get(loops) if timed else None
            print(
                f'{args.scene} {args.duration:g} s, radar0, {loops} loops, {name}: {elapsed:.1f} s'
                + (
                    f' (target {target:.0f} s: {"met" if elapsed <= target else "MISSED"})'
                    if target
                    else ''
                )
            )
        ratio = seconds['realistic'] / seconds['clean']
        reference = seconds['realistic'] / seconds['clean, torch synthesis']
        print(
            f'  realistic physics: {ratio:.2f}x the clean preset with the same synthesis; '
            f'{reference:.2f}x the clean preset with the torch synthesis (at most 1.5x)'
        )
        figures.append(
            f'loops{loops}_s={seconds["realistic"]:.3f} '
            f'loops{loops}_clean_s={seconds["clean"]:.3f} '
            f'loops{loops}_clean_torch_s={seconds["clean, torch synthesis"]:.3f} '
            f'loops{loops}_realistic_vs_clean={ratio:.3f} '
            f'loops{loops}_realistic_vs_clean_torch={reference:.3f}'
        )
    print(' '.join(figures))


if __name__ == '__main__':
    main()
