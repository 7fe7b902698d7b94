"""
Scene surfaces as 2-D segments and as radar scatterers; line-of-sight tests.

Walls are two-sided polylines; boxes and circles (16-gons) are closed
outlines whose normals point outwards and which return only from their
outside. Scatterers sit along every segment at ``spacing`` (a third of the
6 cm range resolution by default, so surfaces look continuous), each the
centre of a piece of surface: contiguous pieces, whose coherent parts add in
phase into the surface's physical optics (rpm_ros.sim.returns), with a random
phase and a speckle amplitude each for their diffuse part (a rough surface). A
circle's pieces lie on the circle itself, each with its own radial normal. The
``clean`` preset's scatterers are jittered along the segment instead, a random
phase on the whole of each.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from rpm_ros.sim.materials import LEGACY, MATERIALS, wall_transmission
from rpm_ros.sim.scene import Scene


CIRCLE_SIDES = 16
# the surfaces' piece length [m]: the signal scale is set for pieces this long, whose field is
# the square root of their length; a piece's field grows with its length (physical optics)
PIECE_M = 0.02
# metal studs inside a stud partition: one every 0.4 m (16 in centres, the common framing), their
# flange 50 mm wide; spacing by wall material (a wall's ``studs`` key overrides it)
STUD_SPACING = {'drywall': 0.4}
STUD_FLANGE = 0.05
_MATERIAL_NAMES = tuple(MATERIALS)


@dataclass(frozen=True)
class Segments:
    """
    Surface segments.

    Endpoints ``a``, ``b`` (S, 2) [m], outward ``normal`` (S, 2), ``two_sided`` (S,), ``material``
    index into ``MATERIALS`` (S,), ``is_wall`` (S,); ``thickness`` of one sheet [m] and ``sheets``
    (S,) of a wall (0 for the outline of a box or circle: a solid, opaque); ``cover`` (S,): for
    a stud inside a wall, the wall's segment (one of its sheets lies in front of the stud on
    either side), -1 for every other segment.
    """

    a: np.ndarray
    b: np.ndarray
    normal: np.ndarray
    two_sided: np.ndarray
    material: np.ndarray
    is_wall: np.ndarray
    label: tuple[str, ...] = ()
    thickness: np.ndarray | None = None
    sheets: np.ndarray | None = None
    cover: np.ndarray | None = None  # (S,) the wall segment whose sheet covers a stud, else -1

    def __len__(self) -> int:
        return len(self.a)

    def of_kind(self, kind: str) -> np.ndarray:
        """Return which segments outline a ``kind`` of object: 'boxes', 'circles', 'walls' (S,)."""
        return np.array([lab.startswith(f'{kind}[') for lab in self.label], bool)


@dataclass(frozen=True)
class Scatterers:
    """
    Point scatterers.

    ``xyz`` (P, 3) [m], ``normal`` (P, 2), ``segment`` (P,) index or -1 for clutter, ``two_sided``
    (P,), ``material`` (P,), ``strength`` (P,) [1] (patch size included), ``phase`` (P,) [rad],
    ``patch`` (P,): the length of surface each stands for [m] (0 for clutter), ``speckle`` (P,)
    [1]: the amplitude of its diffuse part (Rayleigh, mean 1; 1 where ``strength`` holds it).
    """

    xyz: np.ndarray
    normal: np.ndarray
    segment: np.ndarray
    two_sided: np.ndarray
    material: np.ndarray
    strength: np.ndarray
    phase: np.ndarray
    patch: np.ndarray
    speckle: np.ndarray

    def __len__(self) -> int:
        return len(self.xyz)

    def concat(self, other: 'Scatterers') -> 'Scatterers':
        return Scatterers(
            *(
                np.concatenate([getattr(self, f), getattr(other, f)])
                for f in self.__dataclass_fields__
            )
        )

    def subset(self, keep: np.ndarray) -> 'Scatterers':
        return Scatterers(*(getattr(self, f)[keep] for f in self.__dataclass_fields__))


def scene_segments(scene: Scene) -> Segments:
    """All surfaces of the scene as segments."""
    rows = []  # (a, b, outward normal or None, two_sided, material, is_wall)
    labels, build = [], []  # build: (sheet thickness [m], sheets) per segment
    for k, wall in enumerate(scene.walls):
        mat = MATERIALS[wall.material]
        for p, q in zip(wall.points[:-1], wall.points[1:]):
            rows.append((p, q, None, True, wall.material, True))
            labels.append(f'walls[{k}]')
            build.append((wall.thickness or mat.thickness_m, wall.sheets or mat.sheets))
    for k, box in enumerate(scene.boxes):
        c, s = np.cos(np.radians(box.yaw_deg)), np.sin(np.radians(box.yaw_deg))
        hx, hy = box.size / 2
        corners = box.center + np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]]) @ np.array(
            [[c, s], [-s, c]]
        )
        rows += _closed(corners, box.center, box.material)
        labels += [f'boxes[{k}]'] * 4
        build += [(0.0, 0)] * 4
    for k, circle in enumerate(scene.circles):
        ang = np.linspace(0, 2 * np.pi, CIRCLE_SIDES, endpoint=False)
        corners = circle.center + circle.radius * np.stack([np.cos(ang), np.sin(ang)], 1)
        rows += _closed(corners, circle.center, circle.material)
        labels += [f'circles[{k}]'] * CIRCLE_SIDES
        build += [(0.0, 0)] * CIRCLE_SIDES
    cover = [-1] * len(rows)
    if scene.effects.studs:  # after everything else: the other surfaces keep their scatterers
        wall_rows = [i for i, lab in enumerate(labels) if lab.startswith('walls[')]
        for k, wall in enumerate(scene.walls):
            spacing = wall.studs if wall.studs is not None else STUD_SPACING.get(wall.material, 0)
            pieces = [i for i in wall_rows if labels[i] == f'walls[{k}]']
            for i, a, b in _studs(wall.points, spacing, STUD_FLANGE):
                rows.append((a, b, None, True, 'metal', False))
                labels.append(f'walls[{k}].studs')
                build.append((0.0, 0))
                cover.append(pieces[i])
    if not rows:
        empty = np.zeros((0, 2))
        return Segments(
            empty, empty, empty, np.zeros(0, bool), np.zeros(0, int), np.zeros(0, bool), (),
            np.zeros(0), np.zeros(0, int), np.zeros(0, int),
        )
    a = np.array([r[0] for r in rows], float)
    b = np.array([r[1] for r in rows], float)
    d = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    left = np.stack([-d[:, 1], d[:, 0]], 1)
    normal = np.array([left[i] if r[2] is None else r[2] for i, r in enumerate(rows)])
    return Segments(
        a,
        b,
        normal,
        np.array([r[3] for r in rows]),
        np.array([_MATERIAL_NAMES.index(r[4]) for r in rows]),
        np.array([r[5] for r in rows]),
        tuple(labels),
        np.array([b[0] for b in build], float),
        np.array([b[1] for b in build], int),
        np.array(cover, int),
    )


def _studs(points: np.ndarray, spacing: float, flange: float):
    """
    Yield (piece, a, b) for the studs of a wall polyline: flanges ``flange`` [m] wide on its line.

    Centred every ``spacing`` [m] along the polyline from ``spacing / 2``; ``piece``: the index of
    the straight piece the stud stands in; a stud that would straddle a corner is left out.
    """
    if spacing <= 0:
        return
    lengths = np.linalg.norm(np.diff(points, axis=0), axis=1)
    starts = np.concatenate([[0.0], np.cumsum(lengths)])
    for centre in np.arange(spacing / 2, starts[-1], spacing):
        i = int(np.searchsorted(starts, centre, side='right')) - 1
        u0, u1 = centre - flange / 2 - starts[i], centre + flange / 2 - starts[i]
        if u0 < 0 or u1 > lengths[i]:
            continue
        d = (points[i + 1] - points[i]) / lengths[i]
        yield i, points[i] + u0 * d, points[i] + u1 * d


def _closed(corners: np.ndarray, centre: np.ndarray, material: str) -> list:
    rows = []
    for p, q in zip(corners, np.roll(corners, -1, axis=0)):
        d = (q - p) / np.linalg.norm(q - p)
        n = np.array([-d[1], d[0]])
        if np.dot(n, (p + q) / 2 - centre) < 0:
            n = -n
        rows.append((p, q, n, False, material, False))
    return rows


def surface_scatterers(
    segments: Segments, rng: np.random.Generator, spacing: float = PIECE_M, legacy: bool = False
) -> Scatterers:
    """
    Return scatterers along every segment, ``spacing`` [m] apart on average, at z = 0.

    Each stands for the piece of surface around it: its strength is the piece's length over the
    square root of :data:`PIECE_M` (a field that grows with the piece, so that the surface's
    return does not depend on ``spacing``), its ``speckle`` the diffuse part's amplitude; its
    material's reflection is applied where it returns (rpm_ros.sim.returns). ``legacy`` (the
    ``clean`` preset) jitters the scatterers along the segment, folds the speckle into the
    strength and the ad-hoc table's reflectivity too, which that preset's gain applies a second
    time.
    """
    parts = []
    circles = [lab.startswith('circles[') for lab in segments.label] or [False] * len(segments)
    for i in range(len(segments)):
        length = float(np.linalg.norm(segments.b[i] - segments.a[i]))
        n = max(1, int(np.ceil(length / spacing)))
        jitter = rng.uniform(0.0, 1.0, n)
        u = (np.arange(n) + (jitter if legacy else 0.5)) / n  # piece centres, contiguous
        xy = segments.a[i] + u[:, None] * (segments.b[i] - segments.a[i])
        normal = np.broadcast_to(segments.normal[i], (n, 2))
        if circles[i] and not legacy:
            xy, normal = _on_circle(segments, i, xy)
        rough = rng.rayleigh(
            1.0 / np.sqrt(np.pi / 2), n
        )  # mean 1, a speckle-like spread of patch strengths
        parts.append((xy, np.full(n, i), rough, np.full(n, length / n), normal))
    if not parts:
        return _empty()
    xy = np.concatenate([p[0] for p in parts])
    seg = np.concatenate([p[1] for p in parts])
    rough = np.concatenate([p[2] for p in parts])
    patch = np.concatenate([p[3] for p in parts])
    strength = patch / np.sqrt(PIECE_M)
    if legacy:
        strength = (
            np.sqrt(patch) * rough
            * np.array([LEGACY[m].reflectivity for m in _MATERIAL_NAMES])[segments.material[seg]]
        )
    return Scatterers(
        np.c_[xy, np.zeros(len(xy))],
        np.concatenate([p[4] for p in parts]),
        seg,
        segments.two_sided[seg],
        segments.material[seg],
        strength,
        rng.uniform(-np.pi, np.pi, len(xy)),
        patch,
        np.ones(len(xy)) if legacy else rough,
    )


def _on_circle(segments: Segments, i: int, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Return points of a circle's side ``i`` moved onto the circle, and their radial normals.

    The circle through the corners of the regular :data:`CIRCLE_SIDES`-gon the side belongs to:
    its centre lies the side's apothem behind the side's middle, along the outward normal.
    """
    half = np.pi / CIRCLE_SIDES
    side = float(np.linalg.norm(segments.b[i] - segments.a[i]))
    radius = side / (2.0 * np.sin(half))
    centre = (segments.a[i] + segments.b[i]) / 2 - segments.normal[i] * radius * np.cos(half)
    out = xy - centre
    normal = out / np.linalg.norm(out, axis=1, keepdims=True)
    return centre + radius * normal, normal


