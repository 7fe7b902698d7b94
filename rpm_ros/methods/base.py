"""
The interface every mapping method offers: frames with their poses in, an occupancy map out.

The offline mapper (:mod:`rpm_ros.offline`), ``compare``, ``tune`` and ``batch`` drive each method
through it alone; :mod:`rpm_ros.methods` finds a method by name. A frame goes in two steps, so
the heavy work of the next frames can run while one is committed:

- :meth:`MappingMethod.prepare` does what reads no map (SAR: back-project the frame); frames may
  be prepared in several threads at once;
- :meth:`MappingMethod.commit` puts a prepared frame into the map, in stamp order, and runs the
  updates that are due (SAR: the frame two back, the focus delay).

:meth:`~MappingMethod.flush` runs what is still queued at the end, :meth:`~MappingMethod.grid`
gives the map.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np
from rpm_ros.config import MapperConfig
from rpm_ros.errors import ConfigError
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.radar.setup import RadarSetup
from rpm_ros.stage_times import StageTimes


@dataclass
class MapperStats:
    """Frames taken per radar, and occupancy updates made."""

    frames: dict = field(default_factory=dict)
    occupancy_updates: int = 0


@dataclass(frozen=True)
class RawFrame:
    """A frame as :meth:`MappingMethod.prepare` leaves it for a method that prepares nothing."""

    radar: str
    frame: np.ndarray
    poses: np.ndarray


class MappingMethod:
    """
    One mapping method for any number of radars; subclasses say what they are in class fields.

    ``name``: as ``--method`` names it (:data:`rpm_ros.methods.METHODS`). ``takes_iq``: frames
    may come as int16 I/Q pairs (the range FFT reads them as recorded). ``records_updates``: its
    occupancy update is the Rayleigh one that an
    :class:`~rpm_ros.occupancy.replay.UpdateRecorder` can keep (and replay with another
    ``sigma_a``). ``uses_sigma``: it reads ``occupancy.sigma_a``; :meth:`own_sigma`: the value
    its reference fixes, which ``--sigma-a auto`` takes instead of an estimate. A method with a
    state to resume from overrides :meth:`save_state` and :meth:`load_state`.
    """

    name: ClassVar[str] = ''
    takes_iq: ClassVar[bool] = False
    records_updates: ClassVar[bool] = False
    uses_sigma: ClassVar[bool] = True
    recorder = None  # where records_updates: what every update reads, when set

    def __init__(
        self, config: MapperConfig, radars: list[RadarSetup], stages: StageTimes | None = None
    ) -> None:
        self.config = self.configured(config)
        self.radars = {r.name: r for r in radars}
        self.stages = stages or StageTimes()  # where each frame's time goes
        self._stats = MapperStats(dict.fromkeys(self.radars, 0))

    @classmethod
    def configured(cls, config: MapperConfig) -> MapperConfig:
        """Return the configuration this method maps with, given the caller's (the same here)."""
        return config

    @classmethod
    def own_sigma(cls, setups: list[RadarSetup]) -> float | None:
        """Return the ``sigma_a`` [ADC counts] the method fixes; None: estimated from the run."""
        return None

    @property
    def stats(self) -> MapperStats:
        """Return the frames taken per radar and the occupancy updates made."""
        return self._stats

    # -- frames in -------------------------------------------------------------------------------

    def prepare(
        self, radar: str, frame: np.ndarray, poses: np.ndarray, threads: int | None = None
    ):
        """
        Return the frame made ready for :meth:`commit`; no map is read or changed.

        ``poses``: world_T_radar (loops, slots, 4, 4) at each chirp; ``threads``: the cores this
        frame may use. The default does nothing yet (:class:`RawFrame`).
        """
        return RawFrame(radar, frame, poses)

    def commit(self, prepared) -> None:
        """Put a :meth:`prepare`-d frame into the map and run the updates that are due."""
        raise NotImplementedError

    def integrate(self, radar: str, frame: np.ndarray, poses: np.ndarray) -> None:
        """Map one frame: :meth:`prepare`, then :meth:`commit`."""
        self.commit(self.prepare(radar, frame, poses))

    def flush(self) -> None:
        """Run every update still waiting (the end of a run). Nothing by default."""

    # -- the map out -----------------------------------------------------------------------------

    def grid(self) -> GridMap:
        """Return the occupancy map over the export window."""
        raise NotImplementedError

    def amplitude_window(
        self, ix0: int, iy0: int, width: int, height: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the SAR amplitude and ``Mn`` over a window of cells (rows = y); 0 without SAR."""
        return np.zeros((height, width)), np.zeros((height, width))

    def outputs(self) -> dict:
        """Return what the method adds to a map folder: ``{file name: arrays}`` (none here)."""
        return {}

    def run_stats(self) -> dict:
        """Return what the method adds to a run's ``stats.json`` (SAR: its kernel; none here)."""
        return {}

    @property
    def sar_bytes(self) -> int:
        """Return the bytes the SAR sum ``M`` takes (0 without SAR)."""
        return 0

    # -- state -----------------------------------------------------------------------------------

    def save_state(self, path: str | Path, last_stamps: dict[str, float]) -> Path:
        """Write the whole state to ``path`` (.npz), so that a later run can resume; the path."""
        raise ConfigError(f"--save-state saves a SAR map's state; method {self.name!r} has none")

    def load_state(self, path: str | Path) -> dict:
        """Restore a state saved by :meth:`save_state` into this fresh method; its header."""
        raise ConfigError(
            f'--resume continues a SAR map; method {self.name!r} has no state to resume'
        )
