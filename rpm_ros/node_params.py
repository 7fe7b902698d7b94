"""
Node-specific parameter names.

Defaults and descriptions (ROS-free; the sections come from rpm_ros.config).

The shipped ``config/rpm_ros.yaml`` is generated from these tables and the
dataclasses (``python -m rpm_ros.node_params config/rpm_ros.yaml``); a test
checks that it agrees.
"""

INGEST = {
    'radar': ('', "this radar's name (default: the node's namespace)"),
    'capture_dir': (
        '',
        'MMWCAS capture folder (master_0000_data.bin, ...; empty: <radar>.capture)',
    ),
    'rate': (1.0, 'replay speed factor (1 = recorded pace)'),
    'start_offset': (0.0, 'skip this much of the capture [s]'),
    'loop': (False, 'start again at the end of a finished capture'),
    'follow': (False, 'the capture is still being written: publish each frame once complete'),
    'poll_period': (
        0.02,
        'how often to look for new frames when following, or for a replayed one once due [s]',
    ),
    'calibration': (
        '',
        'TI cascade calibration .mat to apply (empty: <radar>.calibration, else none)',
    ),
    'time_offset': (0.0, 'added to capture stamps to get ROS time [s]'),
    'allow_missing_chips': (
        False,
        "map a capture whose folder lacks some chips' files with the chips present (a narrower "
        'virtual array); false: refuse it',
    ),
    'start_time': (
        -1.0,
        'ROS time of the first frame [s] (negative: start_time.txt in the folder)',
    ),
}
STATE = {
    'state_dir': (
        '',
        'folder for ~/save_state and the state saved on shutdown (empty: none at shutdown, '
        '~/save_state into ~/.ros/rpm_ros/state); a restart goes on from it with resume_from',
    ),
    'resume_from': (
        '',
        'a state folder (written by ~/save_state or at shutdown) or a state file (rpm-ros map '
        '--save-state) to start from',
    ),
}
SAR = {
    'queue_seconds': (
        4.0,
        "frames waiting for back-projection, in seconds of the radars' frames (12.6 MB a frame at "
        '64 loops, taken only while frames wait); beyond this the oldest whole frames are dropped '
        '[s]',
    ),
    'projectors': (
        2,
        'frames back-projected at once, each with its share of the CPU cores (1 to 8; the SAR '
        'map takes them in order)',
    ),
    'image_period': (1.0, 'period of the SAR picture for RViz [s] (0: never)'),
    'match_timeout': (
        30.0,
        'a raw frame or chirp poses still without its partner after this long is dropped [s, '
        'wall] (a raw frame over DDS whose lost fragments are sent again can come 10 s late)',
    ),
    **STATE,
}
OCCUPANCY = {
    'publish_period': (1.0, 'map publishing period [s]'),
    'save_dir': (
        '~/.ros/rpm_ros/maps',
        'folder for ~/save_map, the autosave and the map saved on shutdown (~ is the home '
        'folder; the maps a save replaces are kept in <save_dir>/previous/1, 2, ...)',
    ),
    'save_on_shutdown': (True, 'save the map when the node stops'),
    'autosave_period': (
        60.0,
        'save the map into save_dir and the state into state_dir (empty: <save_dir>/state) '
        'this often [s], so a crash loses at most this much (0: never)',
    ),
    'keep_maps': (3, 'maps a save replaces that are kept in <save_dir>/previous (0: none)'),
    'update_queue_seconds': (
        5.0,
        "SAR updates waiting for the occupancy step, in seconds of the radars' frames; beyond "
        'this the oldest are dropped [s]',
    ),
    **STATE,
}
POSE = {
    'buffer_seconds': (30.0, 'odometry kept for interpolation [s]'),
    'odometry_timeout': (
        10.0,
        'a frame still without odometry newer than its last chirp after this long is dropped [s, '
        'wall]',
    ),
    'odometry_best_effort': (
        False,
        'subscribe to the odometry best effort (for a source that publishes with '
        'sensor-data QoS; a reliable subscription never matches a best-effort publisher)',
    ),
}
ALL = set(INGEST) | set(SAR) | set(OCCUPANCY) | set(POSE)


def parameter_document(radars: tuple[str, ...] = ('radar0', 'radar1')) -> dict:
    """Return the complete parameter file for all rpm_ros nodes, with every default."""
    from rpm_ros.config import MapperConfig

    params = {'radars': list(radars), 'odometry_topic': '/Odometry', 'autostart': True}
    for r, side in zip(radars, (1.0, -1.0)):
        params[r] = {
            'extrinsic_T': [0.0, 0.12 * side, 0.0],
            'extrinsic_R': [0.0, -side, 0.0, side, 0.0, 0.0, 0.0, 0.0, 1.0],
            'frame_id': r,
            'capture': '',
            'calibration': '',
        }
    for table in (INGEST, POSE, SAR, OCCUPANCY):
        params.update({k: v[0] for k, v in table.items() if k != 'radar'})
    params.update(MapperConfig().to_dict())
    return {'/**': {'ros__parameters': params}}


HEADER = """\
# rpm_ros parameters for all four nodes (generated from rpm_ros/config.py and
# rpm_ros/node_params.py: python -m rpm_ros.node_params config/rpm_ros.yaml).
# Units: m, s, deg, ADC counts.
# Extrinsics follow FAST-LIO: the radar's pose in the body (IMU) frame, extrinsic_R row-major.
# The example mounts are the paper's: two boards facing left (+y) and right (-y).
"""


if __name__ == '__main__':
    import sys

    import yaml

    text = HEADER + yaml.safe_dump(parameter_document(), sort_keys=False)
    if len(sys.argv) > 1:
        open(sys.argv[1], 'w').write(text)
    else:
        print(text)
