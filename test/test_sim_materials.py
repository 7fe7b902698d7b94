"""
Materials at 77-81 GHz against hand values: ITU-R P.2040-3 permittivity, Fresnel, roughness.

The hand values are the recommendation's formulas evaluated at 78 GHz: |Gamma| of a half-space at
0 / 20 / 40 / 60 / 80 deg, the bulk loss per centimetre, and a slab by an independent transfer
matrix; then two simulated frames: a metal plate against a drywall one, and a target behind a
drywall partition.
"""

from pathlib import Path

import numpy as np
import pytest
from rpm_ros.sim.materials import (
    ament_factor,
    bulk_loss_db_per_m,
    fresnel,
    MATERIALS,
    slab_transmission,
    wall_transmission,
)

F = 78.0e9
C = 299792458.0
ANGLES = (0, 20, 40, 60, 80)
# |Gamma| at 78 GHz (TE, TM) at ANGLES, and the bulk loss [dB/cm], worked from ITU-R P.2040-3
HAND = {
    'drywall': ((0.25, 0.27, 0.33, 0.48, 0.77), (0.25, 0.23, 0.16, 0.02, 0.47), 5.0),
    'concrete': ((0.39, 0.41, 0.48, 0.62, 0.85), (0.39, 0.37, 0.29, 0.11, 0.39), 9.9),
    'glass': ((0.43, 0.45, 0.52, 0.65, 0.86), (0.43, 0.41, 0.33, 0.15, 0.36), 8.0),
    'wood': ((0.17, 0.19, 0.24, 0.38, 0.71), (0.17, 0.16, 0.10, 0.06, 0.49), 5.8),
}


@pytest.mark.parametrize('name', sorted(HAND))
def test_fresnel_reflection_and_bulk_loss_match_the_recommendations_values(name):
    mat = MATERIALS[name]
    te, tm, loss = HAND[name]
    eps = mat.permittivity(F)
    normal = abs((1 - np.sqrt(eps)) / (1 + np.sqrt(eps)))
    assert abs(fresnel(mat, 1.0, F)) == pytest.approx(normal, rel=1e-9)
    cos = np.cos(np.radians(ANGLES))
    np.testing.assert_allclose(np.abs(fresnel(mat, cos, F, 'te')), te, atol=0.006)
    np.testing.assert_allclose(np.abs(fresnel(mat, cos, F, 'tm')), tm, atol=0.006)
    assert bulk_loss_db_per_m(mat, F) / 100 == pytest.approx(loss, abs=0.1)


def test_metal_is_a_perfect_conductor_that_mirrors_everything_and_passes_nothing():
    metal = MATERIALS['metal']
    np.testing.assert_allclose(np.abs(fresnel(metal, np.array([1.0, 0.5, 0.1]), F)), 1.0)
    assert wall_transmission(metal, np.array([1.0]), F)[0] == 0.0


def _transfer_matrix_slab(eps: complex, d: float, theta: float) -> float:
    """|T| of a slab in air by the characteristic-matrix method (Born and Wolf, TE)."""
    k0 = 2 * np.pi * F / C
    n_cos_air = np.cos(theta)
    n_cos = np.sqrt(eps - np.sin(theta) ** 2 + 0j)
    delta = k0 * d * n_cos
    m = np.array([[np.cos(delta), 1j * np.sin(delta) / n_cos], [1j * n_cos * np.sin(delta),
                                                                np.cos(delta)]])
    t = 2 * n_cos_air / (
        (m[0, 0] + m[0, 1] * n_cos_air) * n_cos_air + (m[1, 0] + m[1, 1] * n_cos_air)
    )
    return abs(t)


@pytest.mark.parametrize('name,thickness', [('drywall', 0.0125), ('glass', 0.006), ('wood', 0.02)])
@pytest.mark.parametrize('angle', [0.0, 30.0, 60.0])
def test_slab_transmission_agrees_with_an_independent_transfer_matrix(name, thickness, angle):
    mat = MATERIALS[name]
    theta = np.radians(angle)
    ours = slab_transmission(mat, np.array([np.cos(theta)]), F, thickness, 'te')[0]
    assert ours == pytest.approx(_transfer_matrix_slab(mat.permittivity(F), thickness, theta),
                                 rel=1e-6)


