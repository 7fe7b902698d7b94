"""Launch the rpm_ros graph on a full ROS 2 install (pip-installed ROS has no launch: use `rpm-ros run`).

    ros2 launch rpm_ros rpm_ros.launch.py params_file:=/path/params.yaml radars:=radar0,radar1 use_sim_time:=true

One mmwcas_ingest per radar (namespace = radar name; its capture folder is
`<radar>.capture` in the parameter file) unless `ingest:=false` (frames from a
bag), then pose_interpolator, sar_backprojection and occupancy_mapper.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def _nodes(context):
    params = LaunchConfiguration("params_file").perform(context)
    sim = LaunchConfiguration("use_sim_time").perform(context).lower() == "true"
    radars = [r for r in LaunchConfiguration("radars").perform(context).split(",") if r]
    common = [params, {"use_sim_time": sim}]
    nodes = []
    if LaunchConfiguration("ingest").perform(context).lower() == "true":
        nodes += [Node(package="rpm_ros", executable="mmwcas_ingest", namespace=r, name="mmwcas_ingest",
                       parameters=common + [{"radar": r}], output="screen") for r in radars]
    for exe in ("pose_interpolator", "sar_backprojection", "occupancy_mapper"):
        nodes.append(Node(package="rpm_ros", executable=exe, name=exe, parameters=common, output="screen"))
    return nodes


def generate_launch_description():
    default = [FindPackageShare("rpm_ros"), "/config/rpm_ros.yaml"]
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default, description="rpm_ros parameter file"),
        DeclareLaunchArgument("radars", default_value="radar0,radar1", description="comma-separated radar names"),
        DeclareLaunchArgument("use_sim_time", default_value="false", description="follow /clock"),
        DeclareLaunchArgument("ingest", default_value="true", description="start an mmwcas_ingest per radar"),
        OpaqueFunction(function=_nodes),
    ])
