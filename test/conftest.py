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


#: Modules whose tests start nodes or other processes, build the package or compile the
#: kernels afresh: minutes of the suite. ``python -m pytest -m "not slow"`` (CONTRIBUTING's
#: loop) leaves them out; it keeps every test of the numerics against its references.
SLOW_MODULES = {'test_cli', 'test_client', 'test_concurrency', 'test_feasibility',
                'test_install', 'test_kernel_cache', 'test_lifecycle', 'test_managed',
                'test_node', 'test_reliability', 'test_startup'}


def pytest_collection_modifyitems(items):
    """Mark the tests of ``SLOW_MODULES`` slow (as ``@pytest.mark.slow`` marks one test)."""
    for item in items:
        if item.module.__name__ in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)
