"""The ``climb_planner_node`` console script: stop signals handled from its first moment.

This module imports nothing heavy: it installs the SIGINT/SIGTERM handlers
before rclpy, numpy and numba are imported (about half a second), so that a
signal in that window is not lost. That matters for a node started with ``&``
by a non-interactive shell, which starts it with SIGINT ignored.
"""

import signal
import sys
import threading


class StopSignals:
    """SIGINT and SIGTERM handling: the first one stops the node; later ones are ignored.

    rclpy's own handlers are not used (``SignalHandlerOptions.NO``): they only
    wake its executors and leave the stopping to Python's KeyboardInterrupt,
    which never comes when SIGINT was ignored at exec (the node then hung in
    rcl_wait), and they shut the context down from another thread while
    executor threads still use it. Here a signal sets ``stop``; the main
    thread, which waits on it, then stops the node in order. While
    ``starting`` is True (imports, kernel compilation: before rclpy is
    initialised, so nothing needs cleaning up) the first signal also raises
    KeyboardInterrupt, to abandon the start at once.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.stop = threading.Event()
        self.starting = True
        for number in self.SIGNALS:
            signal.signal(number, self._handle)

    def _handle(self, number, frame):
        first = not self.stop.is_set()
        self.stop.set()
        if first and self.starting:
            raise KeyboardInterrupt


def node():
    """Console script ``climb_planner_node``: run the planner; exit status 0 after a stop."""
    signals = StopSignals()
    try:
        from .node import main
    except KeyboardInterrupt:       # stopped while importing
        return 0
    return main(signals=signals)


if __name__ == '__main__':
    sys.exit(node())
