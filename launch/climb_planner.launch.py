"""Start the climb planner, unmanaged (``climb_planner_node``) or managed (lifecycle).

Use: ``ros2 launch climb_planner climb_planner.launch.py [namespace:=fleet]
[node_name:=climb_planner] [params_file:=/my/params.yaml] [use_sim_time:=true]
[log_level:=debug] [managed:=true [autostart:=true]]``; ``--show-args`` lists
them. A ``params_file`` that does not exist stops the launch with an error.
``managed:=true`` starts ``climb_planner_lifecycle_node`` unconfigured;
``autostart:=true`` then configures it and, once inactive, activates it (as
nav2's bringup does with its lifecycle manager).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction
from launch.actions import RegisterEventHandler
from launch.events import matches_action
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import LifecycleNode, Node
from launch_ros.event_handlers import OnStateTransition
from launch_ros.events.lifecycle import ChangeState
from lifecycle_msgs.msg import Transition

#: name -> (default, description); the params file's default is the package's.
ARGUMENTS = {
    'namespace': ('', 'namespace of the node (its topics and services)'),
    'node_name': ('climb_planner', 'name of the node'),
    'params_file': (None, 'parameters file (units: ft, ft/s, rad, s); must exist'),
    'use_sim_time': ('false', 'true: stamps from /clock (the node clock)'),
    'log_level': ('info', "the node's log level: debug, info, warn, error or fatal"),
    'managed': ('false', 'true: the lifecycle node climb_planner_lifecycle_node'),
    'autostart': ('false', 'managed only: configure, then activate, at start'),
}


def _true(text):
    if text.lower() not in ('true', 'false'):
        raise ValueError(f'expected true or false, got {text!r}')
    return text.lower() == 'true'


def node_actions(values):
    """Return the actions that start the node, from the arguments' values (strings)."""
    params_file = values['params_file']
    if not os.path.isfile(params_file):
        raise FileNotFoundError(f'params_file {params_file!r}: no such file')
    managed, autostart = _true(values['managed']), _true(values['autostart'])
    options = {'package': 'climb_planner', 'name': values['node_name'],
               'namespace': values['namespace'], 'output': 'screen',
               'parameters': [params_file, {'use_sim_time': _true(values['use_sim_time'])}],
               'arguments': ['--ros-args', '--log-level', values['log_level']]}
    if not managed:
        return [Node(executable='climb_planner_node', **options)]
    node = LifecycleNode(executable='climb_planner_lifecycle_node', **options)
    if not autostart:
        return [node]

    def change(transition):
        return EmitEvent(event=ChangeState(lifecycle_node_matcher=matches_action(node),
                                           transition_id=transition))
    return [node,
            # Once: a later deactivate (by hand, or a lifecycle manager's) is not undone.
            RegisterEventHandler(OnStateTransition(
                target_lifecycle_node=node, goal_state='inactive', handle_once=True,
                entities=[change(Transition.TRANSITION_ACTIVATE)])),
            change(Transition.TRANSITION_CONFIGURE)]


def generate_launch_description():
    """Return the launch description: the arguments, then the node they describe."""
    defaults = {name: default for name, (default, _) in ARGUMENTS.items()}
    defaults['params_file'] = os.path.join(get_package_share_directory('climb_planner'),
                                           'config', 'climb_planner.yaml')
    return LaunchDescription(
        [DeclareLaunchArgument(name, default_value=defaults[name], description=description)
         for name, (_, description) in ARGUMENTS.items()]
        + [OpaqueFunction(function=lambda context: node_actions(
            {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}))])
