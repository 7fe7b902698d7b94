"""The paper's own RA mapping (``ra-paper``) against its reference's formulas and processing."""

from dataclasses import replace

import numpy as np
import pytest
from rpm_ros.baselines import ra_paper
from rpm_ros.baselines.range_azimuth import ANGLE_BINS, PolarImage, range_azimuth
from rpm_ros.config import MapperConfig
from rpm_ros.methods import ra_paper as ra_paper_method
from rpm_ros.methods.ra_paper import PaperRangeAzimuthMethod
from rpm_ros.radar.antenna import unique_azimuth_channels, virtual_azimuth_index
from rpm_ros.radar.profile import ChirpProfile
from rpm_ros.radar.setup import RadarSetup

# the reference's own tables (rpl-cmu/rpm params.py): TX ids by slot, RX order, positions
TX_ORDER = [11, 10, 9, 8, 7, 6, 5, 4, 3, 2, 1, 0]
RX_ORDER = [12, 13, 14, 15, 0, 1, 2, 3, 8, 9, 10, 11, 4, 5, 6, 7]
TX_AZI = np.array([11, 10, 9, 32, 28, 24, 20, 16, 12, 8, 4, 0])
TX_ELE = np.array([6, 4, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0])
RX_AZI = np.array([11, 12, 13, 14, 50, 51, 52, 53, 46, 47, 48, 49, 0, 1, 2, 3])


def _logit(p):
    return np.log(p / (1 - p + 1e-7))


def _reference_unique():
    """Return the reference's choice: np.unique over (permuted RX, slot), flattened RX-major."""
    azi = (RX_AZI[RX_ORDER][:, None] + TX_AZI[TX_ORDER][None, :]).reshape(-1)
    ele = np.broadcast_to(TX_ELE[TX_ORDER][None, :], (16, 12)).reshape(-1)
    element = np.flatnonzero(ele == 0)
    _, first = np.unique(azi[element], return_index=True)
    return element[first]  # flat indices into (permuted RX, slot)


