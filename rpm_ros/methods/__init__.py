"""
The mapping methods, found by name: ``sar`` (the method) and its baselines.

Every method implements :class:`~rpm_ros.methods.base.MappingMethod`; :data:`METHODS` names them
for ``rpm-ros map``, ``compare``, ``tune`` and ``batch``. Each is imported when first asked for
(CFAR's brings OctoMap).
"""

from __future__ import annotations

import importlib

from rpm_ros.errors import ConfigError

# name: (module, class, what it is), in the order the tools list them
_PLACES = {
    'sar': ('rpm_ros.methods.sar', 'SarMethod', 'SAR, the method'),
    'sar-paper': (
        'rpm_ros.methods.sar',
        'PaperSarMethod',
        "SAR with the paper's occupancy update, none of rpm_ros's rules",
    ),
    'ra': (
        'rpm_ros.methods.ra',
        'RangeAzimuthMethod',
        "range-azimuth imaging per frame with sar's occupancy update",
    ),
    'ra-paper': (
        'rpm_ros.methods.ra_paper',
        'PaperRangeAzimuthMethod',
        "the paper's own range-azimuth mapping",
    ),
    'cfar': (
        'rpm_ros.methods.cfar',
        'CfarMethod',
        "CFAR in dB with odometry's ego-motion, + OctoMap",
    ),
    'cfar-paper': (
        'rpm_ros.methods.cfar_paper',
        'PaperCfarMethod',
        "the paper's own CFAR point clouds + OctoMap",
    ),
}
METHODS = tuple(_PLACES)
COMPARED = ('sar', 'sar-paper', 'ra', 'ra-paper', 'cfar', 'cfar-paper')  # compare's default


def method_class(name: str):
    """Return the :class:`~rpm_ros.methods.base.MappingMethod` subclass called ``name``."""
    if name not in _PLACES:
        raise ConfigError(
            f'method must be one of {", ".join(METHODS)}, found {name!r}'
        )
    module, cls, _ = _PLACES[name]
    return getattr(importlib.import_module(module), cls)


def make_method(name: str, config, radars, stages=None):
    """Return a fresh method ``name`` for ``radars`` (:class:`~rpm_ros.radar.setup.RadarSetup`)."""
    return method_class(name)(config, radars, stages)


def methods_help() -> str:
    """Return one line per method for ``--help``: its name and what it is."""
    return '; '.join(f'{name}: {what}' for name, (_, _, what) in _PLACES.items())
