"""
ROS parameters derived from the core's dataclasses and :mod:`rpm_ros.node_config`.

The mapper sections (:mod:`rpm_ros.config`), each node's own keys, the shared keys and the
per-radar entries of the run parameter file: declared with their descriptions, units and ranges,
and checked.

Every node declares what it uses; a parameter given in a YAML file or on the
command line that no rpm_ros node knows is an error, not silence (rclpy
ignores undeclared overrides otherwise). Every parameter is read-only once
the node runs (``ros2 param set`` is refused with the reason), except the
few a node names as changeable at runtime and applies when they change
(:func:`on_runtime_change`).
"""

from __future__ import annotations

from dataclasses import fields, replace

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rpm_ros import node_config
from rpm_ros.config import describe, from_flat, live_sar, SECTIONS
from rpm_ros.errors import ConfigError
from rpm_ros.io.params import checked_extrinsic, RadarParams
from rpm_ros.node_config import RADAR, radar_defaults, SHARED


FIXED = (
    'fixed once the node runs (the map and its buffers were built with it): '
    'restart the node to change it'
)


def _descriptor(text: str, lo=None, hi=None, runtime: bool = False) -> ParameterDescriptor:
    d = ParameterDescriptor(
        description=text,
        read_only=not runtime,
        additional_constraints='changeable at runtime' if runtime else FIXED,
    )
    if isinstance(lo, bool) or lo is None:
        return d
    if isinstance(lo, int) and isinstance(hi, int):
        d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=0)]
    else:
        d.floating_point_range = [
            FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
        ]
    return d


def _declare_fields(node: Node, cls, prefix: str, runtime: frozenset) -> dict:
    """Declare every field of the dataclass ``cls`` as ``<prefix><field>``; return the values."""
    values = {}
    meta = {f.name: f.metadata for f in fields(cls)}
    for field_name, default, text in describe(cls):
        key = prefix + field_name
        m = meta[field_name]
        lo, hi = m.get('lo'), m.get('hi')
        ranged = lo is not None and type(lo) is type(default) and type(hi) is type(default)
        try:
            node.declare_parameter(
                key,
                default,
                _descriptor(text, lo if ranged else None, hi if ranged else None, key in runtime),
            )
        except InvalidParameterValueException:  # rclpy checked the range: say it as we do
            given = node._parameter_overrides[key].value
            unit = f' {m["unit"]}' if m.get('unit') else ''
            raise ConfigError(
                f'node {node.get_fully_qualified_name()}: {key}: expected a value in '
                f'[{lo}, {hi}]{unit}, found {given}'
            ) from None
        values[key] = node.get_parameter(key).value
    return values


def declare_sections(node: Node, sections: tuple[str, ...], runtime: frozenset = frozenset()):
    """
    Declare ``<section>.<field>`` for the sections and return the resulting MapperConfig.

    The keys in ``runtime`` stay changeable, every other one is read-only.
    """
    values = {}
    for name in sections:
        values.update(_declare_fields(node, type(SECTIONS[name]()), f'{name}.', runtime))
    return from_flat(values, f'node {node.get_fully_qualified_name()} parameters')


def declare_shared(node: Node) -> tuple[list[str], str]:
    """Declare ``radars`` and ``odometry_topic``; return the radar names and the topic."""
    for key, (default, text) in SHARED.items():
        node.declare_parameter(key, default, _descriptor(text))
    radars = [r for r in node.get_parameter('radars').value if r]
    return radars, node.get_parameter('odometry_topic').value


def declare_radar(node: Node, name: str, required: bool = True) -> RadarParams:
    """``<name>.extrinsic_T`` etc.; raises :class:`ConfigError` naming the missing or bad entry."""
    defaults = radar_defaults(name)
    for key, (_, text) in RADAR.items():
        node.declare_parameter(f'{name}.{key}', defaults[key], _descriptor(text))
    given = set(node._parameter_overrides)
    if required and not {f'{name}.extrinsic_T', f'{name}.extrinsic_R'} <= given:
        raise ConfigError(
            f"radar '{name}' has no extrinsic: set parameters {name}.extrinsic_T [m] and "
            f"{name}.extrinsic_R (row-major 3x3), FAST-LIO's convention"
        )
    t = node.get_parameter(f'{name}.extrinsic_T').value
    r = node.get_parameter(f'{name}.extrinsic_R').value
    return RadarParams(
        name,
        checked_extrinsic(t, r, name, f'node {node.get_fully_qualified_name()}'),
        node.get_parameter(f'{name}.frame_id').value,
        node.get_parameter(f'{name}.capture').value or None,
        node.get_parameter(f'{name}.calibration').value or None,
    )


def all_known_keys(radars: list[str]) -> set[str]:
    """Every parameter some rpm_ros node declares (for the unknown-key check)."""
    keys = node_config.file_keys() | {f'{r}.{k}' for r in radars for k in RADAR}
    for name, factory in SECTIONS.items():
        keys |= {f'{name}.{f.name}' for f in fields(type(factory()))}
    return keys


def check_unknown(node: Node, radars: list[str]) -> None:
    """Raise :class:`ConfigError` for overrides no rpm_ros node declares (typos, old names)."""
    unknown = sorted(set(node._parameter_overrides) - all_known_keys(radars))
    if unknown:
        raise ConfigError(
            f'node {node.get_fully_qualified_name()}: unknown parameter(s) {", ".join(unknown)}; '
            'see config/*.yaml for the known names'
        )


def declare_own(node: Node, cls, runtime: frozenset = frozenset()) -> dict:
    """
    Declare a node's own keys (a dataclass of :mod:`rpm_ros.node_config`); return their values.

    Checked against their types and ranges (:class:`ConfigError` naming the key); ``runtime``: the
    keys that stay changeable.
    """
    values = _declare_fields(node, cls, '', runtime)
    node_config.build(cls, values, f'node {node.get_fully_qualified_name()}')
    return values


def declare_node(
    node: Node, cls, sections: tuple[str, ...], runtime: frozenset = frozenset()
):
    """
    Declare a mapping node's own keys, the shared keys and the sections; refuse unknown keys.

    ``runtime``: the parameters this node applies while it runs; all others are read-only.
    Returns (own values, radar names, odometry topic, MapperConfig), ``sar.backend: auto``
    resolved for mapping live (:func:`rpm_ros.config.live_sar`).
    """
    own = declare_own(node, cls, runtime)
    radars, odometry_topic = declare_shared(node)
    check_unknown(node, radars)
    config = declare_sections(node, sections, runtime)
    if 'sar' in sections:
        config = replace(config, sar=live_sar(config.sar))
    return own, radars, odometry_topic, config


def on_runtime_change(node: Node, apply) -> None:
    """
    Call ``apply(name, value)`` for each runtime parameter ``ros2 param set`` changes.

    A ``ConfigError`` it raises refuses the change with its message (read-only parameters rclpy
    refuses itself).
    """
    from rcl_interfaces.msg import SetParametersResult

    def check(params):
        for p in params:
            if p.name == 'use_sim_time':
                continue
            try:
                apply(p.name, p.value)
            except ConfigError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(check)
