"""
The nodes' own parameters, the one source of every key that is not a mapper section.

Each node's keys are a frozen dataclass (default, description, unit, range) as the sections of
:mod:`rpm_ros.config` are; :mod:`rpm_ros.nodes.parameters` declares them, checked, on the node,
:func:`rpm_ros.io.params.load_params` checks them in a parameter file, and
``python -m rpm_ros.node_params`` writes them into ``config/rpm_ros.yaml``. ROS-free.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from rpm_ros.config import _Validated, param
from rpm_ros.topics import DEFAULT_ODOMETRY_TOPIC


STATE_HOME = '~/.ros/rpm_ros/state'  # ~/save_state's folder where state_dir is empty
# the keys every node takes: name -> (default, description)
SHARED = {
    'radars': (
        [''],
        'radar names; each has <name>.extrinsic_T [m] and <name>.extrinsic_R (row-major)',
    ),
    'odometry_topic': (
        DEFAULT_ODOMETRY_TOPIC,
        'odometry topic (nav_msgs/Odometry, FAST-LIO frames)',
    ),
}
LIFECYCLE = {  # every node is a lifecycle node (rpm_ros.nodes.lifecycle)
    'autostart': (
        True,
        'configure and activate at start, as Nav2 lifecycle_manager autostart does '
        '(false: wait unconfigured for ~/change_state)',
    ),
}
ROS_OWN = frozenset({'use_sim_time', 'start_type_description_service'})  # rclpy declares them
IDENTITY_R = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
# each radar's entry, <radar>.<key>: key -> (default, description); frame_id's default is the name
RADAR = {
    'extrinsic_T': ([0.0, 0.0, 0.0], 'radar position in the body frame [m]'),
    'extrinsic_R': (IDENTITY_R, 'radar rotation in the body frame, row-major 3x3'),
    'frame_id': ('', 'frame of the radar (empty: its name)'),
    'capture': ('', 'MMWCAS capture folder'),
    'calibration': ('', 'TI calibration .mat'),
}


def radar_defaults(name: str) -> dict:
    """Return radar ``name``'s entry with every key at its default (``frame_id``: the name)."""
    return {key: name if key == 'frame_id' else default for key, (default, _) in RADAR.items()}


@dataclass(frozen=True)
class IngestParams(_Validated):
    """``mmwcas_ingest``: one MMWCAS capture folder replayed or followed."""

    radar: str = param('', "this radar's name (default: the node's namespace)")
    capture_dir: str = param(
        '', 'MMWCAS capture folder (master_0000_data.bin, ...; empty: <radar>.capture)'
    )
    rate: float = param(1.0, 'replay speed factor (1 = recorded pace)', 0.001, 1000.0)
    start_offset: float = param(0.0, 'skip this much of the capture', 0.0, 1e7, unit='s')
    loop: bool = param(False, 'start again at the end of a finished capture')
    follow: bool = param(
        False, 'the capture is still being written: publish each frame once complete'
    )
    poll_period: float = param(
        0.02,
        'how often to look for new frames when following, or for a replayed one once due',
        0.001,
        1.0,
        unit='s',
    )
    calibration: str = param(
        '', 'TI cascade calibration .mat to apply (empty: <radar>.calibration, else none)'
    )
    time_offset: float = param(
        0.0, 'added to capture stamps to get ROS time', -1e10, 1e10, unit='s'
    )
    allow_missing_chips: bool = param(
        False,
        "map a capture whose folder lacks some chips' files with the chips present (a narrower "
        'virtual array); false: refuse it',
    )
    start_time: float = param(
        -1.0,
        'ROS time of the first frame (negative: start_time.txt in the folder)',
        -1.0,
        1e10,
        unit='s',
    )


@dataclass(frozen=True)
class StateParams(_Validated):
    """Where a mapping node saves its state, and where it resumes from."""

    state_dir: str = param(
        '',
        'folder for ~/save_state and the state saved on shutdown (empty: none at shutdown, '
        f'~/save_state into {STATE_HOME}); a restart goes on from it with resume_from',
    )
    resume_from: str = param(
        '',
        'a state folder (written by ~/save_state or at shutdown) or a state file (rpm-ros map '
        '--save-state) to start from',
    )


