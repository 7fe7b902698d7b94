"""
The nodes' parameters, refused by name or applied while running, and their saved state.

A restarted graph starts from what was saved; no map is lost.
"""

import time

import numpy as np

import pytest
from rclpy.parameter import Parameter
from ros_helpers import EXTRINSIC, PROFILE, ros  # noqa: F401 (ros: rclpy context)
from rpm_ros.errors import ConfigError
from rpm_ros.io.radar_frames import chirp_config_json
from rpm_ros.nodes.messages import poses_to_msg, sar_update_msg, to_time
from std_msgs.msg import String
from std_srvs.srv import Trigger


def test_an_unknown_parameter_is_refused_by_name():
    from rpm_ros.nodes.sar import SarBackprojection

    with pytest.raises(ConfigError, match='unknown parameter.*sar.fov_degs'):
        SarBackprojection(parameter_overrides=EXTRINSIC + [Parameter('sar.fov_degs', value=45.0)])


def test_the_map_is_in_the_odometry_frame_unless_a_frame_is_named():
    from rpm_ros.config import ExportConfig
    from rpm_ros.nodes.occupancy import OccupancyMapper
    from rpm_ros.occupancy.export import map_frame

    assert map_frame(ExportConfig()) == 'camera_init'  # before any pose: FAST-LIO's frame
    assert map_frame(ExportConfig(), 'odom') == 'odom'
    assert (
        map_frame(ExportConfig(frame_id='map'), 'odom') == 'map'
    )  # a user who publishes map -> odom
    node = OccupancyMapper(parameter_overrides=EXTRINSIC)
    node.occupancy.odometry_frame = 'odom'  # what the chirp poses said
    grid, msg, _ = node.grid_message()
    assert grid.frame_id == msg.header.frame_id == 'odom'
    node.destroy_node()


def test_ros2_param_set_is_refused_with_its_reason_or_applied_while_the_node_runs(tmp_path):
    from rclpy.parameter import Parameter as P
    from rpm_ros.nodes.occupancy import OccupancyMapper
    from rpm_ros.nodes.sar import SarBackprojection

    node = OccupancyMapper(parameter_overrides=EXTRINSIC)
    refused = node.set_parameters([P('occupancy.fov_deg', value=30.0)])[0]
    assert not refused.successful and 'read-only' in refused.reason
    assert node.describe_parameter('occupancy.fov_deg').additional_constraints.startswith(
        'fixed once the node runs'
    )
    assert node.config.occupancy.fov_deg == 15.0
    assert node.set_parameters([P('occupancy.sigma_a', value=70.0)])[0].successful
    assert (
        node.config.occupancy.sigma_a == node.occupancy.logodds.config.sigma_a == 70.0
    )  # the updates use it
    assert not node.set_parameters([P('occupancy.sigma_a', value=-1.0)])[
        0
    ].successful  # its range still holds
    assert node.set_parameters([P('publish_period', value=0.25)])[0].successful
    node.changed, node.published_at = True, time.monotonic()
    assert 0.2 < node.publish_wait() <= 0.25  # a changed map waits the new period
    assert not node.set_parameters([P('publish_period', value=0.0)])[0].successful
    assert node.set_parameters([P('save_dir', value=str(tmp_path / 'maps'))])[0].successful
    reply = node._save_srv(None, Trigger.Response())  # nothing mapped: the new folder is named
    assert not reply.success and f'{tmp_path / "maps"} left as it is' in reply.message
    node.destroy_node()
    sar = SarBackprojection(
        parameter_overrides=EXTRINSIC + [Parameter('sar.backend', value='eager')]
    )
    assert not sar.set_parameters([P('sar.backend', value='exact')])[0].successful
    assert (
        sar.set_parameters([P('image_period', value=0.0)])[0].successful
        and sar.image_timer is None
    )
    assert sar.set_parameters([P('image_period', value=2.0)])[0].successful
    assert sar.image_timer.timer_period_ns == 2_000_000_000
    sar.destroy_node()