def _empty() -> Scatterers:
    z = np.zeros(0)
    return Scatterers(
        np.zeros((0, 3)), np.zeros((0, 2)), z.astype(int), z.astype(bool), z.astype(int), z, z, z,
        z
    )


def crossings(
    origins: np.ndarray, ends: np.ndarray, segments: Segments, exclude: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """
    Return where each ray ``origin -> end`` (R, 2) crosses each segment: (t, hit), both (R, S).

    ``t``: the fraction along the ray; ``hit``: the ray crosses the segment ahead of its origin.
    ``exclude``: a segment index per ray to ignore (R,) (the scatterer's own surface, -1 for none),
    or a mask (R, S) of segments to ignore per ray.
    """
    o = origins[:, None, :]
    r = (ends - origins)[:, None, :]
    a = segments.a[None]
    s = (segments.b - segments.a)[None]
    denom = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]
    qp = a - o
    with np.errstate(divide='ignore', invalid='ignore'):
        t = (qp[..., 0] * s[..., 1] - qp[..., 1] * s[..., 0]) / denom
        u = (qp[..., 0] * r[..., 1] - qp[..., 1] * r[..., 0]) / denom
    hit = (np.abs(denom) > 1e-12) & (t > 1e-9) & (u >= 0.0) & (u <= 1.0)
    if exclude is not None:
        exclude = np.asarray(exclude)
        hit &= (
            ~exclude
            if exclude.ndim == 2
            else np.arange(len(segments))[None, :] != exclude[:, None]
        )
    return t, hit


