"""
What one radar sees from one pose: direct returns, multipath ghosts and their amplitudes.

Amplitude of a direct return [ADC counts]:
``scale * strength * backscatter(incidence) * pattern(azimuth)^2 * T^2 / (R_tx R_rx)``
with a fixed random phase per scatterer: the backscatter of its material
(rpm_ros.sim.materials: Fresnel reflection, its coherent and diffuse parts),
and ``T`` the one-way transmittance of the walls between (0 through solids and
metal). Scatterers behind the radar, facing away, or beyond the maximum range
return nothing. A first-order ghost is the image of a bright scatterer mirrored
in a wall, on the TX leg, the RX leg, or both (double bounce), weighted by the
wall's coherent reflection at the bounce. The ``clean`` preset has ad-hoc
material gains, opaque walls and a constant bounce gain instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.radar.antenna import antenna_pattern as pattern
from rpm_ros.sim.materials import ament_factor, backscatter, fresnel, LEGACY, MATERIALS
from rpm_ros.sim.scene import Effects
from rpm_ros.sim.surfaces import first_hit, Scatterers, Segments, transmittance, visible


_MATS = tuple(MATERIALS.values())
_LEGACY = tuple(LEGACY[name] for name in MATERIALS)
# one-way elevation amplitude pattern cos(el)^4: about +-25 deg two-way 6 dB
ELEVATION_EXPONENT = 4.0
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
) -> Returns:
    """
    Return what a radar at ``origin`` (3,) [m] sees looking along ``boresight``.

    ``boresight``: (2,), a unit vector in the xy plane; ``freq_hz``: the chirp's centre [Hz].
    """
    rel = scat.xyz - origin
    r = np.linalg.norm(rel, axis=1)
    r_xy = np.maximum(np.linalg.norm(rel[:, :2], axis=1), 1e-9)
    cos_az = rel[:, :2] @ boresight / r_xy
    keep = (r > 0.1) & (r < max_range) & (cos_az > 0.0)
    cos_inc = np.einsum('ij,ij->i', scat.normal, -rel[:, :2]) / r_xy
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
    gain = np.empty(len(idx))
    surf = surface[idx]
    mats = scat.material[idx]
    for m in np.unique(mats[surf]):
        sel = surf & (mats == m)
        if effects.fresnel:
            gain[sel] = backscatter(
                _MATS[m], cos_inc[idx][sel], freq_hz, scat.patch[idx][sel], effects.polarisation
            )
        else:
            gain[sel] = _LEGACY[m].gain(cos_inc[idx][sel])
    grazing = (
        np.abs(rel[idx, 2]) / r[idx]
    )  # clutter below the radar: return grows with grazing angle
    gain[~surf] = np.maximum(grazing[~surf], 0.05)
    cos_el = r_xy[idx] / r[idx]
    beam = pattern(cos_az[idx]) * cos_el**ELEVATION_EXPONENT  # one-way, azimuth and elevation
    amp = effects.signal_scale * scat.strength[idx] * gain * beam**2 * through**2 / r[idx] ** 2
    amplitude = amp * np.exp(1j * scat.phase[idx])
    a = b = scat.xyz[idx]
    direct = Returns(a, b, amplitude, len(idx), scat.segment[idx])
    if not effects.multipath or len(idx) == 0:
        return direct
    return _with_ghosts(direct, origin, boresight, segments, effects, max_range, freq_hz)


def _with_ghosts(
    direct: Returns,
    origin: np.ndarray,
    boresight: np.ndarray,
    segments: Segments,
    effects: Effects,
    max_range: float,
    freq_hz: float,
) -> Returns:
    walls = np.flatnonzero(segments.is_wall)
    if len(walls) == 0:
        return direct
    top = np.argsort(-np.abs(direct.amplitude))[:MULTIPATH_SOURCES]
    q = direct.a[top]
    a_w, b_w, n_w = segments.a[walls], segments.b[walls], segments.normal[walls]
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
    if len(p_idx) == 0:
        return direct
    bounce = origin[:2] + t[p_idx, w_idx][:, None] * d[p_idx, w_idx]
    clear = (
        first_hit(
            np.broadcast_to(origin[:2], bounce.shape), bounce, segments, exclude=walls[w_idx]
        )
        >= 1 - 1e-6
    )
    # the bounced wave lights the source's object from the wall side: its own outline does not
    # block it
    labels = np.array(segments.label + ('',))
    own = labels[direct.segment[top][p_idx]]
    mask = (labels[None, :-1] == own[:, None]) & (direct.segment[top][p_idx] >= 0)[:, None]
    mask[np.arange(len(w_idx)), walls[w_idx]] = True
    clear &= first_hit(bounce, q[p_idx, :2], segments, exclude=mask) >= 1 - 1e-6
    p_idx, w_idx = p_idx[clear], w_idx[clear]
    img = np.c_[image[p_idx, w_idx], q[p_idx, 2]]
    r_direct = np.linalg.norm(q[p_idx] - origin, axis=1)
    r_image = np.linalg.norm(img - origin, axis=1)
    keep = r_image < max_range
    p_idx, w_idx, img, r_direct, r_image = (
        p_idx[keep],
        w_idx[keep],
        img[keep],
        r_direct[keep],
        r_image[keep],
    )
    spec = _bounce_reflection(
        segments, walls[w_idx], img[:, :2] - origin[:2], effects, freq_hz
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
    one = base * r_direct / r_image  # TX -> wall -> q -> RX, and the reverse
    two = one * spec * leg * r_direct / r_image  # double bounce
    src = q[p_idx]
    a = np.concatenate([direct.a, img, src, img])
    b = np.concatenate([direct.b, src, img, img])
    amplitude = np.concatenate([direct.amplitude, one, one, two])
    return Returns(a, b, amplitude, direct.n_direct)


def _bounce_reflection(
    segments: Segments, wall: np.ndarray, towards: np.ndarray, effects: Effects, freq_hz: float
) -> np.ndarray:
    """
    Return the field a wall mirrors at each bounce (P,) [1].

    Its coherent reflection ``|Gamma(theta)| rho(theta)`` at the incidence of the ray
    ``towards`` (P, 2) the image; in the ``clean`` preset the constant ``multipath_gain`` times
    the ad-hoc table's specular reflectivity.
    """
    mats = segments.material[wall]
    if not effects.fresnel:
        return effects.multipath_gain * np.array(
            [_LEGACY[m].specular * _LEGACY[m].reflectivity for m in mats]
        )
    d = towards / np.maximum(np.linalg.norm(towards, axis=1, keepdims=True), 1e-9)
    cos_b = np.abs(np.einsum('ij,ij->i', d, segments.normal[wall]))
    out = np.empty(len(wall))
    for m in np.unique(mats):
        sel = mats == m
        mat = _MATS[m]
        out[sel] = np.abs(fresnel(mat, cos_b[sel], freq_hz, effects.polarisation)) * ament_factor(
            mat.roughness_mm, cos_b[sel], freq_hz
        )
    return out