def test_a_stud_partition_costs_about_14_db_and_a_pane_of_glass_about_6_one_way():
    drywall = -20 * np.log10(wall_transmission(MATERIALS['drywall'], np.array([1.0]), F)[0])
    glass = -20 * np.log10(wall_transmission(MATERIALS['glass'], np.array([1.0]), F)[0])
    assert 12.5 < drywall < 15.0 and 5.5 < glass < 7.5


def test_the_ament_factor_is_the_hand_value_and_only_smooth_surfaces_stay_specular():
    k = 2 * np.pi * F / C
    assert ament_factor(0.15, 1.0, F) == pytest.approx(np.exp(-2 * (k * 0.15e-3) ** 2))
    assert ament_factor(0.15, 0.5, F) == pytest.approx(np.exp(-2 * (k * 0.15e-3 * 0.5) ** 2))
    assert ament_factor(MATERIALS['glass'].roughness_mm, 1.0, F) > 0.999
    assert ament_factor(MATERIALS['brick'].roughness_mm, 1.0, F) < 0.1


def _plate_scene(tmp_path: Path, wall: dict, target: bool = False, **effects) -> Path:
    """Simulate a radar looking +y at ``wall`` (if any) and, with ``target``, a pole 4 m off."""
    from rpm_ros.sim.run import simulate
    from rpm_ros.sim.scene import parse_scene

    doc = {
        'name': 'plate',
        'seed': 3,
        'walls': [wall] if wall else [],
        'circles': [{'center': [0.05, 4.0], 'radius': 0.1, 'material': 'metal'}] if target else [],
        'trajectory': {'waypoints': [[0, 0], [0.2, 0]], 'speed': 0.5},
        'radars': [{'name': 'radar0', 'extrinsic': {'xyz': [0, 0, 0], 'rpy': [0, 0, 90]}}],
        'effects': {'noise_std': 0.0, 'multipath': False, 'floor_clutter': 0.0,
                    'clutter_objects': 0.0, 'studs': False, **effects},  # a bare sheet's physics
    }
    out = tmp_path / f'run_{len(list(tmp_path.iterdir()))}'
    simulate(parse_scene(doc), out, duration=0.3, loops=1)
    return out


def _range_spectrum(run: Path):
    """Return the first frame's range spectrum (loops, slots, rx, bins), each bin's range [m]."""
    from rpm_ros.radar.capture import Capture
    from rpm_ros.radar.range_fft import range_spectrum

    cap = Capture(run / 'radar0')
    spec = range_spectrum(cap.frame(0))
    return spec, np.arange(spec.shape[-1]) * cap.profile.range_resolution


def _range_profile(run: Path):
    """Return the mean |range FFT| over the first frame's channels, and each bin's range [m]."""
    spec, r = _range_spectrum(run)
    return np.abs(spec).mean(axis=(0, 1, 2)), r


def test_a_metal_plate_returns_about_12_db_more_than_drywall_at_normal_incidence(tmp_path):
    plate = {'points': [[-0.5, 2.0], [0.7, 2.0]]}
    metal, r = _range_profile(_plate_scene(tmp_path, {**plate, 'material': 'metal'}))
    drywall, _ = _range_profile(_plate_scene(tmp_path, {**plate, 'material': 'drywall'}))
    near = np.abs(r - 2.0) < 0.3
    ratio_db = 20 * np.log10(metal[near].max() / drywall[near].max())
    gamma = MATERIALS['drywall'].permittivity(F)
    expected = -20 * np.log10(abs((1 - np.sqrt(gamma)) / (1 + np.sqrt(gamma))))
    assert expected == pytest.approx(12.1, abs=0.2)
    assert ratio_db == pytest.approx(expected, abs=0.5)


def _target_echo(tmp_path: Path, y: float, **effects):
    """Return the pole's echo alone (the partition at ``y``'s own, simulated alone, taken away)."""
    partition = {'points': [[-3.0, y], [3.0, y]], 'material': 'drywall'}
    both, r = _range_spectrum(_plate_scene(tmp_path, partition, target=True, **effects))
    wall, _ = _range_spectrum(_plate_scene(tmp_path, partition, **effects))
    return np.abs(both - wall).mean(axis=(0, 1, 2)), r


