"""
The FMCW chirp profile of a cascade capture and the values derived from it.

Parsed from an mmWave Studio ``*.mmwave.json``; ``ChirpProfile()`` with no arguments is the
paper's chirp configuration, the built-in default.
"""  # noqa: A005 (rpm_ros.radar.profile: absolute imports never shadow the standard profile)

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
import json
from pathlib import Path

import numpy as np
from rpm_ros.errors import ConfigError


SPEED_OF_LIGHT = 299_792_458.0  # [m/s]
N_TX_SLOTS = 12
N_RX = 16

_PROFILE_KEYS = {  # dataclass field -> rlProfileCfg_t key
    'start_freq_ghz': 'startFreqConst_GHz',
    'slope_mhz_us': 'freqSlopeConst_MHz_usec',
    'num_samples': 'numAdcSamples',
    'sample_rate_ksps': 'digOutSampleRate',
    'idle_us': 'idleTimeConst_usec',
    'adc_start_us': 'adcStartTimeConst_usec',
    'ramp_end_us': 'rampEndTime_usec',
    'rx_gain_db': 'rxGain_dB',
}
_FRAME_KEYS = {  # dataclass field -> rlFrameCfg_t key
    'num_loops': 'numLoops',
    'frame_period_ms': 'framePeriodicity_msec',
    'chirp_start_idx': 'chirpStartIdx',
    'chirp_end_idx': 'chirpEndIdx',
}
_OPTIONAL_DEFAULTS = {'idle_us': 5.0, 'adc_start_us': 6.0, 'rx_gain_db': 30.0}
_RANGES = {  # field -> (min, max), inclusive
    'start_freq_ghz': (76.0, 81.0),
    'slope_mhz_us': (1e-3, 250.0),
    'num_samples': (16, 4096),
    'sample_rate_ksps': (1.0, 50_000.0),
    'idle_us': (0.0, 5_000.0),
    'adc_start_us': (0.0, 5_000.0),
    'ramp_end_us': (1.0, 50_000.0),
    'rx_gain_db': (0.0, 60.0),
    'num_loops': (1, 255),
    'frame_period_ms': (0.1, 10_000.0),
    'chirp_start_idx': (0, 511),
    'chirp_end_idx': (0, 511),
}


