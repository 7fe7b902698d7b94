"""
Physics of the incremental back-projection.

(docs/method.md) on simulated point targets and walls.
"""

import numpy as np
import pytest
from rpm_ros.config import SarConfig
from rpm_ros.poses.se3 import apply, rot_z, transform
from rpm_ros.radar.antenna import rx_positions, tx_positions
from rpm_ros.radar.profile import ChirpProfile
from rpm_ros.radar.range_fft import range_spectrum
from rpm_ros.sar.sar_map import SarMap
from rpm_ros.sim.fmcw import synthesize


PROFILE = ChirpProfile(num_loops=2)


def _radar_poses(
    x0: float, y0: float, t0: float, speed: float = 1.0, yaw: float = np.pi / 2
) -> np.ndarray:
    """
    world_T_radar at every chirp of a frame starting at t0 [s].

    Moving along +x, looking along ``yaw``.
    """
    t = t0 + PROFILE.chirp_start_times()
    return transform(
        rot_z(np.full(t.shape, yaw)),
        np.stack([x0 + speed * t, np.full(t.shape, y0), np.zeros(t.shape)], -1),
    )


def _integrate(
    sar: SarMap,
    scatterers: np.ndarray,
    amplitudes: np.ndarray,
    n_frames: int,
    x0=0.0,
    y0=0.0,
    noise=0.0,
    seed=0,
):
    rng = np.random.default_rng(seed)
    for k in range(n_frames):
        poses = _radar_poses(x0, y0, 0.1 * k)
        tx = apply(poses, tx_positions())
        rx = apply(poses[:, :, None], rx_positions())
        frame = synthesize(PROFILE, tx, rx, scatterers, scatterers, amplitudes)
        if noise:
            frame = frame + noise * (
                rng.standard_normal(frame.shape) + 1j * rng.standard_normal(frame.shape)
            )
        spec = range_spectrum(frame, upsample=sar.config.upsample).reshape(
            -1, PROFILE.num_samples * sar.config.upsample
        )
        n = spec.shape[0]
        sar.integrate(
            spec,
            np.broadcast_to(tx[:, :, None], rx.shape).reshape(n, 3),
            rx.reshape(n, 3),
            poses[1, 6],
            PROFILE,
        )


def _window(sar: SarMap, x0, y0, x1, y1):
    r = sar.config.resolution
    ix0, iy0 = int(np.floor(x0 / r)), int(np.floor(y0 / r))
    w, h = int(round((x1 - x0) / r)), int(round((y1 - y0) / r))
    m = sar.sum.dense(ix0, iy0, w, h)
    n = sar.count.dense(ix0, iy0, w, h)
    return np.where(n > 0, np.abs(m) / (n + 1), 0.0), (ix0, iy0)


def _cfg(**kw):
    base = {
        'resolution': 0.1, 'range_max': 6.0, 'backend': 'eager', 'compile': False,
        'antenna_pattern': False,
    }
    base.update(kw)
    return SarConfig(**base)


def test_point_target_focuses_within_one_cell():
    """On a grid finer than the point-spread function (2 cm), the peak cell holds the target."""
    res = 0.02
    sar = SarMap(_cfg(resolution=res, range_min=3.0, range_max=3.5, fov_deg=15.0))
    target = np.array([[0.73, 3.18, 0.0]])
    _integrate(sar, target, np.array([50.0]), n_frames=5)
    amp, (ix0, iy0) = _window(sar, 0.3, 2.9, 1.2, 3.5)
    r, c = np.unravel_index(np.argmax(amp), amp.shape)
    assert (
        abs(ix0 + c - int(np.floor(0.73 / res))) <= 1
        and abs(iy0 + r - int(np.floor(3.18 / res))) <= 1
    )
    assert amp.max() > 50.0 * 10 ** (
        -1.5 / 20
    )  # coherent: within 1.5 dB of the target's amplitude


def test_range_width_of_a_focused_target_is_close_to_c_over_2b():
    sar = SarMap(_cfg(resolution=0.01, range_min=2.8, range_max=3.2, fov_deg=6.0, upsample=4))
    target = np.array([[0.2, 3.0, 0.0]])
    _integrate(sar, target, np.array([50.0]), n_frames=4)
    amp, (ix0, iy0) = _window(sar, 0.15, 2.7, 0.25, 3.3)
    profile = amp.max(axis=1)  # along y = range direction
    half = profile >= profile.max() / np.sqrt(2)  # -3 dB
    width = half.sum() * 0.01
    res = PROFILE.range_resolution
    assert 0.8 * res <= width <= 2.0 * res  # Hann window widens the main lobe by about 1.44


