"""Choose ``sigma_a`` from the data, without ground truth: from the echoes the rays meet.

``sigma_a`` decides which amplitudes count as a reflector: the Rayleigh CDF
is 1/2 at ``a_half = sigma_a sqrt(2 ln 2)``. What has to fall below that is
not the receiver noise (far below everything) but the blur around real
echoes: range and azimuth sidelobes and the cells beside a wall, which the
transmittance then lets rays cross. So the
scale is tied to the echoes themselves: for every ray of every occupancy
update, the strongest amplitude it reads (normally the first wall it meets);
``a_half`` is put ``dynamic_range_db`` below the median of those peaks:

    sigma_a = median(ray peaks) * 10^(-dynamic_range_db / 20) / sqrt(2 ln 2)

12 dB is the whole-dB value whose estimate lies deepest inside the best-F
plateaus (F within 0.02 of the sweep's best) of the shipped corridor and
hall, each at 8 and at 64 chirp loops, the worst of the four margins
maximised (README, "sigma_a"; 11 dB comes within 0.0004 of it, so the
choice between them is a tie-break); the square was held out at both and
checked afterwards. (Fit on the 8-loop runs alone the rule gave 7 dB,
whose estimate missed the 64-loop hall's plateau.) The amplitudes are
those the updates read, with the configured normalisation
(:mod:`rpm_ros.occupancy.amplitude`; the constant was fit with ``noise``,
the default; with ``mean`` 8 dB was the fit, at 8 loops), recorded by
:class:`~rpm_ros.occupancy.replay.UpdateRecorder`.

A label-free two-population fit (Rayleigh empty cells against brighter
occupied cells) was tried first and landed 3-7x below the plateau: the
populations that matter are echoes and their blur, not noise and echoes.
"""
from __future__ import annotations

import numpy as np

from rpm_ros.errors import ConfigError

HALF_AT = np.sqrt(2.0 * np.log(2.0))   # a Rayleigh(sigma) CDF is 1/2 at sigma sqrt(2 ln 2)
DYNAMIC_RANGE_DB = 12.0


def sigma_a_from_peaks(peaks: np.ndarray, dynamic_range_db: float = DYNAMIC_RANGE_DB) -> float:
    """``sigma_a`` [ADC counts] whose CDF is 1/2 ``dynamic_range_db`` below the median ray peak [ADC counts]."""
    peaks = np.asarray(peaks, dtype=np.float64)
    peaks = peaks[peaks > 0]
    if len(peaks) < 50:
        raise ConfigError(f"estimating sigma_a needs at least 50 rays that read an amplitude, found {len(peaks)}: "
                          "map a longer run")
    return float(np.median(peaks) * 10.0 ** (-dynamic_range_db / 20.0) / HALF_AT)


def estimate_sigma_a(peaks: np.ndarray, dynamic_range_db: float = DYNAMIC_RANGE_DB) -> dict:
    """The estimate and what it rests on: ``sigma_a``, the median ray peak, the number of rays."""
    peaks = np.asarray(peaks, dtype=np.float64)
    return {"sigma_a": sigma_a_from_peaks(peaks, dynamic_range_db),
            "median_ray_peak": float(np.median(peaks[peaks > 0])), "dynamic_range_db": dynamic_range_db,
            "rays": int(np.sum(peaks > 0))}