def _reference_image(frame: np.ndarray) -> np.ndarray:
    """Return the reference's RA image of a frame (loops, slots, raw rx, samples), anew."""
    n = frame.shape[-1]
    half = 0.5 * (1 - np.cos(2 * np.pi * np.arange(1, (n + 1) // 2 + 1) / (n + 1)))
    window = np.concatenate([half, half[::-1]])  # window.py's sym_hanning for even n
    x = frame[:, :, RX_ORDER, :].transpose(0, 2, 1, 3)  # (loops, permuted rx, slot, samples)
    x = x - x.mean(axis=-1, keepdims=True)
    spec = np.fft.fft(x * window, n, axis=-1, norm='forward')
    flat = spec.reshape(spec.shape[0], 16 * 12, n)[:, _reference_unique()]  # (loops, 86, K)
    beams = np.fft.fft(flat * np.hanning(86)[None, :, None], 256, axis=1, norm='forward')
    return np.abs(np.fft.fftshift(beams, axes=1)).mean(axis=0).T  # (K, angle)


def test_the_reference_keeps_the_first_pair_in_permuted_rx_then_slot_order_at_58_positions():
    slots, rxs = ra_paper.reference_azimuth_channels()
    flat = _reference_unique()
    expected = {(TX_ORDER.index(TX_ORDER[f % 12]), RX_ORDER[f // 12]) for f in flat}
    assert set(zip(slots.tolist(), rxs.tolist())) == expected and len(slots) == 86
    az = virtual_azimuth_index()
    np.testing.assert_array_equal(az[slots, rxs], np.arange(86))  # contiguous, by position
    own_slots, own_rxs, _ = unique_azimuth_channels()
    assert int(np.sum((own_slots != slots) | (own_rxs != rxs))) == 58


def test_a_tone_reads_the_reference_scale_and_its_image_through_both_normalisations():
    rng = np.random.default_rng(3)
    profile = ChirpProfile(num_loops=2)
    n, k0, amp = profile.num_samples, 40, 300.0
    sin_t = 2 * 17 / ANGLE_BINS  # on an angle bin
    az = virtual_azimuth_index()
    phase = np.pi * az * sin_t + rng.uniform(-0.3, 0.3, az.shape)  # with a per-channel error
    tone = np.exp(2j * np.pi * k0 * np.arange(n) / n)
    frame = amp * np.exp(1j * phase)[None, :, :, None] * tone
    frame = np.broadcast_to(frame, (2, 12, 16, n)).astype(np.complex64)
    reference = _reference_image(frame)
    image = range_azimuth(frame, profile, channels=ra_paper.reference_azimuth_channels())
    ours = image.amplitude[:, np.argsort(image.sin_theta)] * ra_paper.reference_scale(n)
    assert ra_paper.reference_scale(256) == pytest.approx(128.5 / 256 * 42.5 / 256, rel=1e-12)
    assert ra_paper.reference_sigma(256) == pytest.approx(24.0, rel=2e-3)
    assert ours[k0].max() == pytest.approx(reference[k0].max(), rel=1e-4)
    # the angle profile at the tone's range: the same channels, the same window, the same FFT
    np.testing.assert_allclose(ours[k0], reference[k0], rtol=2e-3, atol=1e-3 * amp / 12)
    # with the project's channel rule the per-channel errors land elsewhere: another image
    own = range_azimuth(frame, profile).amplitude[:, np.argsort(image.sin_theta)]
    own = own[k0] * ra_paper.reference_scale(n)
    assert np.corrcoef(own, reference[k0])[0, 1] < np.corrcoef(ours[k0], reference[k0])[0, 1]


def test_the_reference_log_odds_are_the_rayleigh_cdf_clipped_and_dimmed_by_the_density():
    a_ref = np.array([[0.6, 0.1], [20.0, 0.1], [1.5, 0.1]])  # (rows, columns): a return at 1
    got = ra_paper.paper_log_odds(a_ref, 0.2, 0.7)
    alpha = 1 - np.exp(-np.clip(np.log10(a_ref[:, 0]), 0, None))  # 0, 1 - 1/e^log10(20), ...
    t = np.array([1.0, 1.0 - alpha[0] + 1e-7, (1 - alpha[0] + 1e-7) * (1 - alpha[1] + 1e-7)])
    p = np.clip(1 - np.exp(-a_ref[:, 0] ** 2 / (2 * 2.0**2)), 0.2, 0.7)
    np.testing.assert_allclose(got[:, 0], _logit(p) * t, rtol=1e-6)
    assert got[1, 0] == pytest.approx(_logit(0.7), rel=1e-6)  # the return: full weight
    assert 0 < t[2] < 0.3  # behind it: dimmed, not cut
    np.testing.assert_allclose(got[:, 1], 0.0, atol=1e-6)  # a column below 0.5: no evidence


def test_the_reference_keeps_rows_from_0_12_to_10_m_and_its_wedge_is_62_9_degrees():
    rb = ChirpProfile().range_resolution
    first, end = ra_paper.kept_rows(rb, 0.2, 10.0)
    assert (first, end) == (int(0.2 / rb) - 1, int(10.0 / rb) + 1)
    assert first * rb == pytest.approx(0.119, abs=1e-3) and (end - 1) * rb <= 10.0
    assert np.degrees(np.arcsin(ra_paper.WEDGE_SIN)) == pytest.approx(62.9, abs=0.05)
    assert (ra_paper.KEPT_ANGLE_MIN, ra_paper.KEPT_ANGLE_MAX) == (14, 242)


def _mapper(monkeypatch, a_ref: float):
    """Return a ra-paper mapper whose every frame images to ``a_ref`` (reference units)."""
    counts = a_ref / ra_paper.reference_scale(256)
    image = PolarImage(np.full((100, ANGLE_BINS), counts), 0.1, 2.0 * np.fft.fftfreq(ANGLE_BINS))
    monkeypatch.setattr(ra_paper_method, 'range_azimuth', lambda *a, **k: image)
    setup = RadarSetup('radar0', ChirpProfile(num_loops=1), np.eye(4))
    sigma = PaperRangeAzimuthMethod.own_sigma([setup])
    cfg = MapperConfig()
    cfg = replace(cfg, occupancy=replace(cfg.occupancy, sigma_a=sigma))
    return PaperRangeAzimuthMethod(cfg, [setup]), sigma


def _poses(x: float) -> np.ndarray:
    pose = np.eye(4)
    pose[0, 3] = x
    return np.broadcast_to(pose, (1, 12, 4, 4))


def test_frames_wait_for_0_1_m_of_motion_the_last_is_dropped_and_each_adds_once_in_the_wedge(
    monkeypatch,
):
    mapper, sigma = _mapper(monkeypatch, 0.8)  # weak echoes: free, no density, not empty
    occ = mapper.config.occupancy
    assert sigma == pytest.approx(24.0, rel=2e-3)
    res = mapper.config.sar.resolution

    def at(deg: float) -> float:
        x, y = 0.2 + 5.0 * np.cos(np.radians(deg)), 5.0 * np.sin(np.radians(deg))
        return float(mapper.layer.get(np.array([int(x // res)]), np.array([int(y // res)]))[0])

    frame = np.zeros((1, 12, 16, 256), np.complex64)
    for x in (0.0, 0.05):  # not yet moved more than 0.1 m: skipped
        mapper.integrate('radar0', frame, _poses(x))
    mapper.integrate('radar0', frame, _poses(0.2))  # held: it may be the last
    assert np.isnan(at(0.0))
    mapper.integrate('radar0', frame, _poses(0.2))
    once = {d: at(d) for d in (0.0, 55.0, 70.0)}
    mapper.integrate('radar0', frame, _poses(0.2))
    mapper.flush()
    twice = {d: at(d) for d in (0.0, 55.0, 70.0)}
    free = _logit(occ.p_miss)
    assert once[0.0] == pytest.approx(free, rel=1e-5)  # inside +-62.9 deg: one update each
    assert once[55.0] == pytest.approx(free, rel=1e-5)
    assert np.isnan(once[70.0]) and np.isnan(twice[70.0])  # outside: never touched
    assert twice[0.0] == pytest.approx(max(2 * free, occ.l_min), rel=1e-5)  # a sum
    assert mapper.run_stats() == {'skipped_before_moving': {'radar0': 2}, 'dropped_last': 1}
    assert mapper.stats.frames['radar0'] == 2
    assert (occ.range_max, occ.p_miss, occ.l_min) == (10.0, 0.2, -2.0)  # the reference's