def test_coherent_gain_grows_with_the_aperture():
    """|M| of a target grows with the number of contributions n, that of noise with sqrt(n)."""
    target = np.array([[0.45, 3.05, 0.0]])  # a cell centre, so the cell samples the peak
    sums = {}
    for frames in (2, 8):
        sar = SarMap(_cfg(fov_deg=45.0, range_max=4.5))
        _integrate(sar, target, np.array([5.0]), frames, noise=20.0, seed=frames)
        t_sum = np.abs(sar.sum.get(np.array([4]), np.array([30])))[0]
        ix, iy = np.meshgrid(
            np.arange(-10, 0), np.arange(30, 40)
        )  # empty cells, away from the target
        noise = np.abs(sar.sum.get(ix.ravel(), iy.ravel())).mean()
        sums[frames] = (t_sum, noise)
    target_gain = sums[8][0] / sums[2][0]
    noise_gain = sums[8][1] / sums[2][1]
    assert 3.0 < target_gain < 5.0  # theory: 4
    assert 1.5 < noise_gain < 2.6  # theory: 2


def test_straight_wall_seen_side_on_comes_out_as_a_thin_line():
    rng = np.random.default_rng(1)
    x = np.arange(-2.0, 3.0, 0.02)
    wall = np.c_[x, np.full(x.size, 2.05), np.zeros(x.size)]
    amps = 3.0 * np.exp(1j * rng.uniform(-np.pi, np.pi, x.size))
    sar = SarMap(_cfg(fov_deg=60.0, range_max=4.5))
    _integrate(sar, wall, amps, n_frames=10)
    amp, (ix0, iy0) = _window(sar, -0.5, 0.5, 1.5, 4.0)
    rows = np.argmax(amp, axis=0)
    y_peak = (iy0 + rows + 0.5) * 0.1
    assert np.all(np.abs(y_peak - 2.05) <= 0.1 + 1e-9)  # the line's cell or a neighbour
    peak = amp[rows, np.arange(amp.shape[1])]
    off = amp[
        np.clip(rows + 4, 0, amp.shape[0] - 1), np.arange(amp.shape[1])
    ]  # 0.4 m behind the line
    assert np.median(off / peak) < 0.3


def test_a_run_1_km_from_the_origin_focuses_like_one_at_the_origin():
    target = np.array([[0.73, 3.18, 0.0]])
    maps = []
    for x0, y0 in ((0.0, 0.0), (1000.0, -700.0)):
        sar = SarMap(_cfg(fov_deg=60.0, range_max=4.5))
        _integrate(sar, target + [x0, y0, 0.0], np.array([50.0]), 3, x0=x0, y0=y0)
        maps.append(_window(sar, x0 - 2, y0 + 1, x0 + 3, y0 + 5)[0])
    np.testing.assert_allclose(maps[1], maps[0], rtol=0, atol=1e-3 * maps[0].max())


def test_compiled_and_c_kernels_agree_with_eager():
    target = np.array([[0.5, 2.5, 0.0], [-1.0, 4.0, 0.0]])
    out = []
    for backend, compile_ in (('eager', False), ('torch', True), ('exact', True)):
        sar = SarMap(_cfg(backend=backend, compile=compile_, fov_deg=60.0, range_max=4.5))
        _integrate(sar, target, np.array([30.0, 10.0]), 2)
        out.append(_window(sar, -3, 0, 3, 6)[0])
    assert [SarMap(_cfg(backend=b, compile=True)).kernel for b in ('eager', 'torch', 'exact')] == [
        'eager',
        'compiled',
        'native',
    ]
    np.testing.assert_allclose(out[1], out[0], rtol=0, atol=2e-3 * out[0].max())
    np.testing.assert_allclose(out[2], out[0], rtol=0, atol=2e-3 * out[0].max())


def test_c_kernel_matches_float64_back_projection_over_every_phase_and_bin(c_kernel_target):
    """
    Random geometry spanning many phase turns and range bins.

    Odd cell counts (the kernel's scalar tail holds the farthest cells), with and without cells
    past the last bin pair (they contribute nothing), against float64 numpy; for each of the
    kernel's code paths (AVX-512, AVX2, scalar). Antennas near the cells' origin give 16 cells
    sorted by range bin pairs within one window of the row (AVX-512 loads it whole); antennas
    1.5 m away spread them wider, and each pair is loaded on its own.
    """
    for offset in (0.0, 1.5):
        _c_kernel_against_float64(c_kernel_target, offset)


