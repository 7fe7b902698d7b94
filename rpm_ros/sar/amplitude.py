"""
The normalised SAR amplitude that the Rayleigh model reads (docs/method.md).

A cell's SAR sum ``M`` adds ``Mn`` contributions (chirp-channels). The Rayleigh
CDF ``R = 1 - exp(-A^2 / (2 sigma_a^2))`` asks how unlikely ``A`` is as noise,
which means something only if noise gives ``A`` one distribution, whatever
the cell's count. Receiver noise adds up incoherently: ``|M|`` of a noise-only
cell is Rayleigh with a scale that grows as ``sqrt(Mn)``.

- ``mean``, the paper's ``A = |M| / (Mn + 1)``, the mean contribution: a
  reflector reads its own amplitude at any count, but the noise scale falls
  as ``1 / sqrt(Mn)``, so a cell seen by few frames (the start of a run, a
  wall seen from one leg of a loop) reads brighter noise and blur against
  the same ``sigma_a`` than one seen by many, and a wall that many frames
  saw without an echo is diluted towards zero.
- ``noise`` (default), ``A = |M| / sqrt((Mn + 1) n_f)`` with ``n_f`` the
  chirp-channels one frame adds: noise reads the same Rayleigh scale as
  one frame's mean image at every count, and a reflector's amplitude grows
  as the square root of the frames that focused it (the coherent gain of
  the synthetic aperture). At one frame's count the two nearly agree.
  With radars of different chirp configurations in one map, ``n_f`` is
  that of the frame whose update reads the cell; the pictures (``sar.png``,
  ``/sar_image``, ``map.npz``'s ``sar_amplitude``) take the largest configured.

Cells with ``Mn <= min_count`` read 0 (the paper: too few contributions).
"""

from __future__ import annotations

import numpy as np


NORMALISATIONS = ('noise', 'mean')


def normalised_amplitude(
    magnitude: np.ndarray,
    count: np.ndarray,
    min_count: float,
    frame_count: float,
    normalisation: str = 'noise',
) -> np.ndarray:
    """
    Return ``A`` [ADC counts] from ``|M|`` [ADC counts] and ``Mn`` per cell, as the module says.

    ``min_count``: cells with ``Mn`` at or below it read 0; ``frame_count``:
    the contributions one frame adds to a cell (``n_f``, chirp-channels), used by ``noise``.
    """
    magnitude, count = np.asarray(magnitude, np.float64), np.asarray(count, np.float64)
    if normalisation == 'mean':
        scale = count + 1.0
    elif normalisation == 'noise':
        if not frame_count > 0:
            raise ValueError(
                f"the 'noise' normalisation needs a frame's contributions > 0, found {frame_count}"
            )
        scale = np.sqrt((count + 1.0) * frame_count)
    else:
        raise ValueError(
            f'amplitude normalisation must be one of {NORMALISATIONS}, found {normalisation!r}'
        )
    return np.where(count > min_count, magnitude / scale, 0.0)


class AmplitudeSource:
    """
    A SAR map as the occupancy update reads it: ``|M|`` (:meth:`magnitude_of`) and ``Mn``.

    ``count`` is the ``Mn`` layer; :class:`~rpm_ros.sar.sar_map.SarMap` and the occupancy node's
    :class:`~rpm_ros.sar.sar_map.AmplitudeCopy` are the two kinds.
    """

    count = None  # TiledLayer of Mn, set by each kind
    STATE: dict[str, str] = {}  # its layers in a state file: name there -> attribute

    def magnitude_of(self, ix: np.ndarray, iy: np.ndarray, groups) -> np.ndarray:
        """Return ``|M|`` of the cells [ADC counts x contributions]; ``groups``: their tiles."""
        raise NotImplementedError

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Return the layers as the arrays of a state file, under the names of :attr:`STATE`."""
        out = {}
        for name, attribute in self.STATE.items():
            out.update(getattr(self, attribute).to_arrays(name))
        return out

    def load_arrays(self, arrays) -> None:
        """Restore the layers from a state file's arrays (:meth:`to_arrays`)."""
        for name, attribute in self.STATE.items():
            getattr(self, attribute).load_arrays(arrays, name)

    def normalised_amplitude(
        self,
        ix: np.ndarray,
        iy: np.ndarray,
        min_count: float,
        frame_count: float,
        normalisation: str,
    ) -> np.ndarray:
        """Return ``A`` of the cells (:func:`normalised_amplitude`); 0 at ``Mn <= min_count``."""
        groups = self.count.groups(ix, iy)
        return normalised_amplitude(
            self.magnitude_of(ix, iy, groups),
            self.count.get(ix, iy, groups),
            min_count,
            frame_count,
            normalisation,
        )