@dataclass(frozen=True)
class SarNodeParams(StateParams):
    """``sar_backprojection``: raw frames and chirp poses into the SAR map."""

    queue_seconds: float = param(
        4.0,
        "frames waiting for back-projection, in seconds of the radars' frames (12.6 MB a frame "
        'at 64 loops, taken only while frames wait); beyond this the oldest whole frames are '
        'dropped',
        0.001,
        600.0,
        unit='s',
    )
    projectors: int = param(
        2,
        'frames back-projected at once, each with its share of the CPU cores (the SAR map takes '
        'them in order)',
        1,
        8,
    )
    image_period: float = param(
        1.0, 'period of the SAR picture for RViz (0: never)', 0.0, 3600.0, unit='s'
    )
    match_timeout: float = param(
        30.0,
        'a raw frame or chirp poses still without its partner after this long is dropped '
        '(wall time; a raw frame whose lost DDS fragments are sent again comes late)',
        0.001,
        3600.0,
        unit='s',
    )


@dataclass(frozen=True)
class OccupancyNodeParams(StateParams):
    """``occupancy_mapper``: SAR updates into the published and saved occupancy map."""

    publish_period: float = param(
        0.05,
        'the shortest time between two /map messages: an update that changes the map publishes '
        'it at once, or, within this period of the last, the next tick of a timer of this period',
        0.001,
        3600.0,
        unit='s',
    )
    save_dir: str = param(
        '~/.ros/rpm_ros/maps',
        'folder for ~/save_map, the autosave and the map saved on shutdown (~ is the home '
        'folder; the maps a save replaces are kept in <save_dir>/previous/1, 2, ...)',
    )
    save_on_shutdown: bool = param(True, 'save the map when the node stops')
    autosave_period: float = param(
        60.0,
        'save the map into save_dir and the state into state_dir (empty: <save_dir>/state) '
        'this often, so a crash loses at most this much (0: never)',
        0.0,
        86400.0,
        unit='s',
    )
    keep_maps: int = param(
        3, 'maps a save replaces that are kept in <save_dir>/previous (0: none)', 0, 1000
    )
    update_queue_seconds: float = param(
        5.0,
        "SAR updates waiting for the occupancy step, in seconds of the radars' frames; beyond "
        'this the oldest are dropped',
        0.001,
        600.0,
        unit='s',
    )


@dataclass(frozen=True)
class PoseNodeParams(_Validated):
    """``pose_interpolator``: odometry to every chirp."""

    buffer_seconds: float = param(
        30.0, 'odometry kept for interpolation', 0.1, 3600.0, unit='s'
    )
    odometry_timeout: float = param(
        10.0,
        'a frame still without odometry newer than its last chirp after this long is dropped '
        '(wall time)',
        0.001,
        3600.0,
        unit='s',
    )
    odometry_best_effort: bool = param(
        False,
        'subscribe to the odometry best effort (for a source that publishes with '
        'sensor-data QoS; a reliable subscription never matches a best-effort publisher)',
    )


NODES = {  # node name: its own keys
    'mmwcas_ingest': IngestParams,
    'pose_interpolator': PoseNodeParams,
    'sar_backprojection': SarNodeParams,
    'occupancy_mapper': OccupancyNodeParams,
}
NOT_IN_FILES = frozenset({'radar'})  # a node's own name for itself, not a file's shared key


def own_keys() -> set[str]:
    """Return every node-level key some node declares."""
    return {f.name for cls in NODES.values() for f in fields(cls)}


def file_keys() -> set[str]:
    """Return the node-level keys a shared parameter file may hold (beside sections, radars)."""
    return set(SHARED) | set(LIFECYCLE) | ROS_OWN | own_keys()


def defaults() -> dict:
    """Return every node-level key a parameter file holds with its default (the shipped file)."""
    out = {}
    for cls in (IngestParams, PoseNodeParams, SarNodeParams, OccupancyNodeParams):
        out.update({f.name: f.default for f in fields(cls) if f.name not in NOT_IN_FILES})
    return out


def check_values(values: dict, source: str) -> None:
    """
    Check the node-level keys in ``values`` against every node that declares them.

    Raises :class:`~rpm_ros.errors.ConfigError` naming the key, what it takes and what was found.
    """
    for cls in NODES.values():
        names = {f.name for f in fields(cls)}
        given = {k: v for k, v in values.items() if k in names}
        if given:
            build(cls, given, source)


def build(cls, values: dict, source: str):
    """Return ``cls(**values)``, its errors prefixed with ``source``."""
    from rpm_ros.errors import ConfigError

    try:
        return cls(**values)
    except ConfigError as exc:
        raise ConfigError(f'{source}: {exc}') from None
