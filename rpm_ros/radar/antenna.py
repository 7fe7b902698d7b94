"""
Antenna layout of the MMWCAS-RF-EVM cascade board (TI's layout).

Radar frame: x boresight, y left, z up. Positions are derived from the
half-wavelength grid indices that TI documents, mapped to metres the way the
reference code does (azimuth index to -y, elevation index to -z), so they
reproduce its metric offsets exactly.

Indexing conventions used throughout rpm_ros:
- TX by *slot* (firing order within a loop, 0..11); slot ``s`` fires TX id ``11 - s``.
- RX by *raw* index ``4 * chip + local RX`` (master, slave1, slave2, slave3), the
  order in which the capture files store them. ``RX_PERMUTATION`` reorders raw
  RX into the array order whose azimuth positions are 0-3, 11-14, 46-49, 50-53.
- TX id ``i`` belongs to chip ``i // 3`` (the master carries the elevation TX).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.errors import ConfigError


HALF_WAVELENGTH = 1.953125e-3  # [m] grid pitch of the reference's metric offsets
CHIP_NAMES = ('master', 'slave1', 'slave2', 'slave3')
TX_AZIMUTH_BY_ID = (11, 10, 9, 32, 28, 24, 20, 16, 12, 8, 4, 0)
TX_ELEVATION_BY_ID = (6, 4, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0)
RX_AZIMUTH_BY_RAW = (11, 12, 13, 14, 50, 51, 52, 53, 46, 47, 48, 49, 0, 1, 2, 3)
RX_PERMUTATION = (12, 13, 14, 15, 0, 1, 2, 3, 8, 9, 10, 11, 4, 5, 6, 7)
_TX_Y0, _RX_Y0, _RX_Z = 16, 31, -34  # grid offsets reproducing the reference's mm values
# one-way amplitude pattern cos(azimuth)^0.75: about +-60 deg two-way 6 dB width
PATTERN_EXPONENT = 0.75
# one-way elevation amplitude pattern cos(el)^4: about +-25 deg two-way 6 dB
ELEVATION_EXPONENT = 4.0


def antenna_pattern(cos_azimuth: np.ndarray) -> np.ndarray:
    """
    One-way amplitude pattern of a board antenna [1] for the cosine of the azimuth.

    Zero behind the board.
    """
    return np.clip(cos_azimuth, 0.0, 1.0) ** PATTERN_EXPONENT


def board_pattern(cos_azimuth: np.ndarray, cos_elevation: np.ndarray) -> np.ndarray:
    """One-way amplitude pattern of a board antenna [1] in azimuth and elevation (cosines)."""
    return antenna_pattern(cos_azimuth) * np.asarray(cos_elevation) ** ELEVATION_EXPONENT


def tx_id_of_slot(slot: int) -> int:
    """TX id fired in TDM slot ``slot`` (0..11)."""
    return 11 - slot


@dataclass(frozen=True)
class AntennaLayout:
    """
    Which chips, TX slots and RX channels of the cascade take part.

    ``chips``: chip indices recorded (0 master .. 3 slave3). ``tx_slots`` and
    ``rx``: slots and raw RX indices used; ``None`` selects all those that
    belong to the chips.
    """

    chips: tuple[int, ...] = (0, 1, 2, 3)
    tx_slots: tuple[int, ...] | None = None
    rx: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        if (
            not self.chips
            or any(c not in range(4) for c in self.chips)
            or len(set(self.chips)) != len(self.chips)
        ):
            raise ConfigError(
                f'antenna.chips must be distinct indices in 0..3, found {self.chips}'
            )
        for name, allowed in (('tx_slots', self.chip_tx_slots()), ('rx', self.chip_rx())):
            chosen = getattr(self, name)
            if chosen is not None and (not chosen or any(v not in allowed for v in chosen)):
                raise ConfigError(
                    f'antenna.{name} must be a non-empty subset of {list(allowed)} '
                    f'(those of chips {list(self.chips)}), found {list(chosen)}'
                )

    @classmethod
    def devices(cls, n: int) -> 'AntennaLayout':
        """Return the first ``n`` chips (1..4) with their own TX and RX (the paper's ablation)."""
        if n not in (1, 2, 3, 4):
            raise ConfigError(f'number of devices must be 1..4, found {n}')
        return cls(chips=tuple(range(n)))

    def chip_tx_slots(self) -> tuple[int, ...]:
        """All TX slots whose transmitter sits on one of ``chips``."""
        return tuple(s for s in range(12) if tx_id_of_slot(s) // 3 in self.chips)

    def chip_rx(self) -> tuple[int, ...]:
        """All raw RX indices of ``chips``."""
        return tuple(4 * c + k for c in sorted(self.chips) for k in range(4))

    def selected_tx_slots(self) -> np.ndarray:
        """TX slots used, ascending."""
        return np.array(
            sorted(self.tx_slots if self.tx_slots is not None else self.chip_tx_slots())
        )

    def selected_rx(self) -> np.ndarray:
        """Raw RX indices used, ascending."""
        return np.array(sorted(self.rx if self.rx is not None else self.chip_rx()))

    def recorded_rx(self) -> np.ndarray:
        """Raw RX indices present in a capture of ``chips`` (its RX axis order)."""
        return np.array(self.chip_rx())


def tx_positions() -> np.ndarray:
    """TX phase-centre positions by slot, shape (12, 3) [m], radar frame."""
    ids = [tx_id_of_slot(s) for s in range(12)]
    az = np.array([TX_AZIMUTH_BY_ID[i] for i in ids], dtype=np.float64)
    el = np.array([TX_ELEVATION_BY_ID[i] for i in ids], dtype=np.float64)
    return np.stack([np.zeros(12), (_TX_Y0 - az), -el], axis=1) * HALF_WAVELENGTH


def rx_positions() -> np.ndarray:
    """RX positions by raw index, shape (16, 3) [m], radar frame."""
    az = np.array(RX_AZIMUTH_BY_RAW, dtype=np.float64)
    return np.stack([np.zeros(16), (_RX_Y0 - az), np.full(16, _RX_Z)], axis=1) * HALF_WAVELENGTH


def virtual_azimuth_index() -> np.ndarray:
    """Virtual-array azimuth index (TX + RX, half wavelengths), shape (12 slots, 16 raw RX)."""
    tx_az = np.array([TX_AZIMUTH_BY_ID[tx_id_of_slot(s)] for s in range(12)])
    return tx_az[:, None] + np.array(RX_AZIMUTH_BY_RAW)[None, :]


def aperture_taper(azimuth_index: np.ndarray) -> np.ndarray:
    """
    Per-channel weights that make the array's azimuth aperture a Hann window.

    Mean 1 over the channels given.

    ``azimuth_index``: each channel's virtual azimuth index [half wavelengths]
    (any shape). The cascade's virtual array repeats some positions up to
    five times (elevation rows, overlapping TX): each channel gets the Hann
    weight of its position divided by how many of the given channels share
    it, so the summed weight per position is the window itself. The window
    spans one index beyond either end, so no channel gets zero weight. Mean
    1 keeps the scale of the normalised amplitude.
    """
    az = np.asarray(azimuth_index, dtype=np.int64)
    positions, inverse, counts = np.unique(az, return_inverse=True, return_counts=True)
    lo, hi = positions[0] - 1.0, positions[-1] + 1.0
    hann = 0.5 - 0.5 * np.cos(2.0 * np.pi * (positions - lo) / (hi - lo))
    w = (hann / counts)[inverse].reshape(az.shape)
    return w / w.mean()


def virtual_elevation_index() -> np.ndarray:
    """Virtual-array elevation index, shape (12 slots, 16 raw RX)."""
    tx_el = np.array([TX_ELEVATION_BY_ID[tx_id_of_slot(s)] for s in range(12)])
    return np.repeat(tx_el[:, None], 16, axis=1)


def virtual_positions() -> np.ndarray:
    """
    Virtual element positions ``p_tx + p_rx``, shape (12 slots, 16 raw RX, 3) [m].

    The far-field phase of a (TX, RX) pair is that of a monostatic element at
    half this vector; the array's geometry is this sum.
    """
    return tx_positions()[:, None, :] + rx_positions()[None, :, :]


def unique_azimuth_channels() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return the elevation-0 channels forming the 86-element uniform linear array.

    Returns (slots, raw rx, azimuth index), each of length 86, sorted by
    azimuth index; where two channels share a position the first in (slot,
    raw rx) order wins.
    """
    order = [(s, r) for s in range(12) for r in range(16)]
    slots, rxs, az, _ = channels_by_position(order, keep='first', elevation_zero=True)
    return slots, rxs, az


def channels_by_position(
    order, keep: str, elevation_zero: bool = False
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """
    Return one channel per virtual-array position: (slots, raw rx, azimuth, elevation index).

    Sorted by (azimuth, elevation) index. ``order``: the (TX slot, raw RX)
    pairs in the order they are visited; where pairs share a position,
    ``keep='first'`` keeps the first visited, ``'last'`` the last.
    ``elevation_zero``: only the channels of elevation index 0.
    """
    if keep not in ('first', 'last'):
        raise ValueError(f"keep must be 'first' or 'last', found {keep!r}")
    az, el = virtual_azimuth_index(), virtual_elevation_index()
    chosen: dict[tuple[int, int], tuple[int, int]] = {}
    for slot, rx in order:
        key = (int(az[slot, rx]), int(el[slot, rx]))
        if (elevation_zero and key[1] != 0) or (keep == 'first' and key in chosen):
            continue
        chosen[key] = (slot, rx)
    keys = sorted(chosen)
    return (
        np.array([chosen[k][0] for k in keys]),
        np.array([chosen[k][1] for k in keys]),
        np.array([k[0] for k in keys]),
        np.array([k[1] for k in keys]),
    )
