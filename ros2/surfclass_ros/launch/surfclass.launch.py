"""ros2 launch surfclass_ros surfclass.launch.py bundle:=<model.onnx or bundle dir> [params:=<yaml>]
[imu:=/imu/data] [joint_states:=/joint_states]"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description() -> LaunchDescription:
    params = Path(get_package_share_directory("surfclass_ros")) / "config" / "params.yaml"
    return LaunchDescription(
        [
            DeclareLaunchArgument("bundle", description="a .onnx file exported by surfclass, or a bundle directory"),
            DeclareLaunchArgument("params", default_value=str(params), description="the node's parameter file"),
            DeclareLaunchArgument("imu", default_value="/imu/data", description="the sensor_msgs/Imu topic"),
            DeclareLaunchArgument(
                "joint_states", default_value="/joint_states", description="the sensor_msgs/JointState topic"
            ),
            Node(
                package="surfclass_ros",
                executable="surface_node",
                name="surface_classifier",
                output="screen",
                parameters=[LaunchConfiguration("params"), {"bundle": LaunchConfiguration("bundle")}],
                remappings=[
                    ("~/imu", LaunchConfiguration("imu")),
                    ("~/joint_states", LaunchConfiguration("joint_states")),
                ],
            ),
        ]
    )