def test_a_target_behind_a_drywall_partition_comes_back_down_by_twice_the_one_way_loss(tmp_path):
    through, r = _target_echo(tmp_path, 2.0)     # the partition between the radar and the pole
    clear, _ = _target_echo(tmp_path, 6.0)       # the same partition (same speckle) behind it
    at_target = np.abs(r - 3.9) < 0.2
    measured_db = 20 * np.log10(through[at_target].max() / clear[at_target].max())
    one_way_db = -20 * np.log10(wall_transmission(MATERIALS['drywall'], np.array([1.0]), F)[0])
    assert measured_db == pytest.approx(-2 * one_way_db, abs=1.0)
    hidden, _ = _target_echo(tmp_path, 2.0, transmission=False)    # opaque walls: nothing but
    assert hidden[at_target].max() < 1e-2 * clear[at_target].max()  # the wall's own sidelobes


def test_the_clean_preset_turns_the_materials_physics_off_unless_a_switch_is_set():
    from rpm_ros.errors import SceneError
    from rpm_ros.sim.scene import parse_scene, with_effects

    doc = {'name': 'p', 'trajectory': {'waypoints': [[0, 0], [1, 0]]},
           'radars': [{'name': 'radar0'}]}
    realistic = parse_scene(doc).effects
    assert (realistic.preset, realistic.fresnel, realistic.transmission) == (
        'realistic', True, True)
    clean = parse_scene({**doc, 'effects': {'preset': 'clean'}}).effects
    assert (clean.fresnel, clean.transmission, clean.multipath) == (False, False, True)
    mixed = parse_scene({**doc, 'effects': {'preset': 'clean', 'transmission': True}}).effects
    assert (mixed.fresnel, mixed.transmission) == (False, True)
    scene = with_effects(parse_scene(doc), ['preset=clean', 'transmission=true', 'noise_std=2'])
    assert (scene.effects.fresnel, scene.effects.transmission, scene.effects.noise_std) == (
        False, True, 2.0)
    with pytest.raises(SceneError, match="--effect 'polarization=te': expected KEY=VALUE"):
        with_effects(parse_scene(doc), ['polarization=te'])
    with pytest.raises(SceneError, match='effects.preset: expected one of realistic, clean'):
        parse_scene({**doc, 'effects': {'preset': 'dirty'}})


def _stud_wall():
    from rpm_ros.sim.scene import parse_scene
    from rpm_ros.sim.surfaces import scene_segments

    return scene_segments(parse_scene({
        'name': 'studs',
        'walls': [{'points': [[-1.0, 2.0], [1.0, 2.0]], 'material': 'drywall'}],
        'trajectory': {'waypoints': [[0, 0], [0.2, 0]]},
        'radars': [{'name': 'radar0'}],
    }))


def test_studs_stand_every_0_4_m_inside_drywall_and_block_what_is_behind_them():
    from rpm_ros.sim.surfaces import transmittance

    segments = _stud_wall()
    studs = [i for i, lab in enumerate(segments.label) if lab == 'walls[0].studs']
    centres = 0.5 * (segments.a[studs] + segments.b[studs])
    np.testing.assert_allclose(centres[:, 0], [-0.8, -0.4, 0.0, 0.4, 0.8], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(segments.b[studs] - segments.a[studs], axis=1), 0.05)
    own = np.array([-1, -1])
    t = transmittance(np.zeros(2), np.array([[0.0, 4.0], [0.2, 4.0]]), segments, own, F)
    bare = _transfer_matrix_slab(MATERIALS['drywall'].permittivity(F), 0.0125, 0.0) ** 2
    assert t[0] == 0.0  # behind a metal stud
    assert t[1] == pytest.approx(bare, rel=0.02)  # between studs: the two sheets (at 2.9 deg)


def test_a_stud_comes_back_through_one_sheet_two_ways():
    from dataclasses import replace

    from rpm_ros.sim.returns import radar_returns
    from rpm_ros.sim.scene import Effects
    from rpm_ros.sim.surfaces import surface_scatterers

    segments = _stud_wall()
    scat = surface_scatterers(segments, np.random.default_rng(0))
    quiet = Effects(noise_std=0.0, multipath=False)
    origin, boresight = np.zeros(3), np.array([0.0, 1.0])
    covered = radar_returns(origin, boresight, scat, segments, quiet, 15.0)
    bare = radar_returns(
        origin, boresight, scat, replace(segments, cover=np.full(len(segments), -1)), quiet, 15.0
    )
    centre_stud = [i for i, lab in enumerate(segments.label) if lab == 'walls[0].studs'][2]
    at = (covered.segment == centre_stud)
    assert at.sum() >= 2 and np.array_equal(covered.segment, bare.segment)
    ratio_db = 20 * np.log10(np.abs(covered.amplitude[at]) / np.abs(bare.amplitude[at]))
    one_sheet = -20 * np.log10(
        _transfer_matrix_slab(MATERIALS['drywall'].permittivity(F), 0.0125, 0.0)
    )
    np.testing.assert_allclose(ratio_db, -2 * one_sheet, atol=0.05)  # within 0.7 deg of normal
    assert 6.0 < one_sheet < 7.5


