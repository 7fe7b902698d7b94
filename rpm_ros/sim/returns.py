"""
What one radar sees from one pose: direct returns, multipath ghosts and their amplitudes.

Amplitude of a direct return [ADC counts]:
``scale * strength * backscatter(incidence) * pattern(azimuth)^2 * T^2 / (R_tx R_rx)``:
the backscatter of its material (rpm_ros.sim.materials: Fresnel reflection, its
coherent part at the piece's path phase, so that a surface's pieces add into its
physical optics, and its diffuse part with a speckle amplitude and phase per piece;
clutter and the ``clean`` preset's surfaces a fixed random phase on the whole),
and ``T`` the one-way transmittance of the walls between (0 through solids and
metal). Scatterers behind the radar, facing away, or beyond the maximum range
return nothing. A first-order ghost is the image of a bright scatterer mirrored
in a wall or a box face, or at a circle's specular point (weakened by the convex
mirror's divergence factor), on the TX leg, the RX leg, or both (double
bounce), weighted by the mirror's coherent reflection at the bounce. The
radar-wall-radar ghost is the same with two mirrors on the leg: the wave goes
to a wall, back to the radar's own face, which mirrors it to the wall again
(twice the range of the wall seen square on). The ``clean`` preset has ad-hoc
material gains, opaque walls, a constant bounce gain and only walls for mirrors
instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.radar.antenna import antenna_pattern as pattern
from rpm_ros.sim.ceiling import ceiling_returns, CeilingScatterers
from rpm_ros.sim.echo import echo_amplitude, sight
from rpm_ros.sim.height import bistatic_range, coherent_column, diffuse_column
from rpm_ros.sim.materials import (
    ament_factor,
    backscatter,
    fresnel,
    LEGACY,
    MATERIALS,
    roughened,
)
from rpm_ros.sim.scene import Effects
from rpm_ros.sim.scene_model import Ceiling
from rpm_ros.sim.surfaces import (
    cover_transmission,
    first_hit,
    Scatterers,
    Segments,
    transmittance,
    visible,
)


_LEGACY = tuple(LEGACY[name] for name in MATERIALS)
MULTIPATH_SOURCES = 48  # brightest direct returns that spawn ghosts


@dataclass(frozen=True)
class Returns:
    """
    Paths to synthesise.

    TX-leg points ``a`` and RX-leg points ``b`` (P, 3) [m], ``amplitude`` (P,) complex.
    """

    a: np.ndarray
    b: np.ndarray
    amplitude: np.ndarray
    n_direct: int
    segment: np.ndarray | None = None  # surface segment of each direct return (-1: clutter)

    def __len__(self) -> int:
        return len(self.a)


def radar_returns(
    origin: np.ndarray,
    boresight: np.ndarray,
    scat: Scatterers,
    segments: Segments,
    effects: Effects,
    max_range: float,
    freq_hz: float = 78.0e9,
    above: CeilingScatterers | None = None,
    room_height: float = Ceiling.height,
) -> Returns:
    """
    Return what a radar at ``origin`` (3,) [m] sees looking along ``boresight``.

    ``boresight``: (2,), a unit vector in the xy plane; ``freq_hz``: the chirp's centre [Hz];
    ``above``: what hangs above the scan plane (rpm_ros.sim.ceiling), seen directly;
    ``room_height``: floor to ceiling [m], the height the surfaces stand (``vertical_extent``).
    """
    view = sight(scat.xyz, origin, boresight)
    keep = view.in_front(max_range)
    cos_inc = np.einsum('ij,ij->i', scat.normal, -view.rel[:, :2]) / view.r_xy
    surface = scat.segment >= 0
    keep &= ~surface | np.where(scat.two_sided, np.abs(cos_inc) > 0.02, cos_inc > 0.02)
    idx = np.flatnonzero(keep)
    if effects.transmission:
        through = transmittance(
            origin[:2], scat.xyz[idx, :2], segments, scat.segment[idx], freq_hz,
            effects.polarisation,
        )
        seen = through > 1e-4  # below -80 dB two-way ... -160 dB: nothing the ADC resolves
        idx, through = idx[seen], through[seen]
    else:
        idx = idx[visible(origin[:2], scat.xyz[idx, :2], segments, scat.segment[idx])]
        through = np.ones(len(idx))
    if segments.cover is not None and np.any(segments.cover >= 0):  # studs behind a sheet
        stud = np.flatnonzero(surface[idx] & (segments.cover[scat.segment[idx]] >= 0))
        if effects.transmission:
            through[stud] *= cover_transmission(
                segments, scat.segment[idx][stud], cos_inc[idx][stud], freq_hz,
                effects.polarisation,
            )
        else:
            through[stud] = 0.0  # inside an opaque wall
    gain = np.empty(len(idx))
    surf = surface[idx]
    mats = scat.material[idx]
    table = roughened(effects.roughness_scale)
    view = view[idx]
    coherent, diffuse = _columns(view.r, surf, effects, room_height)
    random_phase = np.exp(1j * scat.phase[idx])
    gain = gain.astype(complex)
    for m in np.unique(mats[surf]):
        sel = surf & (mats == m)
        if effects.fresnel:  # already at its phase: the coherent part's, the diffuse part's own
            gain[sel] = backscatter(
                table[m], cos_inc[idx][sel], freq_hz, scat.patch[idx][sel], effects.polarisation,
                coherent[sel], diffuse[sel], scat.speckle[idx][sel] * random_phase[sel],
            )
        else:  # the ad-hoc table's lobe, as one coherent part, at a random phase
            gain[sel] = _LEGACY[m].gain(cos_inc[idx][sel]) * coherent[sel] * random_phase[sel]
    grazing = np.abs(view.rel[:, 2]) / view.r  # clutter below: the return grows with grazing
    gain[~surf] = np.maximum(grazing[~surf], 0.05) * random_phase[~surf]
    amplitude = echo_amplitude(effects.signal_scale, scat.strength[idx], gain, view, through)
    a = b = scat.xyz[idx]
    direct = Returns(a, b, amplitude, len(idx), scat.segment[idx])
    if above is not None and effects.ceiling and len(above):
        xyz, amp_up = ceiling_returns(
            origin, boresight, above, segments, effects, max_range, freq_hz
        )
        direct = Returns(
            np.r_[a, xyz], np.r_[b, xyz], np.r_[amplitude, amp_up], len(idx) + len(xyz),
            np.r_[scat.segment[idx], np.full(len(xyz), -1)],
        )
    if not effects.multipath or direct.n_direct == 0:
        return direct
    return _with_ghosts(direct, origin, boresight, segments, effects, max_range, freq_hz)


def _columns(
    r: np.ndarray, surface: np.ndarray, effects: Effects, room_height: float
) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the column factors (coherent, diffuse) of returns at ranges ``r`` [m] (each (N,)).

    Those of a surface's column between the floor and the ceiling (rpm_ros.sim.height) where
    ``surface`` and ``vertical_extent``, 1 elsewhere (clutter, the patch alone).
    """
    coherent, diffuse = np.ones(len(r)), np.ones(len(r))
    if effects.vertical_extent and np.any(surface):
        z_low = effects.floor_height
        coherent[surface] = coherent_column(r[surface])
        diffuse[surface] = diffuse_column(r[surface], z_low, z_low + room_height)
    return coherent, diffuse


