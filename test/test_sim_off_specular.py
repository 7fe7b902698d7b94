"""Off specular, surfaces return what physical optics and roughness give, not their facets."""

import numpy as np
import pytest
from rpm_ros.sim.returns import radar_returns
from rpm_ros.sim.scene import parse_scene
from rpm_ros.sim.surfaces import scene_segments, surface_scatterers

F = 78.0e9
K = 2 * np.pi * F / 299792458.0
QUIET = {
    'noise_std': 0.0, 'multipath': False, 'floor_clutter': 0.0, 'clutter_objects': 0.0,
    'face_ghost': False, 'studs': False, 'ceiling': False,
}


def _field(points, material, origin, boresight, seed=0, spacing=0.02, **effects) -> complex:
    """Return the sum of a wall's returns at the radar, each at its two-way path phase."""
    scene = parse_scene({
        'name': 'plate', 'seed': seed,
        'walls': [{'points': [list(p) for p in points], 'material': material}],
        'trajectory': {'waypoints': [[-5, 0], [5, 0]], 'speed': 0.5},
        'radars': [{'name': 'radar0', 'extrinsic': {'rpy': [0, 0, 90]}}],
        'effects': {**QUIET, **effects},
    })
    segments = scene_segments(scene)
    scat = surface_scatterers(segments, np.random.default_rng(seed), spacing)
    o = np.array([origin[0], origin[1], 0.0])
    ret = radar_returns(o, np.asarray(boresight, float), scat, segments, scene.effects, 40.0, F)
    path = np.linalg.norm(ret.a - o, axis=1) + np.linalg.norm(ret.b - o, axis=1)
    return complex(np.sum(ret.amplitude * np.exp(-1j * K * path)))


def _oblique_db(material, theta_deg, spacing=0.02, seed=0, **effects) -> float:
    """Return a 1.2 m plate 3 m beside the path, its normal along it, over a facing one [dB]."""
    broadside = abs(_field([[-0.6, 3.0], [0.6, 3.0]], 'metal', (0.0, 0.0), (0, 1), **effects))
    dx = 3.0 / np.tan(np.radians(theta_deg))  # the radar dx before the plate: theta off normal
    plate = _field([[0.0, 2.4], [0.0, 3.6]], material, (-dx, 0.0), (0, 1), seed=seed,
                   spacing=spacing, **effects)
    return 20 * np.log10(abs(plate) / broadside)


@pytest.mark.parametrize('material', ['metal', 'glass'])
def test_a_mirror_plate_seen_only_obliquely_returns_40_db_below_a_broadside_one(material):
    for theta in (40.0, 50.0, 60.0, 70.0, 80.0):
        assert _oblique_db(material, theta, roughness_scale=0.0) < -40.0


def test_the_oblique_return_of_a_mirror_does_not_follow_the_piece_spacing():
    # physical optics of the whole plate: its edges, whatever length the pieces have
    for theta in (40.0, 60.0):
        levels = [_oblique_db('metal', theta, s, roughness_scale=0.0) for s in (0.01, 0.02, 0.04)]
        assert np.ptp(levels) < 1.5


def test_a_rough_plate_returns_obliquely_by_its_roughness():
    # the diffuse share sqrt(1 - rho^2) grows with roughness: a rough metal plate comes back
    # stronger obliquely than a mirror, by more than the speckle of one draw
    mirror = _oblique_db('metal', 60.0, roughness_scale=0.0)
    draws = [_oblique_db('drywall', 60.0, seed=s, roughness_scale=30.0) for s in range(8)]
    rough = 10 * np.log10(np.mean(10 ** (np.array(draws) / 10)))  # the mean power
    assert rough > mirror + 10.0


def test_a_rough_plates_return_decorrelates_with_the_view_angle_as_van_cittert_zernike_says():
    # a fully diffuse 0.2 m plate 20 m away (its far field): over many draws of its speckle the
    # correlation of its field at two view angles is |sinc(k L d(sin theta))|, first null where
    # d(sin theta) = lambda / (2 L)
    length, r = 0.2, 20.0
    plate = [[-length / 2, 0.0], [length / 2, 0.0]]
    steps = np.array([0.0, 0.25, 0.5, 0.75, 1.0, 1.5]) * np.pi / (K * length)  # d(sin theta)
    sin0 = 0.1
    fields = np.zeros((600, len(steps)), complex)
    for seed in range(fields.shape[0]):
        for j, ds in enumerate(steps):
            s = sin0 + ds
            origin = (r * s, -r * np.sqrt(1 - s**2))
            fields[seed, j] = _field(plate, 'drywall', origin, -np.array(origin) / r, seed=seed,
                                     roughness_scale=30.0)
    ref = fields[:, 0]
    for j, ds in enumerate(steps):
        rho = abs(np.vdot(ref, fields[:, j])) / np.sqrt(
            np.vdot(ref, ref).real * np.vdot(fields[:, j], fields[:, j]).real
        )
        assert rho == pytest.approx(abs(np.sinc(K * length * ds / np.pi)), abs=0.1)
