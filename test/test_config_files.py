"""Shipped parameter files agree with the dataclasses; unknown keys are errors everywhere."""

from pathlib import Path

import pytest
from rpm_ros import node_params
from rpm_ros.config import from_dict, from_flat, load_config, MapperConfig, with_overrides
from rpm_ros.errors import ConfigError
from rpm_ros.io.params import load_params
import yaml


ROOT = Path(__file__).resolve().parents[1]


def test_shipped_parameter_file_is_generated_from_the_dataclasses():
    shipped = yaml.safe_load((ROOT / 'config' / 'rpm_ros.yaml').read_text())
    assert shipped == node_params.parameter_document()


def test_shipped_parameter_file_loads_with_every_default():
    run = load_params(ROOT / 'config' / 'rpm_ros.yaml')
    assert run.config == MapperConfig()
    assert [r.name for r in run.radars] == ['radar0', 'radar1']


def test_unknown_key_in_a_config_is_an_error():
    with pytest.raises(ConfigError, match=r"unknown key 'sar.fov_degs'"):
        from_dict({'sar': {'fov_degs': 45}})
    with pytest.raises(ConfigError, match=r"unknown section 'occupancy_map'"):
        from_dict({'occupancy_map': {}})


def test_out_of_range_values_name_the_parameter_and_unit():
    with pytest.raises(
        ConfigError, match=r'occupancy.p_hit: expected a value in \[0.5, 1.0\], found 0.3'
    ):
        from_flat({'occupancy.p_hit': 0.3})
    with pytest.raises(
        ConfigError, match=r'sar.range_max: expected a value in \[0.5, 100.0\] m, found 0.1'
    ):
        from_flat({'sar.range_max': 0.1})
    with pytest.raises(ConfigError, match=r"sar.device: expected one of \['cpu', 'cuda'\]"):
        from_flat({'sar.device': 'tpu'})


def test_unknown_key_in_a_run_parameter_file_is_an_error(tmp_path):
    doc = node_params.parameter_document()
    doc['/**']['ros__parameters']['publish_periode'] = 2.0
    path = tmp_path / 'p.yaml'
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match="unknown parameter 'publish_periode'"):
        load_params(path)


@pytest.mark.parametrize(
    'key, value, message',
    [
        ('projectors', 99, r'projectors: expected a value in \[1, 8\], found 99'),
        ('image_period', -3.0, r'image_period: expected a value in \[0.0, 3600.0\] s'),
        ('rate', 'fast', r"rate: expected float, found 'fast'"),
        ('keep_maps', 2.5, r'keep_maps: expected int, found 2.5'),
    ],
)
def test_a_node_key_of_the_wrong_type_or_out_of_range_in_a_parameter_file_is_named(
    tmp_path, key, value, message
):
    doc = node_params.parameter_document()
    doc['/**']['ros__parameters'][key] = value
    path = tmp_path / 'p.yaml'
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match=f'{path}: {message}'):
        load_params(path)


def test_an_extrinsic_that_is_no_rotation_is_refused_by_name(tmp_path):
    doc = node_params.parameter_document()
    doc['/**']['ros__parameters']['radar1']['extrinsic_R'] = [2.0, 0, 0, 0, 1, 0, 0, 0, 1]
    path = tmp_path / 'p.yaml'
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match='radar1.extrinsic_R is not a rotation matrix'):
        load_params(path)


def test_radar_without_extrinsic_is_named(tmp_path):
    doc = node_params.parameter_document()
    del doc['/**']['ros__parameters']['radar1']
    path = tmp_path / 'p.yaml'
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match="radar 'radar1' has no extrinsic"):
        load_params(path)


def test_config_yaml_written_by_the_mapper_reads_back(tmp_path):
    cfg = MapperConfig()
    path = tmp_path / 'c.yaml'
    path.write_text(yaml.safe_dump(cfg.to_dict()))
    assert load_config(path) == cfg


