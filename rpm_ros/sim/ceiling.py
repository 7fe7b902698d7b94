"""
What hangs above the scan plane: a suspended ceiling, its T-bar grid, light fittings and ducts.

The 2-D LiDAR that makes the ground truth does not see any of it; the radar does, through its
elevation pattern, at the slant range, so back-projection onto the scan plane lays it over
beyond its ground range. Each kind returns as the walls' physics says (rpm_ros.sim.materials),
in the convention of :mod:`rpm_ros.sim.returns`, where a wall patch of length ``l`` stands for
``l`` x 1 m of wall:

- **tiles**: a rough board seen from below, diffuse only (its specular direction is straight
  down): ``|Gamma| sqrt(1 - rho^2) sqrt(lambda / pi) cos theta`` per patch of a wall's diffuse
  power per square metre, ``theta`` from the vertical; ``Gamma`` in the polarisation a
  horizontal surface sees (TM where the walls see TE: the plane of incidence holds the
  vertical), as the board's transmission for what hangs above it;
- **light fittings**: metal, their louvres fully diffuse (``rho = 0``, a choice: no measured
  pattern found);
- **the T-bar grid**: each bar's web, a vertical metal strip ``BAR_WEB_M`` tall, mirrors in
  azimuth as a wall patch does, times the strip's elevation integral ``h sinc(k h sin el)``
  against what a wall patch stands for: a 1 m line, or with ``vertical_extent`` the coherent
  column of a wall at :data:`~rpm_ros.sim.height.REFERENCE_RANGE_M` (its Fresnel height
  ``sqrt(lambda R / 2)``, :func:`strip_column`);
- **ducts**: metal cylinders, each patch of the axis mirroring at the point of the surface that
  faces the robot's path, weakened by the convex mirror's divergence factor
  ``sqrt(a / (a + r))`` (monostatic, geometrical optics), and with ``vertical_extent`` the
  column factor a wall has (the cylinder's stationary-phase height is the flat column's times
  that same factor); a duct above the tiles is seen through them (one sheet, both ways, at the
  ray's incidence).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.radar.profile import SPEED_OF_LIGHT
from rpm_ros.sim.echo import echo_amplitude, sight
from rpm_ros.sim.height import coherent_column, fresnel_height, REFERENCE_RANGE_M
from rpm_ros.sim.materials import (
    ament_factor,
    fresnel,
    horizontal_polarisation,
    MATERIALS,
    roughened,
    slab_transmission,
    specular_lobe,
)
from rpm_ros.sim.scene import Ceiling, Effects
from rpm_ros.sim.surfaces import Segments, transmittance, visible


TILE, LIGHT, BAR, DUCT = range(4)
TILE_DENSITY = 4.0  # tile scatterers per square metre
LIGHT_DENSITY = 25.0  # light-fitting scatterers per square metre
BAR_SPACING = 0.1  # grid-bar patch length [m]
DUCT_SPACING = 0.05  # duct patch length [m]: its lobe holds the same power as 2 cm ones
BAR_WEB_M = 0.038  # a T-bar's web height [m] (the common 38 mm profile)
WALL_PATCH_M = 0.02  # the walls' patch length (rpm_ros.sim.surfaces) [m]
_NAMES = tuple(MATERIALS)
_METAL = _NAMES.index('metal')


@dataclass(frozen=True)
class CeilingScatterers:
    """
    Points above the scan plane.

    ``xyz`` (P, 3) [m], ``kind`` (P,) (TILE, LIGHT, BAR, DUCT), ``axis`` (P, 3): a bar's or a
    duct's direction (unit; 0 for tiles and lights), ``strength`` (P,) [1] (patch size and
    speckle), ``phase`` (P,) [rad], ``patch`` (P,) [m], ``radius`` (P,): a duct's [m].
    """

    xyz: np.ndarray
    kind: np.ndarray
    axis: np.ndarray
    strength: np.ndarray
    phase: np.ndarray
    patch: np.ndarray
    radius: np.ndarray
    material: int  # the tiles' index into MATERIALS
    tiles_z: float  # the tiles' height above the scan plane [m]

    def __len__(self) -> int:
        return len(self.xyz)


def ceiling_scatterers(
    ceiling: Ceiling,
    segments: Segments,
    path_xy: np.ndarray,
    floor_height: float,
    rng: np.random.Generator,
) -> CeilingScatterers:
    """
    Return the ceiling's scatterers over the scene's extent (its surfaces and path, 1 m more).

    ``floor_height``: the floor below the scan plane [m] (negative); the ceiling stands
    ``ceiling.height`` above it.
    """
    pts = np.concatenate([segments.a, segments.b, path_xy]) if len(segments) else path_xy
    lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
    z = floor_height + ceiling.height
    parts = []
    tiles_rng, lights_rng, bars_rng, ducts_rng = rng.spawn(4)  # each kind its own draws

    def add(g, xyz, kind, axis, patch, radius=0.0, area=None):
        n = len(xyz)
        size = patch if area is None else area
        speckle = g.rayleigh(1.0 / np.sqrt(np.pi / 2), n)
        parts.append((xyz, np.full(n, kind), np.broadcast_to(axis, (n, 3)),
                      np.sqrt(size) * speckle, np.full(n, patch), np.full(n, radius),
                      g.uniform(-np.pi, np.pi, n)))

    n_tiles = tiles_rng.poisson(TILE_DENSITY * np.prod(hi - lo))
    xy = tiles_rng.uniform(lo, hi, (n_tiles, 2))
    in_light = np.zeros(len(xy), bool)
    for light in ceiling.lights:
        half = light.size / 2
        in_light |= np.all(np.abs(xy - light.center) <= half, axis=1)
        n = lights_rng.poisson(LIGHT_DENSITY * np.prod(light.size))
        lxy = light.center + lights_rng.uniform(-half, half, (n, 2))
        add(lights_rng, np.c_[lxy, np.full(n, z - 0.01)], LIGHT, np.zeros(3), 0.0,
            area=1.0 / (LIGHT_DENSITY * WALL_PATCH_M))
    xy = xy[~in_light]
    add(tiles_rng, np.c_[xy, np.full(len(xy), z)], TILE, np.zeros(3), 0.0,
        area=1.0 / (TILE_DENSITY * WALL_PATCH_M))
    if ceiling.grid > 0:
        for axis in (0, 1):  # bars along x, then along y, on the grid through the origin
            other = 1 - axis
            lines = np.arange(np.ceil(lo[other] / ceiling.grid), hi[other] / ceiling.grid + 1e-9)
            along = np.arange(lo[axis], hi[axis], BAR_SPACING)
            g = np.zeros((len(lines) * len(along), 3))
            g[:, axis] = np.tile(along, len(lines)) + bars_rng.uniform(0, BAR_SPACING, len(g))
            g[:, other] = np.repeat(lines * ceiling.grid, len(along))
            g[:, 2] = z - BAR_WEB_M / 2
            add(bars_rng, g, BAR, np.eye(3)[axis], BAR_SPACING)
    for duct in ceiling.ducts:
        zd = floor_height + ceiling.duct_height(duct)
        for p0, p1 in zip(duct.points[:-1], duct.points[1:]):
            length = float(np.linalg.norm(p1 - p0))
            n = max(1, int(np.ceil(length / DUCT_SPACING)))
            u = (np.arange(n) + ducts_rng.uniform(0.0, 1.0, n)) / n
            on_axis = np.c_[p0 + u[:, None] * (p1 - p0), np.full(n, zd)]
            direction = np.r_[(p1 - p0) / length, 0.0]
            add(ducts_rng, _facing_path(on_axis, direction, duct.radius, path_xy), DUCT,
                direction, length / n, duct.radius)
    xyz, kind, axis, strength, patch, radius, phase = (
        np.concatenate([p[k] for p in parts]) for k in range(7)
    )
    return CeilingScatterers(
        xyz, kind, axis, strength, phase, patch, radius, _NAMES.index(ceiling.material), z,
    )


def strip_column(
    height_m: float, sin_el: np.ndarray, freq_hz: float, vertical_extent: bool
) -> np.ndarray:
    """
    Return a vertical strip's elevation integral against what a wall patch stands for [1].

    ``|integral exp(2 j k z sin el) dz|`` over the strip's ``height_m`` [m],
    ``h sinc(k h sin el)``, over 1 m (a line), or with ``vertical_extent`` over a wall column's
    Fresnel height at :data:`~rpm_ros.sim.height.REFERENCE_RANGE_M` (where the column factor is
    1). The strip is
    far shorter than a Fresnel zone, so its integral holds no curvature term.
    """
    k = 2.0 * np.pi * freq_hz / SPEED_OF_LIGHT
    strip = height_m * np.abs(np.sinc(k * height_m * np.asarray(sin_el) / np.pi))
    reference = fresnel_height(REFERENCE_RANGE_M, freq_hz) if vertical_extent else 1.0
    return strip / reference


def _facing_path(on_axis: np.ndarray, direction: np.ndarray, radius: float, path_xy: np.ndarray):
    """Return the points of a duct's surface facing the nearest point of the path (at z = 0)."""
    nearest = path_xy[np.argmin(np.linalg.norm(on_axis[:, None, :2] - path_xy[None], axis=-1), 1)]
    to_path = np.c_[nearest, np.zeros(len(nearest))] - on_axis
    to_path -= (to_path @ direction)[:, None] * direction  # in the duct's cross-section
    norm = np.linalg.norm(to_path, axis=1, keepdims=True)
    return on_axis + radius * to_path / np.maximum(norm, 1e-9)


