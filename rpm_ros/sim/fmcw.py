"""
FMCW synthesis of raw ADC samples (docs/method.md).

For every chirp-channel (loop, TX slot, RX) and every scatterer, the full
two-way path ``L = |p_tx - a| + |p_rx - b|`` (bistatic; ``a = b = q`` for a
direct return, a mirror image on one leg for a multipath bounce) gives

    s[m] = A * exp(+j 2 pi (f_s + mu m / fs) L / c),   m = 0..N-1,

with ``f_s`` the frequency at the first ADC sample. Paths are computed in
float64 and the phase reduced in turns before float32 trigonometry.

Speed: writing ``m = V u + v`` factorises ``exp(j 2 pi w m)`` into
``exp(j 2 pi w V u) * exp(j 2 pi w v)``, so the sum over scatterers of every
chirp-channel becomes one (U x P) @ (P x V) complex matrix product: exact,
with ``U + V`` complex exponentials per scatterer instead of ``N``.
"""

from __future__ import annotations

import math

import numpy as np
from rpm_ros.radar.profile import ChirpProfile, SPEED_OF_LIGHT
import torch


def _split(n: int) -> tuple[int, int]:
    v = 1 << max(0, math.ceil(math.log2(math.sqrt(n))))
    return math.ceil(n / v), v


def synthesize(
    profile: ChirpProfile,
    tx: np.ndarray,
    rx: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    amplitude: np.ndarray,
    channel_gain: np.ndarray | None = None,
    channel_delay: np.ndarray | None = None,
) -> np.ndarray:
    """
    ADC samples of one frame, complex64 (loops, slots, rx, samples) [ADC counts].

    ``tx``: TX positions (loops, slots, 3) [m]; ``rx``: RX positions (loops,
    slots, n_rx, 3) [m], each at its chirp's own time. ``a``/``b``: (P, 3)
    scatterer points seen by the TX/RX leg [m]; ``amplitude``: (P,) complex
    [counts]. ``channel_gain`` (slots, n_rx) complex and ``channel_delay``
    (slots, n_rx) [s]: optional per-channel hardware mismatch.
    """
    loops, slots, n_rx = rx.shape[:3]
    n = profile.num_samples
    out = np.zeros((loops, slots, n_rx, n), np.complex64)
    if len(a) == 0:
        return out
    U, V = _split(n)
    u_turns = torch.arange(U, dtype=torch.float32)[:, None] * V  # (U, 1)
    v_turns = torch.arange(V, dtype=torch.float32)  # (V,)
    amplitude = np.asarray(amplitude, np.complex128)
    mag = torch.from_numpy(np.abs(amplitude).astype(np.float32))
    psi = torch.from_numpy((np.angle(amplitude) / (2 * np.pi)).astype(np.float64))
    a_t, b_t = (
        torch.from_numpy(np.asarray(a, np.float64)),
        torch.from_numpy(np.asarray(b, np.float64)),
    )
    extra = torch.zeros(slots, n_rx, 1, dtype=torch.float64)
    if channel_delay is not None:
        extra = torch.from_numpy(np.asarray(channel_delay, np.float64) * SPEED_OF_LIGHT)[..., None]
    carrier = profile.first_sample_freq / SPEED_OF_LIGHT  # [turns/m]
    beat = profile.slope / (SPEED_OF_LIGHT * profile.sample_rate)  # [turns/sample per m]
    for loop in range(loops):
        t = torch.from_numpy(np.array(tx[loop], np.float64))  # (S, 3)
        r = torch.from_numpy(np.array(rx[loop], np.float64))  # (S, R, 3)
        d_tx = torch.cdist(t, a_t)[:, None, :]  # (S, 1, P)
        d_rx = torch.cdist(r.reshape(-1, 3), b_t).reshape(slots, n_rx, -1)
        path = (d_tx + d_rx + extra).reshape(slots * n_rx, -1)  # (C, P) [m]
        phase0 = torch.frac(path * carrier + psi).float()  # [turns]
        w = torch.frac(path * beat).float()  # [turns/sample]
        tu = torch.addcmul(phase0[:, None, :], w[:, None, :], u_turns)  # (C, U, P)
        tu.frac_().mul_(2 * math.pi)
        xc, xs = torch.cos(tu).mul_(mag), torch.sin(tu).mul_(mag)
        tv = (w[:, :, None] * v_turns).frac_().mul_(2 * math.pi)  # (C, P, V)
        bc, bs = torch.cos(tv), torch.sin(tv)
        real = torch.bmm(xc, bc).sub_(torch.bmm(xs, bs))
        imag = torch.bmm(xc, bs).add_(torch.bmm(xs, bc))
        block = torch.complex(real, imag).reshape(slots, n_rx, U * V)[..., :n]
        out[loop] = block.numpy()
    if channel_gain is not None:
        out *= np.asarray(channel_gain, np.complex64)[None, :, :, None]
    return out
