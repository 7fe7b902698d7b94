"""
A raw frame as the cascade's chips recorded it, read where it lies.

Each MMWCAS chip records its own four RX: per chirp (loop, then TX slot), per ADC sample, the
four RX's I/Q pairs side by side (docs/mmwcas.md). :class:`ChipFrame` holds one frame's views
of the four chips' recordings (memory-mapped by :class:`~rpm_ros.radar.capture.Capture`, no
copy) and stands for the frame in the int16 I/Q form ``(loops, slots, rx, samples, 2)``, rx =
``4 * chip + local RX``: the range FFT reads it in place
(:func:`rpm_ros.radar.range_fft.range_spectrum`), anything else takes :meth:`ChipFrame.iq`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np


@dataclass(frozen=True)
class ChipFrame:
    """
    One frame: ``chips[k]`` is chip k's part, int16 (loops, slots, samples, 4 rx, 2), read-only.

    Looks like the int16 I/Q frame it stands for (``shape``, ``dtype``, ``ndim``; ``np.asarray``
    gives the copy :meth:`iq` makes).
    """

    chips: tuple[np.ndarray, ...]
    dtype: ClassVar[np.dtype] = np.dtype('<i2')
    ndim: ClassVar[int] = 5

    def __post_init__(self) -> None:
        shapes = {c.shape for c in self.chips}
        if (
            not self.chips
            or len(shapes) != 1
            or any(c.dtype != self.dtype or c.ndim != 5 or c.shape[3:] != (4, 2)
                   for c in self.chips)
        ):
            raise ValueError(
                'ChipFrame: expected one or more chips of int16 (loops, slots, samples, 4, 2), '
                f'found {[(c.dtype.str, c.shape) for c in self.chips]}'
            )

    @property
    def shape(self) -> tuple[int, int, int, int, int]:
        """(loops, slots, rx, samples, 2) of the frame it stands for."""
        loops, slots, samples = self.chips[0].shape[:3]
        return (loops, slots, 4 * len(self.chips), samples, 2)

    def iq(self) -> np.ndarray:
        """
        Return the frame as C-contiguous int16 I/Q, shape (loops, slots, rx, samples, 2).

        One copy per chip, each I/Q pair moved as one 32-bit unit.
        """
        out = np.empty(self.shape, dtype=self.dtype)
        pairs = out.view('<i4')[..., 0]  # (loops, slots, rx, samples)
        for k, words in enumerate(self.chips):
            pairs[:, :, 4 * k: 4 * k + 4] = words.view('<i4')[..., 0].transpose(0, 1, 3, 2)
        return out

    def __array__(self, dtype=None, copy=None) -> np.ndarray:
        """Return :meth:`iq` (as ``dtype``), for code that takes arrays."""
        out = self.iq()
        return out if dtype is None else out.astype(dtype, copy=False)