def _with_ghosts(
    direct: Returns,
    origin: np.ndarray,
    boresight: np.ndarray,
    segments: Segments,
    effects: Effects,
    max_range: float,
    freq_hz: float,
) -> Returns:
    top = np.argsort(-np.abs(direct.amplitude))[:MULTIPATH_SOURCES]
    q = direct.a[top]
    labels = np.array(segments.label + ('',))
    flat = np.flatnonzero(
        segments.is_wall
        | (effects.solid_mirrors & segments.of_kind('boxes'))
    )
    parts = [_flat_bounces(q, origin, segments, flat)]
    if effects.solid_mirrors:
        parts.append(_circle_bounces(q, origin, segments))
    if effects.face_ghost and effects.face_reflectivity > 0:
        parts.append(
            _face_bounces(
                q, origin, boresight, segments, flat, effects.face_width,
                effects.face_reflectivity,
            )
        )
    p_idx, seg, bounce, image, normal, divergence = (
        np.concatenate([part[n] for part in parts]) for n in range(6)
    )
    if len(p_idx) == 0:
        return direct
    # the mirror does not block the legs to and from its bounce (a circle: none of its sides),
    # nor does the outline of the object the source belongs to block the leg to it (the bounced
    # wave lights it from the mirror's side)
    mirror = np.zeros((len(p_idx), len(segments)), bool)
    mirror[np.arange(len(p_idx)), seg] = True
    curved = segments.of_kind('circles')[seg]
    mirror[curved] |= labels[None, :-1] == labels[seg][curved][:, None]
    own = labels[direct.segment[top][p_idx]]
    mask = (labels[None, :-1] == own[:, None]) & (direct.segment[top][p_idx] >= 0)[:, None]
    clear = first_hit(np.broadcast_to(origin[:2], bounce.shape), bounce, segments, exclude=mirror)
    clear = clear >= 1 - 1e-6
    clear &= first_hit(bounce, q[p_idx, :2], segments, exclude=mask | mirror) >= 1 - 1e-6
    img = np.c_[image, q[p_idx, 2]]
    r_direct = np.linalg.norm(q[p_idx] - origin, axis=1)
    r_image = np.linalg.norm(img - origin, axis=1)
    keep = clear & (r_image < max_range)
    p_idx, seg, img, normal, divergence, r_direct, r_image = (
        x[keep] for x in (p_idx, seg, img, normal, divergence, r_direct, r_image)
    )
    spec = divergence * _bounce_reflection(
        segments.material[seg], normal, img[:, :2] - origin[:2], effects, freq_hz
    )
    # the bounced leg leaves the board towards the image: weight it by the pattern there instead
    cos_direct = (
        (q[p_idx, :2] - origin[:2])
        @ boresight
        / np.maximum(np.linalg.norm(q[p_idx, :2] - origin[:2], axis=1), 1e-9)
    )
    cos_image = (
        (img[:, :2] - origin[:2])
        @ boresight
        / np.maximum(np.linalg.norm(img[:, :2] - origin[:2], axis=1), 1e-9)
    )
    leg = pattern(cos_image) / np.maximum(pattern(cos_direct), 1e-6)
    base = direct.amplitude[top][p_idx] * spec * leg
    one = base * r_direct / r_image  # TX -> mirror -> q -> RX, and the reverse
    two = one * spec * leg * r_direct / r_image  # double bounce
    if effects.vertical_extent:  # a surface's column over the longer path's Fresnel zone
        column = direct.segment[top][p_idx] >= 0
        one[column] *= np.sqrt(bistatic_range(r_image, r_direct)[column] / r_direct[column])
        two[column] *= np.sqrt(r_image[column] / r_direct[column])
    src = q[p_idx]
    a = np.concatenate([direct.a, img, src, img])
    b = np.concatenate([direct.b, src, img, img])
    amplitude = np.concatenate([direct.amplitude, one, one, two])
    return Returns(a, b, amplitude, direct.n_direct)


