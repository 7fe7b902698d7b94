"""
Pose at any time from timestamped odometry (docs/method.md).

Translation: a cubic Hermite curve between the two samples that bracket
each time, with each sample's velocity the derivative of the parabola
through it and its two neighbours (``cubic``, the default), or a straight
line (``linear``). At 77 GHz a millimetre is 3.2 rad of phase: in a 1 m/s,
1 rad/s turn sampled at 10 Hz the straight line errs by about 1.2 mm, the
cubic by a few hundredths of one. Rotation: slerp. Never extrapolated.
Shared by the offline mapper, the simulator's tests and the pose node.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.errors import PoseError
from rpm_ros.poses.se3 import apply, matrix_to_quaternion, quaternion_to_matrix, slerp, transform


@dataclass(frozen=True)
class PoseTrack:
    """
    Timestamped body poses.

    ``stamps`` (n,) [s], ``positions`` (n, 3) [m], ``quaternions`` (n, 4) xyzw.
    """

    stamps: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.stamps)
        if self.positions.shape != (n, 3) or self.quaternions.shape != (n, 4):
            raise PoseError(
                f'pose track: {n} stamps but positions {self.positions.shape} and quaternions '
                f'{self.quaternions.shape}; expected ({n}, 3) and ({n}, 4)'
            )
        if n and np.any(np.diff(self.stamps) <= 0):
            bad = int(np.flatnonzero(np.diff(self.stamps) <= 0)[0])
            raise PoseError(
                f'pose track: stamps must increase; sample {bad + 1} ({self.stamps[bad + 1]:.6f} '
                's) '
                f'is not after sample {bad} ({self.stamps[bad]:.6f} s)'
            )

    @classmethod
    def from_matrices(cls, stamps: np.ndarray, poses: np.ndarray) -> PoseTrack:
        """Return the track of (n, 4, 4) poses at ``stamps`` (n,) [s]."""
        poses = np.asarray(poses, np.float64)
        return cls(
            np.asarray(stamps, np.float64), poses[:, :3, 3], matrix_to_quaternion(poses[:, :3, :3])
        )

    def bracket(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Index of the sample at or before each time and the fraction towards the next."""
        times = np.asarray(times, dtype=np.float64)
        i = np.clip(np.searchsorted(self.stamps, times, side='right') - 1, 0, len(self.stamps) - 2)
        u = (times - self.stamps[i]) / (self.stamps[i + 1] - self.stamps[i])
        return i, u

    def check(self, times: np.ndarray, max_gap: float) -> None:
        """Raise :class:`PoseError` unless samples bracket every time, ``max_gap`` [s] apart."""
        times = np.asarray(times, dtype=np.float64)
        if len(self.stamps) < 2:
            raise PoseError(
                f'pose track: need at least 2 odometry samples, have {len(self.stamps)}'
            )
        lo, hi = float(times.min()), float(times.max())
        if lo < self.stamps[0] or hi > self.stamps[-1]:
            raise PoseError(
                f'times {lo:.6f}..{hi:.6f} s are not inside the odometry '
                f'{self.stamps[0]:.6f}..{self.stamps[-1]:.6f} s (no extrapolation)'
            )
        i, _ = self.bracket(times)
        gap = float(np.max(self.stamps[i + 1] - self.stamps[i]))
        if gap > max_gap:
            raise PoseError(
                f'odometry bracket of {gap:.3f} s around {lo:.6f}..{hi:.6f} s exceeds '
                f'max_gap {max_gap:.3f} s'
            )

    def at(
        self, times: np.ndarray, max_gap: float = np.inf, interpolation: str = 'cubic'
    ) -> np.ndarray:
        """
        Body poses (..., 4, 4) at ``times`` [s] (any shape).

        Raises :class:`PoseError` if not bracketed.

        ``interpolation``: ``cubic`` (Hermite) or ``linear`` translation between the bracketing
        samples.
        """
        times = np.asarray(times, dtype=np.float64)
        self.check(times, max_gap)
        i, u = self.bracket(times)
        p0, p1 = self.positions[i], self.positions[i + 1]
        if interpolation == 'linear':
            p = p0 + (p1 - p0) * u[..., None]
        elif interpolation == 'cubic':
            h = (self.stamps[i + 1] - self.stamps[i])[..., None]
            u3 = u[..., None]
            # the velocities at the few samples bracketing the times, each computed once
            samples, which = np.unique(i, return_inverse=True)
            v = self.velocity(np.concatenate([samples, samples + 1]))
            v0 = v[: len(samples)][which].reshape(p0.shape)
            v1 = v[len(samples):][which].reshape(p0.shape)
            p = (
                (2 * u3**3 - 3 * u3**2 + 1) * p0
                + (u3**3 - 2 * u3**2 + u3) * h * v0
                + (-2 * u3**3 + 3 * u3**2) * p1
                + (u3**3 - u3**2) * h * v1
            )
        else:
            raise PoseError(f"interpolation must be 'cubic' or 'linear', found {interpolation!r}")
        q = slerp(self.quaternions[i], self.quaternions[i + 1], u)
        return transform(quaternion_to_matrix(q), p)

    def velocity(self, k: np.ndarray) -> np.ndarray:
        """
        Return the velocity [m/s] at samples ``k``: the derivative at ``t_k`` of a parabola.

        The parabola through samples k - 1, k, k + 1; at the track's ends, the slope to the one
        neighbour.
        """
        k = np.asarray(k)
        n = len(self.stamps)
        lo, hi = np.maximum(k - 1, 0), np.minimum(k + 1, n - 1)
        t, p = self.stamps, self.positions
        h_prev, h_next = t[k] - t[lo], t[hi] - t[k]
        d_prev = (p[k] - p[lo]) / np.where(h_prev > 0, h_prev, 1.0)[..., None]
        d_next = (p[hi] - p[k]) / np.where(h_next > 0, h_next, 1.0)[..., None]
        both = (h_prev > 0) & (h_next > 0)
        w_prev = np.where(
            both, h_next / np.where(both, h_prev + h_next, 1.0), (h_prev > 0).astype(float)
        )
        return w_prev[..., None] * d_prev + (1.0 - w_prev)[..., None] * d_next


def antenna_positions(
    body_poses: np.ndarray, body_T_radar: np.ndarray, antennas: np.ndarray
) -> np.ndarray:
    """
    World positions of antennas.

    Poses (..., 4, 4) x antennas (k, 3) in the radar frame -> (..., k, 3) [m].
    """
    world_T_radar = body_poses @ body_T_radar
    return apply(world_T_radar[..., None, :, :], antennas)
