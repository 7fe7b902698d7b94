"""
No map is ever lost.

Saves are atomic and keep what they replace, an empty map never overwrites a good one, a failed
save says so, and an autosaved state resumes to the map of an unbroken run.
"""

import numpy as np
import pytest
from ros_helpers import (  # noqa: F401 (ros: rclpy context)
    map_frames, noise_frames, ros, sar_and_occupancy,
)
from rpm_ros.io import map_files
from std_srvs.srv import Trigger


def _save(occ) -> Trigger.Response:
    return occ._save_srv(None, Trigger.Response())


def test_a_save_with_nothing_mapped_leaves_the_saved_map_as_it_was(tmp_path):
    sar, occ = sar_and_occupancy({'save_dir': str(tmp_path / 'maps')})
    map_frames(sar, occ, noise_frames(4))
    assert _save(occ).success
    before = {f.name: f.read_bytes() for f in (tmp_path / 'maps').iterdir() if f.is_file()}
    _, fresh = sar_and_occupancy({'save_dir': str(tmp_path / 'maps')})  # a restart: nothing mapped
    reply = _save(fresh)
    assert not reply.success and 'nothing mapped' in reply.message
    assert 'left as it is' in reply.message
    fresh.shutdown()  # Ctrl-C with nothing mapped
    after = {f.name: f.read_bytes() for f in (tmp_path / 'maps').iterdir() if f.is_file()}
    assert after == before and len(before['map.pgm']) > 100
    for n in (sar, occ, fresh):
        n.destroy_node()


def test_each_save_keeps_the_maps_it_replaces(tmp_path):
    sar, occ = sar_and_occupancy({'save_dir': str(tmp_path), 'keep_maps': 2})
    saved = []
    for first in (0, 3, 6, 9):
        map_frames(sar, occ, noise_frames(3, first))
        assert _save(occ).success
        saved.append(map_files.read_npz(tmp_path / 'map.npz'))
    newest, *older = saved[::-1]
    for a, b in ((newest, older[0]), (older[0], older[1])):  # the radar moved on: each differs
        assert np.isfinite(a.probability).sum() > np.isfinite(b.probability).sum()
    for path, expected in (
        (tmp_path, newest),
        (tmp_path / 'previous' / '1', older[0]),
        (tmp_path / 'previous' / '2', older[1]),
    ):
        np.testing.assert_array_equal(
            map_files.read_npz(path / 'map.npz').probability, expected.probability
        )
        assert map_files.read_map_server(path / 'map.yaml').shape == expected.shape
    assert not (tmp_path / 'previous' / '3').exists()  # keep_maps 2
    for n in (sar, occ):
        n.destroy_node()


def test_a_failed_save_says_so_and_leaves_the_previous_map_whole(tmp_path, monkeypatch):
    sar, occ = sar_and_occupancy({'save_dir': str(tmp_path)})
    map_frames(sar, occ, noise_frames(3))
    assert _save(occ).success
    before = {f.name: f.read_bytes() for f in tmp_path.iterdir() if f.is_file()}
    map_frames(sar, occ, noise_frames(3, 3))

    def disk_full(*args, **kwargs):
        raise OSError(28, 'No space left on device')

    monkeypatch.setattr(np, 'savez_compressed', disk_full)  # the PGM and YAML got written
    said = []
    monkeypatch.setattr(occ.get_logger(), 'error', lambda m, **k: said.append(m))
    reply = _save(occ)
    assert not reply.success and 'No space left on device' in reply.message
    assert 'as it was' in reply.message and said == [reply.message]
    after = {f.name: f.read_bytes() for f in tmp_path.iterdir() if f.is_file()}
    assert after == before and not (tmp_path / '.saving').exists()
    for n in (sar, occ):
        n.destroy_node()


