"""What hangs above the scan plane returns as its physics says, and the ground truth lacks it."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from rpm_ros.radar.antenna import antenna_pattern
from rpm_ros.sim.ceiling import (
    BAR,
    BAR_WEB_M,
    ceiling_returns,
    ceiling_scatterers,
    DUCT,
    LIGHT,
    strip_column,
    TILE,
)
from rpm_ros.sim.materials import (
    ament_factor,
    fresnel,
    horizontal_polarisation,
    MATERIALS,
    slab_transmission,
    wall_transmission,
)
from rpm_ros.sim.scene import Effects, parse_scene
from rpm_ros.sim.surfaces import scene_segments

F = 78.0e9
RADAR = [{'name': 'radar0', 'extrinsic': {'xyz': [0, 0, 0], 'rpy': [0, 0, 90]}}]


def _scene(ceiling: dict, walls=(), waypoints=((-2.0, 0.0), (2.0, 0.0)), **effects):
    return parse_scene({
        'name': 'ceiling',
        'seed': 4,
        'walls': list(walls),
        'trajectory': {'waypoints': [list(p) for p in waypoints], 'speed': 0.5},
        'radars': RADAR,
        'ceiling': ceiling,
        'effects': effects,
    })


def _seen(scene, origin=np.zeros(3), effects=None):
    segments = scene_segments(scene)
    path = np.c_[np.linspace(-2, 2, 81), np.zeros(81)]
    above = ceiling_scatterers(scene.ceiling, segments, path, -0.45, np.random.default_rng(0))
    xyz, amp = ceiling_returns(
        origin, np.array([0.0, 1.0]), above, segments, effects or scene.effects, 10.0, F
    )
    where = {tuple(p): k for k, p in enumerate(above.xyz)}
    k = np.array([where[tuple(p)] for p in xyz], int)
    return above, k, amp


def test_a_duct_returns_from_the_side_facing_the_path_weighed_by_the_elevation_pattern():
    # a metal duct (radius 0.15) along x, 3 m to the side, its axis 2 m above the scan plane:
    # the patch square to the radar at the origin lies on the surface facing the path, at the
    # slant range minus the radius; its field is the flat patch's times sqrt(a / (a + r)), the
    # wall column's sqrt(r / 3) and cos(el)^4 one way
    h, d, a = 2.0, 3.0, 0.15
    duct = {'points': [[-2, d], [2, d]], 'radius': a, 'height': 0.45 + h}
    above, k, amp = _seen(_scene({'height': 3.0, 'grid': 0, 'ducts': [duct]}))
    ducts = above.kind[k] == DUCT
    nearest = np.argmin(np.abs(above.xyz[k[ducts], 0]))
    p = above.xyz[k[ducts]][nearest]
    slant = np.hypot(d, h)
    assert np.linalg.norm(p) == pytest.approx(np.hypot(p[0], slant - a), abs=1e-9)
    np.testing.assert_allclose(p[1:] / np.linalg.norm(p[1:]), [d / slant, h / slant], atol=1e-9)
    r = np.linalg.norm(p)
    cos_el, cos_az = np.hypot(p[0], p[1]) / r, p[1] / np.hypot(p[0], p[1])
    sin_psi = abs(p[0]) / r
    lobe = abs(np.sinc(2 * np.pi * F / 299792458.0 * above.patch[k[ducts]][nearest] * sin_psi
                       / np.pi))
    by_hand = (
        Effects().signal_scale * above.strength[k[ducts]][nearest]
        * ament_factor(MATERIALS['metal'].roughness_mm, np.sqrt(1 - sin_psi**2), F) * lobe
        * np.sqrt(a / (a + r)) * np.sqrt(r / 3.0)
        * (antenna_pattern(cos_az) * cos_el**4) ** 2 / r**2
    )
    assert abs(amp[ducts][nearest]) == pytest.approx(by_hand, rel=1e-9)
    # the same duct higher up: weaker by the elevation pattern, far beyond the spreading alone
    _, k2, amp2 = _seen(_scene({'height': 4.0, 'grid': 0,
                                'ducts': [{**duct, 'height': 0.45 + 3.0}]}))
    assert np.abs(amp2).max() < 0.5 * np.abs(amp[ducts]).max() * (slant / np.hypot(d, 3.0)) ** 2


def test_tiles_return_only_their_diffuse_share_and_lights_and_bars_as_metal():
    # tiles: |Gamma| sqrt(1 - rho^2) sqrt(lambda / pi) sin(el) per patch, by hand for one, Gamma
    # in TM: the walls see the board's vertical field as TE, a horizontal surface as TM
    above, k, amp = _seen(_scene({'height': 2.7, 'grid': 0.6,
                                  'lights': [{'center': [0, 3], 'size': [0.6, 1.2]}]}))
    kind = above.kind[k]
    assert {TILE, LIGHT, BAR} <= set(kind.tolist())
    t = np.flatnonzero(kind == TILE)[0]
    p = above.xyz[k[t]]
    r = np.linalg.norm(p)
    sin_el, cos_el = p[2] / r, np.hypot(p[0], p[1]) / r
    board = MATERIALS['ceiling_board']
    rho = ament_factor(board.roughness_mm, sin_el, F)
    by_hand = (
        Effects().signal_scale * above.strength[k[t]]
        * abs(fresnel(board, np.array(sin_el), F, 'tm')) * np.sqrt(1 - rho**2)
        * np.sqrt(299792458.0 / F / np.pi) * sin_el
        * (antenna_pattern(p[1] / np.hypot(p[0], p[1])) * cos_el**4) ** 2 / r**2
    )
    assert abs(amp[t]) == pytest.approx(float(by_hand), rel=1e-9)
    # a light fitting (metal, all diffuse) outshines the tiles around it by about 1/|Gamma|
    tile_power = np.mean(np.abs(amp[kind == TILE]) ** 2 / above.strength[k[kind == TILE]] ** 2)
    light_power = np.mean(np.abs(amp[kind == LIGHT]) ** 2 / above.strength[k[kind == LIGHT]] ** 2)
    assert light_power > 10 * tile_power
    # the grid's 38 mm webs seen from below: weaker than the tiles (their elevation lobe)
    assert np.abs(amp[kind == BAR]).max() < 0.2 * np.abs(amp[kind == TILE]).max()


def test_a_horizontal_surface_sees_the_other_polarisation_22_db_weaker_near_brewster():
    assert horizontal_polarisation('te') == 'tm' and horizontal_polarisation('tm') == 'te'
    with pytest.raises(ValueError, match='te'):
        horizontal_polarisation('vertical')
    board = MATERIALS['ceiling_board']
    cos_brewster = 1 / np.sqrt(1 + board.permittivity(F).real)
    te, tm = (abs(fresnel(board, np.array(cos_brewster), F, p)) for p in ('te', 'tm'))
    assert 20 * np.log10(te / tm) > 20  # near Brewster TM all but vanishes
    # the tiles 2.2 m up, 3 m ahead: the same scene in the two polarisations, by TE / TM
    scene = _scene({'height': 2.7, 'grid': 0})
    above, k, amp = _seen(scene)
    _, k_tm, amp_tm = _seen(scene, effects=replace(scene.effects, polarisation='tm'))
    t = above.kind[k] == TILE
    p = above.xyz[k[t]]
    sin_el = p[:, 2] / np.linalg.norm(p, axis=1)
    ratio = np.abs(fresnel(board, sin_el, F, 'tm')) / np.abs(fresnel(board, sin_el, F, 'te'))
    np.testing.assert_allclose(np.abs(amp[t]) / np.abs(amp_tm[above.kind[k_tm] == TILE]), ratio,
                               rtol=1e-9)


def test_a_t_bar_web_returns_its_strip_against_a_walls_column_as_the_fresnel_integrals_say():
    # at elevation 0, a 38 mm strip against a wall column at range R: |integral over the strip|
    # over |integral over the column| of exp(-j k z^2 / R), numerically; the simulator's factor
    # is the strip's over the column's at 3 m, and the column grows as sqrt(R / 3)
    k = 2 * np.pi * F / 299792458.0
    for r in (3.0, 6.0):
        z = np.linspace(-4.0, 4.0, 800001)
        column = abs(np.trapezoid(np.exp(-1j * k * z**2 / r), z))
        zs = np.linspace(-BAR_WEB_M / 2, BAR_WEB_M / 2, 2001)
        strip = abs(np.trapezoid(np.exp(-1j * k * zs**2 / r), zs))
        ours = strip_column(BAR_WEB_M, 0.0, F, True) / np.sqrt(r / 3.0)
        assert ours == pytest.approx(strip / column, rel=0.01)
    assert strip_column(BAR_WEB_M, 0.0, F, False) == pytest.approx(BAR_WEB_M)  # a line: 1 m
    assert 20 * np.log10(strip_column(BAR_WEB_M, 0.0, F, True) / BAR_WEB_M) == pytest.approx(
        22.3, abs=0.2
    )


def test_a_wall_between_the_radar_and_the_ceiling_attenuates_it_and_the_clean_preset_has_none():
    duct = {'points': [[-2, 4], [2, 4]], 'radius': 0.15}
    wall = {'points': [[-2, 0.8], [2, 0.8]], 'material': 'drywall'}  # inside the path's extent
    open_, k_open, amp_open = _seen(_scene({'height': 2.7, 'grid': 0, 'ducts': [duct]}))
    walled, k_wall, amp_wall = _seen(_scene({'height': 2.7, 'grid': 0, 'ducts': [duct]}, [wall]))
    at_open, at_wall = open_.kind[k_open] == DUCT, walled.kind[k_wall] == DUCT
    np.testing.assert_array_equal(open_.xyz[k_open[at_open]], walled.xyz[k_wall[at_wall]])
    # each patch through the partition both ways, at the ray's incidence on it in 3-D: the
    # cosine of the angle from the wall's normal (y) is the ray's y over its length
    p = open_.xyz[k_open[at_open]]
    cos_inc = np.abs(p[:, 1]) / np.linalg.norm(p, axis=1)
    crosses = np.abs(p[:, 0] * 0.8 / p[:, 1]) <= 2.0
    assert crosses.sum() > 10
    one_way = np.where(crosses, wall_transmission(MATERIALS['drywall'], cos_inc, F), 1.0)
    np.testing.assert_allclose(
        np.abs(amp_wall[at_wall]), np.abs(amp_open[at_open]) * one_way**2, rtol=1e-9
    )
    assert (-20 * np.log10(one_way[crosses])).min() > 13.7  # the loss at normal incidence
    # the same duct above the tiles (the ceiling 0.5 m lower): seen through one board both ways,
    # in TM (a horizontal sheet)
    high = {**duct, 'height': 2.85}
    below, k_b, amp_b = _seen(_scene({'height': 3.2, 'grid': 0, 'ducts': [high]}))
    above, k_a, amp_a = _seen(_scene({'height': 2.7, 'grid': 0, 'ducts': [high]}))
    at_b, at_a = below.kind[k_b] == DUCT, above.kind[k_a] == DUCT
    np.testing.assert_array_equal(below.xyz[k_b[at_b]], above.xyz[k_a[at_a]])
    p = below.xyz[k_b[at_b]]
    sin_el = p[:, 2] / np.linalg.norm(p, axis=1)
    board = slab_transmission(MATERIALS['ceiling_board'], sin_el, F, None, 'tm')
    np.testing.assert_allclose(np.abs(amp_a[at_a]), np.abs(amp_b[at_b]) * board**2, rtol=1e-9)
    assert 0.3 < board.min() and board.max() <= 1.0
    clean = _scene({'height': 2.7, 'ducts': [duct]}, preset='clean')
    assert not clean.effects.ceiling


def test_in_a_simulated_frame_a_duct_shows_at_its_slant_range_and_not_in_the_ground_truth(
    tmp_path: Path,
):
    from rpm_ros.io.map_files import read_map_server
    from rpm_ros.radar.capture import Capture
    from rpm_ros.radar.range_fft import range_spectrum
    from rpm_ros.sim.run import simulate

    h, d = 1.5, 2.5
    duct = {'points': [[-1, d], [1, d]], 'radius': 0.1, 'height': 0.45 + h}
    quiet = {'noise_std': 0.0, 'multipath': False, 'floor_clutter': 0.0, 'clutter_objects': 0.0}
    profiles = {}
    high = {'height': 20.0, 'grid': 0, 'ducts': [duct]}  # tiles beyond the range: the duct alone
    for name, ceiling in (('with', high), ('without', None)):
        scene = _scene(ceiling, waypoints=((0.0, 0.0), (0.2, 0.0)), **quiet)
        out = simulate(scene, tmp_path / name, duration=0.3, loops=1)
        cap = Capture(out / 'radar0')
        spec = np.abs(range_spectrum(cap.frame(0))).mean(axis=(0, 1, 2))
        profiles[name] = spec, np.arange(len(spec)) * cap.profile.range_resolution
        gt = read_map_server(out / 'gt' / 'map.yaml')
        profiles[name + '_gt'] = gt.probability
    spec, r = profiles['with']
    peak = r[np.argmax(spec)]
    assert peak == pytest.approx(np.hypot(d, h) - 0.1, abs=0.1)  # slant, not ground range d
    assert spec.max() > 1e3 * max(profiles['without'][0].max(), 1e-6)
    np.testing.assert_array_equal(profiles['with_gt'], profiles['without_gt'])