def distance_to_segments(xy: np.ndarray, segments: Segments) -> np.ndarray:
    """Distance of each point ``xy`` (P, 2) to the nearest segment [m] (P,); inf without any."""
    if not len(segments):
        return np.full(len(xy), np.inf)
    ab = segments.b - segments.a
    t = np.clip(
        np.einsum('pwj,wj->pw', xy[:, None] - segments.a[None], ab) / np.sum(ab * ab, 1), 0, 1
    )
    closest = segments.a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(xy[:, None] - closest, axis=-1), axis=1)


def first_hit(
    origins: np.ndarray, ends: np.ndarray, segments: Segments, exclude: np.ndarray | None = None
) -> np.ndarray:
    """
    Fraction along each ray ``origin -> end`` (R, 2) where it first crosses a segment.

    Inf if none. ``exclude`` as for :func:`crossings`.
    """
    if len(segments) == 0:
        return np.full(len(origins), np.inf)
    t, hit = crossings(origins, ends, segments, exclude)
    return np.where(hit, t, np.inf).min(axis=1)


def visible(
    origin: np.ndarray, points: np.ndarray, segments: Segments, own: np.ndarray
) -> np.ndarray:
    """
    Return whether each point (P, 2) is in line of sight of ``origin`` (2,).

    The point's own segment does not block it.
    """
    if len(points) == 0:
        return np.zeros(0, bool)
    t = first_hit(np.broadcast_to(origin, points.shape), points, segments, exclude=own)
    return t >= 1.0 - 1e-6


