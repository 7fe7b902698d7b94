"""
Configuration: frozen dataclasses per section, the one source of truth.

ROS parameter names are ``<section>.<field>`` (``sar.fov_deg``,
``occupancy.p_hit``); their descriptions, units and valid ranges come from
the field metadata here, and ``config/*.yaml`` are generated from these
classes (a test checks they agree). Unknown keys are errors, never ignored.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from rpm_ros.errors import ConfigError


P_OCCUPIED, P_FREE = 0.65, 0.25  # the trinary map's thresholds on P, map_saver_cli's defaults


def param(default, description: str, lo=None, hi=None, choices=None, unit: str = ''):
    """Return a dataclass field carrying its ROS parameter description, unit and range."""
    return field(
        default=default,
        metadata={
            'description': description,
            'lo': lo,
            'hi': hi,
            'choices': choices,
            'unit': unit,
        },
    )


class _Validated:
    """Sections check their own types and ranges on construction."""

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class SarConfig(_Validated):
    """Incremental SAR back-projection (docs/method.md)."""

    resolution: float = param(0.1, 'grid cell size', 0.01, 1.0, unit='m')
    range_min: float = param(0.2, 'back-projection range gate, near end', 0.0, 50.0, unit='m')
    range_max: float = param(10.0, 'back-projection range gate, far end', 0.5, 100.0, unit='m')
    fov_deg: float = param(
        90.0, 'back-projection azimuth gate, half angle from boresight', 1.0, 90.0, unit='deg'
    )
    upsample: int = param(
        2, 'range-FFT zero-padding factor (1 with backend grouped: the real-time setting)', 1, 16
    )
    antenna_pattern: bool = param(
        True, "weight contributions by the antenna pattern at the cell's azimuth"
    )
    aperture_window: str = param(
        'none',
        "taper over the virtual array's azimuth within a frame: hann (one frame's azimuth "
        "sidelobes -31 dB instead of the repeated positions' -9 dB, as the RA baseline's "
        "windowed angle FFT), none (the paper's)",
        choices=('none', 'hann'),
    )
    devices: int = param(4, "cascade chips used (1..4, the paper's ablation)", 1, 4)
    tx_slots: str = param(
        '',
        'TX slots used, comma-separated (0..11, firing order), of the chips in use; empty: all '
        'of theirs',
    )
    rx: str = param(
        '',
        'RX channels used, comma-separated raw indices (0..15), of the chips in use; empty: all '
        'of theirs',
    )
    backend: str = param(
        'auto',
        'back-projection kernel: auto (in the nodes the real-time setting on a CPU and exact on '
        'CUDA; offline exact), exact (the C kernel on the CPU, torch.compile on CUDA), grouped '
        '(accelerated, CPU: one range-Doppler lookup per group of loops), torch (torch.compile), '
        'eager (plain torch reference)',
        choices=('auto', 'exact', 'grouped', 'torch', 'eager'),
    )
    group_loops: int = param(
        16,
        'grouped backend: chirp loops per group at most (shorter near the radar, where a '
        "cell's range is not linear over the group)",
        1,
        256,
    )
    doppler_oversample: int = param(
        4, 'grouped backend: slow-time DFT grid points per 1/group_loops turn per loop', 2, 32
    )
    device: str = param('cpu', 'torch device', choices=('cpu', 'cuda'))
    # sar.compile, a parameter's name
    compile: bool = param(True, 'torch.compile the kernel (CPU and CUDA)')  # noqa: A003
    tile_cells: int = param(64, 'map tile edge; the map grows tile by tile', 8, 1024, unit='cells')

    def __post_init__(self) -> None:
        super().__post_init__()
        (
            self.tx_slot_subset(),
            self.rx_subset(),
        )  # malformed lists are errors now, not at the first frame

    def tx_slot_subset(self) -> tuple[int, ...] | None:
        """``tx_slots`` as a tuple, or None (all)."""
        return int_list(self.tx_slots, 'sar.tx_slots', 0, 11)

    def rx_subset(self) -> tuple[int, ...] | None:
        """``rx`` as a tuple, or None (all)."""
        return int_list(self.rx, 'sar.rx', 0, 15)


# The real-time setting on a CPU (README; docs/performance.md): grouped back-projection of whole
# frames (shorter groups near the radar) on the range spectrum without zero padding.
REAL_TIME_SAR = {'backend': 'grouped', 'upsample': 1, 'group_loops': 64, 'doppler_oversample': 2}


def live_sar(sar: SarConfig) -> SarConfig:
    """
    Return ``sar`` with ``backend: auto`` resolved for a node that maps as the frames come.

    On CUDA (or where the C kernels cannot be built) ``exact``; on a CPU the real-time setting
    (:data:`REAL_TIME_SAR`), whose
    ``upsample``, ``group_loops`` and ``doppler_oversample`` replace only values left at their
    defaults. Any other backend is returned as it is. (Offline, ``auto`` back-projects exactly.)
    """
    if sar.backend != 'auto':
        return sar
    from rpm_ros import native

    if sar.device == 'cuda' or not native.available():  # grouped needs the C kernel
        return replace(sar, backend='exact')
    default = SarConfig()
    return replace(
        sar,
        **{
            k: v
            for k, v in REAL_TIME_SAR.items()
            if k == 'backend' or getattr(sar, k) == getattr(default, k)
        },
    )


@dataclass(frozen=True)
class OccupancyConfig(_Validated):
    """Rayleigh model, ray casting with transmittance, log-odds (docs/method.md)."""

    amplitude_normalisation: str = param(
        'noise',
        'how the SAR sum becomes the amplitude the Rayleigh model reads: noise, |M| / sqrt((Mn + '
        '1) n_frame), receiver noise on one scale at every count and echoes growing with the '
        "frames that focus them; mean, |M| / (Mn + 1) (the paper's), whose noise scale falls as "
        '1/sqrt(Mn)',
        choices=('noise', 'mean'),
    )
    sigma_a: float = param(
        18.0,
        "Rayleigh scale of the normalised SAR amplitude (a run's own estimate: "
        'sigma_a_estimate, or map with --sigma-a auto; RA reads amplitudes on another scale)',
        1e-6,
        1e6,
        unit='ADC counts',
    )
    sigma_a_rule: str = param(
        'own',
        "how sigma_a is estimated from a run's echoes (sigma_a_estimate, --sigma-a auto): own, "
        "each method's (SAR: a_half 15 dB above the median amplitude two cells in front of each "
        "ray's peak, blur; RA: 12 dB below the median ray peak, peak), or blur or peak for all "
        '(docs/evaluation.md)',
        choices=('own', 'blur', 'peak'),
    )
    min_count_frames: float = param(
        1.0, "cells with fewer contributions than this many frames' worth stay 0", 0.0, 100.0
    )
    fov_deg: float = param(15.0, 'occupancy wedge half angle', 0.5, 90.0, unit='deg')
    ray_step_deg: float = param(0.5, 'angle between rays', 0.05, 10.0, unit='deg')
    range_min: float = param(0.2, 'ray start', 0.0, 50.0, unit='m')
    range_max: float = param(9.9, 'ray end', 0.5, 100.0, unit='m')
    p_hit: float = param(0.7, 'inverse sensor model upper clamp (sensor_model.hit)', 0.5, 1.0)
    p_miss: float = param(0.2, 'inverse sensor model lower clamp (sensor_model.miss)', 0.0, 0.5)
    l_max: float = param(3.5, 'log-odds upper clamp (sensor_model.max, about 0.97)', 0.0, 20.0)
    l_min: float = param(-2.0, 'log-odds lower clamp (sensor_model.min, about 0.12)', -20.0, 0.0)
    transmittance_cut: float = param(
        0.2, 'cells with transmittance below this stay unknown', 0.0, 1.0
    )
    free_needs_return: bool = param(
        True,
        "a ray's free evidence stops where what the radar sees from this pose (its recent "
        'frames) absorbs the ray, or at its last return seen from here, and a ray with none '
        'clears nothing, so an obstacle the radar cannot see from here (a smooth wall at grazing '
        'incidence, a speckle hole) is not cleared through; occupied evidence is unchanged; '
        'false: the paper as written',
    )
    seen_sigma_a: float = param(
        60.0,
        "Rayleigh scale of the radar's recent image (its frames t..t+delay), whose returns back "
        "a ray's free evidence: coherent over a short aperture and mean-normalised (its count "
        "hardly varies), so on another scale than the map's amplitude",
        1e-6,
        1e6,
        unit='ADC counts',
    )
    ray_peaks_only: bool = param(
        True,
        'only a cell whose amplitude is a peak along the ray (not below either neighbour on it) '
        "can be occupied or opaque; the cells on a peak's flanks read R = 0: they hold the blur "
        'of the echo beside them, not a reflector; false: the paper as written',
    )
    wide_occlusion: bool = param(
        True,
        "a ray's opacity at a cell is the largest R of the cell and its two neighbours across "
        'the ray, so one speckle-faded wall cell does not let rays through',
    )
    occlusion_cells: int = param(
        1, 'with wide_occlusion: how many cells either side across the ray count', 1, 10
    )
    near_free: float = param(0.2, 'cells this close to the radar are set free', 0.0, 5.0, unit='m')
    update_weight: float = param(
        3.0, "log-odds update weight per frame (1: the paper's)", 0.1, 50.0
    )
    delay_frames: int = param(2, 'focus delay: update frame t after frames t+1..t+delay', 0, 20)


@dataclass(frozen=True)
class PoseConfig(_Validated):
    """Pose interpolation (docs/method.md)."""

    max_gap: float = param(
        0.25, 'largest odometry bracket a frame may be posed across', 0.001, 10.0, unit='s'
    )
    time_offset: float = param(
        0.0,
        'added to radar stamps before posing (radar clock to odometry clock)',
        -10.0,
        10.0,
        unit='s',
    )
    interpolation: str = param(
        'cubic',
        'translation between odometry samples: cubic (Hermite, velocities from the '
        'neighbouring samples; focuses turns) or linear',
        choices=('cubic', 'linear'),
    )


@dataclass(frozen=True)
class ExportConfig(_Validated):
    """The published/saved grid."""

    frame_id: str = param(
        '',
        'frame of the published map; empty: the frame of the odometry the poses came from '
        "(FAST-LIO's camera_init), where the map's coordinates are; 'map' only where a "
        'map -> odometry transform is published',
    )
    occupied: float = param(P_OCCUPIED, 'P above this is occupied (100)', 0.5, 1.0)
    free: float = param(P_FREE, 'P below this is free (0)', 0.0, 0.5)
    trinary: bool = param(True, 'publish 0/100/-1 (Nav2 trinary); false: round(100 P)')
    grow_step: float = param(
        8.0, "the grid's bounds grow in steps of this size", 0.5, 1000.0, unit='m'
    )


@dataclass(frozen=True)
class MapperConfig:
    sar: SarConfig = field(default_factory=SarConfig)
    occupancy: OccupancyConfig = field(default_factory=OccupancyConfig)
    pose: PoseConfig = field(default_factory=PoseConfig)
    export: ExportConfig = field(default_factory=ExportConfig)

    def __post_init__(self) -> None:
        if self.sar.range_min >= self.sar.range_max:
            raise ConfigError(
                f'sar.range_min ({self.sar.range_min}) must be below sar.range_max '
                f'({self.sar.range_max})'
            )
        if self.occupancy.range_min >= self.occupancy.range_max:
            raise ConfigError('occupancy.range_min must be below occupancy.range_max')

    def to_dict(self) -> dict:
        """Nested plain dict, the layout of ``config/*.yaml``."""
        return dataclasses.asdict(self)

    def flat(self) -> dict[str, Any]:
        """ROS parameter names and values: ``{"sar.fov_deg": 90.0, ...}``."""
        return {f'{s}.{k}': v for s, sec in self.to_dict().items() for k, v in sec.items()}


_TRUE, _FALSE = ('1', 'true', 'yes', 'on'), ('0', 'false', 'no', 'off')


def typed_value(example: Any, text: str, key: str) -> Any:
    """
    ``text`` as a value of ``example``'s type.

    A :class:`ConfigError` naming ``key`` when it is not one.
    """
    if isinstance(example, bool):
        word = text.strip().lower()
        if word in _TRUE + _FALSE:
            return word in _TRUE
        raise ConfigError(
            f'{key}: expected a boolean ({"/".join(_TRUE)} or {"/".join(_FALSE)}), found {text!r}'
        )
    try:
        return type(example)(text)
    except ValueError:
        raise ConfigError(f'{key}: expected {type(example).__name__}, found {text!r}') from None


def with_overrides(
    config: 'MapperConfig', items: list[str], source: str = '--set'
) -> 'MapperConfig':
    """
    Return ``config`` with ``PARAM=VALUE`` items applied and validated.

    PARAM is a dotted name, as the ROS parameters are.
    """
    flat = config.flat()
    for item in items:
        key, sep, text = item.partition('=')
        if not sep or key not in flat:
            raise ConfigError(
                f'{source} {item!r}: expected PARAM=VALUE with PARAM one of '
                f'{", ".join(sorted(flat))}'
            )
        flat[key] = typed_value(flat[key], text, f'{source} {key}')
    return from_flat(flat, source)


SECTIONS = {f.name: f.default_factory for f in fields(MapperConfig)}


def validate(section) -> None:
    """Type and range checks of one section; errors name ``section.field``."""
    name = _section_name(section)
    for f in fields(section):
        value, meta = getattr(section, f.name), f.metadata
        key = f'{name}.{f.name}' if name else f.name
        expected = type(f.default)
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            object.__setattr__(section, f.name, float(value))
            value = float(value)
        if not isinstance(value, expected) or (expected is not bool and isinstance(value, bool)):
            raise ConfigError(f'{key}: expected {expected.__name__}, found {value!r}')
        if meta.get('choices') and value not in meta['choices']:
            raise ConfigError(f'{key}: expected one of {list(meta["choices"])}, found {value!r}')
        lo, hi = meta.get('lo'), meta.get('hi')
        if lo is not None and not lo <= value <= hi:
            raise ConfigError(
                f'{key}: expected a value in [{lo}, '
                f'{hi}]{" " + meta["unit"] if meta["unit"] else ""}, '
                f'found {value}'
            )


def int_list(text: str, key: str, lo: int, hi: int) -> tuple[int, ...] | None:
    """``"0, 3,5"`` as ``(0, 3, 5)``; None for an empty text; errors name ``key``."""
    if not text.strip():
        return None
    try:
        values = tuple(int(v) for v in text.split(','))
    except ValueError:
        raise ConfigError(f'{key}: expected comma-separated integers, found {text!r}') from None
    if any(not lo <= v <= hi for v in values) or len(set(values)) != len(values):
        raise ConfigError(f'{key}: expected distinct integers in [{lo}, {hi}], found {text!r}')
    return values


_SECTION_OF_CLASS = {
    'SarConfig': 'sar',
    'OccupancyConfig': 'occupancy',
    'PoseConfig': 'pose',
    'ExportConfig': 'export',
}


def _section_name(section) -> str:
    """Return the section a class is (``sar``, ...), or '' for a node's own keys."""
    return _SECTION_OF_CLASS.get(type(section).__name__, '')


def from_dict(doc: dict | None, source: str = '<dict>') -> MapperConfig:
    """
    Build a config from nested ``{section: {field: value}}``.

    Unknown sections or keys are errors.
    """
    doc = doc or {}
    if not isinstance(doc, dict):
        raise ConfigError(f'{source}: expected a mapping of sections, found {type(doc).__name__}')
    sections = {}
    for name, values in doc.items():
        if name not in SECTIONS:
            raise ConfigError(f"{source}: unknown section '{name}' (known: {', '.join(SECTIONS)})")
        cls = type(SECTIONS[name]())
        known = {f.name for f in fields(cls)}
        values = values or {}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigError(
                f"{source}: unknown key '{name}.{unknown[0]}' (known: {', '.join(sorted(known))})"
            )
        try:
            sections[name] = cls(**values)
        except ConfigError as exc:
            raise ConfigError(f'{source}: {exc}') from None
    try:
        return MapperConfig(**sections)
    except ConfigError as exc:
        raise ConfigError(f'{source}: {exc}') from None


def from_flat(values: dict[str, Any], source: str = '<parameters>') -> MapperConfig:
    """Build a config from ROS-style dotted names; unknown names are errors."""
    nested: dict[str, dict] = {}
    for key, value in values.items():
        section, _, name = key.partition('.')
        if not name:
            raise ConfigError(f"{source}: parameter '{key}' is not of the form section.name")
        nested.setdefault(section, {})[name] = value
    return from_dict(nested, source)


def load_config(path: str | Path | None) -> MapperConfig:
    """
    Read a mapper configuration from a YAML file.

    Nested sections, or a ROS params file whose ``ros__parameters`` hold them.
    """
    if path is None:
        return MapperConfig()
    from rpm_ros.files import read_yaml

    path = Path(path)
    return from_dict(read_yaml(path, ConfigError, 'config file') or {}, str(path))


def describe(cfg_class) -> list[tuple[str, Any, str]]:
    """Return (name, default, description with unit and range) of each field, for ROS."""
    out = []
    for f in fields(cfg_class):
        m = f.metadata
        text = m['description'] + (f' [{m["unit"]}]' if m['unit'] else '')
        if m.get('lo') is not None:
            text += f', range [{m["lo"]}, {m["hi"]}]'
        if m.get('choices'):
            text += f', one of {list(m["choices"])}'
        out.append((f.name, f.default, text))
    return out