@dataclass(frozen=True)
class ChirpProfile:
    """
    One TDM-MIMO chirp profile, as mmWave Studio configures it.

    Units are those of the JSON fields: [GHz], [MHz/us], [ksps], [us], [ms].
    """

    start_freq_ghz: float = 77.0
    slope_mhz_us: float = 79.0
    num_samples: int = 256
    sample_rate_ksps: float = 8000.0
    idle_us: float = 5.0
    adc_start_us: float = 6.0
    ramp_end_us: float = 40.0
    rx_gain_db: float = 30.0
    num_loops: int = 64
    frame_period_ms: float = 100.0
    chirp_start_idx: int = 0
    chirp_end_idx: int = N_TX_SLOTS - 1

    def __post_init__(self) -> None:
        _validate(self, 'ChirpProfile')

    # --- derived values -------------------------------------------------
    @property
    def n_tx_slots(self) -> int:
        """TX slots fired per loop (TDM-MIMO)."""
        return self.chirp_end_idx - self.chirp_start_idx + 1

    @property
    def slope(self) -> float:
        """Chirp slope ``mu`` [Hz/s]."""
        return self.slope_mhz_us * 1e12

    @property
    def sample_rate(self) -> float:
        """Complex ADC sample rate ``fs`` [Hz]."""
        return self.sample_rate_ksps * 1e3

    @property
    def bandwidth(self) -> float:
        """Return the sampled bandwidth ``B = mu * N / fs`` [Hz]."""
        return self.slope * self.num_samples / self.sample_rate

    @property
    def range_resolution(self) -> float:
        """Range resolution ``c / (2 B)`` [m]."""
        return SPEED_OF_LIGHT / (2.0 * self.bandwidth)

    @property
    def max_range(self) -> float:
        """Maximum unambiguous range with complex sampling ``c fs / (2 mu)`` [m]."""
        return SPEED_OF_LIGHT * self.sample_rate / (2.0 * self.slope)

    @property
    def chirp_interval(self) -> float:
        """Time between chirp starts, idle + ramp end [s]."""
        return (self.idle_us + self.ramp_end_us) * 1e-6

    @property
    def frame_active_time(self) -> float:
        """Time from the first chirp start to the last chirp end [s]."""
        return self.num_loops * self.n_tx_slots * self.chirp_interval

    @property
    def frame_period(self) -> float:
        """Frame period [s]."""
        return self.frame_period_ms * 1e-3

    @property
    def first_sample_freq(self) -> float:
        """Instantaneous frequency at the first ADC sample ``f0 + mu t_adc`` [Hz]."""
        return self.start_freq_ghz * 1e9 + self.slope * self.adc_start_us * 1e-6

    @property
    def centre_sample_freq(self) -> float:
        """Frequency at the middle of the ADC window, ``f0 + mu (t_adc + (N-1)/(2 fs))`` [Hz]."""
        mid = self.adc_start_us * 1e-6 + (self.num_samples - 1) / (2.0 * self.sample_rate)
        return self.start_freq_ghz * 1e9 + self.slope * mid

    @property
    def frame_bytes_per_chip(self) -> int:
        """Bytes of one frame in one chip's data file (int16 I/Q, 4 RX)."""
        return self.num_samples * self.n_tx_slots * self.num_loops * 4 * 2 * 2

    def chirp_start_times(self) -> np.ndarray:
        """Start of every chirp relative to the frame start, shape (loops, tx slots) [s]."""
        index = np.arange(self.num_loops * self.n_tx_slots, dtype=np.float64)
        return (index * self.chirp_interval).reshape(self.num_loops, self.n_tx_slots)

    def range_bin_spacing(self, upsample: int = 1) -> float:
        """Range spanned by one FFT bin after zero padding by ``upsample`` [m]."""
        return self.range_resolution / upsample

    def with_loops(self, num_loops: int) -> 'ChirpProfile':
        """Return the same profile with another number of chirp loops per frame."""
        values = asdict(self)
        values['num_loops'] = int(num_loops)
        return ChirpProfile(**values)

    # --- mmWave Studio JSON --------------------------------------------
    @classmethod
    def from_mmwave_json(
        cls, path: str | Path, problems: list[str] | None = None
    ) -> 'ChirpProfile':
        """
        Parse the fields rpm_ros needs from an mmWave Studio ``*.mmwave.json``; check its chirps.

        The devices' ``rlChirps`` say which TX each chirp of a loop fires (:func:`firing_order`);
        rpm_ros's virtual array is TI's cascade TDM order, slot ``s`` firing TX id ``11 - s``, and
        a file that fires another order is refused by name. A file with no chirp table is read with
        that order assumed, noted in ``problems``.
        """
        path = Path(path)
        try:
            doc = json.loads(path.read_text())
        except FileNotFoundError:
            raise ConfigError(f'{path}: chirp configuration file not found') from None
        except json.JSONDecodeError as exc:
            raise ConfigError(f'{path}: not valid JSON ({exc})') from None
        devices = _get(doc, ['mmWaveDevices'], path)
        if not isinstance(devices, list) or not devices:
            raise ConfigError(
                f"{path}: 'mmWaveDevices' must be a non-empty list, found {devices!r}"
            )
        profiles = [_profile_of_device(dev, path, i) for i, dev in enumerate(devices)]
        for i, other in enumerate(profiles[1:], start=1):
            if other != profiles[0]:
                diff = [
                    f.name
                    for f in fields(cls)
                    if getattr(other, f.name) != getattr(profiles[0], f.name)
                ]
                raise ConfigError(
                    f'{path}: mmWaveDevices[{i}] disagrees with mmWaveDevices[0] on {diff}'
                )
        profile = profiles[0]
        order = firing_order(devices, path, profile)
        expected = tuple(11 - s for s in range(profile.n_tx_slots))
        if order is None:
            if problems is not None:
                problems.append(
                    f"{path}: no rlChirps chirp table; assumed TI's cascade order (slot s fires "
                    'TX id '
                    '11 - s)'
                )
        else:
            listed = {
                _index(dev.get('mmWaveDeviceId', i), 'mmWaveDeviceId', path, f'mmWaveDevices[{i}]')
                for i, dev in enumerate(devices)
            }
            silent = [k for k, tx in enumerate(order) if tx is None and expected[k] // 3 in listed]
            if silent:
                raise ConfigError(
                    f'{path}: chirp {profile.chirp_start_idx + silent[0]} (TDM slot {silent[0]}) '
                    'fires '
                    f"no TX; TI's cascade order fires TX id {expected[silent[0]]} there, on "
                    'device '
                    f'{expected[silent[0]] // 3}'
                )
        wrong = [
            k for k, (a, b) in enumerate(zip(order or (), expected)) if a is not None and a != b
        ]
        if wrong:
            slot = wrong[0]
            raise ConfigError(
                f'{path}: chirp {profile.chirp_start_idx + slot} (TDM slot {slot}) fires TX id '
                f"{order[slot]} (TX{order[slot] + 1} in TI's numbering); rpm_ros's virtual array "
                'needs '
                f"TI's cascade order, slot s firing TX id 11 - s (here TX id {expected[slot]}). "
                'Firing '
                f'order found: {list(order)}; capture again with the cascade MIMO chirp table'
            )
        return profile

    def to_mmwave_json(self, n_devices: int = 4) -> dict:
        """
        Return the mmWave Studio JSON layout holding this profile, for ``n_devices`` chips.

        With the chirp table of TI's cascade order (slot ``s`` fires TX id ``11 - s``; ``txEnable``
        and ``rxGain_dB`` as hex strings, as mmWave Studio writes them, the other fields numbers).
        """
        profile = {key: getattr(self, name) for name, key in _PROFILE_KEYS.items()}
        profile['rxGain_dB'] = f'0x{int(round(self.rx_gain_db)):X}'  # a hex string, as Studio's
        frame = {key: getattr(self, name) for name, key in _FRAME_KEYS.items()}

        def chirps(device: int) -> list[dict]:
            table = []
            for slot in range(self.n_tx_slots):
                tx = 11 - slot
                enable = 1 << (tx % 3) if tx // 3 == device else 0
                table.append(
                    {
                        'rlChirpCfg_t': {
                            'chirpStartIdx': self.chirp_start_idx + slot,
                            'chirpEndIdx': self.chirp_start_idx + slot,
                            'profileId': 0,
                            'txEnable': hex(enable),
                        }
                    }
                )
            return table

        return {
            'configGenerator': 'rpm_ros',
            'mmWaveDevices': [
                {
                    'mmWaveDeviceId': i,
                    'rfConfig': {
                        'rlProfiles': [{'rlProfileCfg_t': dict(profile)}],
                        'rlFrameCfg_t': dict(frame),
                        'rlChirps': chirps(i),
                    },
                }
                for i in range(n_devices)
            ],
        }

    def write_mmwave_json(self, path: str | Path, n_devices: int = 4) -> Path:
        """Write :meth:`to_mmwave_json` to ``path``."""
        path = Path(path)
        path.write_text(json.dumps(self.to_mmwave_json(n_devices), indent=2))
        return path

    def summary(self) -> dict:
        """Return the configuration and derived values, JSON-ready (SI units in the names)."""
        return {
            **asdict(self),
            'n_tx_slots': self.n_tx_slots,
            'bandwidth_hz': self.bandwidth,
            'range_resolution_m': self.range_resolution,
            'max_range_m': self.max_range,
            'chirp_interval_s': self.chirp_interval,
            'frame_active_time_s': self.frame_active_time,
            'first_sample_freq_hz': self.first_sample_freq,
        }


def firing_order(
    devices: list, path: Path, profile: ChirpProfile
) -> tuple[int | None, ...] | None:
    """
    Return the TX id each TDM slot fires, from every device's ``rfConfig.rlChirps``.

    None where no device has one.

    Device ``d`` (``mmWaveDeviceId``, else its place in the list: master, slave1, slave2, slave3)
    drives TX ids ``3 d .. 3 d + 2``; ``txEnable`` bit ``b`` of its chirp entry enables TX id ``3 d
    + b``. Every slot of the frame (``chirpStartIdx`` .. ``chirpEndIdx``) fires at most one TX; a
    slot that none of the listed devices fires reads None (a capture of fewer chips lists fewer
    devices).
    """
    tables = [
        (
            _index(dev.get('mmWaveDeviceId', i), 'mmWaveDeviceId', path, f'mmWaveDevices[{i}]'),
            dev.get('rfConfig', {}).get('rlChirps'),
        )
        for i, dev in enumerate(devices)
    ]
    if all(table is None for _, table in tables):
        return None
    fired: dict[int, list[int]] = {
        c: [] for c in range(profile.chirp_start_idx, profile.chirp_end_idx + 1)
    }
    for device, table in tables:
        where = f'mmWaveDevices[{device}].rfConfig.rlChirps'
        if not isinstance(table, list):
            raise ConfigError(f'{path}: {where} must be a list of chirp entries, found {table!r}')
        enabled: dict[int, int] = {}
        for k, entry in enumerate(table):
            cfg = entry.get('rlChirpCfg_t', entry) if isinstance(entry, dict) else None
            if not isinstance(cfg, dict) or not {
                'chirpStartIdx',
                'chirpEndIdx',
                'txEnable',
            } <= set(cfg):
                raise ConfigError(
                    f'{path}: {where}[{k}] needs chirpStartIdx, chirpEndIdx and txEnable, found '
                    f'{entry!r}'
                )
            lo, hi = (
                _index(cfg[key], key, path, f'{where}[{k}]')
                for key in ('chirpStartIdx', 'chirpEndIdx')
            )
            bits = _index(cfg['txEnable'], 'txEnable', path, f'{where}[{k}]')
            for c in range(lo, hi + 1):
                enabled[c] = bits
        for c in fired:
            fired[c] += [3 * device + b for b in range(3) if enabled.get(c, 0) >> b & 1]
    for c, txs in fired.items():
        if len(txs) > 1:
            named = ', '.join(f'TX id {t}' for t in txs)
            raise ConfigError(
                f'{path}: chirp {c} fires {len(txs)} TX ({named}); TDM-MIMO needs exactly one per '
                'chirp'
            )
    return tuple(txs[0] if txs else None for _, txs in sorted(fired.items()))


def _index(value, key: str, path: Path, where: str) -> int:
    """
    Return a non-negative integer field, written as a number or as a string ("0x1", "3").

    Both as mmWave Studio writes them.
    """
    try:
        number = int(value, 0) if isinstance(value, str) else value
    except ValueError:
        number = None
    if isinstance(number, bool) or not isinstance(number, int) or number < 0:
        raise ConfigError(
            f'{path}: {where}.{key} must be a non-negative integer (or a hex string such as '
            f"'0x1'), found {value!r}"
        )
    return number


def _get(doc, keys: list, path: Path, prefix: str = ''):
    node = doc
    for depth, key in enumerate(keys):
        where = '.'.join([prefix] * bool(prefix) + [str(k) for k in keys[:depth]]) or 'top level'
        if isinstance(key, int):
            if not isinstance(node, list) or len(node) <= key:
                raise ConfigError(
                    f'{path}: expected a list with index {key} at {where}, found '
                    f'{type(node).__name__}'
                )
        elif not isinstance(node, dict) or key not in node:
            raise ConfigError(f"{path}: missing field '{key}' at {where}")
        node = node[key]
    return node


def _number(value, key: str, path: Path, where: str) -> float:
    """
    Return a numeric field.

    A number, or a string of one, decimal or hex ("0xb"), as mmWave Studio writes them.
    """
    if isinstance(value, str):
        try:
            value = int(value, 0) if value.strip().lower().startswith('0x') else float(value)
        except ValueError:
            raise ConfigError(
                f'{path}: field {where}.{key} must be a number, found {value!r}'
            ) from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'{path}: field {where}.{key} must be a number, found {value!r}')
    return float(value)


