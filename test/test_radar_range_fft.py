from conftest import tone
import numpy as np
import pytest
from rpm_ros.radar.capture import Capture
from rpm_ros.radar.capture_writer import CaptureWriter
from rpm_ros.radar.range_fft import bin_ranges, range_spectrum, range_to_bin


@pytest.mark.parametrize('upsample', [1, 2, 4])
def test_tone_lands_at_its_range_in_every_channel(tmp_path, small_profile, upsample):
    """
    A tone at the beat frequency of 4.2 m, written to a capture and read back.

    Peaks at 4.2 m.
    """
    distance = 4.2
    frame = np.broadcast_to(tone(small_profile, distance, 3000.0), (2, 12, 16, 256))
    with CaptureWriter(tmp_path, small_profile) as w:
        w.write(frame)
    spec = range_spectrum(Capture(tmp_path).frame(0), upsample=upsample)
    peaks = np.abs(spec).argmax(axis=-1)
    expected = bin_ranges(small_profile, upsample)[peaks]
    assert np.all(
        np.abs(expected - distance) <= small_profile.range_bin_spacing(upsample) / 2 + 1e-9
    )


def test_centred_spectrum_keeps_mid_bin_targets_under_linear_interpolation(small_profile):
    """
    docs/method.md.

    Centring the time axis cuts the mean coherent loss of linear interpolation.
    """
    losses = {True: [], False: []}
    for distance in np.linspace(3.0, 3.0 + small_profile.range_resolution, 21):
        x = tone(small_profile, distance)
        k = float(range_to_bin(small_profile, distance))
        for centred in (True, False):
            s = range_spectrum(x, centred=centred)
            lo = int(np.floor(k))
            interp = s[lo] * (1 - (k - lo)) + s[lo + 1] * (k - lo)
            peak = np.abs(range_spectrum(x, upsample=16, centred=centred)).max()
            losses[centred].append(20 * np.log10(np.abs(interp) / peak))
    assert np.mean(losses[True]) > -1.5  # docs/method.md: about -0.9 dB
    assert np.mean(losses[False]) < -5.0  # docs/method.md: about -7.3 dB (the reference's defect)


def test_centred_phase_is_the_phase_at_mid_window(small_profile):
    """After centring, the peak phase equals 4 pi f_mid d / c (what back-projection removes)."""
    from rpm_ros.radar.profile import SPEED_OF_LIGHT

    d = range_to_bin(small_profile, 1.0) * small_profile.range_resolution  # exactly on a bin
    d = float(np.round(d)) * small_profile.range_resolution
    s = range_spectrum(tone(small_profile, d), centred=True)
    k = int(round(float(range_to_bin(small_profile, d))))
    expected = 4 * np.pi * small_profile.centre_sample_freq * d / SPEED_OF_LIGHT
    assert np.angle(s[k] * np.exp(-1j * expected)) == pytest.approx(0.0, abs=1e-3)


@pytest.mark.parametrize('upsample,centred', [(1, True), (2, True), (4, False)])
def test_c_preparation_gives_the_numpy_spectrum(upsample, centred):
    """
    The fused C mean/window/padding/centring against the plain numpy arithmetic.

    On noise plus an offset.
    """
    from rpm_ros.radar.range_fft import range_spectrum_numpy
    from rpm_ros import native

    if not native.available():
        pytest.fail(f'the C kernels did not build: {native.build_error()}')
    rng = np.random.default_rng(4)
    x = (rng.normal(size=(3, 5, 7, 96)) + 1j * rng.normal(size=(3, 5, 7, 96)) + (40 - 25j)).astype(
        np.complex64
    )
    fast = range_spectrum(x, upsample=upsample, centred=centred)
    plain = range_spectrum_numpy(x, upsample=upsample, centred=centred)
    assert fast.shape == plain.shape == (3, 5, 7, 96 * upsample) and fast.dtype == np.complex64
    np.testing.assert_allclose(fast, plain, rtol=0, atol=1e-5 * np.abs(plain).max())
    reused = np.full(fast.shape, np.nan, np.complex64)
    assert range_spectrum(x, upsample=upsample, centred=centred, out=reused) is reused
    np.testing.assert_array_equal(reused, fast)


