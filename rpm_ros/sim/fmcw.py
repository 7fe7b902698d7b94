"""
FMCW synthesis of raw ADC samples (docs/method.md).

For every chirp-channel (loop, TX slot, RX) and every scatterer, the full
two-way path ``L = |p_tx - a| + |p_rx - b|`` (bistatic; ``a = b = q`` for a
direct return, a mirror image on one leg for a multipath bounce) gives

    s[m] = A * exp(+j 2 pi (f_s + mu m / fs) L / c),   m = 0..N-1,

with ``f_s`` the frequency at the first ADC sample. Paths are computed in
float64 and the phase reduced in turns before float32 trigonometry.

Speed: writing ``m = V u + v`` factorises ``exp(j 2 pi w m)`` into
``exp(j 2 pi w V u) * exp(j 2 pi w v)``: ``U + V`` complex exponentials per
scatterer instead of ``N``, exact. The C kernel (``rpm_synthesize`` in
``rpm_ros/native/synthesis.c``, one vector of ``V`` lanes per block of
samples) sums them in one pass; without a C compiler the same sum runs as
one (U x P) @ (P x V) complex matrix product per chirp-channel in torch.
"""

from __future__ import annotations

import math

import numpy as np
from rpm_ros import native
from rpm_ros.native import loaded, run_parts, split
from rpm_ros.radar.profile import ChirpProfile, SPEED_OF_LIGHT
import torch

BACKENDS = ('auto', 'native', 'torch')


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
    backend: str = 'auto',
) -> np.ndarray:
    """
    ADC samples of one frame, complex64 (loops, slots, rx, samples) [ADC counts].

    ``tx``: TX positions (loops, slots, 3) [m]; ``rx``: RX positions (loops,
    slots, n_rx, 3) [m], each at its chirp's own time. ``a``/``b``: (P, 3)
    scatterer points seen by the TX/RX leg [m]; ``amplitude``: (P,) complex
    [counts]. ``channel_gain`` (slots, n_rx) complex and ``channel_delay``
    (slots, n_rx) [s]: optional per-channel hardware mismatch. ``backend``: 'native' (the C
    kernel), 'torch', or 'auto' (the C kernel where it builds).
    """
    if backend not in BACKENDS:
        raise ValueError(f'synthesize: backend must be one of {BACKENDS}, found {backend!r}')
    loops, slots, n_rx = rx.shape[:3]
    n = profile.num_samples
    if len(a) == 0:
        return np.zeros((loops, slots, n_rx, n), np.complex64)
    extra = np.zeros((slots, n_rx))
    if channel_delay is not None:
        extra = np.asarray(channel_delay, np.float64) * SPEED_OF_LIGHT  # [m]
    amplitude = np.asarray(amplitude, np.complex128)
    mag = np.abs(amplitude).astype(np.float32)  # [counts]
    psi = np.angle(amplitude) / (2 * np.pi)  # [turns]
    carrier = profile.first_sample_freq / SPEED_OF_LIGHT  # [turns/m]
    beat = profile.slope / (SPEED_OF_LIGHT * profile.sample_rate)  # [turns/sample per m]
    native_ok = n <= MAX_SAMPLES and native.available()
    if backend == 'native' or (backend == 'auto' and native_ok):
        tx_c = np.broadcast_to(np.asarray(tx, np.float64)[:, :, None, :], rx.shape).reshape(-1, 3)
        out = synthesize_c(
            tx_c,
            np.asarray(rx, np.float64).reshape(-1, 3),
            np.broadcast_to(extra[None], (loops, slots, n_rx)).reshape(-1),
            a,
            b,
            mag,
            psi,
            n,
            carrier,
            beat,
            torch.get_num_threads(),
        ).reshape(loops, slots, n_rx, n)
    else:
        out = np.zeros((loops, slots, n_rx, n), np.complex64)
        _torch_sum(tx, rx, a, b, mag, psi, extra, carrier, beat, out)
    if channel_gain is not None:
        out *= np.asarray(channel_gain, np.complex64)[None, :, :, None]
    return out


def _torch_sum(tx, rx, a, b, mag, psi, extra, carrier, beat, out) -> None:
    """
    Write the sum over paths into ``out`` (loops, slots, rx, samples): torch matrix products.

    ``mag`` [counts], ``psi`` [turns] (P,); ``extra`` (slots, rx) [m]; ``carrier`` [turns/m],
    ``beat`` [turns per sample per m].
    """
    loops, slots, n_rx, n = out.shape
    U, V = _split(n)
    u_turns = torch.arange(U, dtype=torch.float32)[:, None] * V  # (U, 1)
    v_turns = torch.arange(V, dtype=torch.float32)  # (V,)
    mag = torch.from_numpy(mag)
    psi = torch.from_numpy(np.asarray(psi, np.float64))
    a_t, b_t = (
        torch.from_numpy(np.asarray(a, np.float64)),
        torch.from_numpy(np.asarray(b, np.float64)),
    )
    extra = torch.from_numpy(np.asarray(extra, np.float64))[..., None]  # (S, R, 1) [m]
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


MAX_SAMPLES = 4096  # SYN_MAX_SAMPLES in native/synthesis.c


def synthesize_c(
    tx: np.ndarray,
    rx: np.ndarray,
    extra: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    mag: np.ndarray,
    psi: np.ndarray,
    n: int,
    carrier: float,
    beat: float,
    threads: int = 1,
) -> np.ndarray:
    """
    FMCW samples of C chirp-channels, complex64 (C, n) (``native/synthesis.c``, rpm_synthesize).

    ``tx``, ``rx`` (C, 3) and ``a``, ``b`` (P, 3) [m]; ``extra`` (C,) path added per channel [m];
    ``mag`` (P,) [counts]; ``psi`` (P,) path phase [turns]; ``carrier`` [turns/m] and ``beat``
    [turns per sample per m]. Chirp-channels are split between ``threads``.
    """
    dll = loaded()
    if not 1 <= n <= MAX_SAMPLES:
        raise ValueError(f'synthesize: expected 1 to {MAX_SAMPLES} samples per chirp, found {n}')
    tx, rx, extra, a, b, psi = (
        np.ascontiguousarray(x, np.float64) for x in (tx, rx, extra, a, b, psi)
    )
    mag = np.ascontiguousarray(mag, np.float32)
    out = np.empty((len(tx), n), np.complex64)
    run_parts(
        split(len(tx), threads),
        lambda lo, hi: dll.rpm_synthesize(
            out.ctypes.data, lo, hi, n, tx.ctypes.data, rx.ctypes.data, extra.ctypes.data,
            a.ctypes.data, b.ctypes.data, mag.ctypes.data, psi.ctypes.data, len(a), carrier, beat,
        ),
    )
    return out
