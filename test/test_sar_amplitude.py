"""
The normalised amplitude the Rayleigh model reads.

Noise on one scale at every count, echoes that grow with the aperture.
"""

import numpy as np
import pytest
from rpm_ros.sar.amplitude import normalised_amplitude
from rpm_ros.sar.sar_map import SarMap
from test_sar_backprojection import _cfg, _integrate


def test_both_normalisations_by_hand_and_the_count_gate():
    magnitude, count = np.array([100.0, 100.0, 5.0]), np.array([99.0, 399.0, 10.0])
    np.testing.assert_allclose(
        normalised_amplitude(magnitude, count, 10.0, 100.0, 'mean'), [1.0, 0.25, 0.0]
    )
    np.testing.assert_allclose(
        normalised_amplitude(magnitude, count, 10.0, 100.0, 'noise'),
        [100.0 / 100.0, 100.0 / 200.0, 0.0],
    )  # sqrt(100 * 100), sqrt(400 * 100)
    with pytest.raises(ValueError, match='one of'):
        normalised_amplitude(magnitude, count, 10.0, 100.0, 'median')
    with pytest.raises(ValueError, match='contributions > 0'):
        normalised_amplitude(magnitude, count, 10.0, 0.0, 'noise')


def test_noise_normalisation_keeps_receiver_noise_on_one_scale_as_the_target_gains():
    """
    Back-projected frames of a target in receiver noise, and of the noise alone.

    Read after 2 and after 16 frames.

    Noise adds incoherently (``|M|`` ~ sqrt(Mn)), the target coherently (``|M|`` ~ Mn). Theory, 16
    against 2 frames: ``noise`` keeps the noise cells' Rayleigh scale (ratio 1) and raises the
    target by sqrt(8) = 2.83; ``mean`` (the paper's) keeps the target (ratio 1) and lowers the
    noise by sqrt(8).
    """
    target = np.array([[0.45, 3.05, 0.0]])  # a cell centre: the cell samples the peak
    ix, iy = np.meshgrid(np.arange(-10, 0), np.arange(30, 40))
    cells = (ix.ravel(), iy.ravel())  # 100 cells in every frame's view
    read = {}
    for frames in (2, 16):
        sar, noise_only = (
            SarMap(_cfg(fov_deg=45.0, range_max=4.5)),
            SarMap(_cfg(fov_deg=45.0, range_max=4.5)),
        )
        _integrate(sar, target, np.array([5.0]), frames, noise=20.0, seed=frames)
        _integrate(noise_only, target, np.array([0.0]), frames, noise=20.0, seed=100 + frames)
        per_frame = sar.count.get(np.array([4]), np.array([30]))[0] / frames
        for how in ('noise', 'mean'):
            t = sar.normalised_amplitude(np.array([4]), np.array([30]), 0.0, per_frame, how)[0]
            a = noise_only.normalised_amplitude(*cells, 0.0, per_frame, how)
            read[frames, how] = (
                t,
                np.sqrt(np.mean(a * a) / 2.0),
            )  # target, Rayleigh scale of the noise
    ratio = {
        how: (read[16, how][0] / read[2, how][0], read[16, how][1] / read[2, how][1])
        for how in ('noise', 'mean')
    }
    assert 2.3 < ratio['noise'][0] < 3.4 and 0.85 < ratio['noise'][1] < 1.18, ratio
    assert 0.8 < ratio['mean'][0] < 1.25 and 0.28 < ratio['mean'][1] < 0.42, ratio
    contrast = {k: read[k][0] / read[k][1] for k in read}
    assert contrast[16, 'noise'] == pytest.approx(
        contrast[16, 'mean'], rel=0.02
    )  # the same image, rescaled