def _profile_of_device(device: dict, path: Path, index: int) -> ChirpProfile:
    prefix = f'mmWaveDevices[{index}]'
    prof = _get(device, ['rfConfig', 'rlProfiles', 0, 'rlProfileCfg_t'], path, prefix)
    frame = _get(device, ['rfConfig', 'rlFrameCfg_t'], path, prefix)
    values = {}
    for table, section, where in (
        (_PROFILE_KEYS, prof, 'rlProfileCfg_t'),
        (_FRAME_KEYS, frame, 'rlFrameCfg_t'),
    ):
        for name, key in table.items():
            if key not in section:
                if name in _OPTIONAL_DEFAULTS:
                    values[name] = _OPTIONAL_DEFAULTS[name]
                    continue
                raise ConfigError(f"{path}: missing field '{key}' in {prefix}.rfConfig...{where}")
            values[name] = _number(section[key], key, path, where)
    for f in fields(ChirpProfile):
        if f.type in ('int', int):
            values[f.name] = int(round(values[f.name]))
    try:
        return ChirpProfile(**values)
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from None


def _validate(profile: ChirpProfile, where: str) -> None:
    for name, (lo, hi) in _RANGES.items():
        value = getattr(profile, name)
        if not lo <= value <= hi:
            raise ConfigError(f'{where}.{name} must lie in [{lo}, {hi}], found {value}')
    if profile.chirp_end_idx < profile.chirp_start_idx:
        raise ConfigError(
            f'{where}: chirp_end_idx ({profile.chirp_end_idx}) is before chirp_start_idx '
            f'({profile.chirp_start_idx})'
        )
    sampling_end = profile.adc_start_us + profile.num_samples / profile.sample_rate_ksps * 1e3
    if sampling_end > profile.ramp_end_us + 1e-9:
        raise ConfigError(
            f'{where}: ADC sampling ends at {sampling_end:.2f} us (adc_start_us + num_samples / '
            f'sample rate), after ramp_end_us = {profile.ramp_end_us}; lengthen the ramp or '
            'sample less'
        )
    if profile.frame_active_time > profile.frame_period + 1e-12:
        raise ConfigError(
            f'{where}: the chirps of a frame take {profile.frame_active_time * 1e3:.2f} ms, '
            'longer than '
            f'frame_period_ms = {profile.frame_period_ms}'
        )
