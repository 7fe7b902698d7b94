"""
Back-projection kernels (docs/method.md), one function for CPU and CUDA.

For chirp-channels c and cells q, in frame-local float32 coordinates:
``d = (|p_tx - q| + |p_rx - q|) / 2`` (exact bistatic), fractional bin
``k = d / bin`` of the centred, zero-padded range spectrum, linear
interpolation of the spectrum at ``k``, times ``exp(-j 2 pi t)`` with
``t = 2 f_mid d / c`` reduced to ``t - round(t)`` before the sine and cosine.
The sum over chirp-channels comes back per cell; the caller adds it to the map.

``backproject_eager`` is the plain torch reference; ``backproject`` runs the
same arithmetic through ``torch.compile`` (one fused loop, no per-update
intermediates in memory) when asked and available.
"""

from __future__ import annotations

import math

import torch


_COMPILED = {}


def _kernel(
    spec_r: torch.Tensor,
    spec_i: torch.Tensor,
    tx: torch.Tensor,
    rx: torch.Tensor,
    cells: torch.Tensor,
    inv_bin: float,
    turns_per_m: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    n_bins = spec_r.shape[1]
    dt = torch.sqrt(((tx[:, None, :] - cells[None, :, :]) ** 2).sum(-1))  # (C, Q) [m]
    dr = torch.sqrt(((rx[:, None, :] - cells[None, :, :]) ** 2).sum(-1))
    d = 0.5 * (dt + dr)
    k = d * inv_bin
    k0 = torch.floor(k)
    frac = k - k0
    valid = (k0 < n_bins - 1).to(spec_r.dtype)
    i0 = k0.to(torch.int64).clamp(0, n_bins - 2)
    i1 = i0 + 1
    s0r, s1r = torch.gather(spec_r, 1, i0), torch.gather(spec_r, 1, i1)
    s0i, s1i = torch.gather(spec_i, 1, i0), torch.gather(spec_i, 1, i1)
    sr = (s0r + frac * (s1r - s0r)) * valid
    si = (s0i + frac * (s1i - s0i)) * valid
    t = d * turns_per_m
    ang = (t - torch.round(t)) * (2.0 * math.pi)
    c, s = torch.cos(ang), torch.sin(ang)
    return (sr * c + si * s).sum(0), (si * c - sr * s).sum(0)


def backproject_eager(spec_r, spec_i, tx, rx, cells, inv_bin: float, turns_per_m: float):
    """Return the sum over chirp-channels of the back-projected spectrum at each cell."""
    return _kernel(spec_r, spec_i, tx, rx, cells, inv_bin, turns_per_m)


def backproject(
    spec_r,
    spec_i,
    tx,
    rx,
    cells,
    inv_bin: float,
    turns_per_m: float,
    compile: bool = True,  # noqa: A002
):
    """As :func:`backproject_eager`, through ``torch.compile`` when ``compile``."""
    if not compile:
        return _kernel(spec_r, spec_i, tx, rx, cells, inv_bin, turns_per_m)
    fn = _COMPILED.get(spec_r.device.type)
    if fn is None:
        fn = _COMPILED[spec_r.device.type] = torch.compile(_kernel, dynamic=False, fullgraph=True)
    return fn(spec_r, spec_i, tx, rx, cells, inv_bin, turns_per_m)
