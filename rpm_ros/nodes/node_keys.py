"""Node-specific parameter names and defaults (the dataclass sections come from rpm_ros.config)."""

INGEST = {
    "radar": ("", "this radar's name (default: the node's namespace)"),
    "capture_dir": ("", "MMWCAS capture folder (master_0000_data.bin, ...)"),
    "rate": (1.0, "replay speed factor (1 = recorded pace)"),
    "start_offset": (0.0, "skip this much of the capture [s]"),
    "loop": (False, "start again at the end of a finished capture"),
    "follow": (False, "the capture is still being written: publish each frame once complete"),
    "poll_period": (0.02, "how often to look for new frames when following [s]"),
    "calibration": ("", "TI cascade calibration .mat to apply (empty: none)"),
    "time_offset": (0.0, "added to capture stamps to get ROS time [s]"),
    "start_time": (-1.0, "ROS time of the first frame [s] (negative: start_time.txt in the folder)"),
}
SAR = {
    "queue_depth": (4, "frames waiting for back-projection; beyond this whole frames are dropped"),
    "image_period": (1.0, "period of the SAR picture for RViz [s] (0: never)"),
}
OCCUPANCY = {
    "publish_period": (1.0, "map publishing period [s]"),
    "save_dir": ("rpm_maps", "folder for ~/save_map and the map saved on shutdown"),
    "save_on_shutdown": (True, "save the map when the node stops"),
}
POSE = {
    "buffer_seconds": (30.0, "odometry kept for interpolation [s]"),
}
ALL = set(INGEST) | set(SAR) | set(OCCUPANCY) | set(POSE)


def declare(node, table: dict) -> dict:
    """Declare ``table``'s parameters on ``node`` and return their values."""
    from rcl_interfaces.msg import ParameterDescriptor
    out = {}
    for key, (default, text) in table.items():
        node.declare_parameter(key, default, ParameterDescriptor(description=text))
        out[key] = node.get_parameter(key).value
    return out
