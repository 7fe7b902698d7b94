import json

import numpy as np
import pytest
from rpm_ros.cli import main as cli_main
from rpm_ros.errors import CaptureError
from rpm_ros.radar.capture import Capture
from rpm_ros.radar.capture_writer import CaptureWriter
from rpm_ros.radar.idx_file import read_idx, write_idx


def _frames(profile, n_chips, n, seed=0):
    rng = np.random.default_rng(seed)
    shape = (profile.num_loops, profile.n_tx_slots, 4 * n_chips, profile.num_samples, 2)
    return [rng.integers(-32768, 32767, shape, endpoint=True).astype(np.int16) for _ in range(n)]


def _write(
    folder,
    profile,
    frames,
    n_chips=4,
    frames_per_file=None,
    start_time=1700000000.0,
    t0=123_456_789,
):
    with CaptureWriter(
        folder,
        profile,
        n_chips=n_chips,
        frames_per_file=frames_per_file,
        start_time=start_time,
        board_t0_us=t0,
    ) as w:
        for f in frames:
            w.write(f)


@pytest.mark.parametrize('n_chips', [1, 2, 3, 4])
def test_written_capture_reads_back_int16_exact_across_split_files(
    tmp_path, small_profile, n_chips
):
    frames = _frames(small_profile, n_chips, 5, seed=n_chips)
    _write(tmp_path, small_profile, frames, n_chips=n_chips, frames_per_file=2)
    cap = Capture(tmp_path)
    assert cap.chips == tuple(range(n_chips))
    assert len(cap) == 5
    assert len(list(tmp_path.glob('master_*_data.bin'))) == 3
    for i, f in enumerate(frames):
        np.testing.assert_array_equal(cap.frame_iq(i), f)
    np.testing.assert_allclose(cap.timestamps, 1700000000.0 + 0.1 * np.arange(5), atol=1e-6)
    assert cap.problems == []


def test_complex_frame_is_i_plus_j_q(tmp_path, small_profile):
    frames = _frames(small_profile, 1, 1)
    _write(tmp_path, small_profile, frames, n_chips=1)
    z = Capture(tmp_path).frame(0)
    assert z.dtype == np.complex64 and z.shape == (2, 12, 4, 256)
    np.testing.assert_array_equal(z.real, frames[0][..., 0])
    np.testing.assert_array_equal(z.imag, frames[0][..., 1])


def test_file_layout_is_samples_tx_loops_rx_iq_with_iq_fastest(tmp_path, small_profile):
    frame = np.zeros((2, 12, 4, 256, 2), np.int16)
    frame[1, 3, 2, 5, 1] = 77  # loop 1, slot 3, rx 2, sample 5, Q
    _write(tmp_path, small_profile, [frame], n_chips=1)
    words = np.fromfile(tmp_path / 'master_0000_data.bin', '<i2')
    expected = (((1 * 12 + 3) * 256 + 5) * 4 + 2) * 2 + 1
    assert np.flatnonzero(words).tolist() == [expected]


def test_nanosecond_timestamps_are_detected_from_the_frame_period(tmp_path, small_profile):
    frames = _frames(small_profile, 1, 3)
    with CaptureWriter(tmp_path, small_profile, n_chips=1, start_time=10.0) as w:
        for i, f in enumerate(frames):
            w.write(
                f, board_time_us=5_000_000_000 + i * 100_000_000
            )  # ns ticks stored in the field
    cap = Capture(tmp_path)
    np.testing.assert_allclose(cap.timestamps, [10.0, 10.1, 10.2])
    assert cap.summary()['timestamp_unit'] == 'ns'


def test_start_time_argument_overrides_file(tmp_path, small_profile):
    _write(tmp_path, small_profile, _frames(small_profile, 1, 2), n_chips=1)
    assert Capture(tmp_path, start_time=5.0).timestamps[0] == 5.0


def test_missing_start_time_is_reported_not_hidden(tmp_path, small_profile):
    _write(tmp_path, small_profile, _frames(small_profile, 1, 2), n_chips=1, start_time=None)
    cap = Capture(tmp_path)
    assert cap.timestamps[0] == 0.0
    assert any('start_time.txt' in p for p in cap.problems)


def test_missing_chip_files_are_named(tmp_path, small_profile):
    _write(tmp_path, small_profile, _frames(small_profile, 3, 2), n_chips=3)
    for p in tmp_path.glob('slave1_*'):
        p.unlink()
    with pytest.raises(CaptureError, match='missing chip files for slave1'):
        Capture(tmp_path)


