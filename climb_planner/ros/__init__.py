"""The ROS 2 adapters: the nodes, their messages and bytes, the client (they call the numerics).

Nothing is imported here: the console scripts (``entry``) must start light.
"""
