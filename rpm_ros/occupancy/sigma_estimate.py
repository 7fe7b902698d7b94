"""
Choose ``sigma_a`` from the data, without ground truth: from the echoes the rays meet.

``sigma_a`` decides which amplitudes count as a reflector: the Rayleigh CDF
is 1/2 at ``a_half = sigma_a sqrt(2 ln 2)``. What has to fall below that is
not the receiver noise (far below everything) but the blur around real
echoes: range and azimuth sidelobes and the cells beside a wall, which the
transmittance then lets rays cross. So the scale is read off the echoes
themselves, ray by ray, over every occupancy update: each ray's strongest
amplitude (its *peak*, normally the first wall it meets) and the amplitude
:data:`BLUR_CELLS` cells in front of it along the ray (its *blur*: 0.2 m at
0.1 m cells, where a focused wall has fallen off but its sidelobes have
not).

- ``blur`` (SAR): ``a_half`` :data:`BLUR_MARGIN_DB` above the median blur,
  ``sigma_a = median(blur) * 10^(15 / 20) / sqrt(2 ln 2)``. The threshold
  clears the blur that the SAR image spreads in front of its walls,
  whatever their strength, range or the run's chirp loops.
- ``peak`` (RA, RA-paper): ``a_half`` :data:`DYNAMIC_RANGE_DB` below the
  median peak, ``sigma_a = median(peak) * 10^(-12 / 20) / sqrt(2 ln 2)``.

Why two rules, and where the constants come from: docs/results.md, "sigma_a from the data".

The amplitudes are those the updates read, with the configured normalisation
(:mod:`rpm_ros.sar.amplitude`; the constants hold for ``noise``, the default), recorded by
:class:`~rpm_ros.occupancy.replay.UpdateRecorder`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from rpm_ros.config import MapperConfig, OccupancyConfig
from rpm_ros.errors import ConfigError
from rpm_ros.occupancy.log_odds import wedge_cells
from rpm_ros.occupancy.replay import RecordedUpdate, UpdateRecorder


HALF_AT = np.sqrt(2.0 * np.log(2.0))  # a Rayleigh(sigma) CDF is 1/2 at sigma sqrt(2 ln 2)
BLUR_CELLS = 2  # cells along a ray from its peak to where its blur is read
BLUR_MARGIN_DB = 15.0  # SAR: a_half this far above the median blur
DYNAMIC_RANGE_DB = 12.0  # RA: a_half this far below the median peak
MIN_RAYS = 50
RULES = {'sar': 'blur', 'sar-paper': 'blur', 'ra': 'peak', 'ra-paper': 'peak'}


@dataclass(frozen=True)
class RayEchoes:
    """
    Per ray: its peak and its blur [ADC counts].

    ``peak`` 0: the ray read nothing; ``blur`` NaN: no read cell
    :data:`BLUR_CELLS` in front of the peak (the peak lies nearer, or that
    cell had too few contributions).
    """

    peak: np.ndarray
    blur: np.ndarray

    @staticmethod
    def of_update(
        rec: RecordedUpdate, config: OccupancyConfig, resolution: float, image: str = 'map'
    ) -> 'RayEchoes':
        """
        Return the echoes of one recorded update's rays.

        ``image``: ``map`` (the amplitudes the Rayleigh model reads) or ``seen``
        (the radar's recent image, whose returns back the free evidence).
        """
        values = {'map': rec.amplitudes, 'seen': rec.seen}[image]
        if rec.counted is None or values is None:
            return RayEchoes(np.zeros(0), np.zeros(0))
        _, ix, _, valid = wedge_cells(rec.pose, config, resolution)
        read = np.zeros(ix.shape, bool)
        read[valid] = rec.counted
        amp = np.zeros(ix.shape)
        amp[read] = values
        at = amp.argmax(axis=1)
        rays = np.arange(len(at))
        front = np.maximum(at - BLUR_CELLS, 0)
        has_front = (at >= BLUR_CELLS) & read[rays, front]
        return RayEchoes(amp[rays, at], np.where(has_front, amp[rays, front], np.nan))

    @staticmethod
    def of_recorder(
        recorder: UpdateRecorder, config: OccupancyConfig, resolution: float, image: str = 'map'
    ) -> 'RayEchoes':
        """Return the echoes of every update a recorder kept, in order (``image``: as above)."""
        return RayEchoes.joined(
            [RayEchoes.of_update(rec, config, resolution, image) for rec in recorder.updates]
        )

    @staticmethod
    def joined(parts: list['RayEchoes']) -> 'RayEchoes':
        if not parts:
            return RayEchoes(np.zeros(0), np.zeros(0))
        return RayEchoes(
            np.concatenate([p.peak for p in parts]), np.concatenate([p.blur for p in parts])
        )

    def echoing(self) -> 'RayEchoes':
        """Return the rays that read an amplitude (peak > 0)."""
        keep = self.peak > 0
        return RayEchoes(self.peak[keep], self.blur[keep])

    def medians(self) -> dict:
        """Return the median ray peak and blur [ADC counts] of the echoing rays and their count."""
        echoes = self.echoing()
        blur = _usable(echoes.blur)
        return {
            'median_ray_peak': float(np.median(echoes.peak)) if len(echoes.peak) else 0.0,
            'median_blur': float(np.median(blur)) if len(blur) else 0.0,
            'rays': int(len(echoes.peak)),
        }


def rule_of(method: str, rule: str = 'own') -> str:
    """
    Return the estimate's rule (``blur`` or ``peak``) for a mapping method.

    ``rule``: ``own`` (the method's, :data:`RULES`) or a rule for every method
    (``occupancy.sigma_a_rule``).
    """
    if method not in RULES:
        raise ConfigError(
            f'no sigma_a estimate for method {method!r} (known: {", ".join(RULES)})'
        )
    if rule not in ('own', 'blur', 'peak'):
        raise ConfigError(
            f"occupancy.sigma_a_rule: expected one of ['own', 'blur', 'peak'], found {rule!r}"
        )
    return RULES[method] if rule == 'own' else rule


def sigma_a_from_peaks(peaks: np.ndarray, dynamic_range_db: float = DYNAMIC_RANGE_DB) -> float:
    """``sigma_a`` [ADC counts] whose CDF is 1/2 ``dynamic_range_db`` below the median peak."""
    peaks = _enough(np.asarray(peaks, dtype=np.float64), 'read an amplitude')
    return float(np.median(peaks) * 10.0 ** (-dynamic_range_db / 20.0) / HALF_AT)


def sigma_a_from_blur(blur: np.ndarray, margin_db: float = BLUR_MARGIN_DB) -> float:
    """``sigma_a`` [ADC counts] whose CDF is 1/2 ``margin_db`` above the median blur."""
    blur = _enough(np.asarray(blur, dtype=np.float64), 'read a blur in front of their peak')
    return float(np.median(blur) * 10.0 ** (margin_db / 20.0) / HALF_AT)


def _usable(values: np.ndarray) -> np.ndarray:
    """Return the finite, positive values (NaN blur: no cell in front; 0 peak: nothing read)."""
    return values[np.isfinite(values) & (values > 0)]


def _enough(values: np.ndarray, what: str) -> np.ndarray:
    values = _usable(values)
    if len(values) < MIN_RAYS:
        raise ConfigError(
            f'estimating sigma_a needs at least {MIN_RAYS} rays that {what}, '
            f'found {len(values)}: map a longer run'
        )
    return values


def estimate_sigma_a(echoes: RayEchoes, method: str = 'sar', rule: str = 'own') -> dict:
    """
    Return the estimate for ``method``'s maps and what it rests on.

    ``sigma_a``, the rule, its margin [dB], the median ray peak and blur, the rays. ``rule``:
    as :func:`rule_of`.
    """
    rule = rule_of(method, rule)
    echoes = echoes.echoing()
    if rule == 'blur':
        sigma, margin = sigma_a_from_blur(echoes.blur), BLUR_MARGIN_DB
    else:
        sigma, margin = sigma_a_from_peaks(echoes.peak), -DYNAMIC_RANGE_DB
    return {'sigma_a': sigma, 'rule': rule, 'margin_db': margin, **echoes.medians()}


def estimate_of_recording(
    recorder: UpdateRecorder, config: MapperConfig, method: str = 'sar'
) -> dict:
    """Return :func:`estimate_sigma_a` of every update ``recorder`` kept, by ``config``'s rule."""
    echoes = RayEchoes.of_recorder(recorder, config.occupancy, config.sar.resolution)
    return estimate_sigma_a(echoes, method, config.occupancy.sigma_a_rule)


def seen_echoes_of_recording(recorder: UpdateRecorder, config: MapperConfig) -> dict | None:
    """
    Return the recent image's echoes over a recorded run: what ``seen_sigma_a`` is set against.

    Its median ray peak and blur [ADC counts] (as :func:`estimate_sigma_a`
    reports the map's) and the rays that read one; a cell of it backs a ray's
    free evidence above ``seen_sigma_a sqrt(2 ln 2)``. None when no update
    read a recent image.
    """
    echoes = RayEchoes.of_recorder(recorder, config.occupancy, config.sar.resolution, 'seen')
    medians = echoes.medians()
    return medians if medians['rays'] else None


def describe(estimate: dict) -> str:
    """One line: the estimate and what it rests on."""
    if estimate['rule'] == 'reference':
        return f"{estimate['sigma_a']:.3g} ADC counts: the reference's sigma = 2 in its units"
    if estimate['rule'] == 'blur':
        basis = (
            f'{estimate["margin_db"]:g} dB above the median blur {estimate["median_blur"]:.3g} '
            f"({BLUR_CELLS} cells in front of each ray's peak)"
        )
    else:
        basis = (
            f'{-estimate["margin_db"]:g} dB below the median ray peak '
            f'{estimate["median_ray_peak"]:.3g}'
        )
    return (
        f'{estimate["sigma_a"]:.3g} ADC counts: the Rayleigh CDF is 1/2 {basis}; '
        f'{estimate["rays"]} rays'
    )


class RayEchoTracker:
    """
    The estimate over a live run: each occupancy update's ray echoes, kept in bounded memory.

    Plugs in where an :class:`~rpm_ros.occupancy.replay.UpdateRecorder` does
    (``Mapper.recorder``), but keeps only the peak and blur of the last
    ``keep`` rays that read an amplitude (at least 13 minutes of one radar at
    10 Hz with 61 rays per update; 8 MB) instead of every amplitude read, so
    the occupancy node can report ``sigma_a`` from the data on /diagnostics.
    Over a run that fits in the window it equals the offline estimate of the
    same updates.
    """

    def __init__(
        self, config: OccupancyConfig, resolution: float, keep: int = 500_000, method: str = 'sar'
    ) -> None:
        self.config, self.resolution, self.method = config, resolution, method
        rule_of(method, config.sigma_a_rule)
        self._recorder = UpdateRecorder()
        self._ring = np.zeros((2, keep))  # peak and blur of echoing rays [ADC counts]
        self._seen = 0  # rays ever added

    def wrap(self, pose: np.ndarray, amplitude_of, count_ok_of, seen_of=None):
        """
        As :meth:`UpdateRecorder.wrap`.

        The previous update's echoes are taken first, its arrays let go.
        """
        self._settle()
        return self._recorder.wrap(pose, amplitude_of, count_ok_of, seen_of)

    def _settle(self) -> None:
        keep = self._ring.shape[1]
        for rec in self._recorder.updates:
            echoes = RayEchoes.of_update(rec, self.config, self.resolution).echoing()
            n = min(len(echoes.peak), keep)
            slots = (self._seen + np.arange(n)) % keep
            self._ring[0, slots], self._ring[1, slots] = echoes.peak[-n:], echoes.blur[-n:]
            self._seen += n
        self._recorder.updates.clear()

    def echoes(self) -> RayEchoes:
        """Return the kept rays' echoes, in no particular order."""
        self._settle()
        n = min(self._seen, self._ring.shape[1])
        return RayEchoes(self._ring[0, :n].copy(), self._ring[1, :n].copy())

    def estimate(self) -> dict | None:
        """
        :func:`estimate_sigma_a` of the kept rays.

        None until the estimate has :data:`MIN_RAYS` rays to rest on.
        """
        try:
            return estimate_sigma_a(self.echoes(), self.method, self.config.sigma_a_rule)
        except ConfigError:
            return None
