"""The radar's pose at every chirp of a frame (docs/method.md)."""

from __future__ import annotations

import numpy as np
from rpm_ros.poses.interpolation import PoseTrack
from rpm_ros.radar.profile import ChirpProfile


def chirp_radar_poses(
    track: PoseTrack,
    frame_stamp: float,
    profile: ChirpProfile,
    body_T_radar: np.ndarray,
    max_gap: float,
    time_offset: float = 0.0,
    interpolation: str = 'cubic',
) -> np.ndarray:
    """
    world_T_radar (loops, slots, 4, 4) at each chirp's start.

    Raises PoseError when not bracketed.

    ``frame_stamp`` [s] is the frame start on the radar clock; ``time_offset``
    [s] converts it to the odometry clock; ``interpolation``: see :meth:`PoseTrack.at`.
    """
    times = frame_stamp + time_offset + profile.chirp_start_times()
    return track.at(times, max_gap, interpolation) @ body_T_radar


def extrinsic_matrix(extrinsic_T, extrinsic_R) -> np.ndarray:
    """body_T_radar from FAST-LIO style parameters: translation [3] and row-major rotation [9]."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(extrinsic_R, dtype=np.float64).reshape(3, 3)
    T[:3, 3] = np.asarray(extrinsic_T, dtype=np.float64)
    return T


def mid_frame_pose(radar_poses: np.ndarray) -> np.ndarray:
    """
    Return the frame's reference pose.

    Loop ``L // 2``, TX slot ``S // 2`` of world_T_radar (L, S, 4, 4).
    """
    return radar_poses[radar_poses.shape[0] // 2, radar_poses.shape[1] // 2]
