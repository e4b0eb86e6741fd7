"""The nodes' console scripts: stop signals handled from their first moment.

This module imports nothing heavy: it installs the SIGINT/SIGTERM handlers
before rclpy, numpy and numba are imported (about half a second), so that a
signal in that window is not lost. That matters for a node started with ``&``
by a non-interactive shell, which starts it with SIGINT ignored. The process's
malloc settings come next, before any import starts a thread (``malloc``).
"""

from .signals import StopSignals
from ..malloc import keep_freed_memory


def _signals():
    """Install the stop signals and the malloc settings, then watch for signals."""
    signals = StopSignals()
    keep_freed_memory()             # before any thread exists (``malloc``)
    signals.watch()
    return signals


def node():
    """Console script ``climb_planner_node``: run the planner; exit status 0 after a stop.

    The process ends here (``StopSignals.exit``): no signal that comes during
    the stop, however late, changes its exit status.
    """
    signals = _signals()
    from .run import main           # rclpy, numpy, numba: a stop now ends the process at once
    signals.exit(main(signals=signals))


def lifecycle_node():
    """Console script ``climb_planner_lifecycle_node``: the managed planner (``managed``)."""
    signals = _signals()
    from .managed import main       # as ``node``
    signals.exit(main(signals=signals))


if __name__ == '__main__':
    node()