def _c_kernel_against_float64(c_kernel_target: str, offset: float) -> None:
    from rpm_ros.sar import exact

    rng = np.random.default_rng(3)
    n_c, n_q = 37, 1031
    tx, rx = (
        (rng.uniform(-0.1, 0.1, (n_c, 3)) + [offset, 0.0, 0.0]).astype(np.float32)
        for _ in range(2)
    )
    cells = np.c_[rng.uniform(-2.5, 2.5, (n_q, 2)), rng.uniform(-0.3, 0.3, n_q)].astype(np.float32)
    inv_bin, turns = 1 / 0.04, 2 * 77.0e9 / 299_792_458.0
    d = 0.5 * (
        np.linalg.norm(tx[:, None].astype(float) - cells[None], axis=-1)
        + np.linalg.norm(rx[:, None].astype(float) - cells[None], axis=-1)
    )
    k = d * inv_bin
    k0 = np.floor(k).astype(int)
    rows = np.arange(n_c)[:, None]
    for n_k, past_the_spectrum in ((64, (0.05, 0.5)), (128, (0.0, 0.0))):
        spec = (rng.standard_normal((n_c, n_k)) + 1j * rng.standard_normal((n_c, n_k))).astype(
            np.complex64
        )
        valid = k0 <= n_k - 2
        k0c = np.where(valid, k0, 0)
        s = spec[rows, k0c] + (k - k0) * (spec[rows, k0c + 1] - spec[rows, k0c])
        reference = (np.where(valid, s, 0) * np.exp(-2j * np.pi * turns * d)).sum(0)
        assert past_the_spectrum[0] <= (~valid).mean() <= past_the_spectrum[1]
        for threads in (1, 3):
            got = exact.backproject(spec, tx, rx, cells, inv_bin, turns, threads=threads)
            # float32 geometry: 1 ulp of a 3 m range is 2.4e-7 m, 1.2e-4 turns of phase
            err = np.abs(got - reference).max() / np.abs(reference).max()
            ser = 10 * np.log10(
                np.sum(np.abs(reference) ** 2) / np.sum(np.abs(got - reference) ** 2)
            )
            assert err < 1e-3 and ser > 60, (
                f'{c_kernel_target}, antennas {offset} m off, {n_k} bins, threads {threads}: '
                f'relative error {err:.2e}, SER {ser:.1f} dB'
            )


def _moving_array(speed: float, loops: int = 3):
    """
    TX and RX positions (loops, 12, 16, 3) of the cascade's array at every chirp, frame-local.

    The radar drives at ``speed`` [m/s] along x while turning at 1 rad/s.
    """
    profile = ChirpProfile(num_loops=loops)
    t = profile.chirp_start_times() - profile.chirp_start_times().mean()
    poses = transform(
        rot_z(np.pi / 2 + 1.0 * t), np.stack([speed * t, np.zeros_like(t), np.zeros_like(t)], -1)
    )
    rx = apply(poses[:, :, None], rx_positions())
    tx = np.broadcast_to(apply(poses, tx_positions())[:, :, None], rx.shape)
    return tx.reshape(-1, 3).astype(np.float32), rx.reshape(-1, 3).astype(np.float32)


def _float64_back_projection(spec, tx, rx, cells, inv_bin, turns):
    d = 0.5 * (
        np.linalg.norm(tx[:, None].astype(float) - cells[None], axis=-1)
        + np.linalg.norm(rx[:, None].astype(float) - cells[None], axis=-1)
    )
    k = d * inv_bin
    k0 = np.floor(k).astype(int)
    valid = k0 <= spec.shape[1] - 2
    k0c = np.where(valid, k0, 0)
    rows = np.arange(len(spec))[:, None]
    s = spec[rows, k0c] + (k - k0) * (spec[rows, k0c + 1] - spec[rows, k0c])
    return (np.where(valid, s, 0) * np.exp(-2j * np.pi * turns * d)).sum(0)


