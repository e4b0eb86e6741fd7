"""Isolate every test run's DDS traffic: loopback only, a domain of its own."""

import os
import random

import pytest

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(random.SystemRandom().randint(1, 101)))


@pytest.fixture(scope='module')
def ros():
    """Initialise rclpy's default context for the tests of one module."""
    import rclpy
    rclpy.init()
    yield
    rclpy.shutdown()
