"""The ``climb_planner_node`` console script: stop signals handled from its first moment.

This module imports nothing heavy: it installs the SIGINT/SIGTERM handlers
before rclpy, numpy and numba are imported (about half a second), so that a
signal in that window is not lost. That matters for a node started with ``&``
by a non-interactive shell, which starts it with SIGINT ignored. The process's
malloc settings come next, before any import starts a thread (``memory``).
"""

import contextlib
import os
import signal
import sys

from .memory import keep_freed_memory


class StopSignals:
    """SIGINT and SIGTERM handling: the first one stops the node; later ones change nothing.

    rclpy's own handlers are not used (``SignalHandlerOptions.NO``): they only
    wake its executors and leave the stopping to Python's KeyboardInterrupt,
    which never comes when SIGINT was ignored at exec (the node then hung in
    rcl_wait), and they shut the context down from another thread while
    executor threads still use it.

    Here a signal writes a byte to a pipe, on which ``wait`` blocks the main
    thread; ``serve`` then stops the node in order. The byte is written by
    Python's C-level handler itself (``signal.set_wakeup_fd``): the kernel may
    deliver the signal to any thread (DDS has many), and then the main thread,
    blocked in ``read``, is never interrupted to run a Python handler (that hung
    a node in a volley of signals). The Python handler takes no lock: Python
    runs it between any two bytecodes of the main thread, possibly inside
    ``threading`` code holding the very lock it would take (a second SIGINT
    inside the first one's ``Event.set`` deadlocked that way). While
    ``starting`` is True (imports, kernel compilation: before rclpy is
    initialised, so nothing needs cleaning up) the first signal also raises
    KeyboardInterrupt, to abandon the start at once.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.starting = True
        self.signalled = False
        self.requested = False
        self._read, self._write = os.pipe()
        os.set_blocking(self._write, False)
        for number in self.SIGNALS:
            signal.signal(number, self._handle)
        signal.set_wakeup_fd(self._write, warn_on_full_buffer=False)

    def _handle(self, number, frame):
        first = not self.signalled
        self.signalled = True
        self.set()
        if first and self.starting:
            raise KeyboardInterrupt

    def set(self):  # noqa: A003 (the name threading.Event has: serve takes either)
        """Ask the node to stop (from the handler, or from any thread)."""
        self.requested = True
        with contextlib.suppress(BlockingIOError):     # the pipe is full: a stop is pending
            os.write(self._write, b'\0')

    def wait(self):
        """Block until ``set`` was called (by a signal's handler, or by the executor thread).

        A wake-up byte of a signal whose Python handler has not run yet is
        followed by the handler's own byte, so the loop never blocks for good.
        """
        while not self.requested:
            os.read(self._read, 1)


def node():
    """Console script ``climb_planner_node``: run the planner; exit status 0 after a stop."""
    signals = StopSignals()
    keep_freed_memory()             # before any thread exists (``memory``)
    try:
        # The kernels first, before rclpy is even imported: with the ROS libraries
        # loaded, numba compiles ~20% slower (measured: 4.6 s against 3.8 s).
        from .precompile import precompile
        precompile()
        from .node import main
    except KeyboardInterrupt:       # stopped while starting
        return 0
    return main(signals=signals)


if __name__ == '__main__':
    sys.exit(node())
