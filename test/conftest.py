"""Shared fixtures: small chirp profiles and synthetic tones written by hand."""

from __future__ import annotations

from pathlib import Path
import platform

import numpy as np
import pytest
from rpm_ros.nodes.probe import private_domain
from rpm_ros.radar.profile import ChirpProfile, SPEED_OF_LIGHT

# the ROS tests' graphs on a DDS domain of this test run's own (the module imports no rclpy)
private_domain()


@pytest.fixture
def small_profile() -> ChirpProfile:
    """Return the paper's chirp with 2 loops per frame, to keep test files small."""
    return ChirpProfile(num_loops=2)


def tone(profile: ChirpProfile, distance: float, amplitude: complex = 1000.0) -> np.ndarray:
    """ADC samples of one scatterer at half two-way path ``distance`` [m] (docs/method.md)."""
    m = np.arange(profile.num_samples)
    phase = (
        4
        * np.pi
        * distance
        * (profile.first_sample_freq + profile.slope * m / profile.sample_rate)
        / SPEED_OF_LIGHT
    )
    return amplitude * np.exp(1j * phase)


# the C kernels' code paths: the machine's own build, AVX2 without AVX-512, x86-64 without SIMD
# intrinsics (the
# scalar loops every path ends with), and -mavx2 alone (no FMA: the AVX2 paths, which need FMA,
# stand aside)
_C_TARGETS = {
    'native': (None, None),
    'avx2': ('-march=x86-64-v3', 'avx2'),
    'scalar': ('-march=x86-64', 'sse2'),
    'avx2-without-fma': ('-march=x86-64 -mavx2', 'avx2'),
}


@pytest.fixture(params=list(_C_TARGETS))
def c_kernel_target(request, monkeypatch) -> str:
    """Build rpm_ros.native's kernels for each code path in turn (RPM_ROS_KERNEL_FLAGS)."""
    from rpm_ros.native import build as kernel_build

    flags, needs = _C_TARGETS[request.param]
    if flags is not None:
        if platform.machine() != 'x86_64':
            pytest.skip(
                f'the {request.param} target is an x86-64 build; this machine is '
                f'{platform.machine()}'
            )
        cpu = Path('/proc/cpuinfo').read_text() if Path('/proc/cpuinfo').exists() else ''
        if f' {needs}' not in cpu:
            pytest.skip(f'this CPU has no {needs}: the {request.param} build cannot run here')
        monkeypatch.setenv('RPM_ROS_KERNEL_FLAGS', flags)
        monkeypatch.setattr(kernel_build, '_state', {})
    return request.param


@pytest.fixture(scope='session')
def corridor_run(tmp_path_factory):
    """Simulate 4 s of the example corridor at 4 loops and map it with the defaults."""
    from rpm_ros.cli import main as cli

    scenes = Path(__file__).resolve().parents[1] / 'rpm_ros' / 'data' / 'scenes' / 'simple'
    out = tmp_path_factory.mktemp('corridor')
    assert (
        cli(
            [
                'simulate',
                str(scenes / 'corridor.yaml'),
                '--out',
                str(out / 'sim'),
                '--duration',
                '4',
                '--loops',
                '4',
                '--quiet',
            ]
        )
        == 0
    )
    # the default sigma_a: with the noise normalisation one value serves a 4 s run and a whole one
    assert cli(['map', str(out / 'sim'), '--out', str(out / 'map'), '--quiet']) == 0
    return out
