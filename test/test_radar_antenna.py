import numpy as np
import pytest
from rpm_ros.errors import ConfigError
from rpm_ros.radar import antenna


# TI's layout as the reference code uses it, [mm]
TX_Y_PER_SLOT = [31.25, 23.44, 15.63, 7.81, 0, -7.81, -15.63, -23.44, -31.25, 13.67, 11.72, 9.77]
TX_Z_PER_SLOT = [0] * 9 + [-1.95, -7.81, -11.72]
RX_Y_PER_PERMUTED = [
    60.55,
    58.59,
    56.64,
    54.69,
    39.06,
    37.11,
    35.16,
    33.20,
    -29.30,
    -31.25,
    -33.20,
    -35.16,
    -37.11,
    -39.06,
    -41.02,
    -42.97,
]


def test_tx_positions_match_the_reference_offsets():
    tx = antenna.tx_positions() * 1e3
    np.testing.assert_allclose(tx[:, 1], TX_Y_PER_SLOT, atol=0.006)
    np.testing.assert_allclose(tx[:, 2], TX_Z_PER_SLOT, atol=0.006)
    assert np.all(tx[:, 0] == 0)


def test_rx_positions_after_permutation_match_the_reference_offsets():
    rx = antenna.rx_positions()[list(antenna.RX_PERMUTATION)] * 1e3
    np.testing.assert_allclose(rx[:, 1], RX_Y_PER_PERMUTED, atol=0.006)
    np.testing.assert_allclose(rx[:, 2], -66.41, atol=0.006)


def test_permutation_sorts_rx_azimuth_into_four_blocks():
    az = np.array(antenna.RX_AZIMUTH_BY_RAW)[list(antenna.RX_PERMUTATION)]
    assert az.tolist() == [0, 1, 2, 3, 11, 12, 13, 14, 46, 47, 48, 49, 50, 51, 52, 53]


def test_firing_order_slot_azimuths():
    az = [antenna.TX_AZIMUTH_BY_ID[antenna.tx_id_of_slot(s)] for s in range(12)]
    assert az == [0, 4, 8, 12, 16, 20, 24, 28, 32, 9, 10, 11]


def test_virtual_array_has_86_contiguous_elevation_zero_positions():
    slots, rx, az = antenna.unique_azimuth_channels()
    assert az.tolist() == list(range(86))
    assert np.all(antenna.virtual_elevation_index()[slots, rx] == 0)
    pos = antenna.virtual_positions()[slots, rx]
    steps = np.diff(pos[:, 1])
    np.testing.assert_allclose(steps, -antenna.HALF_WAVELENGTH)  # one grid index per element


def _array_factor_db(
    weights: np.ndarray, az_index: np.ndarray, sin_theta: np.ndarray
) -> np.ndarray:
    """
    Far-field azimuth response of weighted channels at half-wavelength indices.

    dB of the broadside peak.
    """
    af = np.abs(np.exp(1j * np.pi * np.outer(sin_theta, az_index.ravel())) @ weights.ravel())
    return 20 * np.log10(af / abs(weights.sum()) + 1e-12)


def test_aperture_taper_sums_to_a_hann_window_per_position_and_brings_sidelobes_below_30_db():
    az = antenna.virtual_azimuth_index()  # 192 channels on 86 positions, up to 5 per position
    w = antenna.aperture_taper(az)
    assert w.shape == az.shape and abs(w.mean() - 1.0) < 1e-12 and w.min() > 0
    per_position = np.bincount(az.ravel(), w.ravel())
    k = np.arange(86)
    hann = 0.5 - 0.5 * np.cos(
        2 * np.pi * (k + 1) / 87
    )  # by hand: the window one index beyond either end
    np.testing.assert_allclose(per_position / per_position.max(), hann / hann.max(), rtol=1e-12)
    sin_t = np.sin(
        np.radians(np.linspace(10, 90, 801))
    )  # beyond both main lobes (nulls near 1.4 and 2.7 deg)
    assert (
        _array_factor_db(np.ones(az.shape), az, sin_t).max() > -20.0
    )  # plain sum: the repeats' lumps
    assert _array_factor_db(w, az, sin_t).max() < -30.0  # tapered: Hann's -31.5 dB sidelobe


def test_aperture_taper_of_a_subset_spans_the_subset():
    az = antenna.virtual_azimuth_index()[:3, :4]  # chip 0's TX and RX
    w = antenna.aperture_taper(az)
    assert abs(w.mean() - 1.0) < 1e-12
    per_position = np.bincount(az.ravel() - az.min(), w.ravel())
    positions = np.unique(az)
    hann = 0.5 - 0.5 * np.cos(
        2 * np.pi * (positions - positions[0] + 1) / (positions[-1] - positions[0] + 2)
    )
    np.testing.assert_allclose(
        per_position[positions - az.min()] / per_position.max(), hann / hann.max(), rtol=1e-12
    )


def test_device_subsets_select_their_own_tx_and_rx():
    one = antenna.AntennaLayout.devices(1)
    assert one.selected_rx().tolist() == [0, 1, 2, 3]
    assert sorted(antenna.tx_id_of_slot(s) for s in one.selected_tx_slots()) == [0, 1, 2]
    assert len(antenna.AntennaLayout.devices(4).selected_tx_slots()) == 12
    assert antenna.AntennaLayout.devices(2).recorded_rx().tolist() == list(range(8))


def test_bad_subsets_are_rejected_by_name():
    with pytest.raises(ConfigError, match='antenna.rx'):
        antenna.AntennaLayout(chips=(0,), rx=(5,))
    with pytest.raises(ConfigError, match='antenna.chips'):
        antenna.AntennaLayout(chips=(0, 4))
    with pytest.raises(ConfigError, match='1..4'):
        antenna.AntennaLayout.devices(5)


def test_channels_by_position_keeps_the_first_or_the_last_pair_visited_at_a_shared_position():
    az, el = antenna.virtual_azimuth_index(), antenna.virtual_elevation_index()
    order = [(s, r) for s in range(12) for r in range(16)]
    first = antenna.channels_by_position(order, keep='first')
    last = antenna.channels_by_position(order, keep='last')
    for slots, rxs, a, e in (first, last):  # each pair sits at the position it stands for
        assert np.array_equal(az[slots, rxs], a) and np.array_equal(el[slots, rxs], e)
    assert np.array_equal(first[2], last[2]) and np.array_equal(first[3], last[3])
    positions = {}
    for s, r in order:  # by hand: the pairs at each position, in visiting order
        positions.setdefault((az[s, r], el[s, r]), []).append((s, r))
    for k, key in enumerate(zip(first[2], first[3])):
        assert (first[0][k], first[1][k]) == positions[key][0]
        assert (last[0][k], last[1][k]) == positions[key][-1]
    assert any(len(v) > 1 for v in positions.values())  # the two rules differ somewhere
    zero = antenna.channels_by_position(order, keep='first', elevation_zero=True)
    assert len(zero[0]) == 86 and not zero[3].any()
    with pytest.raises(ValueError, match="keep must be 'first' or 'last', found 'any'"):
        antenna.channels_by_position(order, keep='any')
