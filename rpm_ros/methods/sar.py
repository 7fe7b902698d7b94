"""
``sar``, the method (docs/method.md): incremental SAR back-projection, focus-delayed occupancy.

:class:`~rpm_ros.sar.integration.SarIntegration` sums every frame into ``M`` and ``Mn``;
:class:`~rpm_ros.occupancy.focus.FocusDelayedOccupancy` updates the log-odds of each frame once
the frames after it are in.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
from rpm_ros import mapper_state
from rpm_ros.config import MapperConfig
from rpm_ros.methods.base import MapperStats, MappingMethod
from rpm_ros.occupancy.focus import FocusDelayedOccupancy
from rpm_ros.occupancy.grid_map import GridMap
from rpm_ros.radar.setup import RadarSetup
from rpm_ros.sar.integration import ProjectedFrame, SarIntegration
from rpm_ros.stage_times import StageTimes


class SarMethod(MappingMethod):
    """SAR integration of any number of radars, and the focus-delayed occupancy update."""

    name = 'sar'
    takes_iq = True
    records_updates = True

    def __init__(
        self, config: MapperConfig, radars: list[RadarSetup], stages: StageTimes | None = None
    ) -> None:
        super().__init__(config, radars, stages)
        self.integration = SarIntegration(self.config, radars, self.stages)
        self.occupancy = FocusDelayedOccupancy(self.config, self.integration.sar, self.stages)

    @property
    def stats(self) -> MapperStats:
        """Return the frames in ``M`` per radar and the occupancy updates made."""
        return MapperStats(self.integration.frames, self.occupancy.updates)

    @property
    def recorder(self):
        """Return what keeps every occupancy update's reads (the occupancy half's)."""
        return self.occupancy.recorder

    @recorder.setter
    def recorder(self, value) -> None:
        self.occupancy.recorder = value

    def prepare(
        self, radar: str, frame: np.ndarray, poses: np.ndarray, threads: int | None = None
    ) -> ProjectedFrame:
        """Return the frame back-projected (:meth:`SarIntegration.project`); ``M`` untouched."""
        return self.integration.project(radar, frame, poses, threads)

    def commit(self, prepared: ProjectedFrame) -> None:
        """Add the frame to ``M`` and queue its occupancy update (the one two frames back runs)."""
        self.integration.add(prepared)
        self.occupancy.queue(prepared)

    def flush(self) -> None:
        """Run every queued occupancy update (the end of a run): no frame is lost."""
        self.occupancy.flush()

    def grid(self) -> GridMap:
        """Return the occupancy map over the export window."""
        return self.occupancy.grid()

    def amplitude_window(
        self, ix0: int, iy0: int, width: int, height: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Return the SAR amplitude and ``Mn`` over a window of cells (rows = y)."""
        return self.integration.amplitude_window(ix0, iy0, width, height)

    def run_stats(self) -> dict:
        """Return the kernel that back-projected: native (C), grouped, compiled or eager."""
        return {'kernel': self.integration.sar.kernel}

    @property
    def sar_bytes(self) -> int:
        """Return the bytes the SAR sum ``M`` takes."""
        return self.integration.sar.sum.nbytes

    def save_state(self, path: str | Path, last_stamps: dict[str, float]) -> Path:
        """Write ``M``, ``Mn``, the occupancy and the frames waiting to ``path`` (.npz)."""
        return mapper_state.save_state(
            path,
            self.config,
            last_stamps,
            sar=self.integration.sar,
            frames=self.integration.frames,
            occupancy=self.occupancy,
        )

    def load_state(self, path: str | Path) -> dict:
        """Restore a state file or folder of parts (:func:`rpm_ros.mapper_state.load_state`)."""
        meta = mapper_state.load_state(
            path, self.config, sar=self.integration.sar, occupancy=self.occupancy
        )
        self.integration.frames.update(meta['stats']['frames'])
        return meta


# the paper's update as it wrote it: none of rpm_ros's rules, its amplitude, update weight 1
PAPER_OCCUPANCY = {
    'free_needs_return': False,
    'ray_peaks_only': False,
    'wide_occlusion': False,
    'amplitude_normalisation': 'mean',
    'update_weight': 1.0,
}


class PaperSarMethod(SarMethod):
    """
    ``sar-paper``: SAR as the paper wrote it, beside ``sar`` with rpm_ros's own rules.

    The same back-projection and focus delay; the occupancy update without ``free_needs_return``,
    ``ray_peaks_only`` and ``wide_occlusion``, with the paper's amplitude ``|M| / (Mn + 1)``
    (``amplitude_normalisation: mean``) and an update weight of 1 (:data:`PAPER_OCCUPANCY`).
    ``sigma_a`` stays the caller's: the paper's value does not carry over to these units.
    """

    name = 'sar-paper'

    @classmethod
    def configured(cls, config: MapperConfig) -> MapperConfig:
        """Return ``config`` with the paper's occupancy update (:data:`PAPER_OCCUPANCY`)."""
        return replace(config, occupancy=replace(config.occupancy, **PAPER_OCCUPANCY))
