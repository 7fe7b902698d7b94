"""
TI cascade calibration (docs/dataset.md).

The ``.mat`` file from a corner-reflector measurement holds ``calibResult``
with ``RangeMat`` (peak range bin of each channel from a 5x interpolated FFT),
``PeakValMat`` (complex peak value of each channel) and ``params``
(``Slope_calib`` [MHz/us], ``Sampling_Rate_sps`` [Hz]). Both matrices are
indexed (TX id 0..11, raw RX 0..15) as TI stores them; channel (0, 0) is the
reference. Per channel the correction is a frequency shift that moves its
peak onto the reference's bin and a complex gain ``PeakValMat[0, 0] /
PeakValMat`` that equalises phase and amplitude.

Where TI's script scales the bin offset by ``slope_calib / slope_data``, we
scale by ``slope_data / slope_calib``: a channel delay ``tau`` puts its beat
at ``slope * tau``, so the offset in bins grows with the data's slope. The two
agree whenever calibration and data share a chirp slope, as they normally do.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rpm_ros.errors import CalibrationError
from rpm_ros.radar.antenna import tx_id_of_slot
from rpm_ros.radar.profile import ChirpProfile, SPEED_OF_LIGHT


CALIB_INTERP = 5  # TI interpolates the calibration FFT 5x
SHAPE = (12, 16)  # (TX id, raw RX)


@dataclass(frozen=True)
class Calibration:
    """Per-channel range-bin peaks and complex peak values, (TX id, raw RX)."""

    range_bins: np.ndarray
    peak_values: np.ndarray
    slope_mhz_us: float
    sample_rate_sps: float
    source: str = '<memory>'

    def __post_init__(self) -> None:
        for name in ('range_bins', 'peak_values'):
            shape = np.shape(getattr(self, name))
            if shape != SHAPE:
                raise CalibrationError(
                    f'{self.source}: '
                    f'calibResult.{"RangeMat" if name == "range_bins" else "PeakValMat"}'
                    f' has shape {shape}, expected {SHAPE} (TX x RX)'
                )
        if not np.all(np.isfinite(self.peak_values)) or np.any(np.abs(self.peak_values) == 0):
            raise CalibrationError(
                f'{self.source}: calibResult.PeakValMat must be finite and non-zero everywhere'
            )
        if self.slope_mhz_us <= 0 or self.sample_rate_sps <= 0:
            raise CalibrationError(
                f'{self.source}: calibResult.params needs Slope_calib > 0 and '
                f'Sampling_Rate_sps > 0, found {self.slope_mhz_us}, {self.sample_rate_sps}'
            )

    def correction(self, profile: ChirpProfile, rx: np.ndarray) -> np.ndarray:
        """Multiplicative correction for a frame, shape (slots, len(rx), samples), complex64."""
        rows = np.array([tx_id_of_slot(s) for s in range(profile.n_tx_slots)])
        bins = self.range_bins[np.ix_(rows, rx)] - self.range_bins[0, 0]
        dbin = (
            bins
            * (self.sample_rate_sps / profile.sample_rate)
            * (profile.slope_mhz_us / self.slope_mhz_us)
        )
        n = np.arange(profile.num_samples)
        freq = np.exp(-2j * np.pi * dbin[..., None] * n / (profile.num_samples * CALIB_INTERP))
        gain = self.peak_values[0, 0] / self.peak_values[np.ix_(rows, rx)]
        return (freq * gain[..., None]).astype(np.complex64)

    def apply(
        self, frame: np.ndarray, profile: ChirpProfile, rx: np.ndarray | None = None
    ) -> np.ndarray:
        """Calibrated copy of ``frame`` (loops, slots, rx, samples); ``rx``: its raw RX indices."""
        rx = np.arange(frame.shape[2]) if rx is None else np.asarray(rx)
        return frame * self.correction(profile, rx)[None]


def load_calibration(path: str | Path) -> Calibration:
    """Read TI's cascade calibration ``.mat``; errors name the file and the field."""
    from scipy.io import loadmat  # scipy is a dependency; imported here to keep start-up light

    path = Path(path)
    if not path.exists():
        raise CalibrationError(f'{path}: calibration file not found')
    try:
        mat = loadmat(path, squeeze_me=True, struct_as_record=False)
    except Exception as exc:  # scipy raises several unrelated types for a bad file
        raise CalibrationError(f'{path}: not a MATLAB .mat file ({exc})') from None
    if 'calibResult' not in mat:
        raise CalibrationError(
            f"{path}: no 'calibResult' variable (found "
            f"{sorted(k for k in mat if not k.startswith('__'))})"
        )
    result = mat['calibResult']
    fields = {name: getattr(result, name, None) for name in ('RangeMat', 'PeakValMat', 'params')}
    missing = [k for k, v in fields.items() if v is None]
    if missing:
        raise CalibrationError(f'{path}: calibResult lacks {missing}')
    params = fields['params']
    try:
        slope, fs = float(params.Slope_calib), float(params.Sampling_Rate_sps)
    except AttributeError as exc:
        raise CalibrationError(f'{path}: calibResult.params lacks a field ({exc})') from None
    return Calibration(
        np.asarray(fields['RangeMat'], dtype=np.float64),
        np.asarray(fields['PeakValMat'], np.complex128),
        slope,
        fs,
        source=str(path),
    )


def write_calibration(path: str | Path, calib: Calibration) -> Path:
    """Write ``calib`` in TI's ``.mat`` layout."""
    from scipy.io import savemat

    path = Path(path)
    savemat(
        path,
        {
            'calibResult': {
                'RangeMat': np.asarray(calib.range_bins, dtype=np.float64),
                'PeakValMat': np.asarray(calib.peak_values, dtype=np.complex128),
                'params': {
                    'Slope_calib': float(calib.slope_mhz_us),
                    'Sampling_Rate_sps': float(calib.sample_rate_sps),
                },
            }
        },
    )
    return path


def calibration_for_errors(
    profile: ChirpProfile,
    gain: np.ndarray,
    phase: np.ndarray,
    delay: np.ndarray,
    reflector_range: float = 5.0,
) -> Calibration:
    """
    Return what an ideal corner-reflector measurement would record for given channel errors.

    ``gain`` [1], ``phase`` [rad] and ``delay`` [s] are (TX id, raw RX)
    arrays; the reflector sits at ``reflector_range`` [m] (two-way delay
    ``2 R / c``). The peak bin and complex peak follow the signal model of
    docs/method.md, with the FFT time origin at the first sample.
    """
    tau = 2.0 * reflector_range / SPEED_OF_LIGHT + np.asarray(delay, dtype=np.float64)
    bins = profile.slope * tau * profile.num_samples * CALIB_INTERP / profile.sample_rate
    peak = np.asarray(gain) * np.exp(
        1j * (np.asarray(phase) + 2 * np.pi * profile.first_sample_freq * tau)
    )
    return Calibration(bins, peak, profile.slope_mhz_us, profile.sample_rate)