def test_a_row_gain_scales_each_slot_and_rx_in_every_loop_in_c_and_numpy():
    """
    The aperture taper rides in the range preparation.

    spectrum(x, gain) = gain[slot, rx] * spectrum(x).
    """
    from rpm_ros.radar.range_fft import range_spectrum_numpy

    rng = np.random.default_rng(5)
    x = (rng.normal(size=(3, 5, 7, 96)) + 1j * rng.normal(size=(3, 5, 7, 96)) + (40 - 25j)).astype(
        np.complex64
    )
    gain = rng.uniform(0.1, 2.0, (5, 7)).astype(np.float32)
    expected = range_spectrum(x, upsample=2) * gain[None, :, :, None]
    for got in (
        range_spectrum(x, upsample=2, row_gain=gain),
        range_spectrum_numpy(x, upsample=2, row_gain=gain),
    ):
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-5 * np.abs(expected).max())
    with pytest.raises(ValueError, match='4 row gains do not divide 105 rows'):
        range_spectrum(x, row_gain=np.ones(4, np.float32))


def test_the_one_pass_c_range_fft_gives_the_float64_spectrum_for_every_build(c_kernel_target):
    """
    Rows of 8 to 1024 samples, a power of two, through rpm_range_fft, against float64 numpy.

    105 chirps (not a multiple of the eight or sixteen a block holds), a row gain, centred or
    not. The AVX2 and AVX-512 builds take the one pass; the others say they cannot, and the
    three steps run apart.
    """
    from rpm_ros.radar.range_fft import centring_ramp, scaled_window
    from rpm_ros.radar import range_fft as range_kernels

    rng = np.random.default_rng(6)
    gain = rng.uniform(0.1, 2.0, (5, 7)).astype(np.float32)
    for n, upsample, centred in ((256, 1, True), (256, 2, True), (64, 4, False), (8, 1, True)):
        x = rng.normal(size=(3, 5, 7, n)) + 1j * rng.normal(size=(3, 5, 7, n)) + (40 - 25j)
        x = x.astype(np.complex64)
        y = x.astype(np.complex128)
        y = (y - y.mean(axis=-1, keepdims=True)) * np.hanning(n) / np.hanning(n).sum()
        exact = np.fft.fft(y * gain[..., None], n * upsample, axis=-1)
        k = np.arange(n * upsample)
        if centred:
            exact *= np.exp(2j * np.pi * k * (n - 1) / (2.0 * n * upsample))
        fast = range_spectrum(x, upsample, centred, row_gain=gain)
        # float32 rounding of samples 40 counts off zero: 1e-5 of the peak
        np.testing.assert_allclose(fast, exact, rtol=0, atol=1e-5 * np.abs(exact).max())
        out = np.empty_like(fast)
        ramp = centring_ramp(n, upsample)
        one_pass = range_kernels.range_fft(
            x, scaled_window(n), ramp, out, threads=3, row_gain=gain
        )
        assert one_pass == (c_kernel_target in ('native', 'avx2')), c_kernel_target


def test_range_fft_reads_int16_iq_as_recorded_to_the_same_spectrum(c_kernel_target):
    """
    A recorded frame's int16 I/Q pairs (..., samples, 2) give the spectrum of its complex form.

    Bit for bit: the one C pass converts each row as it reads it; the builds without it convert
    the frame first. Rows of 256 and 96 samples (the second not a power of two: the steps apart).
    """
    from rpm_ros.radar.capture import complex_from_iq

    rng = np.random.default_rng(7)
    gain = rng.uniform(0.1, 2.0, (5, 7)).astype(np.float32)
    for n in (256, 96):
        iq = rng.integers(-2048, 2048, (3, 5, 7, n, 2)).astype(np.int16)
        from_iq = range_spectrum(iq, 2, row_gain=gain)
        assert from_iq.shape == (3, 5, 7, 2 * n) and from_iq.dtype == np.complex64
        assert np.array_equal(from_iq, range_spectrum(complex_from_iq(iq), 2, row_gain=gain))
        assert np.abs(from_iq).max() > 1.0  # a spectrum, not zeros


