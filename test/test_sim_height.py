"""
Surfaces in height: a wall's column against stationary phase, quadrature and image theory.

The coherent part of a column is its first Fresnel zone; its diffuse part the elevation
pattern's integral between the floor and the ceiling; with both, a flat metal wall seen square
on falls off as a mirror does (1 / R in field), not as a line in the scan plane.
"""

from dataclasses import replace
from math import comb

import numpy as np
import pytest
from rpm_ros.sim import height

C0 = 299792458.0
F = 78.0e9


@pytest.mark.parametrize('range_m', [1.0, 3.0, 8.0])
def test_the_coherent_height_is_the_stationary_phase_integral_over_a_tall_column(range_m):
    # the two-way phase over a vertical column at range R: exp(-j k z^2 / R); summed by plain
    # quadrature over +-1.5 m (many Fresnel zones), its magnitude against sqrt(lambda R / 2)
    k = 2 * np.pi * F / C0
    z = np.linspace(-1.5, 1.5, 400001)
    field = np.exp(-1j * k * z**2 / range_m)
    numeric = abs(np.sum(0.5 * (field[1:] + field[:-1]) * np.diff(z)))
    assert height.fresnel_height(range_m, F) == pytest.approx(numeric, rel=0.03)
    assert height.fresnel_height(3.0, F) == pytest.approx(np.sqrt(C0 / F * 1.5), rel=1e-12)
    assert height.coherent_column(range_m) == pytest.approx(np.sqrt(range_m / 3.0), rel=1e-12)


def test_the_diffuse_power_of_an_unbounded_column_is_r_times_the_cosine_power_integral():
    # integral of cos^20 over (-pi/2, pi/2) = pi C(20, 10) / 2^20 (Wallis), with E = 4
    wallis = np.pi * comb(20, 10) / 2**20
    for r in (0.5, 2.0, 7.0):
        assert height.diffuse_power(r, -1e6, 1e6) == pytest.approx(r * wallis, rel=1e-5)
    # half a column (above the radar only) holds half of it; a column cut close to the radar
    # holds less the farther it is: its elevation span shrinks
    assert height.diffuse_power(2.0, 0.0, 1e6) == pytest.approx(wallis, rel=1e-5)
    near, far = (height.diffuse_power(r, -0.45, 2.25) / r for r in (1.0, 8.0))
    assert far < near < wallis
    assert height.diffuse_column(3.0, -0.45, 2.25) == pytest.approx(1.0, abs=1e-12)
    with pytest.raises(ValueError, match='a column must rise'):
        height.diffuse_column(3.0, 1.0, -1.0)


def test_a_paths_fresnel_zone_is_the_monostatic_one_at_the_harmonic_mean_of_its_legs():
    assert height.bistatic_range(4.0, 4.0) == pytest.approx(4.0)
    assert height.bistatic_range(2.0, 6.0) == pytest.approx(3.0)  # 2 / (1/2 + 1/6)


def _wall_power(range_m: float, vertical_extent: bool, seeds: int = 8) -> float:
    """Return the summed path power of a metal wall ``range_m`` ahead, averaged over seeds."""
    from rpm_ros.sim.returns import radar_returns
    from rpm_ros.sim.scene import parse_scene
    from rpm_ros.sim.surfaces import scene_segments, surface_scatterers

    powers = []
    for seed in range(seeds):
        scene = parse_scene({
            'name': 'wall', 'seed': seed,
            'walls': [{'points': [[-3.0, range_m], [3.0, range_m]], 'material': 'metal'}],
            'trajectory': {'waypoints': [[0, 0], [0.2, 0]]},
            'radars': [{'name': 'radar0'}],
        })
        effects = replace(
            scene.effects, noise_std=0.0, multipath=False, vertical_extent=vertical_extent
        )
        segments = scene_segments(scene)
        scat = surface_scatterers(segments, np.random.default_rng(seed))
        found = radar_returns(np.zeros(3), np.array([0.0, 1.0]), scat, segments, effects, 20.0, F)
        powers.append(np.sum(np.abs(found.amplitude) ** 2))
    return float(np.mean(powers))


def test_a_metal_wall_falls_off_as_a_mirror_with_its_height_and_as_a_line_without():
    # image theory: a mirror's field falls as 1 / R (6.0 dB in power from 2 to 4 m); a line of
    # random-phase patches in the scan plane as R^-1.5 (9.0 dB): its lobe's length grows as R
    tall = 10 * np.log10(_wall_power(2.0, True) / _wall_power(4.0, True))
    line = 10 * np.log10(_wall_power(2.0, False) / _wall_power(4.0, False))
    assert tall == pytest.approx(20 * np.log10(2.0), abs=0.5)
    assert line == pytest.approx(30 * np.log10(2.0), abs=0.5)
    # at 3 m the column returns what the patch alone did
    assert _wall_power(3.0, True) == pytest.approx(_wall_power(3.0, False), rel=0.02)


def test_the_clean_preset_keeps_surfaces_as_lines_in_the_scan_plane():
    from rpm_ros.sim.scene import parse_scene

    doc = {'name': 'p', 'trajectory': {'waypoints': [[0, 0], [1, 0]]},
           'radars': [{'name': 'radar0'}]}
    assert parse_scene(doc).effects.vertical_extent is True
    assert parse_scene({**doc, 'effects': {'preset': 'clean'}}).effects.vertical_extent is False
