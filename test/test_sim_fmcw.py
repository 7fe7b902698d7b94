"""
The synthesised ADC samples obey the signal model of docs/method.md.

(checked against direct numpy evaluation).
"""

from pathlib import Path

import numpy as np
import pytest
from rpm_ros import native
from rpm_ros.radar.antenna import rx_positions, tx_positions
from rpm_ros.radar.profile import ChirpProfile, SPEED_OF_LIGHT
from rpm_ros.radar.range_fft import bin_ranges, range_spectrum
from rpm_ros.sim.fmcw import synthesize


SCENES = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes'


def _static_antennas(profile):
    tx = np.broadcast_to(tx_positions()[None], (profile.num_loops, 12, 3))
    rx = np.broadcast_to(rx_positions()[None, None], (profile.num_loops, 12, 16, 3))
    return tx, rx


@pytest.mark.parametrize('samples', [256, 61])
def test_the_c_synthesis_matches_the_signal_model_sample_by_sample(c_kernel_target, samples):
    if not native.available():
        pytest.skip(f'the C kernels do not build here: {native.build_error()}')
    _matches_the_signal_model('native', samples)


@pytest.mark.parametrize('samples', [256, 61])
def test_the_torch_synthesis_matches_the_signal_model_sample_by_sample(samples):
    _matches_the_signal_model('torch', samples)


def _matches_the_signal_model(backend, samples):
    p = ChirpProfile(num_loops=2, num_samples=samples)
    rng = np.random.default_rng(3)
    q = np.c_[rng.uniform(1, 8, (20, 2)), np.zeros(20)]
    b = q + rng.normal(size=q.shape) * 0.3  # a bistatic leg, as a multipath bounce has
    amp = rng.normal(size=20) + 1j * rng.normal(size=20)
    tx = rng.normal(size=(2, 12, 3)) * 0.05
    rx = rng.normal(size=(2, 12, 16, 3)) * 0.05
    delay = rng.normal(size=(12, 16)) * 2e-11  # [s]
    out = synthesize(p, tx, rx, q, b, amp, channel_delay=delay, backend=backend)
    m = np.arange(p.num_samples)
    L = (
        np.linalg.norm(tx[:, :, None, None] - q, axis=-1)
        + np.linalg.norm(rx[:, :, :, None] - b, axis=-1)
        + delay[None, :, :, None] * SPEED_OF_LIGHT
    )
    f = p.first_sample_freq + p.slope * m / p.sample_rate
    ref = np.einsum('p,lsrpm->lsrm', amp, np.exp(2j * np.pi * f * L[..., None] / SPEED_OF_LIGHT))
    assert out.shape == ref.shape and out.dtype == np.complex64
    assert np.abs(out - ref).max() < 1e-4 * np.abs(ref).max()


def test_an_unknown_synthesis_backend_is_named():
    p = ChirpProfile(num_loops=1)
    with pytest.raises(ValueError, match="backend must be one of .* found 'cuda'"):
        synthesize(p, np.zeros((1, 12, 3)), np.zeros((1, 12, 16, 3)), np.ones((1, 3)),
                   np.ones((1, 3)), np.ones(1), backend='cuda')


def test_point_scatterer_peaks_at_its_range_with_the_geometric_phase_in_every_channel():
    p = ChirpProfile(num_loops=1)
    q = np.array([[4.0, 1.5, 0.0]])
    tx, rx = _static_antennas(p)
    frame = synthesize(p, tx, rx, q, q, np.array([100.0]))
    spec = range_spectrum(frame, upsample=4)[0]  # (12, 16, K)
    d = 0.5 * (
        np.linalg.norm(tx_positions() - q, axis=1)[:, None]
        + np.linalg.norm(rx_positions() - q, axis=1)[None]
    )
    peak = np.abs(spec).argmax(axis=-1)
    ranges = bin_ranges(p, 4)[peak]
    assert np.all(np.abs(ranges - d) <= p.range_bin_spacing(4))
    k = int(np.round(np.median(d) / p.range_bin_spacing(4)))
    measured = np.angle(spec[..., k] * np.conj(spec[0, 0, k]))
    expected = 4 * np.pi * p.centre_sample_freq * (d - d[0, 0]) / SPEED_OF_LIGHT
    err = np.angle(np.exp(1j * (measured - expected)))
    assert np.abs(err).max() < 0.05  # [rad]; the range gradient across the array is < 2 mm


def test_a_run_synthesised_in_c_equals_the_torch_one_to_the_adc_count(tmp_path):
    from rpm_ros.radar.capture import Capture
    from rpm_ros.sim.run import simulate
    from rpm_ros.sim.scene import load_scene

    if not native.available():
        pytest.skip(f'the C kernels do not build here: {native.build_error()}')
    scene = load_scene(SCENES / 'office.yaml')  # rooms behind walls, ceiling, ghosts
    frames = {}
    for backend in ('native', 'torch'):
        out = simulate(scene, tmp_path / backend, duration=0.25, loops=1, radars=['radar0'],
                       write_bag=False, synthesis=backend)
        capture = Capture(out / 'radar0')
        frames[backend] = np.stack([capture.frame(i) for i in range(len(capture))])
    c, t = frames['native'], frames['torch']
    assert c.shape == t.shape and len(c) >= 1
    signal = np.sqrt(np.mean(np.abs(t.astype(complex)) ** 2))
    assert signal > 10.0  # counts: the frames hold the scene, not just quiet noise
    diff = np.abs(c.astype(complex) - t.astype(complex))
    assert diff.max() <= 1.5  # one int16 step in I or Q, where rounding falls either way
    assert np.mean(diff > 0) < 0.05