def test_the_nodes_save_their_state_on_request_and_a_restarted_graph_starts_from_it(tmp_path):
    from rpm_ros.nodes.occupancy import OccupancyMapper
    from rpm_ros.nodes.sar import SarBackprojection
    from rpm_ros.methods.sar import SarMethod

    config = String(data=chirp_config_json(PROFILE, (0, 1, 2, 3)))
    sar = SarBackprojection(
        parameter_overrides=EXTRINSIC
        + [Parameter('sar.backend', value='eager'), Parameter('state_dir', value=str(tmp_path))]
    )
    sar._on_config('radar0', config)
    rng = np.random.default_rng(3)
    frame = (rng.normal(size=(1, 12, 16, 64)) + 1j * rng.normal(size=(1, 12, 16, 64))).astype(
        np.complex64
    )
    poses = np.broadcast_to(np.eye(4), (1, 12, 4, 4)).copy()
    pending = sar.integration.project('radar0', frame, poses)
    sar.integration.add(pending)
    sar.last_stamps['radar0'] = 12.5
    occ = OccupancyMapper(  # the same settings as the SAR node, as from one parameter file
        parameter_overrides=EXTRINSIC
        + [Parameter('sar.backend', value='eager'), Parameter('state_dir', value=str(tmp_path))]
    )
    occ.worker.stop()  # the test applies the update itself
    occ._on_config('radar0', config)
    cells = sar.integration.last_cells
    stamp = to_time(12.5)
    occ._on_poses('radar0', poses_to_msg(poses.reshape(-1, 4, 4), stamp, 'camera_init'))
    occ._on_update(  # the frame's update as the SAR node publishes it
        'radar0',
        sar_update_msg(
            cells.ix, cells.iy, np.abs(sar.integration.sar.sum.get(cells.ix, cells.iy)),
            sar.integration.sar.count.get(cells.ix, cells.iy), pending.contributions, cells.values,
            stamp, 'camera_init',
        ),
    )
    occ._process()  # it waits for its focus: in the state's queue
    assert sar._save_state_srv(None, Trigger.Response()).success
    assert occ._save_state_srv(None, Trigger.Response()).success
    sar2 = SarBackprojection(
        parameter_overrides=EXTRINSIC
        + [Parameter('sar.backend', value='eager'), Parameter('resume_from', value=str(tmp_path))]
    )
    sar2._on_config('radar0', config)
    occ2 = OccupancyMapper(
        parameter_overrides=EXTRINSIC
        + [Parameter('sar.backend', value='eager'), Parameter('resume_from', value=str(tmp_path))]
    )
    np.testing.assert_array_equal(
        sar2.integration.sar.sum.get(cells.ix, cells.iy),
        sar.integration.sar.sum.get(cells.ix, cells.iy),
    )
    assert sar2.last_stamps == {'radar0': 12.5}
    assert [len(q) for q in occ2.occupancy.waiting.values()] == [1]
    np.testing.assert_array_equal(
        occ2.amplitudes.count.get(cells.ix, cells.iy), occ.amplitudes.count.get(cells.ix, cells.iy)
    )
    np.testing.assert_array_equal(
        occ2.occupancy.waiting['radar0'][0].cells.values, pending.cells.values
    )
    offline = SarMethod(occ.config, [])  # rpm-ros map --resume reads the folder of both parts
    offline.load_state(tmp_path)
    np.testing.assert_array_equal(
        offline.integration.sar.sum.get(cells.ix, cells.iy),
        sar.integration.sar.sum.get(cells.ix, cells.iy),
    )
    assert len(offline.occupancy.waiting['radar0']) == 1
    for n in (sar, occ, sar2, occ2):
        n.destroy_node()


def test_backend_auto_maps_live_in_the_real_time_setting_on_a_cpu_and_exactly_offline():
    from rpm_ros.config import live_sar, REAL_TIME_SAR, SarConfig
    from rpm_ros.nodes.sar import SarBackprojection
    from rpm_ros.sar.sar_map import SarMap

    assert SarConfig().backend == 'auto'
    node = SarBackprojection(parameter_overrides=EXTRINSIC)
    assert {k: getattr(node.config.sar, k) for k in REAL_TIME_SAR} == REAL_TIME_SAR
    node.destroy_node()
    # a value the user set stays; the ones left at their defaults take the real-time setting's
    mine = live_sar(SarConfig(upsample=4))
    assert (mine.backend, mine.upsample, mine.group_loops) == ('grouped', 4, 64)
    assert live_sar(SarConfig(backend='exact')) == SarConfig(backend='exact')
    cuda = live_sar(SarConfig(device='cuda'))
    assert (cuda.backend, cuda.upsample) == ('exact', 2)
    assert SarMap(SarConfig()).kernel == SarMap(SarConfig(backend='exact')).kernel  # offline
