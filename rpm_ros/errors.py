"""
Exceptions with messages that say what to fix.

Library code raises these and never prints or exits; the CLI and the nodes
turn them into one clear log line. Every message names the file, topic, field
or key involved, with what was expected and what was found.
"""

from __future__ import annotations


class RpmError(Exception):
    """Base class of every error rpm_ros raises on purpose."""


class ConfigError(RpmError, ValueError):
    """A configuration value or file is missing, unknown or out of range."""


class CaptureError(RpmError):
    """An MMWCAS capture folder or file is missing, inconsistent or truncated."""


class CalibrationError(RpmError):
    """A cascade calibration file has the wrong layout or values."""


def expect(condition: bool, error: type[RpmError], message: str) -> None:
    """Raise ``error(message)`` unless ``condition`` holds."""
    if not condition:
        raise error(message)


class SceneError(RpmError, ValueError):
    """A simulator scene file has an unknown key, a bad value or impossible geometry."""


class PoseError(RpmError):
    """No trustworthy pose for a time: outside the odometry, or a bracket gap too wide."""


class BagError(RpmError):
    """A rosbag lacks a topic, or a message does not have the expected layout."""


class FrameError(RpmError):
    """A radar frame does not match its radar's configuration (shape, layout, stamp)."""


class MessageError(RpmError, ValueError):
    """A ROS message's fields or sizes are not what its topic carries."""