def _flat_bounces(q: np.ndarray, origin: np.ndarray, segments: Segments, mirrors: np.ndarray):
    """
    Return the bounces of the sources ``q`` (P, 3) off the flat ``mirrors`` (segment indices).

    (source, segment, bounce point (B, 2), image (B, 2), normal (B, 2), divergence (B,) = 1):
    the image of each source mirrored in each segment's line, where the ray from the radar at
    ``origin`` to the image crosses the segment itself, the source and the radar on the same
    side of it.
    """
    a_w, b_w, n_w = segments.a[mirrors], segments.b[mirrors], segments.normal[mirrors]
    side_q = np.einsum('pwj,wj->pw', q[:, None, :2] - a_w[None], n_w)  # (P, W)
    side_o = np.einsum('wj,wj->w', origin[:2] - a_w, n_w)  # (W,)
    image = q[:, None, :2] - 2 * side_q[..., None] * n_w[None]  # (P, W, 2)
    d = image - origin[:2]
    seg = b_w - a_w
    denom = d[..., 0] * seg[None, :, 1] - d[..., 1] * seg[None, :, 0]
    qp = a_w[None] - origin[:2]
    with np.errstate(divide='ignore', invalid='ignore'):
        t = (qp[..., 0] * seg[None, :, 1] - qp[..., 1] * seg[None, :, 0]) / denom
        u = (qp[..., 0] * d[..., 1] - qp[..., 1] * d[..., 0]) / denom
    ok = (
        (np.sign(side_q) == np.sign(side_o)[None])
        & (np.abs(side_q) > 0.05)
        & (t > 0)
        & (t < 1)
        & (u >= 0)
        & (u <= 1)
    )
    p_idx, w_idx = np.nonzero(ok)
    bounce = origin[:2] + t[p_idx, w_idx][:, None] * d[p_idx, w_idx]
    return (
        p_idx,
        mirrors[w_idx],
        bounce,
        image[p_idx, w_idx],
        n_w[w_idx],
        np.ones(len(p_idx)),
    )