def test_command_line_overrides_are_typed_and_bad_ones_name_the_parameter():
    config = with_overrides(
        MapperConfig(),
        ['occupancy.sigma_a=12.5', 'sar.upsample=2', 'occupancy.ray_peaks_only=off'],
    )
    assert (config.occupancy.sigma_a, config.sar.upsample, config.occupancy.ray_peaks_only) == (
        12.5,
        2,
        False,
    )
    assert (
        with_overrides(config, ['occupancy.ray_peaks_only=Yes']).occupancy.ray_peaks_only is True
    )
    for item, message in [
        ('occupancy.ray_peaks_only=tru', r'--set occupancy.ray_peaks_only: expected a boolean'),
        ('sar.upsample=1.5', r"--set sar.upsample: expected int, found '1.5'"),
        ('occupancy.sigma_a=loud', r"--set occupancy.sigma_a: expected float, found 'loud'"),
        (
            'occupancy.sigma=3',
            r"--set 'occupancy.sigma=3': expected PARAM=VALUE with PARAM one of",
        ),
        ('occupancy.sigma_a=-1', r'occupancy.sigma_a'),
    ]:
        with pytest.raises(ConfigError, match=message):
            with_overrides(MapperConfig(), [item])


def test_rviz_config_subscribes_to_the_topics_the_nodes_publish_with_their_qos():
    from rpm_ros.nodes import pose

    config = yaml.safe_load((ROOT / 'rviz' / 'rpm_ros.rviz').read_text())
    displays = {
        d['Class']: d
        for d in config['Visualization Manager']['Displays']
        if d['Class'].endswith('/Map')
    }
    topics = {
        d['Topic']['Value']: d['Topic']
        for d in config['Visualization Manager']['Displays']
        if 'Topic' in d
    }
    assert set(topics) == {
        '/map',
        '/Odometry',
        '/sar_image',
        f'/radar0/{pose.POSES_TOPIC}',
        f'/radar1/{pose.POSES_TOPIC}',
    }
    for latched in ('/map', '/sar_image'):  # a transient-local publisher's last message on joining
        assert topics[latched]['Durability Policy'] == 'Transient Local'
        assert topics[latched]['Reliability Policy'] == 'Reliable'
    assert displays['rviz_default_plugins/Map']['Update Topic']['Value'] == '/map_updates'
    # each display of the type its topic carries: the chirp poses are a PointCloud2 (x, y, z)
    shown = {
        d['Topic']['Value']: d['Class'].split('/')[-1]
        for d in config['Visualization Manager']['Displays']
        if 'Topic' in d
    }
    assert shown == {
        '/map': 'Map',
        '/Odometry': 'Odometry',
        '/sar_image': 'Image',
        f'/radar0/{pose.POSES_TOPIC}': 'PointCloud2',
        f'/radar1/{pose.POSES_TOPIC}': 'PointCloud2',
    }
    import numpy as np
    from rpm_ros.nodes.messages import poses_to_msg, to_time

    cloud = poses_to_msg(np.broadcast_to(np.eye(4), (2, 4, 4)), to_time(1.0), 'camera_init')
    assert type(cloud).__name__ == 'PointCloud2'
    assert [f.name for f in cloud.fields][:3] == ['x', 'y', 'z']  # what the XYZ transformer reads
    assert (
        config['Visualization Manager']['Global Options']['Fixed Frame'] == 'camera_init'
    )  # FAST-LIO's


