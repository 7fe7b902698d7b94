"""
Launch the rpm_ros graph on a full ROS 2 install.

(pip-installed ROS has no launch: use `rpm-ros run`).

    ros2 launch rpm_ros rpm_ros.launch.py params_file:=/path/params.yaml [namespace:=robot1] \
        [log_level:=debug] [use_sim_time:=true] [ingest:=false] [one_process:=false] \
        [resume_from:=~/.ros/rpm_ros/maps/state]

The radars are those of the parameter file (`radars`): one mmwcas_ingest per radar in
`<namespace>/<radar>` (its capture folder is `<radar>.capture`) unless `ingest:=false` (frames from
a bag), then pose_interpolator, sar_backprojection and occupancy_mapper in `<namespace>`. By
default they run in one process (`rpm-ros run`), which hands each radar's raw frames (12.6 MB at
10 Hz) to back-projection without DDS: one process per node (`one_process:=false`) costs the
serialisation of every frame, measured in docs/performance.md.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare
from rpm_ros.io.launch_plan import node_specs


def _nodes(context):
    value = lambda name: LaunchConfiguration(name).perform(context)  # noqa: E731
    specs = node_specs(
        value('params_file'),
        value('namespace'),
        value('log_level'),
        ingest=value('ingest').lower() == 'true',
        use_sim_time=value('use_sim_time').lower() == 'true',
        one_process=value('one_process').lower() == 'true',
        resume_from=value('resume_from'),
    )
    return [Node(package='rpm_ros', output='screen', **spec) for spec in specs]


def generate_launch_description():
    default = [FindPackageShare('rpm_ros'), '/config/rpm_ros.yaml']
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                'params_file',
                default_value=default,
                description="rpm_ros parameter file (its 'radars' decide the ingest nodes)",
            ),
            DeclareLaunchArgument(
                'namespace', default_value='', description='namespace of every rpm_ros node'
            ),
            DeclareLaunchArgument(
                'log_level', default_value='info', description='debug, info, warn, error or fatal'
            ),
            DeclareLaunchArgument(
                'use_sim_time', default_value='false', description='follow /clock'
            ),
            DeclareLaunchArgument(
                'ingest', default_value='true', description='start an mmwcas_ingest per radar'
            ),
            DeclareLaunchArgument(
                'one_process',
                default_value='true',
                description='the nodes in one process (rpm-ros run: raw frames skip DDS); false: '
                'a process per node',
            ),
            DeclareLaunchArgument(
                'resume_from',
                default_value='',
                description='a state folder (the autosave writes <save_dir>/state) the SAR and '
                'occupancy nodes go on from',
            ),
            OpaqueFunction(function=_nodes),
        ]
    )
