"""
Conversions between rclpy messages and the core's arrays.

Large arrays go into messages via array.array and are read back with numpy.frombuffer.
"""

from __future__ import annotations

import array
from dataclasses import dataclass

from builtin_interfaces.msg import Time
from nav_msgs.msg import MapMetaData, OccupancyGrid
import numpy as np
from rpm_ros.errors import MessageError
from rpm_ros.io import radar_frames
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.poses.se3 import matrix_to_quaternion, quaternion_to_matrix, transform
from rpm_ros.radar.chip_frame import ChipFrame
from rpm_ros.topics import POSES_TOPIC, UPDATE_TOPIC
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
# one chirp pose: world_T_radar as position [m] and unit quaternion (x, y, z, w)
POSE_DTYPE = np.dtype([(n, '<f8') for n in ('x', 'y', 'z', 'qx', 'qy', 'qz', 'qw')])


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
    A raw frame handed from the ingest to the SAR node in one process (``link_in_process``).

    The header and the int16 I/Q array (loops, slots, rx, samples, 2) an ``adc_raw`` Image would
    carry, without building the Image (12.6 MB at 64 loops); or a
    :class:`~rpm_ros.radar.chip_frame.ChipFrame` standing for it, the capture's own memory.
    """

    header: Header
    iq: np.ndarray | ChipFrame


@dataclass(frozen=True)
class InProcessPoses:
    """
    Chirp poses handed to the nodes of this process (``in_process.Outlet``), no cloud built.

    The header a ``chirp_poses`` cloud would carry and its (n, 4, 4) transforms, read-only.
    """

    header: Header
    poses: np.ndarray


@dataclass(frozen=True)
class InProcessCloud:
    """A PointCloud2 handed to the nodes of this process: its header and records, read-only."""

    header: Header
    records: np.ndarray


def handed_poses(poses: np.ndarray, stamp: Time, frame_id: str) -> InProcessPoses:
    """Return (n, 4, 4) ``poses`` with their header, to hand in process (read-only)."""
    poses = np.array(poses, np.float64)  # the nodes that take it share it
    poses.setflags(write=False)
    return InProcessPoses(Header(stamp=stamp, frame_id=frame_id), poses)


def poses_message(handed: InProcessPoses) -> PointCloud2:
    """Return the ``chirp_poses`` cloud of poses handed in process."""
    return poses_to_msg(handed.poses, handed.header.stamp, handed.header.frame_id)


def handed_records(rec: np.ndarray, stamp: Time, frame_id: str) -> InProcessCloud:
    """Return a structured array with its header, to hand in process (read-only)."""
    rec.setflags(write=False)
    return InProcessCloud(Header(stamp=stamp, frame_id=frame_id), rec)


def cloud_message(handed: InProcessCloud) -> PointCloud2:
    """Return the PointCloud2 of records handed in process."""
    return records_to_cloud(handed.records, handed.header.stamp, handed.header.frame_id)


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
    msg.data = byte_array('B', f['data'])  # one copy, straight from the contiguous array
    return msg


def poses_to_msg(poses: np.ndarray, stamp: Time, frame_id: str) -> PointCloud2:
    """
    Return (n, 4, 4) transforms as a PointCloud2 of poses (fields ``POSE_DTYPE``).

    One float64 record per pose: position [m] and unit quaternion, built and parsed as one
    array rather than one Pose object each. RViz shows the positions as points.
    """
    rec = np.empty(len(poses), POSE_DTYPE)
    rec['x'], rec['y'], rec['z'] = poses[:, 0, 3], poses[:, 1, 3], poses[:, 2, 3]
    q = matrix_to_quaternion(poses[:, :3, :3])
    rec['qx'], rec['qy'], rec['qz'], rec['qw'] = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return records_to_cloud(rec, stamp, frame_id)


def poses_from_msg(msg: PointCloud2 | InProcessPoses, topic: str = POSES_TOPIC) -> np.ndarray:
    """Return the (n, 4, 4) transforms of a :func:`poses_to_msg` cloud, or of poses handed."""
    if isinstance(msg, InProcessPoses):
        return msg.poses
    rec = records_from_cloud(msg, POSE_DTYPE, topic)
    q = np.stack([rec['qx'], rec['qy'], rec['qz'], rec['qw']], axis=1)
    return transform(quaternion_to_matrix(q), np.stack([rec['x'], rec['y'], rec['z']], axis=1))


def sar_update_msg(
    ix, iy, magnitude, count, frame_count: float, frame_values, stamp: Time, frame_id: str
) -> PointCloud2:
    """
    Return the updated SAR cells as a message, lossless (int32 indices, float64 values).

    ``|M|`` and ``Mn`` after the frame, and the frame's own complex contribution ``frame_values``
    (for the radar's recent image).
    """
    return records_to_cloud(
        sar_update_records(ix, iy, magnitude, count, frame_count, frame_values), stamp, frame_id
    )


def sar_update_records(ix, iy, magnitude, count, frame_count: float, frame_values) -> np.ndarray:
    """Return the records (``UPDATE_DTYPE``) of :func:`sar_update_msg`."""
    rec = np.zeros(len(ix), UPDATE_DTYPE)
    rec['ix'], rec['iy'], rec['magnitude'], rec['count'], rec['frame_count'] = (
        ix,
        iy,
        magnitude,
        count,
        frame_count,
    )
    rec['frame_re'], rec['frame_im'] = np.real(frame_values), np.imag(frame_values)
    return rec


def sar_update_from_msg(
    msg: PointCloud2 | InProcessCloud, topic: str = UPDATE_TOPIC
) -> np.ndarray:
    """Return the records of a :func:`sar_update_msg` cloud, or of records handed (read-only)."""
    return records_from_cloud(msg, UPDATE_DTYPE, topic)


_POINT_TYPES = {np.dtype('<i4'): PointField.INT32, np.dtype('<f8'): PointField.FLOAT64}


def records_to_cloud(rec: np.ndarray, stamp: Time, frame_id: str) -> PointCloud2:
    """Return a structured array (int32 / float64 fields) as one unorganised PointCloud2."""
    dtype = rec.dtype
    msg = PointCloud2(
        height=1,
        width=len(rec),
        is_bigendian=False,
        point_step=dtype.itemsize,
        row_step=dtype.itemsize * len(rec),
        is_dense=True,
    )
    msg.fields = [
        PointField(
            name=n, offset=dtype.fields[n][1], datatype=_POINT_TYPES[dtype.fields[n][0]], count=1
        )
        for n in dtype.names
    ]
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    msg.data = byte_array('B', rec)
    return msg


def byte_array(typecode: str, values: np.ndarray) -> array.array:
    """
    Return ``values``' bytes as the array.array a message's byte sequence takes: one copy.

    Straight from the array's memory: no bytes object in between, which would be a second copy.
    """
    out = array.array(typecode)
    out.frombytes(memoryview(np.ascontiguousarray(values)).cast('B'))
    return out


def records_from_cloud(msg: PointCloud2, dtype: np.dtype, topic: str) -> np.ndarray:
    """
    Return the records of ``msg`` as a read-only structured array of ``dtype``.

    Raises :class:`MessageError`, naming ``topic``, unless its fields, point step and data size
    are those of ``dtype``. Records handed in process are returned as they are (of ``dtype``).
    """
    if isinstance(msg, InProcessCloud):
        if msg.records.dtype != dtype:
            raise MessageError(f'{topic}: records {msg.records.dtype}, expected {dtype}')
        return msg.records
    names = [f.name for f in msg.fields]
    if names != list(dtype.names) or msg.point_step != dtype.itemsize:
        raise MessageError(
            f'{topic}: fields {names} with point_step {msg.point_step}, expected '
            f'{list(dtype.names)} with point_step {dtype.itemsize}'
        )
    n = msg.width * msg.height
    if len(msg.data) != n * dtype.itemsize:
        raise MessageError(
            f'{topic}: {len(msg.data)} bytes of data, {n} points of {dtype.itemsize} bytes '
            f'need {n * dtype.itemsize}'
        )
    return np.frombuffer(msg.data, dtype, count=n)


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
    msg.data = byte_array('b', np.asarray(data, np.int8))
    return msg, info