def test_the_launch_plan_takes_its_radars_from_the_parameter_file_with_namespace_and_log_level(
    tmp_path,
):
    from rpm_ros.io.launch_plan import command_line, node_specs

    doc = yaml.safe_load((ROOT / 'config' / 'rpm_ros.yaml').read_text())
    params = doc['/**']['ros__parameters']
    params['radars'] = ['front']
    params['front'] = {**params.pop('radar0'), 'capture': str(tmp_path / 'cap')}
    params.pop('radar1')
    (tmp_path / 'p.yaml').write_text(yaml.safe_dump(doc))
    specs = node_specs(tmp_path / 'p.yaml', namespace='robot1', log_level='DEBUG')
    assert [(s['executable'], s['namespace']) for s in specs] == [
        ('mmwcas_ingest', '/robot1/front'),
        ('pose_interpolator', '/robot1'),
        ('sar_backprojection', '/robot1'),
        ('occupancy_mapper', '/robot1'),
    ]
    assert all(s['ros_arguments'] == ['--log-level', 'debug'] for s in specs)
    assert specs[0]['parameters'][-1] == {
        'radar': 'front',
        'capture_dir': str(tmp_path / 'cap'),
        'calibration': '',
    }
    assert [s['namespace'] for s in node_specs(tmp_path / 'p.yaml', ingest=False)] == [
        '/',
        '/',
        '/',
    ]
    params['front'].update(
        capture='cap', calibration='cap/calib.mat'
    )  # relative to the file, not the cwd
    (tmp_path / 'p.yaml').write_text(yaml.safe_dump(doc))
    assert node_specs(tmp_path / 'p.yaml')[0]['parameters'][-1] == {
        'radar': 'front',
        'capture_dir': str(tmp_path / 'cap'),
        'calibration': str(tmp_path / 'cap' / 'calib.mat'),
    }
    assert command_line(
        node_specs(tmp_path / 'p.yaml', use_sim_time=True)[0], '/opt/bin', ['-p', 'rate:=2.0']
    ) == [
        '/opt/bin/mmwcas_ingest',
        '--ros-args',
        '-r',
        '__node:=mmwcas_ingest',
        '-r',
        '__ns:=/front',
        '--log-level',
        'info',
        '--params-file',
        str(tmp_path / 'p.yaml'),
        '-p',
        'use_sim_time:=true',
        '-p',
        'radar:=front',
        '-p',
        f'capture_dir:={tmp_path / "cap"}',
        '-p',
        f'calibration:={tmp_path / "cap" / "calib.mat"}',
        '-p',
        'rate:=2.0',
    ]
    one = node_specs(tmp_path / 'p.yaml', namespace='robot1', use_sim_time=True, one_process=True)
    assert command_line(one[0], '/opt/bin') == [
        '/opt/bin/rpm-ros', 'run', '--params', str(tmp_path / 'p.yaml'), '--namespace', '/robot1',
        '--use-sim-time', '--ros-args', '--log-level', 'info']
    bag = node_specs(tmp_path / 'p.yaml', ingest=False, one_process=True)[0]
    assert bag['arguments'][-1] == '--no-ingest' and bag['arguments'][4] == ''
    with pytest.raises(ConfigError, match='log_level must be one of'):
        node_specs(tmp_path / 'p.yaml', log_level='loud')
    with pytest.raises(
        ConfigError, match=r"radar\(s\) radar0, radar1 have no '<radar>.capture' folder"
    ):
        node_specs(ROOT / 'config' / 'rpm_ros.yaml')


def test_the_launch_plan_resumes_the_sar_and_occupancy_nodes_from_a_state(tmp_path):
    from rpm_ros.io.launch_plan import node_specs

    doc = node_params.parameter_document(('radar0',))
    path = tmp_path / 'p.yaml'
    path.write_text(yaml.safe_dump(doc))
    specs = node_specs(path, ingest=False, resume_from='/state')
    resumed = {
        s['executable'] for s in specs if {'resume_from': '/state'} in s['parameters']
    }
    assert resumed == {'sar_backprojection', 'occupancy_mapper'}
    (one,) = node_specs(path, ingest=False, one_process=True, resume_from='/state')
    assert one['arguments'][-2:] == ['--resume-from', '/state']
    assert all(
        {'resume_from': '/state'} not in s['parameters'] for s in node_specs(path, ingest=False)
    )