def test_missing_idx_file_is_named(tmp_path, small_profile):
    _write(tmp_path, small_profile, _frames(small_profile, 2, 2), n_chips=2)
    (tmp_path / 'slave1_0000_idx.bin').unlink()
    with pytest.raises(CaptureError, match='slave1_0000_idx.bin is missing'):
        Capture(tmp_path)


def test_empty_folder_says_what_files_are_expected(tmp_path):
    with pytest.raises(CaptureError, match='master_0000_data.bin'):
        Capture(tmp_path)


def test_chips_with_different_frame_counts_are_rejected(tmp_path, small_profile):
    frames = _frames(small_profile, 2, 3)
    _write(tmp_path, small_profile, frames, n_chips=2)
    fb = small_profile.frame_bytes_per_chip
    data = tmp_path / 'slave1_0000_data.bin'
    data.write_bytes(data.read_bytes()[: 2 * fb])
    idx = read_idx(tmp_path / 'slave1_0000_idx.bin')
    write_idx(idx.path, fb, idx.timestamps[:2], data_size=2 * fb)
    with pytest.raises(
        CaptureError, match='master_0000_data.bin has 3, slave1_0000_data.bin has 2'
    ):
        Capture(tmp_path)


def test_truncated_last_frame_is_dropped_with_a_warning(tmp_path, small_profile):
    frames = _frames(small_profile, 2, 4)
    _write(tmp_path, small_profile, frames, n_chips=2)
    for chip in ('master', 'slave1'):
        data = tmp_path / f'{chip}_0000_data.bin'
        data.write_bytes(data.read_bytes()[:-1000])
    with pytest.warns(UserWarning, match='last frame truncated'):
        cap = Capture(tmp_path)
    assert len(cap) == 3
    for i in range(3):
        np.testing.assert_array_equal(cap.frame_iq(i), frames[i])
    assert any('truncated' in p for p in cap.problems)


def test_idx_that_disagrees_with_its_data_file_is_rejected(tmp_path, small_profile):
    _write(tmp_path, small_profile, _frames(small_profile, 1, 4), n_chips=1)
    idx = read_idx(tmp_path / 'master_0000_idx.bin')
    fb = small_profile.frame_bytes_per_chip
    write_idx(idx.path, fb, idx.timestamps[:2], data_size=2 * fb)  # index lists 2, data holds 4
    with pytest.raises(
        CaptureError, match=r'master_0000_idx.bin: lists 2 frames.*holds 4.000 frames'
    ):
        Capture(tmp_path)


def test_idx_header_with_wrong_frame_count_is_rejected(tmp_path, small_profile):
    _write(tmp_path, small_profile, _frames(small_profile, 1, 2), n_chips=1)
    path = tmp_path / 'master_0000_idx.bin'
    raw = bytearray(path.read_bytes())
    raw[12:16] = (7).to_bytes(4, 'little')
    path.write_bytes(bytes(raw))
    with pytest.raises(CaptureError, match='header says 7 frames, the file holds 2 records'):
        Capture(tmp_path)


def test_frame_size_that_does_not_match_the_profile_is_rejected(tmp_path, small_profile):
    _write(tmp_path, small_profile, _frames(small_profile, 1, 2), n_chips=1)
    with pytest.raises(CaptureError, match=r'frame 0 has 98304 bytes.*expects 196608.*4 loops'):
        Capture(tmp_path, profile=small_profile.with_loops(4))


def test_a_huge_capture_opens_without_reading_its_data(tmp_path, small_profile):
    """A sparse 25 GB data file: opening and reading its last frame must not load it."""
    profile = small_profile.with_loops(64)
    fb = profile.frame_bytes_per_chip
    n = 8000
    with open(tmp_path / 'master_0000_data.bin', 'wb') as f:
        f.truncate(n * fb)
    write_idx(tmp_path / 'master_0000_idx.bin', fb, np.arange(n) * 100_000, data_size=n * fb)
    profile.write_mmwave_json(tmp_path / 'c.mmwave.json', n_devices=1)
    cap = Capture(tmp_path, start_time=0.0)
    assert len(cap) == n
    assert not np.any(cap.frame_iq(n - 1))
    assert cap.timestamps[-1] == pytest.approx((n - 1) * 0.1)