def test_save_state_without_a_state_dir_replies_the_absolute_path_it_wrote(
    tmp_path, monkeypatch
):
    monkeypatch.setenv('HOME', str(tmp_path / 'home'))
    monkeypatch.chdir(tmp_path)
    sar, occ = sar_and_occupancy({})
    map_frames(sar, occ, noise_frames(3))
    for node, name in ((occ, 'occupancy_state.npz'), (sar, 'sar_state.npz')):
        reply = node._save_state_srv(None, Trigger.Response())
        path = tmp_path / 'home' / '.ros' / 'rpm_ros' / 'state' / name
        assert reply.success and reply.message == f'saved {path}' and path.is_file()
    assert not list(tmp_path.glob('*.npz'))  # nothing in the working directory
    for n in (sar, occ):
        n.destroy_node()


def test_the_default_save_dir_is_in_ros_home_not_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.setenv('HOME', str(tmp_path / 'home'))
    monkeypatch.chdir(tmp_path)
    sar, occ = sar_and_occupancy({})
    map_frames(sar, occ, noise_frames(3))
    assert _save(occ).message == f'saved {tmp_path}/home/.ros/rpm_ros/maps/map.yaml'
    for n in (sar, occ):
        n.destroy_node()


def test_an_autosaved_state_resumes_to_the_map_of_an_unbroken_run(tmp_path):
    # the unbroken run: 12 frames
    sar, occ = sar_and_occupancy({'save_dir': str(tmp_path / 'whole')})
    map_frames(sar, occ, noise_frames(12))
    whole = occ.occupancy.grid_flushed()
    # the broken one: the autosave after frame 7, then two more frames lost with the process
    sar1, occ1 = sar_and_occupancy({'save_dir': str(tmp_path / 'broken')})
    map_frames(sar1, occ1, noise_frames(7))
    occ1.autosave()
    occ1.autosaving.join()  # the autosave writes in a thread of its own
    map_frames(sar1, occ1, noise_frames(2, 7))
    state = tmp_path / 'broken' / 'state'
    assert {p.name for p in state.iterdir()} == {'sar_state.npz', 'occupancy_state.npz'}
    assert (tmp_path / 'broken' / 'map.yaml').is_file()
    # the restart replays every frame: those in the state are skipped
    sar2, occ2 = sar_and_occupancy({'resume_from': str(state)}, {'resume_from': str(state)})
    np.testing.assert_array_equal(  # the occupancy node's M is the SAR node's, bit for bit
        sar2.integration.sar.sum.get(*_cells(sar1)), _sar_after(7).sum.get(*_cells(sar1))
    )
    map_frames(sar2, occ2, noise_frames(12))
    assert sar2.diag.counts['skipped_in_state'] == 7
    resumed = occ2.occupancy.grid_flushed()
    assert resumed.shape == whole.shape and resumed.origin == whole.origin
    np.testing.assert_array_equal(resumed.probability, whole.probability)
    for n in (sar, occ, sar1, occ1, sar2, occ2):
        n.destroy_node()


def _cells(sar):
    """Every cell of ``sar``'s map so far: (ix, iy)."""
    keys = sorted(sar.integration.sar.count.tiles)
    tile = sar.integration.sar.count.tile
    ix, iy = np.meshgrid(np.arange(tile), np.arange(tile), indexing='ij')
    return (
        np.concatenate([kx * tile + ix.ravel() for kx, _ in keys]),
        np.concatenate([ky * tile + iy.ravel() for _, ky in keys]),
    )


def _sar_after(frames: int):
    """Return the SAR map of a SAR node that back-projected the first ``frames`` frames."""
    sar, occ = sar_and_occupancy({})
    map_frames(sar, occ, noise_frames(frames))
    sar_map = sar.integration.sar
    sar.destroy_node()
    occ.destroy_node()
    return sar_map


@pytest.mark.parametrize('period', [-1.0])
def test_a_negative_autosave_period_is_refused_by_name(period):
    from rpm_ros.errors import ConfigError

    with pytest.raises(
        ConfigError, match=r'autosave_period: expected a value in \[0.0, 86400.0\] s, found -1'
    ):
        sar_and_occupancy({'autosave_period': period})
