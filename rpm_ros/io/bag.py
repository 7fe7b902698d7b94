"""
Writing runs as rosbag2 folders with rosbags (MCAP by default, sqlite3 too).

Topics of a recorded run: ``/Odometry`` (nav_msgs/Odometry, FAST-LIO
frames ``camera_init`` -> ``body``), and per radar ``/<radar>/adc_raw``
(sensor_msgs/Image, see :mod:`radar_frames`), its header on ``/<radar>/frame_info`` and
``/<radar>/chirp_config`` (std_msgs/String, offered latched). Reading them is
:mod:`rpm_ros.io.run_input`'s (offline) and :mod:`rpm_ros.nodes.player`'s (``rpm-ros play``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
from rpm_ros.io import radar_frames
from rpm_ros.topics import ADC_TOPIC, CONFIG_TOPIC, DEFAULT_ODOMETRY_TOPIC, INFO_TOPIC


TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
ODOMETRY_TOPIC = DEFAULT_ODOMETRY_TOPIC
_ZERO = QosTime(0, 0)
_INF = QosTime(2147483647, 4294967295)


def qos(depth: int, latched: bool) -> Qos:
    """Return a reliable keep-last QoS, transient-local when ``latched``."""
    return Qos(
        QosHistory.KEEP_LAST,
        depth,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
        _INF,
        _INF,
        QosLiveliness.AUTOMATIC,
        _INF,
        False,
    )


def stamp(t: float):
    """builtin_interfaces/Time for ``t`` [s]."""
    sec = int(np.floor(t))
    return TYPESTORE.types['builtin_interfaces/msg/Time'](
        sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000
    )


def header(t: float, frame_id: str):
    return TYPESTORE.types['std_msgs/msg/Header'](stamp=stamp(t), frame_id=frame_id)


def to_ns(t: float) -> int:
    return int(round(t * 1e9))


class RunBagWriter:
    """Write odometry and raw radar frames of a run, in stamp order per topic."""

    def __init__(self, path: str | Path, storage: str = 'mcap') -> None:
        plugin = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}[storage]
        self._writer = Writer(Path(path), version=9, storage_plugin=plugin)
        self._writer.open()
        self._conns: dict[str, object] = {}
        self._types = TYPESTORE.types

    def _conn(self, topic: str, msgtype: str, latched: bool = False, depth: int = 10):
        if topic not in self._conns:
            self._conns[topic] = self._writer.add_connection(
                topic, msgtype, typestore=TYPESTORE, offered_qos_profiles=[qos(depth, latched)]
            )
        return self._conns[topic]

    def odometry(
        self,
        t: float,
        position: np.ndarray,
        quaternion: np.ndarray,
        frame_id: str = 'camera_init',
        child_frame_id: str = 'body',
    ) -> None:
        T = self._types
        pose = T['geometry_msgs/msg/Pose'](
            position=T['geometry_msgs/msg/Point'](
                x=float(position[0]), y=float(position[1]), z=float(position[2])
            ),
            orientation=T['geometry_msgs/msg/Quaternion'](
                x=float(quaternion[0]),
                y=float(quaternion[1]),
                z=float(quaternion[2]),
                w=float(quaternion[3]),
            ),
        )
        zero3 = T['geometry_msgs/msg/Vector3'](x=0.0, y=0.0, z=0.0)
        msg = T['nav_msgs/msg/Odometry'](
            header=header(t, frame_id),
            child_frame_id=child_frame_id,
            pose=T['geometry_msgs/msg/PoseWithCovariance'](pose=pose, covariance=np.zeros(36)),
            twist=T['geometry_msgs/msg/TwistWithCovariance'](
                twist=T['geometry_msgs/msg/Twist'](linear=zero3, angular=zero3),
                covariance=np.zeros(36),
            ),
        )
        self._write(ODOMETRY_TOPIC, 'nav_msgs/msg/Odometry', t, msg, depth=20)

    def chirp_config(self, radar: str, t: float, text: str) -> None:
        msg = self._types['std_msgs/msg/String'](data=text)
        self._write(
            f'/{radar}/{CONFIG_TOPIC}',
            'std_msgs/msg/String',
            t,
            msg,
            latched=True,
            depth=1,
        )

    def radar_frame(
        self, radar: str, t: float, frame_iq: np.ndarray, frame_id: str | None = None
    ) -> None:
        """
        Write the frame on ``/<radar>/adc_raw`` and its header on ``/<radar>/frame_info``.

        Both as the ingest node publishes them.
        """
        fields = radar_frames.image_fields(frame_iq)
        head = header(t, frame_id or radar)
        msg = self._types['sensor_msgs/msg/Image'](header=head, **fields)
        self._write(f'/{radar}/{ADC_TOPIC}', 'sensor_msgs/msg/Image', t, msg, depth=2)
        self._write(
            f'/{radar}/{INFO_TOPIC}', 'std_msgs/msg/Header', t, head, depth=20
        )

    def _write(self, topic, msgtype, t, msg, latched=False, depth=10) -> None:
        conn = self._conn(topic, msgtype, latched, depth)
        self._writer.write(conn, to_ns(t), TYPESTORE.serialize_cdr(msg, msgtype))

    def close(self) -> None:
        self._writer.close()

    def __enter__(self) -> 'RunBagWriter':
        return self

    def __exit__(self, *exc) -> None:
        self.close()
