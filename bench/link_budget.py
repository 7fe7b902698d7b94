"""
The simulator's noise against the cascade's link budget.

A flat metal wall square to the radar's boresight is simulated without noise at each range; the
per-sample power its paths carry (on average over its surface's speckle), against the complex
noise of ``noise_std`` per I and Q, is its SNR in the simulator. The link budget of
:mod:`rpm_ros.sim.link_budget` (TI's stated detection range for the board, TI's CFAR threshold,
the radar equation) gives the SNR a real wall of metal there has; the ``noise_std`` at which the
two agree is printed per range, with the antenna gain the reference design implies.

    .venv/bin/python bench/link_budget.py [--ranges 1,2,3,4,6,8] [--seeds 16] [--effect KEY=VALUE]
"""

from __future__ import annotations

import argparse

import numpy as np
from rpm_ros.sim import link_budget as lb
from rpm_ros.sim.returns import radar_returns
from rpm_ros.sim.run import plan
from rpm_ros.sim.scene import parse_scene, with_effects
from rpm_ros.sim.scene_model import Effects
from rpm_ros.sim.surfaces import scene_segments, surface_scatterers


def wall_scene(range_m: float, seed: int = 1) -> dict:
    """Return a radar looking +y at a 3.2 m metal wall ``range_m`` [m] away, nothing else."""
    return {
        'name': 'metal_wall',
        'seed': seed,
        'walls': [{'points': [[-1.5, range_m], [1.7, range_m]], 'material': 'metal'}],
        'trajectory': {'waypoints': [[0, 0], [0.2, 0]], 'speed': 0.5},
        'radars': [{'name': 'radar0', 'extrinsic': {'xyz': [0, 0, 0], 'rpy': [0, 0, 90]}}],
        'effects': {
            'noise_std': 0.0, 'multipath': False, 'floor_clutter': 0.0, 'clutter_objects': 0.0,
            'face_ghost': False, 'residue_aoa_deg': 0.0,
        },
    }


def simulated_power(
    range_m: float, seeds: int, effects: list[str] = ()
) -> tuple[float, float, float]:
    """
    Return the wall's per-sample power [counts^2], sample rate [Hz], frequency [Hz].

    The power the simulator's frames hold on average over the speckle of the wall's surface:
    the sum of its paths' powers, averaged over ``seeds`` draws of its scatterers (one frame's
    per-sample power scatters a few dB about it: its patches add with random phases).
    ``effects``: ``KEY=VALUE`` settings over the scene's, as ``rpm-ros simulate --effect``.
    """
    powers = []
    for seed in range(1, seeds + 1):
        scene = with_effects(parse_scene(wall_scene(range_m, seed)), list(effects))
        profile = plan(scene, 0.3, 1).profile
        segments = scene_segments(scene)
        scat = surface_scatterers(segments, np.random.default_rng([seed, 1]))
        found = radar_returns(
            np.zeros(3), np.array([0.0, 1.0]), scat, segments, scene.effects,
            profile.max_range, profile.centre_sample_freq,
        )
        powers.append(float(np.sum(np.abs(found.amplitude) ** 2)))
    return float(np.mean(powers)), profile.sample_rate, profile.centre_sample_freq


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--ranges', default='1,2,3,4,6,8', help='wall ranges [m], comma-separated')
    ap.add_argument('--seeds', type=int, default=16, help='speckle draws averaged per range')
    ap.add_argument('--effect', action='append', default=[], metavar='KEY=VALUE',
                    help='a simulator effect over the default (repeatable)')
    args = ap.parse_args()
    ref = lb.REFERENCE
    snr_det = lb.detection_snr_per_sample_db(ref['cfar_k0'], ref['samples'], ref['chirps'])
    c = lb.reference_constant_hz()
    print(
        f"reference design: {ref['rcs_m2']:g} m^2 at {ref['range_m']:g} m, CFAR K0 "
        f"{ref['cfar_k0']:g}: {snr_det:.1f} dB per sample; C = {c:.3g} Hz"
    )
    for nf in (12.0, 15.5):
        print(
            f'  the antenna gain it implies at 13 dBm and NF {nf:g} dB: '
            f'{lb.antenna_gain_dbi(c, 13.0, nf):.1f} dBi'
        )
    # the wall's own scene is noiseless: the noise it is set against is the default's, or the
    # one --effect names
    noise_std = with_effects(parse_scene(wall_scene(1.0)), args.effect).effects.noise_std
    noise_std = noise_std or Effects().noise_std
    print(f'\n| wall range [m] | simulated SNR at noise_std {noise_std:g} [dB] | link budget [dB] '
          '| noise_std for the link budget [ADC counts] |')
    print('|---|---|---|---|')
    figures = {'noise_std': f'{noise_std:g}'}
    for r in [float(v) for v in args.ranges.split(',')]:
        power, fs, freq = simulated_power(r, args.seeds, args.effect)
        simulated = 10 * np.log10(power / (2 * noise_std**2))
        link = lb.mirror_snr_per_sample_db(c, r, fs, freq)
        matching = np.sqrt(power / (2 * 10 ** (link / 10)))
        print(f'| {r:g} | {simulated:.1f} | {link:.1f} | {matching:.1f} |', flush=True)
        figures[f'noise_std_link_{r:g}m'] = f'{matching:.1f}'
    print(' '.join(f'{k}={v}' for k, v in figures.items()))


if __name__ == '__main__':
    main()
