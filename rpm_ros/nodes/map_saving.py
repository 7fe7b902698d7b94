"""
Saving what the occupancy node has mapped: the map and the whole mapper state, and resuming.

With the state service's answer and the resume log's line both nodes share.

:class:`MapSaving` is the part of :class:`~rpm_ros.nodes.occupancy.OccupancyMapper` that writes
the map (YAML + PGM + npz, :func:`rpm_ros.io.map_files.save_map_folder`: atomic, keeping the maps
it replaces) on ``~/save_map``, on shutdown and every ``autosave_period``; writes the state
(:mod:`rpm_ros.mapper_state`: this node's log-odds, recent images, focus queue and copy of
``|M|`` and ``Mn``, and ``M`` and ``Mn`` as the SAR node's part) on ``~/save_state`` and with
each autosave; and resumes from a state (``resume_from``). A saved map has the focus queue's
pending updates applied to a copy; the live map goes on unharmed.
"""

from __future__ import annotations

from pathlib import Path
import threading
import time
import warnings

from rpm_ros.errors import RpmError
from rpm_ros.io import map_files
from rpm_ros.node_config import STATE_HOME


class NothingMapped(RpmError):
    """A save asked for before any update reached the map: the folder is left as it is."""


def answer_save_state(response, save_state, logger):
    """
    Answer a ``~/save_state`` request (std_srvs/Trigger) of either node with ``save_state()``.

    Success names the file written; a failure (a file error, or a state that cannot be written)
    says why, in the response and in the log, and the node goes on.
    """
    try:
        response.success, response.message = True, f'saved {save_state()}'
    except (OSError, RpmError) as exc:
        response.success, response.message = False, f'could not save the state: {exc}'
        logger.error(response.message)
    return response


def skipped_up_to(stamps: dict) -> str:
    """Return the resume log's end: which frames, up to each radar's stamp [s], are skipped."""
    return (
        'frames up to '
        + ', '.join(f'{r} {t:.3f} s' for r, t in sorted(stamps.items()))
        + ' are skipped'
    )