def ceiling_returns(
    origin: np.ndarray,
    boresight: np.ndarray,
    above: CeilingScatterers,
    segments: Segments,
    effects: Effects,
    max_range: float,
    freq_hz: float,
):
    """
    Return the points (Q, 3) and complex amplitudes (Q,) [ADC counts] seen from ``origin``.

    As :func:`rpm_ros.sim.returns.radar_returns`: 1/(R_tx R_rx) spreading, the board's pattern
    in azimuth and elevation one way, and the walls between passed through (boxes and circles
    stand lower than the ceiling and do not block it).
    """
    view = sight(above.xyz, origin, boresight)
    idx = np.flatnonzero(view.in_front(max_range))
    view = view[idx]
    rel, r, r_xy = view.rel, view.r, view.r_xy
    kind = above.kind[idx]
    sin_el = np.abs(rel[:, 2]) / r
    gain = np.zeros(len(idx))
    wavelength = SPEED_OF_LIGHT / freq_hz
    tiles = kind == TILE
    table = roughened(effects.roughness_scale)
    board = table[above.material]
    rho = ament_factor(board.roughness_mm, sin_el[tiles], freq_hz)
    flat = horizontal_polarisation(effects.polarisation)  # what a horizontal surface sees
    gain[tiles] = (
        np.abs(fresnel(board, sin_el[tiles], freq_hz, flat))
        * np.sqrt(np.maximum(1.0 - rho**2, 0.0)) * np.sqrt(wavelength / np.pi) * sin_el[tiles]
    )
    lights = kind == LIGHT
    gain[lights] = np.sqrt(wavelength / np.pi) * sin_el[lights]
    metal = table[_METAL].roughness_mm
    bars = kind == BAR
    if np.any(bars):
        normal = np.c_[-above.axis[idx][bars, 1], above.axis[idx][bars, 0]]
        cos_inc = np.abs(np.einsum('ij,ij->i', normal, rel[bars, :2])) / r_xy[bars]
        strip = strip_column(BAR_WEB_M, sin_el[bars], freq_hz, effects.vertical_extent)
        gain[bars] = (
            ament_factor(metal, cos_inc, freq_hz)
            * specular_lobe(cos_inc, BAR_SPACING, freq_hz) * strip
        )
    ducts = kind == DUCT
    if np.any(ducts):
        sin_psi = np.abs(np.einsum('ij,ij->i', above.axis[idx][ducts], rel[ducts])) / r[ducts]
        cos_psi = np.sqrt(np.maximum(1.0 - sin_psi**2, 0.0))
        a = above.radius[idx][ducts]
        gain[ducts] = (
            ament_factor(metal, cos_psi, freq_hz)
            * specular_lobe(cos_psi, above.patch[idx][ducts], freq_hz)
            * np.sqrt(a / (a + r[ducts]))
        )
        if effects.vertical_extent:
            gain[ducts] *= coherent_column(r[ducts])
    xy = above.xyz[idx, :2]
    walls_only = np.broadcast_to(~segments.is_wall, (len(idx), len(segments)))
    if effects.transmission:
        through = transmittance(origin[:2], xy, segments, walls_only, freq_hz,
                                effects.polarisation, r_xy / r)
    else:
        through = visible(origin[:2], xy, segments, walls_only).astype(float)
    hidden = above.xyz[idx, 2] > above.tiles_z + 1e-9
    if np.any(hidden):
        through[hidden] *= slab_transmission(board, sin_el[hidden], freq_hz, None, flat)
    amp = echo_amplitude(effects.signal_scale, above.strength[idx], gain, view, through)
    return above.xyz[idx], amp * np.exp(1j * above.phase[idx])
