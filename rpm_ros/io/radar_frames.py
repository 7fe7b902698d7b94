"""
How a raw MMWCAS frame travels as a ``sensor_msgs/Image``.

Layout (checked on receipt): encoding ``16SC2`` (int16 I/Q pairs), one row
per chirp-channel in the order (loop, TX slot, RX raw index), one column per
ADC sample: ``height = loops * slots * rx``, ``width = samples``, ``step =
4 * samples`` bytes, little-endian. ``header.stamp`` is the frame start in
ROS time; ``header.frame_id`` the radar's frame. The chirp configuration
travels beside it as latched ``std_msgs/String`` JSON (:func:`chirp_config_json`).
ROS-free: these functions work on plain values, for rclpy messages and rosbags alike.
"""

from __future__ import annotations

from dataclasses import asdict
import json

import numpy as np
from rpm_ros.errors import BagError
from rpm_ros.radar.capture import complex_from_iq
from rpm_ros.radar.profile import ChirpProfile


ENCODING = '16SC2'


def chirp_config_json(profile: ChirpProfile, chips: tuple[int, ...]) -> str:
    """Return the latched configuration message body."""
    return json.dumps(
        {
            'profile': asdict(profile),
            'chips': list(chips),
            'layout': 'rows (loop, tx slot, rx), columns samples, 16SC2',
        }
    )


def parse_chirp_config(text: str, where: str) -> tuple[ChirpProfile, tuple[int, ...]]:
    """Inverse of :func:`chirp_config_json`; errors name ``where`` (topic or file)."""
    try:
        doc = json.loads(text)
        return ChirpProfile(**doc['profile']), tuple(int(c) for c in doc['chips'])
    except (ValueError, KeyError, TypeError) as exc:
        raise BagError(
            f'{where}: not a chirp configuration ({type(exc).__name__}: {exc})'
        ) from None


def image_fields(frame_iq: np.ndarray) -> dict:
    """Image fields for an int16 I/Q frame (loops, slots, rx, samples, 2)."""
    loops, slots, rx, samples, _ = frame_iq.shape
    return {
        'height': loops * slots * rx,
        'width': samples,
        'encoding': ENCODING,
        'is_bigendian': 0,
        'step': 4 * samples,
        'data': np.ascontiguousarray(frame_iq, dtype='<i2').view(np.uint8).reshape(-1),
    }


def frame_from_image(
    height: int,
    width: int,
    encoding: str,
    step: int,
    data,
    profile: ChirpProfile,
    n_rx: int,
    where: str,
    as_iq: bool = False,
) -> np.ndarray:
    """
    Complex64 frame (loops, slots, rx, samples) from Image fields.

    :class:`BagError` names the bad field. ``as_iq``: the int16 I/Q pairs instead (loops, slots,
    rx, samples, 2), a view of ``data``.
    """
    rows = profile.num_loops * profile.n_tx_slots * n_rx
    expected = {
        'encoding': ENCODING,
        'height': rows,
        'width': profile.num_samples,
        'step': 4 * profile.num_samples,
    }
    found = {'encoding': encoding, 'height': height, 'width': width, 'step': step}
    for key, value in expected.items():
        if found[key] != value:
            raise BagError(
                f'{where}: field {key} is {found[key]!r}, the chirp configuration expects '
                f'{value!r} '
                f'({profile.num_loops} loops x {profile.n_tx_slots} slots x {n_rx} rx rows of '
                f'{profile.num_samples} samples, {ENCODING})'
            )
    raw = np.frombuffer(data, dtype='<i2')
    if raw.size != rows * profile.num_samples * 2:
        raise BagError(
            f'{where}: data holds {raw.size * 2} bytes, expected {rows * step} (height x step)'
        )
    return frame_from_iq(
        raw.reshape(profile.num_loops, profile.n_tx_slots, n_rx, profile.num_samples, 2),
        profile,
        n_rx,
        where,
        as_iq,
    )


def frame_from_iq(
    iq: np.ndarray, profile: ChirpProfile, n_rx: int, where: str, as_iq: bool = False
) -> np.ndarray:
    """
    Complex64 frame (loops, slots, rx, samples) from int16 I/Q (..., 2).

    :class:`BagError` on another shape. ``as_iq``: ``iq`` itself, checked.
    """
    expected = (profile.num_loops, profile.n_tx_slots, n_rx, profile.num_samples, 2)
    if iq.shape != expected:
        raise BagError(
            f'{where}: a frame of shape {iq.shape}, the chirp configuration expects {expected} '
            '(loops, tx slots, rx, samples, I/Q)'
        )
    return iq if as_iq else complex_from_iq(iq)