class MapSaving:
    """
    Saving, autosaving and resuming, for the occupancy node.

    Reads the node's ``params``, ``config``, ``map_lock``, ``occupancy``, ``replica``,
    ``amplitudes``, ``frames``, ``last_stamps``, ``revision`` and ``diag``; keeps ``saved``,
    ``autosaved_into``, ``autosaved_revision``, ``autosaving``, ``sar_part`` and
    ``resumed_stamps``.
    """

    def save_folder(self) -> Path:
        """Return ``save_dir``, ``~`` expanded, absolute."""
        return Path(self.params['save_dir']).expanduser().resolve()

    def autosave_state_folder(self) -> Path:
        """Return where the autosave writes the state: ``state_dir``, else ``<save_dir>/state``."""
        if self.params['state_dir']:
            return Path(self.params['state_dir']).expanduser().resolve()
        return self.save_folder() / 'state'

    def save(self, folder: str | None = None, autosave: bool = False) -> Path:
        """
        Write YAML + PGM + npz into ``folder`` (default ``save_dir``); return the YAML's path.

        The map with the focus queue's pending updates applied to a copy
        (:meth:`FocusDelayedOccupancy.grid_flushed`), so a map saved mid-run holds every frame
        seen so far and the live map goes on unharmed. Atomic, keeping ``keep_maps`` maps it
        replaced (an autosave replaces this run's last autosave in place); raises
        :class:`NothingMapped` (the folder untouched) while no update has reached the map.
        """
        out = Path(folder).expanduser().resolve() if folder else self.save_folder()
        with self.map_lock:
            grid = self.occupancy.grid_flushed()
        return self._write_map(grid, out, autosave)

    def _write_map(self, grid, out: Path, autosave: bool) -> Path:
        if not grid.known.any():
            raise NothingMapped(
                f'nothing mapped yet (no SAR update reached the map): {out} left as it is'
            )
        rotate = not (autosave and self.autosaved_into == out)
        path = map_files.save_map_folder(
            grid,
            out,
            self.config.export.occupied,
            self.config.export.free,
            self.params['keep_maps'] if rotate else 0,
        )
        self.autosaved_into = out if autosave else None
        self.saved = True
        if self.context.ok():
            self._publish(
                force=True, grid=grid
            )  # /map now says what the file says, until the map changes
        return path

    def _state_parts(self) -> dict:
        """Return the state's parts as arrays (under the map's lock): this node's, ``M`` too."""
        from rpm_ros.mapper_state import OCCUPANCY_FILE, SAR_FILE, state_arrays

        parts = {OCCUPANCY_FILE: 'occupancy', **({SAR_FILE: 'sar'} if self.sar_part else {})}
        return {
            name: state_arrays(
                self.config,
                self.last_stamps,
                sar=self.replica,
                frames=self.frames,
                occupancy=self.occupancy,
                copy=self.amplitudes,
                odometry_frame=self.occupancy.odometry_frame,
                part=part,
            )
            for name, part in parts.items()
        }

    def save_state(self, folder: str | None = None) -> Path:
        """
        Write the state into ``folder``; return the absolute path of this node's part.

        ``folder`` defaults to ``state_dir`` (:data:`STATE_HOME` where that is empty). This node's
        part (the log-odds, the recent images, the focus queue and its copy of ``|M|`` and ``Mn``)
        and, written at the same frame, ``M`` and ``Mn`` as the SAR node's part, which this node
        keeps from the updates (not where it was resumed from a state without them).
        """
        from rpm_ros.mapper_state import OCCUPANCY_FILE, write_states

        folder = Path(folder or self.params['state_dir'] or STATE_HOME).expanduser().resolve()
        with self.map_lock:
            parts = self._state_parts()
        write_states(folder, parts)
        return folder / OCCUPANCY_FILE

    def autosave(self) -> None:
        """Start saving the map and the state in a thread of its own, unless one is saving."""
        if self.revision == self.autosaved_revision:
            return  # nothing new since the last autosave: what is on disk stays
        if self.autosaving is not None and self.autosaving.is_alive():
            return
        self.autosaving = threading.Thread(target=self._autosave, name='autosave', daemon=True)
        self.autosaving.start()

    def _autosave(self) -> None:
        """Save the map and the whole state; only the copying holds the map's lock."""
        from rpm_ros.mapper_state import write_states

        start = time.monotonic()
        try:
            with self.map_lock:
                revision = self.revision
                grid = self.occupancy.grid_flushed()
                parts = self._state_parts()
            path = self._write_map(grid, self.save_folder(), autosave=True)
            state = self.autosave_state_folder()
            write_states(state, parts)
        except NothingMapped:
            return
        except Exception as exc:  # a failed save must not end the node: the next one tries again
            self.diag.count('autosave_failed')
            self.get_logger().error(f'autosave failed: {exc}', throttle_duration_sec=60.0)
            return
        self.autosaved_revision = revision
        self.diag.count('autosaved')
        self.get_logger().info(
            f'autosaved {path} and the state in {state} ({time.monotonic() - start:.2f} s)',
            throttle_duration_sec=600.0,
        )

    def _resume(self, source: str) -> None:
        from rpm_ros.mapper_state import load_state, OCCUPANCY_FILE, SAR_FILE

        path = Path(source).expanduser()
        if path.is_dir() and not (path / SAR_FILE).is_file():
            path = path / OCCUPANCY_FILE
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter('always')
            meta = load_state(
                path, self.config, sar=self.replica, occupancy=self.occupancy, copy=self.amplitudes
            )
        self.frames.update(meta['stats']['frames'])
        for w in caught:
            self.get_logger().warning(str(w.message))
        self.sar_part = 'sar_sum' in meta['layers'] or path.is_dir()
        own = meta.get('part_stamps', {}).get('occupancy', meta['last_stamps'])
        self.last_stamps.update(own)
        self.resumed_stamps = dict(own)
        self.mark_changed()
        self.get_logger().info(
            f'resumed from {path}: {meta["stats"]["occupancy_updates"]} occupancy updates '
            f'and {sum(len(q) for q in meta["queues"].values())} waiting for their focus; '
            'the updates of ' + skipped_up_to(self.resumed_stamps)
        )

    def _save_state_srv(self, request, response):
        return answer_save_state(response, self.save_state, self.get_logger())

    def _save_srv(self, request, response):
        try:
            path = self.save()
            response.success, response.message = True, f'saved {path}'
        except NothingMapped as exc:
            response.success, response.message = False, str(exc)
            self.get_logger().warning(response.message)
        except OSError as exc:
            response.success, response.message = (
                False,
                f'could not save into {self.save_folder()}: {exc}; the map there is as it was',
            )
            self.get_logger().error(response.message)
        return response