def test_c_kernel_sharing_each_antennas_distance_over_a_loop_stays_exact_to_float32(
    c_kernel_target,
):
    """
    The legs computed once per loop (RX interpolated over the slots) against float64.

    A radar driving at 1 m/s while turning takes the shared path; at 8 m/s the chord error of
    the interpolation would pass its tolerance, so every leg is computed exactly; where the TX
    differs between the RX of a slot, every channel is. Each matches float64 back-projection.
    """
    from rpm_ros.sar import exact

    rng = np.random.default_rng(5)
    n_q = 613
    r, az = rng.uniform(0.2, 4.0, n_q), rng.uniform(-np.pi / 2, np.pi / 2, n_q)
    cells = np.c_[r * np.cos(az + np.pi / 2), r * np.sin(az + np.pi / 2), np.full(n_q, -0.1)]
    cells = cells.astype(np.float32)
    inv_bin, turns = 1 / 0.03, 2 * 78.3e9 / 299_792_458.0
    for speed, shared in ((1.0, (3, 12, 16)), (8.0, (36, 1, 16)), (1.0, (576, 1, 1))):
        tx, rx = _moving_array(speed)
        if shared[2] == 1:
            tx = tx + rng.normal(scale=1e-3, size=tx.shape).astype(np.float32)
        assert exact.channel_layout(tx, rx, (12, 16), 0.2) == shared
        spec = (rng.standard_normal((len(tx), 160)) + 1j * rng.standard_normal((len(tx), 160)))
        spec = spec.astype(np.complex64)
        reference = _float64_back_projection(spec, tx, rx, cells, inv_bin, turns)
        got = exact.backproject(spec, tx, rx, cells, inv_bin, turns, threads=2, layout=(12, 16))
        ser = 10 * np.log10(np.sum(np.abs(reference) ** 2) / np.sum(np.abs(got - reference) ** 2))
        assert ser > 60, f'{c_kernel_target}, {speed} m/s, layout {shared}: SER {ser:.1f} dB'


def test_the_slot_interpolation_bound_is_the_chord_error_of_a_straight_pass():
    """A straight pass by a point: the RX leg's chord error is D^2 / (8 d) where it is closest."""
    from rpm_ros.sar import exact

    slots, d, shift = 12, 0.05, 0.6e-3  # 0.6 mm in a loop, 5 cm from the nearest cell
    x = np.linspace(-shift / 2, shift / 2, slots)
    rx = np.zeros((1, slots, 1, 3))
    rx[..., 0] = x[None, :, None]
    leg = np.hypot(x, d)
    chord = leg[0] + (leg[-1] - leg[0]) * np.arange(slots) / (slots - 1)
    worst = float(np.abs(chord - leg).max())  # at the middle, where the pass is closest
    assert worst == pytest.approx(shift**2 / (8 * d), rel=0.05)
    tx = np.zeros_like(rx)
    ok = np.sqrt(8 * d * exact.SLOT_TOLERANCE_M)  # the displacement at the tolerance
    for shift_m, expected in ((0.9 * ok, (1, slots, 1)), (1.1 * ok, (slots, 1, 1))):
        rx[..., 0] = np.linspace(-shift_m / 2, shift_m / 2, slots)[None, :, None]
        reach = float(np.abs(rx).max() * np.sqrt(3.0))
        got = exact.channel_layout(tx.reshape(-1, 3), rx.reshape(-1, 3), (slots, 1), d + reach)
        assert got == expected


def test_without_the_c_kernel_exact_falls_back_to_torch_with_a_warning_and_grouped_says_why(
    monkeypatch,
):
    from rpm_ros.errors import ConfigError
    from rpm_ros.native import build as kernel_build

    monkeypatch.setattr(
        kernel_build, '_state', {'error': 'no C compiler found (set CC, or install gcc)'}
    )
    with pytest.warns(RuntimeWarning, match='C kernel is unavailable.*no C compiler'):
        assert SarMap(_cfg(backend='exact', compile=True)).kernel == 'compiled'
    with pytest.raises(ConfigError, match='grouped.*no C compiler'):
        SarMap(_cfg(backend='grouped'))


def _tiny_frame():
    rng = np.random.default_rng(7)
    spectrum = (rng.normal(size=(12, 128)) + 1j * rng.normal(size=(12, 128))).astype(np.complex64)
    tx = rng.normal(scale=0.05, size=(12, 3)).astype(np.float32)
    cells = np.array([[1.0, 0.2, 0.0], [2.5, -0.4, 0.0], [4.0, 1.0, 0.0]], np.float32)
    return (
        spectrum,
        tx,
        tx[::-1].copy(),
        cells,
        ChirpProfile(num_loops=1, num_samples=64, ramp_end_us=20.0),
    )