def _face_bounces(
    q: np.ndarray,
    origin: np.ndarray,
    boresight: np.ndarray,
    segments: Segments,
    mirrors: np.ndarray,
    face_width: float,
    face_reflectivity: float,
):
    """
    Return the bounces of ``q`` (P, 3) via a wall and the radar's face, as _flat_bounces does.

    The face is a mirror ``face_width`` [m] wide through ``origin``, square to ``boresight`` (2,).
    The leg from the radar goes to a wall (the bounce returned), back to the face, and from it
    to the source: its unfolded length is the distance to the source mirrored in the face and
    then in the wall (the image returned). Kept where the ray meets the face within half its
    width of the centre; the face's ``face_reflectivity`` [1] is returned as the divergence.
    """
    ahead = (q[:, :2] - origin[:2]) @ boresight
    behind = q[:, :2] - 2.0 * ahead[:, None] * boresight  # the sources mirrored in the face
    p_idx, seg, bounce, image, normal, _ = _flat_bounces(
        np.c_[behind, q[:, 2]], origin, segments, mirrors
    )
    # from the bounce the wave heads for the mirrored source: where it crosses the face's line
    src = behind[p_idx]
    h_b, h_s = (bounce - origin[:2]) @ boresight, (src - origin[:2]) @ boresight
    ok = (ahead[p_idx] > 0) & (h_b > 0) & (h_s < 0)
    with np.errstate(divide='ignore', invalid='ignore'):
        at = bounce + (h_b / (h_b - h_s))[:, None] * (src - bounce)
    ok &= np.linalg.norm(at - origin[:2], axis=1) <= 0.5 * face_width
    return (
        p_idx[ok], seg[ok], bounce[ok], image[ok], normal[ok],
        np.full(int(ok.sum()), face_reflectivity),
    )