def test_capture_info_prints_the_documented_keys(tmp_path, small_profile, capsys):
    _write(tmp_path, small_profile, _frames(small_profile, 4, 3), frames_per_file=2)
    assert cli_main(['capture-info', str(tmp_path)]) == 0
    info = json.loads(capsys.readouterr().out)
    for key in (
        'chips',
        'files',
        'frames',
        'chirp_config',
        'first_stamp',
        'last_stamp',
        'frame_period',
        'problems',
    ):
        assert key in info
    assert info['chips'] == ['master', 'slave1', 'slave2', 'slave3']
    assert info['frames'] == 3
    assert info['frame_period'] == pytest.approx(0.1)
    assert info['chirp_config']['num_loops'] == 2
    assert len(info['files']) == 16


def test_capture_info_turns_errors_into_one_line(tmp_path, capsys):
    assert cli_main(['capture-info', str(tmp_path / 'nope')]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('rpm-ros capture-info: error:') and 'nope' in err and '\n' not in err


def test_a_frame_read_in_c_equals_the_int16_samples_read_in_numpy(tmp_path, small_profile):
    """
    Capture.frame (C, straight from the memory map) against frame_iq converted by numpy.

    Two chips.
    """
    from rpm_ros.radar.capture import complex_from_iq
    from rpm_ros import native

    if not native.available():
        pytest.fail(f'the C kernels did not build: {native.build_error()}')
    rng = np.random.default_rng(7)
    frame = rng.integers(-3000, 3000, (2, 12, 8, 256)) + 1j * rng.integers(
        -3000, 3000, (2, 12, 8, 256)
    )
    with CaptureWriter(tmp_path, small_profile, n_chips=2) as w:
        w.write(frame.astype(np.complex64))
        w.write((2 * frame).astype(np.complex64))
    cap = Capture(tmp_path)
    for i in range(2):
        fast = cap.frame(i)
        assert fast.flags.c_contiguous and fast.dtype == np.complex64
        np.testing.assert_array_equal(fast, complex_from_iq(cap.frame_iq(i)))
    np.testing.assert_array_equal(cap.frame(1), 2 * frame)


def test_a_capture_missing_a_chips_files_is_refused_or_read_with_the_chips_present_when_allowed(
    tmp_path, small_profile, capsys
):
    frames = _frames(small_profile, 4, 2)
    _write(tmp_path, small_profile, frames, n_chips=4)
    for f in tmp_path.glob('slave3_*'):
        f.unlink()  # the last chip's copy never arrived
    with pytest.raises(CaptureError, match='lists 4 devices .* 3 chip.*no slave3_\\*_data.bin'):
        Capture(tmp_path)
    cap = Capture(tmp_path, allow_missing_chips=True)
    assert cap.chips == (0, 1, 2) and cap.num_rx == 12
    np.testing.assert_array_equal(cap.frame_iq(1), frames[1][:, :, :12])
    assert any('3 chip(s) present only' in p for p in cap.problems)
    assert cli_main(['capture-info', str(tmp_path)]) == 0
    problems = json.loads(capsys.readouterr().out)['problems']
    assert any('no slave3_*_data.bin' in p for p in problems), problems


def _mapped_data_files(folder) -> set[str]:
    """Return the capture's data files this process has mapped (/proc/self/maps)."""
    lines = open('/proc/self/maps').read().splitlines()
    return {line.split()[-1] for line in lines if str(folder) in line and '_data.bin' in line}


@pytest.mark.skipif(not __import__('os').path.exists('/proc/self/maps'), reason='needs Linux')
def test_reading_a_capture_holds_no_mapping_of_its_files_once_the_frames_are_dropped(
    tmp_path, small_profile
):
    import gc

    frames = _frames(small_profile, 4, 6)
    _write(tmp_path, small_profile, frames, frames_per_file=3)
    cap = Capture(tmp_path)
    held = cap.frame_chips(4)
    assert len(_mapped_data_files(tmp_path)) == 4  # the frame's four chips, mapped while held
    for i, f in enumerate(frames):
        np.testing.assert_array_equal(cap.frame_chips(i).iq(), f)
        np.testing.assert_array_equal(cap.frame_iq(i), f)
        cap.frame(i)
    del held
    gc.collect()
    assert _mapped_data_files(tmp_path) == set()  # a long run's pages are not kept resident
