"""
The body path.

Waypoints joined by straight lines and circular fillets, driven at constant speed.

Corners become arcs of at most ``turn_radius`` (smaller where the adjacent
segments are short), so heading changes smoothly as an Ackermann vehicle's
does. Body pose: position (x, y, 0), yaw along the path tangent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.errors import SceneError
from rpm_ros.poses.se3 import rot_z, transform


@dataclass(frozen=True)
class _Piece:
    start: np.ndarray  # (2,)
    heading: float  # [rad] at the start
    length: float  # [m]
    curvature: float  # [1/m], 0 for a line


class Path2D:
    """A smoothed waypoint path; poses by arc length [m]."""

    def __init__(
        self, waypoints: np.ndarray, turn_radius: float, source: str = 'trajectory'
    ) -> None:
        pts = np.asarray(waypoints, dtype=np.float64)
        seg = np.diff(pts, axis=0)
        lengths = np.linalg.norm(seg, axis=1)
        if np.any(lengths < 1e-6):
            raise SceneError(f'{source}.waypoints: two consecutive waypoints coincide')
        headings = np.arctan2(seg[:, 1], seg[:, 0])
        self.pieces: list[_Piece] = []
        cursor = pts[0]
        for i in range(len(seg)):
            end = pts[i + 1]
            tangent_out = 0.0
            if i + 1 < len(seg):
                turn = _wrap(headings[i + 1] - headings[i])
                if abs(turn) > np.radians(179):
                    raise SceneError(
                        f'{source}.waypoints: the path reverses at waypoint {i + 1}; '
                        'a vehicle cannot turn on the spot'
                    )
                half = np.tan(abs(turn) / 2)
                radius = (
                    min(turn_radius, 0.5 * min(lengths[i], lengths[i + 1]) / half)
                    if half > 1e-9
                    else 0.0
                )
                tangent_out = radius * half
            direction = seg[i] / lengths[i]
            line_end = end - direction * tangent_out
            self._add_line(cursor, line_end, headings[i])
            if tangent_out > 0:
                turn = _wrap(headings[i + 1] - headings[i])
                radius = tangent_out / np.tan(abs(turn) / 2)
                self.pieces.append(
                    _Piece(line_end, headings[i], radius * abs(turn), np.sign(turn) / radius)
                )
                cursor = end + seg[i + 1] / lengths[i + 1] * tangent_out
            else:
                cursor = end
        self.cumulative = np.concatenate([[0.0], np.cumsum([p.length for p in self.pieces])])

    @property
    def length(self) -> float:
        """Total path length [m]."""
        return float(self.cumulative[-1])

    def _add_line(self, a: np.ndarray, b: np.ndarray, heading: float) -> None:
        length = float(np.linalg.norm(b - a))
        if length > 1e-9:
            self.pieces.append(_Piece(np.array(a, float), heading, length, 0.0))

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """
        Return positions (..., 2) [m] and headings (...) [rad] at arc lengths ``s`` [m].

        Arc lengths beyond the path are clamped to its ends.
        """
        s = np.clip(np.asarray(s, dtype=np.float64), 0.0, self.length)
        k = np.clip(np.searchsorted(self.cumulative, s, side='right') - 1, 0, len(self.pieces) - 1)
        local = s - self.cumulative[k]
        start = np.array([p.start for p in self.pieces])[k]
        h0 = np.array([p.heading for p in self.pieces])[k]
        kappa = np.array([p.curvature for p in self.pieces])[k]
        straight = np.abs(kappa) < 1e-12
        safe = np.where(straight, 1.0, kappa)
        heading = h0 + kappa * local
        dx = np.where(straight, local * np.cos(h0), (np.sin(heading) - np.sin(h0)) / safe)
        dy = np.where(straight, local * np.sin(h0), (np.cos(h0) - np.cos(heading)) / safe)
        return start + np.stack([dx, dy], axis=-1), heading


def body_poses(path: Path2D, s: np.ndarray) -> np.ndarray:
    """Body poses (..., 4, 4) at arc lengths ``s`` [m], z = 0."""
    xy, yaw = path.at(s)
    return transform(rot_z(yaw), np.concatenate([xy, np.zeros(xy.shape[:-1] + (1,))], axis=-1))


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)
