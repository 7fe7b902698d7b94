"""The graph helpers live in the package (rpm-ros demo uses them too)."""

from rpm_ros.nodes.probe import BIN, GraphProbe, nav2_checks, start, stop  # noqa: F401
