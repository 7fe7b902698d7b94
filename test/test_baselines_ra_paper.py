"""The paper's own RA mapping (``ra-paper``) against its formulas worked by hand."""

import numpy as np
import pytest
from rpm_ros.baselines import ra_paper
from rpm_ros.baselines.range_azimuth import ANGLE_BINS, PolarImage
from rpm_ros.config import MapperConfig
from rpm_ros.methods import ra_paper as ra_paper_method
from rpm_ros.methods.ra_paper import PaperRangeAzimuthMethod
from rpm_ros.radar.profile import ChirpProfile
from rpm_ros.radar.setup import RadarSetup


def _logit(p):
    return np.log(p / (1 - p + 1e-7))


def test_the_reference_log_odds_are_the_rayleigh_cdf_clipped_and_dimmed_by_the_density():
    sigma = 4.0
    amplitude = np.array([[2.0, 0.1], [40.0, 0.1], [3.0, 0.1]])   # (range, angle): a return at 1
    got = ra_paper.paper_log_odds(amplitude, sigma, 0.2, 0.7)
    a_ref = 2.0 * amplitude[:, 0] / sigma                         # the reference's units
    alpha = 1 - np.exp(-np.clip(np.log10(a_ref), 0, None))        # 0, 1 - 1/e^log10(20), 0
    t = np.array([1.0, 1.0 - alpha[0] + 1e-7, (1 - alpha[0] + 1e-7) * (1 - alpha[1] + 1e-7)])
    p = np.clip(1 - np.exp(-amplitude[:, 0] ** 2 / (2 * sigma**2)), 0.2, 0.7)
    np.testing.assert_allclose(got[:, 0], _logit(p) * t, rtol=1e-6)
    assert got[1, 0] == pytest.approx(_logit(0.7), rel=1e-6)      # the return: full weight
    assert 0 < t[2] < 0.3                                         # behind it: dimmed, not cut
    np.testing.assert_allclose(got[:, 1], 0.0, atol=1e-6)       # a column of noise: no evidence


def _mapper(monkeypatch, amplitude: np.ndarray):
    """Return a ra-paper mapper whose every frame images to ``amplitude`` (range, angle bins)."""
    image = PolarImage(amplitude, 0.1, 2.0 * np.fft.fftfreq(ANGLE_BINS, 1.0) * 1.0)
    monkeypatch.setattr(ra_paper_method, 'range_azimuth', lambda *a, **k: image)
    cfg = MapperConfig()
    setup = RadarSetup('radar0', ChirpProfile(num_loops=1), np.eye(4))
    return PaperRangeAzimuthMethod(cfg, [setup]), cfg


def test_each_frame_adds_its_log_odds_with_weight_one_inside_the_63_degree_wedge(monkeypatch):
    sigma = MapperConfig().occupancy.sigma_a
    # weak echoes everywhere: free evidence logit(p_miss), and no density (A_ref = 1: T stays 1)
    mapper, cfg = _mapper(monkeypatch, np.full((100, ANGLE_BINS), sigma / 2))
    poses = np.broadcast_to(np.eye(4), (1, 12, 4, 4))
    res = cfg.sar.resolution

    def at(deg: float) -> float:
        x, y = 5.0 * np.cos(np.radians(deg)), 5.0 * np.sin(np.radians(deg))
        return float(mapper.layer.get(np.array([int(x // res)]), np.array([int(y // res)]))[0])

    frame = np.zeros((1, 12, 16, 256), np.complex64)
    mapper.integrate('radar0', frame, poses)
    once = {d: at(d) for d in (0.0, 55.0, 70.0)}
    mapper.integrate('radar0', frame, poses)
    twice = {d: at(d) for d in (0.0, 55.0, 70.0)}
    free = _logit(cfg.occupancy.p_miss)
    assert once[0.0] == pytest.approx(free, rel=1e-5)        # inside +-63 deg: one update each
    assert once[55.0] == pytest.approx(free, rel=1e-5)
    assert np.isnan(once[70.0]) and np.isnan(twice[70.0])    # outside: never touched
    assert twice[0.0] == pytest.approx(max(2 * free, cfg.occupancy.l_min), rel=1e-5)  # a sum