def circle_specular_point(
    origin: np.ndarray, q: np.ndarray, centre: np.ndarray, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """
    Return where rays from ``origin`` (2,) to each ``q`` (P, 2) mirror off a circle.

    (points (P, 2) [m], valid (P,)): the point of the arc facing both that makes the path
    ``|origin - p| + |p - q|`` stationary (angle of incidence = angle of reflection; for a convex
    mirror the shortest such path), found on 64 angles and refined twice by a parabola through
    the best angle and its neighbours. Not valid where no point of the circle faces both.
    """
    phi = np.linspace(-np.pi, np.pi, 64, endpoint=False)
    step = phi[1] - phi[0]

    def path(angles: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Path lengths (P, K) via the circle at ``angles`` (P, K) to ``ends``; inf: not facing."""
        n = np.stack([np.cos(angles), np.sin(angles)], -1)  # (P, K, 2)
        p = centre + radius * n
        to_o, to_q = origin - p, ends[:, None] - p
        faces = (np.einsum('pkj,pkj->pk', n, to_o) > 0) & (np.einsum('pkj,pkj->pk', n, to_q) > 0)
        length = np.linalg.norm(to_o, axis=-1) + np.linalg.norm(to_q, axis=-1)
        return np.where(faces, length, np.inf)

    coarse = path(np.broadcast_to(phi, (len(q), len(phi))), q)
    valid = np.isfinite(coarse).any(axis=1)
    best = phi[np.argmin(coarse, axis=1)]  # an invalid row keeps phi[0]
    for h in (step, step / 8):
        around = best[valid, None] + h * np.array([-1.0, 0.0, 1.0])
        f = path(around, q[valid])
        f = np.where(np.isfinite(f), f, f[:, 1:2])  # an edge of the arc: no step across it
        with np.errstate(invalid='ignore'):  # a centre off the arc (inf): no step, as curv <= 0
            curv = f[:, 0] - 2 * f[:, 1] + f[:, 2]
            shift = np.where(curv > 0, 0.5 * (f[:, 0] - f[:, 2]) / np.maximum(curv, 1e-30), 0.0)
        best[valid] += h * np.clip(shift, -1.0, 1.0)
    points = centre + radius * np.stack([np.cos(best), np.sin(best)], -1)
    return points, valid


def _circle_bounces(q: np.ndarray, origin: np.ndarray, segments: Segments):
    """
    Return the bounces of the sources ``q`` (P, 3) off the scene's circles, as _flat_bounces.

    The bounce is the circle's specular point (:func:`circle_specular_point`); the image lies
    on the incident ray, ``|p - q|`` beyond the bounce (the path length at the radar); the
    reflected field is weakened by the convex mirror's divergence factor
    ``sqrt((s1 + s2) / (s1 + s2 + 2 s1 s2 / (a cos theta)))`` (geometrical optics, the in-plane
    curvature ``1 / a``; 1 for a flat mirror).
    """
    labels = np.array(segments.label)
    out = [[] for _ in range(6)]
    for name in sorted({lab for lab in segments.label if lab.startswith('circles[')}):
        facets = np.flatnonzero(labels == name)
        centre = segments.a[facets].mean(axis=0)
        radius = float(np.linalg.norm(segments.a[facets[0]] - centre))
        points, valid = circle_specular_point(origin[:2], q[:, :2], centre, radius)
        p_idx = np.flatnonzero(valid)
        bounce = points[p_idx]
        normal = (bounce - centre) / radius
        s1 = np.linalg.norm(bounce - origin[:2], axis=1)
        s2 = np.linalg.norm(q[p_idx, :2] - bounce, axis=1)
        incident = (bounce - origin[:2]) / np.maximum(s1[:, None], 1e-9)
        cos_t = np.clip(-np.einsum('ij,ij->i', incident, normal), 1e-3, 1.0)
        divergence = np.sqrt((s1 + s2) / (s1 + s2 + 2.0 * s1 * s2 / (radius * cos_t)))
        nearest = facets[
            np.argmin(
                np.linalg.norm(
                    0.5 * (segments.a[facets] + segments.b[facets])[None] - bounce[:, None],
                    axis=-1,
                ),
                axis=1,
            )
        ]
        image = bounce + incident * s2[:, None]
        for lst, x in zip(out, (p_idx, nearest, bounce, image, normal, divergence)):
            lst.append(x)
    if not out[0]:
        return (
            np.zeros(0, int), np.zeros(0, int), np.zeros((0, 2)), np.zeros((0, 2)),
            np.zeros((0, 2)), np.zeros(0),
        )
    return tuple(np.concatenate(lst) for lst in out)


def _bounce_reflection(
    materials: np.ndarray,
    normal: np.ndarray,
    towards: np.ndarray,
    effects: Effects,
    freq_hz: float,
) -> np.ndarray:
    """
    Return the field a mirror reflects at each bounce (P,) [1].

    Its coherent reflection ``|Gamma(theta)| rho(theta)`` (material indices ``materials``, unit
    ``normal`` (P, 2) at the bounce) at the incidence of the ray ``towards`` (P, 2) the image; in
    the ``clean`` preset the constant ``multipath_gain`` times the ad-hoc table's specular
    reflectivity.
    """
    mats = materials
    if not effects.fresnel:
        return effects.multipath_gain * np.array(
            [_LEGACY[m].specular * _LEGACY[m].reflectivity for m in mats]
        )
    d = towards / np.maximum(np.linalg.norm(towards, axis=1, keepdims=True), 1e-9)
    cos_b = np.abs(np.einsum('ij,ij->i', d, normal))
    out = np.empty(len(mats))
    table = roughened(effects.roughness_scale)
    for m in np.unique(mats):
        sel = mats == m
        mat = table[m]
        out[sel] = np.abs(fresnel(mat, cos_b[sel], freq_hz, effects.polarisation)) * ament_factor(
            mat.roughness_mm, cos_b[sel], freq_hz
        )
    return out
