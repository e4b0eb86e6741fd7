"""Isolate every test run's DDS traffic: loopback only, a domain of its own for each worker.

pytest-xdist (``-n auto`` in pytest.ini) runs the suite in a worker per core:
the workers of one run share ``PYTEST_XDIST_TESTRUNUID``, from which each takes
a domain of its own (consecutive ones from a base the run's id picks), so that
no worker's nodes answer another's.
"""

import hashlib
import os
import random

import pytest

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
_RUN = os.environ.get('PYTEST_XDIST_TESTRUNUID')
if _RUN is not None:
    _WORKER = int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0')[2:])
    _BASE = int(hashlib.sha256(_RUN.encode()).hexdigest(), 16) % 64
    os.environ['ROS_DOMAIN_ID'] = str(1 + (_BASE + _WORKER) % 101)
else:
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