def test_the_roughness_scale_moves_a_walls_return_between_its_mirror_and_its_diffuse_part():
    from rpm_ros.sim.returns import radar_returns
    from rpm_ros.sim.scene import Effects, parse_scene
    from rpm_ros.sim.surfaces import scene_segments, surface_scatterers

    segments = scene_segments(parse_scene({
        'name': 'rough',
        'walls': [{'points': [[-3.0, 2.0], [3.0, 2.0]], 'material': 'concrete'}],
        'trajectory': {'waypoints': [[0, 0], [0.2, 0]]},
        'radars': [{'name': 'radar0'}],
    }))
    scat = surface_scatterers(segments, np.random.default_rng(0))
    origin, boresight = np.zeros(3), np.array([0.0, 1.0])

    def seen(scale):
        quiet = Effects(  # the patch alone (its column in height: test_sim_height)
            noise_std=0.0, multipath=False, roughness_scale=scale, vertical_extent=False
        )
        found = radar_returns(origin, boresight, scat, segments, quiet, 15.0)
        return found.a[:found.n_direct], found.amplitude[:found.n_direct]

    at, measured = seen(1.0)
    patch = scat.patch[0]
    assert np.ptp(scat.patch) < 1e-12
    k, lam = 2 * np.pi * F / C, C / F
    cos_t = 2.0 / np.linalg.norm(at[:, :2], axis=1)    # the wall's normal is -y, 2 m off

    gamma = fresnel(MATERIALS['concrete'], cos_t, F)
    speckle = (scat.speckle * np.exp(1j * scat.phase))[np.isin(scat.xyz[:, 0], at[:, 0])]

    def by_hand(sigma_mm):      # Ament's share in the piece's signed lobe, the rest Lambertian
        rho = np.exp(-2 * (k * sigma_mm * 1e-3 * cos_t) ** 2)
        lobe = np.sinc(k * patch * np.sqrt(1 - cos_t**2) / np.pi)
        diffuse = np.sqrt(1 - rho**2) * np.sqrt(lam / (np.pi * patch)) * cos_t * speckle
        return np.abs(gamma * rho * lobe + np.abs(gamma) * diffuse)

    sigma = MATERIALS['concrete'].roughness_mm
    for scale in (0.0, 0.3, 3.0):
        at_s, amp = seen(scale)
        assert np.array_equal(at_s, at)
        np.testing.assert_allclose(
            np.abs(amp) / np.abs(measured), by_hand(scale * sigma) / by_hand(sigma), rtol=1e-9
        )
    oblique = cos_t < np.cos(np.radians(45))
    mirror = np.abs(seen(0.0)[1])
    assert np.median(mirror[oblique] / np.abs(measured[oblique])) < 0.25   # a mirror: dark


def test_a_metal_wall_in_a_simulated_frame_has_its_ghost_at_twice_its_range(tmp_path):
    # a metal wall 2 m ahead, square to the radar: the radar's face sends its return back to it,
    # one more round trip, a peak at 4 m. By the image method, for a mirror wall and a face as
    # wide as its Fresnel zone, the ghost is 0.5 (the face) x 1/2 (the image twice as far) of
    # the wall's field, once on the TX leg and once on the RX leg, in phase: 6 dB below; the
    # face's 0.2 m keeps it lower
    wall = {'points': [[-1.0, 2.0], [1.0, 2.0]], 'material': 'metal'}
    on, r = _range_profile(_plate_scene(tmp_path, wall, multipath=True))
    off, _ = _range_profile(_plate_scene(tmp_path, wall, multipath=True, face_ghost=False))
    at_wall, ghost = np.abs(r - 2.0) < 0.15, np.abs(r - 4.0) < 0.15
    rise_db = 20 * np.log10(on[ghost].max() / off[ghost].max())
    below_wall_db = 20 * np.log10(on[at_wall].max() / on[ghost].max())
    assert rise_db > 10.0
    assert 6.0 < below_wall_db < 30.0
    assert r[ghost][np.argmax(on[ghost])] == pytest.approx(4.0, abs=0.1)
