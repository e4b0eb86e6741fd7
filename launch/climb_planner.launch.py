"""Start climb_planner_node with the package's parameters file.

Use: ``ros2 launch climb_planner climb_planner.launch.py [namespace:=fleet]
[params_file:=/my/params.yaml]``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    """Return the launch description: one climb_planner_node."""
    default_params = os.path.join(get_package_share_directory('climb_planner'), 'config',
                                  'climb_planner.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the node (its topics and services)'),
        DeclareLaunchArgument('params_file', default_value=default_params,
                              description='parameters file (units: ft, ft/s, rad, s)'),
        Node(package='climb_planner', executable='climb_planner_node', name='climb_planner',
             namespace=LaunchConfiguration('namespace'),
             parameters=[LaunchConfiguration('params_file')], output='screen'),
    ])
