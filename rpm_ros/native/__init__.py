"""
The C kernels, for every module that calls C: built once, loaded, their work split over threads.

One file per kernel family, compiled together into one library (:mod:`rpm_ros.native.build`):

| file | kernels | Python caller |
|---|---|---|
| ``backproject.c`` | exact back-projection | :mod:`rpm_ros.sar.exact` |
| ``grouped.c`` | grouped back-projection, its slow-time tables | :mod:`rpm_ros.sar.grouped` |
| ``range_fft.c`` | the range FFT, its preparation and centring | :mod:`rpm_ros.radar.range_fft` |
| ``iq.c`` | int16 I/Q pairs to complex | :mod:`rpm_ros.radar.capture` |
| ``synthesis.c`` | the simulator's FMCW samples | :mod:`rpm_ros.sim.fmcw` |

``simd.h``, ``geometry.h`` and ``fft8.h`` hold what several of them share.
"""

from rpm_ros.native.build import available, build_error, loaded
from rpm_ros.native.parallel import check_codes, run_parts, scratch, split

__all__ = ['available', 'build_error', 'check_codes', 'loaded', 'run_parts', 'scratch', 'split']