def test_with_no_compiler_at_all_exact_back_projects_with_eager_torch_and_says_so_once(
    monkeypatch, tmp_path
):
    from rpm_ros import native
    from rpm_ros.native import build as kernel_build

    monkeypatch.setenv('CC', str(tmp_path / 'no-cc'))
    monkeypatch.setenv('CXX', str(tmp_path / 'no-cxx'))
    monkeypatch.setattr(kernel_build, '_state', {})
    with pytest.warns(
        RuntimeWarning, match='needs a C/C\\+\\+ compiler, and none was found'
    ) as caught:
        m = SarMap(_cfg(backend='exact', compile=True))
    assert m.kernel == 'eager' and len(caught) == 1
    assert 'is not an executable' in native.build_error()
    reference = SarMap(_cfg(backend='eager'))._backproject(*_tiny_frame())
    np.testing.assert_array_equal(m._backproject(*_tiny_frame()), reference)


def test_a_torch_compile_failure_at_the_first_frame_switches_to_eager_for_good(monkeypatch):
    from rpm_ros.native import build as kernel_build
    from rpm_ros.sar import sar_map

    monkeypatch.setattr(kernel_build, '_state', {'error': 'not built in this test'})
    monkeypatch.setattr(sar_map, '_compile_failures', [])
    real = sar_map.backproject

    def inductor_fails(*args, compile=False, **kwargs):  # noqa: A002 (backproject's keyword)
        if compile:
            raise RuntimeError('InductorError: CppCompileError')
        return real(*args, compile=False, **kwargs)

    monkeypatch.setattr(sar_map, 'backproject', inductor_fails)
    with pytest.warns(RuntimeWarning, match='using torch.compile'):
        m = SarMap(_cfg(backend='exact', compile=True))
    assert m.kernel == 'compiled'
    with pytest.warns(
        RuntimeWarning,
        match='torch.compile failed .RuntimeError: InductorError.*eager torch from now on',
    ):
        first = m._backproject(*_tiny_frame())
    assert m.kernel == 'eager'
    np.testing.assert_array_equal(
        first, SarMap(_cfg(backend='eager'))._backproject(*_tiny_frame())
    )
    with pytest.warns(RuntimeWarning, match='torch.compile failed here before'):
        assert (
            SarMap(_cfg(backend='torch', compile=True)).kernel == 'eager'
        )  # later maps start eager


def test_the_c_kernel_builds_with_the_next_target_flag_when_one_is_refused(monkeypatch, tmp_path):
    from rpm_ros.native import build as kernel_build
    from rpm_ros.sar import exact

    monkeypatch.delenv('RPM_ROS_KERNEL_FLAGS', raising=False)
    monkeypatch.setenv('RPM_ROS_CACHE', str(tmp_path))
    monkeypatch.setattr(kernel_build, 'TARGETS', ('-march=no-such-cpu', '-mcpu=no-such-cpu', ''))
    monkeypatch.setattr(kernel_build, '_state', {})
    assert kernel_build.available(), kernel_build.build_error()
    assert kernel_build._state['flags'] == ''
    spectrum, tx, rx, cells, profile = _tiny_frame()
    out = exact.backproject(
        spectrum,
        tx,
        rx,
        cells,
        1.0 / profile.range_bin_spacing(2),
        2 * profile.centre_sample_freq / 299792458.0,
    )
    assert out.shape == (3,) and np.all(np.isfinite(out))


def test_the_kernel_cache_tells_cpus_apart_by_what_arm_and_x86_report():
    from rpm_ros.native.build import cpu_tag

    arm = (
        'processor\t: 0\nBogoMIPS\t: 50.00\nFeatures\t: fp asimd evtstrm aes\n'
        'CPU implementer\t: 0x41\nCPU part\t: 0xd0c\n'
    )
    other_core = arm.replace('0xd0c', '0xd40')
    fewer_features = arm.replace(' aes', '')
    assert len({cpu_tag(arm), cpu_tag(other_core), cpu_tag(fewer_features)}) == 3
    assert cpu_tag(arm + 'BogoMIPS\t: 99.0\n') == cpu_tag(
        arm
    )  # what does not change the code, ignored
    x86 = 'model name\t: Some CPU\nflags\t\t: fpu sse2 avx2 fma\ncpu MHz\t\t: 2000\n'
    assert cpu_tag(x86) != cpu_tag(x86.replace(' fma', '')) and cpu_tag(x86) == cpu_tag(
        x86.replace('2000', '3100')
    )
