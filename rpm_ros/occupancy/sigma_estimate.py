"""
Choose ``sigma_a`` from the data, without ground truth: from the echoes the rays meet.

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
maximised (docs/results.md, "sigma_a sweeps"; 11 dB comes within 0.0004 of it, so the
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
from rpm_ros.config import OccupancyConfig
from rpm_ros.errors import ConfigError
from rpm_ros.occupancy.replay import ray_peaks_of, UpdateRecorder


HALF_AT = np.sqrt(2.0 * np.log(2.0))  # a Rayleigh(sigma) CDF is 1/2 at sigma sqrt(2 ln 2)
DYNAMIC_RANGE_DB = 12.0
MIN_RAYS = 50


def sigma_a_from_peaks(peaks: np.ndarray, dynamic_range_db: float = DYNAMIC_RANGE_DB) -> float:
    """
    ``sigma_a`` [ADC counts] whose CDF is 1/2 ``dynamic_range_db`` below the median ray peak.

    [ADC counts].
    """
    peaks = np.asarray(peaks, dtype=np.float64)
    peaks = peaks[peaks > 0]
    if len(peaks) < MIN_RAYS:
        raise ConfigError(
            f'estimating sigma_a needs at least {MIN_RAYS} rays that read an amplitude, '
            f'found {len(peaks)}: map a longer run'
        )
    return float(np.median(peaks) * 10.0 ** (-dynamic_range_db / 20.0) / HALF_AT)


def estimate_sigma_a(peaks: np.ndarray, dynamic_range_db: float = DYNAMIC_RANGE_DB) -> dict:
    """
    Return the estimate and what it rests on.

    ``sigma_a``, the median ray peak, the number of rays.
    """
    peaks = np.asarray(peaks, dtype=np.float64)
    return {
        'sigma_a': sigma_a_from_peaks(peaks, dynamic_range_db),
        'median_ray_peak': float(np.median(peaks[peaks > 0])),
        'dynamic_range_db': dynamic_range_db,
        'rays': int(np.sum(peaks > 0)),
    }


class RayPeakTracker:
    """
    The estimate over a live run: each occupancy update's ray peaks, kept in bounded memory.

    Plugs in where an :class:`~rpm_ros.occupancy.replay.UpdateRecorder` does
    (``Mapper.recorder``), but keeps only the last ``keep`` positive ray peaks
    (at least 13 minutes of one radar at 10 Hz with 61 rays per update; 4 MB)
    instead of every amplitude read, so the occupancy node can report
    ``sigma_a`` from the data on /diagnostics. Over a run that fits in the
    window it equals the offline estimate of the same updates.
    """

    def __init__(self, config: OccupancyConfig, resolution: float, keep: int = 500_000) -> None:
        self.config, self.resolution = config, resolution
        self._recorder = UpdateRecorder()
        self._peaks = np.zeros(keep)  # a ring of positive ray peaks [ADC counts]
        self._seen = 0  # peaks ever added

    def wrap(self, pose: np.ndarray, amplitude_of, count_ok_of, seen_of=None):
        """
        As :meth:`UpdateRecorder.wrap`.

        The previous update's peaks are taken first, its arrays let go.
        """
        self._settle()
        return self._recorder.wrap(pose, amplitude_of, count_ok_of, seen_of)

    def _settle(self) -> None:
        for rec in self._recorder.updates:
            peaks = ray_peaks_of(rec, self.config, self.resolution)
            peaks = peaks[peaks > 0][-len(self._peaks):]
            self._peaks[(self._seen + np.arange(len(peaks))) % len(self._peaks)] = peaks
            self._seen += len(peaks)
        self._recorder.updates.clear()

    def peaks(self) -> np.ndarray:
        """Return the kept ray peaks [ADC counts], in no particular order."""
        self._settle()
        return self._peaks[: min(self._seen, len(self._peaks))].copy()

    def estimate(self) -> dict | None:
        """
        :func:`estimate_sigma_a` of the kept peaks.

        None until :data:`MIN_RAYS` rays read an amplitude.
        """
        peaks = self.peaks()
        return estimate_sigma_a(peaks) if len(peaks) >= MIN_RAYS else None
