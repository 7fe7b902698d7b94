"""
Conversions between rclpy messages and the core's arrays.

(large arrays via array.array, read with frombuffer).
"""

from __future__ import annotations

import array
from dataclasses import dataclass

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseArray
from nav_msgs.msg import MapMetaData, OccupancyGrid
import numpy as np
from rpm_ros.io import radar_frames
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.poses.se3 import matrix_to_quaternion, quaternion_to_matrix, transform
from sensor_msgs.msg import Image, PointCloud2, PointField
from std_msgs.msg import Header


UPDATE_DTYPE = np.dtype(
    [
        ('ix', '<i4'),
        ('iy', '<i4'),
        ('magnitude', '<f8'),
        ('count', '<f8'),
        ('frame_count', '<f8'),
        ('frame_re', '<f8'),
        ('frame_im', '<f8'),
    ]
)


def to_time(t: float) -> Time:
    sec = int(np.floor(t))
    return Time(sec=sec, nanosec=min(int(round((t - sec) * 1e9)), 999_999_999))


def from_time(msg: Time) -> float:
    return msg.sec + msg.nanosec * 1e-9


def stamp_key(msg: Time) -> tuple[int, int]:
    """Return an exact key for matching messages of the same frame."""
    return (msg.sec, msg.nanosec)


@dataclass(frozen=True)
class InProcessFrame:
    """
    A raw frame handed from the ingest to the SAR node in one process.

    (``graph.link_in_process``): the header and the int16 I/Q array (loops, slots, rx, samples, 2)
    an ``adc_raw`` Image would carry, without building the 12.6 MB message (its copy and its
    construction cost 10-45 ms a frame here).
    """

    header: Header
    iq: np.ndarray


def image_from_frame(frame_iq: np.ndarray, stamp: float, frame_id: str) -> Image:
    f = radar_frames.image_fields(frame_iq)
    msg = Image(
        height=f['height'],
        width=f['width'],
        encoding=f['encoding'],
        is_bigendian=0,
        step=f['step'],
    )
    msg.header.stamp, msg.header.frame_id = to_time(stamp), frame_id
    data = array.array('B')
    data.frombytes(f['data'])  # one copy, straight from the contiguous array
    msg.data = data
    return msg


def poses_to_msg(poses: np.ndarray, stamp: Time, frame_id: str) -> PoseArray:
    """(n, 4, 4) transforms as a PoseArray."""
    msg = PoseArray()
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    q = matrix_to_quaternion(poses[:, :3, :3])
    out = []
    for T, qq in zip(poses, q):
        p = Pose()
        p.position.x, p.position.y, p.position.z = (float(v) for v in T[:3, 3])
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = (float(v) for v in qq)
        out.append(p)
    msg.poses = out
    return msg


def poses_from_msg(msg: PoseArray) -> np.ndarray:
    pos = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses])
    q = np.array(
        [[p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w] for p in msg.poses]
    )
    return transform(quaternion_to_matrix(q), pos)


def sar_update_msg(
    ix, iy, magnitude, count, frame_count: float, frame_values, stamp: Time, frame_id: str
) -> PointCloud2:
    """
    Return the updated SAR cells as a message, lossless (int32 indices, float64 values).

    ``|M|`` and ``Mn`` after the frame, and the frame's own complex contribution ``frame_values``
    (for the radar's recent image).
    """
    rec = np.zeros(len(ix), UPDATE_DTYPE)
    rec['ix'], rec['iy'], rec['magnitude'], rec['count'], rec['frame_count'] = (
        ix,
        iy,
        magnitude,
        count,
        frame_count,
    )
    rec['frame_re'], rec['frame_im'] = np.real(frame_values), np.imag(frame_values)
    msg = PointCloud2(
        height=1,
        width=len(rec),
        is_bigendian=False,
        point_step=UPDATE_DTYPE.itemsize,
        row_step=UPDATE_DTYPE.itemsize * len(rec),
        is_dense=True,
    )
    msg.fields = [
        PointField(
            name=n,
            offset=UPDATE_DTYPE.fields[n][1],
            datatype=PointField.INT32 if n in ('ix', 'iy') else PointField.FLOAT64,
            count=1,
        )
        for n in UPDATE_DTYPE.names
    ]
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    msg.data = array.array('B', rec.tobytes())
    return msg


def sar_update_from_msg(msg: PointCloud2) -> np.ndarray:
    names = [f.name for f in msg.fields]
    if names != list(UPDATE_DTYPE.names) or msg.point_step != UPDATE_DTYPE.itemsize:
        raise ValueError(
            f'sar update fields {names} / point_step {msg.point_step}, expected '
            f'{list(UPDATE_DTYPE.names)} / {UPDATE_DTYPE.itemsize}'
        )
    return np.frombuffer(msg.data, UPDATE_DTYPE, count=msg.width * msg.height)


def occupancy_grid(
    grid: GridMap, data: np.ndarray, stamp: Time
) -> tuple[OccupancyGrid, MapMetaData]:
    """nav_msgs/OccupancyGrid (unit origin quaternion) and its MapMetaData."""
    info = MapMetaData(
        resolution=float(grid.resolution), width=int(grid.shape[1]), height=int(grid.shape[0])
    )
    info.map_load_time = stamp
    info.origin.position.x, info.origin.position.y = float(grid.origin[0]), float(grid.origin[1])
    info.origin.orientation.w = 1.0
    msg = OccupancyGrid(info=info)
    msg.header.stamp, msg.header.frame_id = stamp, grid.frame_id
    msg.data = array.array('b', np.ascontiguousarray(data, np.int8).tobytes())
    return msg, info