def transmittance(
    origin: np.ndarray,
    points: np.ndarray,
    segments: Segments,
    own: np.ndarray,
    freq_hz: float,
    polarisation: str = 'te',
    cos_el: np.ndarray | None = None,
) -> np.ndarray:
    """
    Return the one-way field transmittance from ``origin`` (2,) to each point (P, 2) [1].

    The product of :func:`rpm_ros.sim.materials.wall_transmission` over every wall the ray
    crosses, at the ray's incidence on it (``cos_el`` (P,): the cosine of each ray's elevation,
    for rays out of the scan plane; the walls are vertical); 0 through a box or circle (solid)
    or a conductor. The point's own segment is not crossed.
    """
    if len(points) == 0 or len(segments) == 0:
        return np.ones(len(points))
    t, hit = crossings(np.broadcast_to(origin, points.shape), points, segments, own)
    out = np.ones(len(points))
    rays, segs = np.nonzero(hit & (t < 1.0 - 1e-6))  # walls between, not beyond the point
    if len(rays) == 0:
        return out
    ray = points[rays] - origin
    d = ray / np.linalg.norm(ray, axis=1, keepdims=True)
    cos_inc = np.abs(np.einsum('ij,ij->i', d, segments.normal[segs]))
    if cos_el is not None:
        cos_inc = cos_inc * cos_el[rays]
    trans = np.zeros(len(rays))  # solids and conductors stay 0
    for k in np.unique(segs):
        sel = segs == k
        trans[sel] = _wall_transmission(segments, int(k), cos_inc[sel], freq_hz, polarisation)
    np.multiply.at(out, rays, trans)
    return out


def cover_transmission(
    segments: Segments, seg: np.ndarray, cos_inc: np.ndarray, freq_hz: float, polarisation: str
) -> np.ndarray:
    """
    Return the one-way |T| of the sheet in front of each scatterer of segments ``seg`` (P,) [1].

    One sheet of the covering wall (``segments.cover``) at incidences ``cos_inc`` for a stud, 1
    for every other surface.
    """
    out = np.ones(len(seg))
    if segments.cover is None or len(seg) == 0:
        return out
    cover = segments.cover[seg]
    for k in np.unique(cover[cover >= 0]):
        sel = cover == k
        out[sel] = _wall_transmission(
            segments, int(k), np.abs(cos_inc[sel]), freq_hz, polarisation, sheets=1
        )
    return out


def _wall_transmission(
    segments: Segments,
    k: int,
    cos_inc,
    freq_hz: float,
    polarisation: str,
    sheets: int | None = None,
):
    """
    Return segment ``k``'s one-way |T| at incidences ``cos_inc`` (0 for a solid's outline).

    ``sheets``: that many of its sheets instead of all of them (the one in front of a stud).
    """
    if sheets is None:
        sheets = int(segments.sheets[k]) if segments.sheets is not None else 0
    if sheets == 0:
        return np.zeros(len(cos_inc))
    wall = replace(
        MATERIALS[_MATERIAL_NAMES[segments.material[k]]],
        thickness_m=float(segments.thickness[k]),
        sheets=sheets,
    )
    return wall_transmission(wall, cos_inc, freq_hz, polarisation)
