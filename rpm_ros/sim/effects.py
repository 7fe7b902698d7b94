"""
Switchable effects beyond the geometry.

Clutter, noise, ADC limits, channel mismatch and what calibration leaves of it, timing error.
See :class:`rpm_ros.sim.scene_model.Effects` for the switches and their defaults.
"""

from __future__ import annotations

import numpy as np
from rpm_ros.radar.antenna import tx_id_of_slot, virtual_positions
from rpm_ros.radar.profile import SPEED_OF_LIGHT
from rpm_ros.sim.scene import Effects
from rpm_ros.sim.surfaces import distance_to_segments, Scatterers, Segments


_KEEP_CLEAR = 0.3  # clutter objects keep this far from surfaces and the path [m]


def clutter_scatterers(
    segments: Segments,
    path_xy: np.ndarray,
    effects: Effects,
    rng: np.random.Generator,
    radar_z: float = 0.0,
) -> Scatterers:
    """Return floor scatterers (seen at grazing angles) and small low objects in the scene."""
    pts = np.concatenate([segments.a, segments.b, path_xy]) if len(segments) else path_xy
    lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
    area = float(np.prod(hi - lo))
    parts = []
    if effects.floor_clutter > 0:
        n = rng.poisson(effects.floor_clutter * area)
        xy = rng.uniform(lo, hi, (n, 2))
        strength = np.full(n, effects.floor_strength / np.sqrt(effects.floor_clutter))
        parts.append((xy, np.full(n, radar_z + effects.floor_height), strength))
    if effects.clutter_objects > 0:
        n = rng.poisson(effects.clutter_objects * area)
        xy = rng.uniform(lo, hi, (n, 2))
        far = _clearance(xy, segments, path_xy) > _KEEP_CLEAR
        xy = xy[far]
        parts.append(
            (
                xy,
                np.full(len(xy), radar_z + effects.floor_height + 0.15),
                rng.uniform(0.05, 0.2, len(xy)),
            )
        )
    if not parts:
        z = np.zeros(0)
        return Scatterers(
            np.zeros((0, 3)), np.zeros((0, 2)), z.astype(int), z.astype(bool), z.astype(int), z, z,
            z, z,
        )
    xy = np.concatenate([p[0] for p in parts])
    z = np.concatenate([p[1] for p in parts])
    strength = np.concatenate([p[2] for p in parts])
    n = len(xy)
    return Scatterers(
        np.c_[xy, z],
        np.zeros((n, 2)),
        np.full(n, -1),
        np.ones(n, bool),
        np.zeros(n, int),
        strength,
        rng.uniform(-np.pi, np.pi, n),
        np.zeros(n),
        np.ones(n),
    )


def _clearance(xy: np.ndarray, segments: Segments, path_xy: np.ndarray) -> np.ndarray:
    d = np.min(np.linalg.norm(xy[:, None] - path_xy[None, ::5], axis=-1), axis=1)
    return np.minimum(d, distance_to_segments(xy, segments))


def add_noise(frame: np.ndarray, effects: Effects, rng: np.random.Generator) -> np.ndarray:
    """
    Thermal noise (complex Gaussian, ``noise_std`` per I and Q) and ADC clipping.

    Returns complex64.
    """
    if effects.noise_std > 0:
        noise = rng.standard_normal(frame.shape + (2,), dtype=np.float32) * np.float32(
            effects.noise_std
        )
        frame = frame + (noise[..., 0] + 1j * noise[..., 1])
    if effects.saturation is not None:
        s = np.float32(effects.saturation)
        frame = np.clip(frame.real, -s, s) + 1j * np.clip(frame.imag, -s, s)
    return frame.astype(np.complex64)


def channel_mismatch(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Per-channel gain [1], phase [rad] and delay [s], (TX id, raw RX).

    Channel (0, 0) is the reference.
    """
    gain = rng.uniform(0.8, 1.25, (12, 16))
    phase = rng.uniform(-np.pi, np.pi, (12, 16))
    delay = rng.uniform(0.0, 0.3e-9, (12, 16))
    gain[0, 0], phase[0, 0], delay[0, 0] = 1.0, 0.0, 0.0
    return gain, phase, delay


def calibration_residue(
    effects: Effects, freq_hz: float, rng: np.random.Generator
) -> np.ndarray | None:
    """
    Return the per-channel complex gain calibration leaves (12 TX slots, 16 raw RX) [1].

    None where it leaves nothing. An angle-of-arrival bias ``residue_aoa_deg`` (sign drawn) is
    the phase ramp a calibration target that far off boresight leaves across the virtual
    array, ``exp(-j k y sin b)`` with ``y`` each channel's virtual azimuth position; a phase
    step per chip (``residue_chip_phase_deg``: its LO path, which enters what its TX sends as
    ``+s`` and what its RX mixes down as ``-s``, so a TX and RX of one chip see none) and each
    channel's own phase and gain (``residue_phase_deg``, ``residue_gain_db``) are Gaussian.
    """
    if not any((effects.residue_aoa_deg, effects.residue_chip_phase_deg,
                effects.residue_phase_deg, effects.residue_gain_db)):
        return None
    k = 2.0 * np.pi * freq_hz / SPEED_OF_LIGHT
    bias = np.radians(effects.residue_aoa_deg) * rng.choice([-1.0, 1.0])
    phase = -k * virtual_positions()[..., 1] * np.sin(bias)
    steps = rng.normal(0.0, np.radians(effects.residue_chip_phase_deg), 4)
    tx_chip = np.array([tx_id_of_slot(s) // 3 for s in range(12)])
    phase = phase + steps[tx_chip][:, None] - steps[np.arange(16) // 4][None, :]
    phase = phase + rng.normal(0.0, np.radians(effects.residue_phase_deg), (12, 16))
    gain = 10.0 ** (rng.normal(0.0, effects.residue_gain_db, (12, 16)) / 20.0)
    return gain * np.exp(1j * phase)


def frame_stamp_errors(n: int, effects: Effects, rng: np.random.Generator) -> np.ndarray:
    """Radar stamp minus true time for ``n`` frames [s]: constant offset plus jitter."""
    jitter = (
        rng.normal(0.0, effects.timing_jitter, n) if effects.timing_jitter > 0 else np.zeros(n)
    )
    return effects.timing_offset + jitter