def test_a_spectrum_cut_to_its_first_bins_is_those_bins_of_the_whole_spectrum(c_kernel_target):
    """
    ``range_spectrum(..., bins=k)`` is the whole spectrum's first k bins, bit for bit.

    On every build: the one C pass writes only those bins (rows of 256), the steps apart (rows of
    96, not a power of two) cut the whole spectrum; complex and int16 input, padded and not.
    """
    rng = np.random.default_rng(11)
    gain = rng.uniform(0.1, 2.0, (5, 7)).astype(np.float32)
    for n, upsample, bins in ((256, 1, 176), (256, 2, 340), (96, 2, 100), (256, 1, 256)):
        iq = rng.integers(-2048, 2048, (3, 5, 7, n, 2)).astype(np.int16)
        for chirps in (iq, iq[..., 0] + 1j * iq[..., 1].astype(np.complex64)):
            whole = range_spectrum(chirps, upsample, row_gain=gain)
            cut = range_spectrum(chirps, upsample, row_gain=gain, bins=bins)
            assert cut.shape == (3, 5, 7, bins)
            assert np.array_equal(cut, whole[..., :bins])
    with pytest.raises(ValueError, match='513 bins kept of 512'):
        range_spectrum(iq, 2, bins=513)


def test_a_frame_read_where_the_chips_recorded_it_gives_the_spectrum_of_its_copy(
    tmp_path, small_profile, c_kernel_target
):
    """
    ``Capture.frame_chips`` (no copy) gives ``frame_iq``'s spectrum bit for bit, on every build.

    A capture of seeded noise written by the writer (each chip's four RX interleaved per sample);
    with AVX-512 the range FFT reads the four chips in place, the other builds copy the frame out.
    Padded and not, cut to the bins read or not, with a row gain; and a capture of two chips (in
    place with AVX2's blocks of eight rows, a copy with AVX-512's sixteen) as well.
    """
    from rpm_ros.radar import range_fft as range_kernels
    from rpm_ros.radar.range_fft import centring_ramp, scaled_window

    rng = np.random.default_rng(12)
    gain = rng.uniform(0.1, 2.0, (12, 16)).astype(np.float32)
    frame = rng.normal(0, 500, (2, 12, 16, 256)) + 1j * rng.normal(0, 500, (2, 12, 16, 256))
    with CaptureWriter(tmp_path / 'four', small_profile) as w:
        w.write(frame.astype(np.complex64))
    capture = Capture(tmp_path / 'four')
    chips, iq = capture.frame_chips(0), capture.frame_iq(0)
    assert chips.shape == iq.shape == (2, 12, 16, 256, 2)
    assert np.array_equal(np.asarray(chips), iq)
    for upsample, bins in ((1, 176), (2, 348), (2, None)):
        from_iq = range_spectrum(iq, upsample, row_gain=gain, bins=bins)
        assert np.array_equal(range_spectrum(chips, upsample, row_gain=gain, bins=bins), from_iq)
        assert np.abs(from_iq).max() > 10.0  # a spectrum, not zeros
    out = np.empty((2, 12, 16, 256), np.complex64)
    in_place = range_kernels.range_fft_chips(
        chips, scaled_window(256), centring_ramp(256), out, row_gain=gain
    )
    assert in_place == (c_kernel_target in ('native', 'avx2')), c_kernel_target
    with CaptureWriter(tmp_path / 'two', small_profile, n_chips=2) as w:
        w.write(frame[:, :, :8].astype(np.complex64))
    two = Capture(tmp_path / 'two', allow_missing_chips=True)
    assert np.array_equal(
        range_spectrum(two.frame_chips(0), 2), range_spectrum(two.frame_iq(0), 2)
    )
    assert np.array_equal(two.frame_iq(0), iq[:, :, :8])  # chips 0 and 1: RX 0 to 7
