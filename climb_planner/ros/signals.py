"""SIGINT and SIGTERM for the nodes: acted on from a thread of their own, never raised.

Light on purpose (the standard library only): the console scripts (``entry``)
install these handlers before rclpy, numpy and numba are imported.
"""

import atexit
import ctypes
import os
import signal
import sys
import threading


def _ignore(number, frame):
    """Python-level handler that does nothing: the signal's work is done by ``StopSignals``."""


def flush_streams():
    """Flush Python's stdout and stderr, then C's streams (rcutils logs through C's stdio)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):   # a reader that went away, a closed stream
            pass
    ctypes.CDLL(None).fflush(None)


def exit_now(status=0):
    """End the process at once with ``status`` (default 0), its output flushed first."""
    flush_streams()
    os._exit(status)


class StopSignals:
    """SIGINT and SIGTERM: the first one stops the node; later ones change nothing.

    rclpy's own handlers are not used (``SignalHandlerOptions.NO``): they only
    wake its executors and leave the stopping to Python's KeyboardInterrupt,
    which never comes when SIGINT was ignored at exec, and they shut the
    context down from another thread while executor threads still use it.

    Each signal makes Python's C-level handler write a byte to a pipe
    (``signal.set_wakeup_fd``), whichever thread the kernel delivers it to
    (DDS has many); a thread of its own (``watch``) reads the pipe and acts.
    Nothing is raised in the main thread: an exception raised at an arbitrary
    bytecode (KeyboardInterrupt) can land inside the compiler, in a finaliser
    or in ``threading`` code holding a lock, and be swallowed or leave a
    half-built state behind.

    What a stop does depends on where the start is (``phase``): before anything
    needs cleaning up, and while the kernels compile, ``abandon`` ends the
    process at once from the watching thread; otherwise the stop is only
    recorded and ``wait`` returns, for the main thread to stop in order.
    ``exit`` ends the process once the node is stopped, with no moment left in
    which a signal has its default action.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.requested = False
        self._lock = threading.Lock()
        self._stopped = threading.Event()
        self._abandon = exit_now
        self._read, self._write = os.pipe()
        os.set_blocking(self._write, False)
        for number in self.SIGNALS:
            signal.signal(number, _ignore)
        signal.set_wakeup_fd(self._write, warn_on_full_buffer=False)
        self._watcher = None

    def watch(self):
        """Start acting on signals (a thread: start it after the malloc settings)."""
        if self._watcher is None:
            self._watcher = threading.Thread(target=self._watch, name='stop signals',
                                             daemon=True)
            self._watcher.start()

    def _watch(self):
        while True:
            os.read(self._read, 1)      # a signal arrived (also one that came before this ran)
            self.set()

    def phase(self, abandon):
        """Make ``abandon`` (a callable that ends the process, or None) what a stop does now.

        Returns False, and changes nothing, when a stop was requested already.
        While a stop's ``abandon`` runs, this blocks (until the process ends).
        """
        with self._lock:
            if self.requested:
                return False
            self._abandon = abandon
            return True

    def set(self):  # noqa: A003 (the name threading.Event has: serve takes either)
        """Ask the node to stop (from the watching thread, or from any other)."""
        with self._lock:
            self.requested = True
            if self._abandon is not None:
                self._abandon()         # does not return
        self._stopped.set()

    def wait(self):
        """Block until ``set`` was called."""
        self._stopped.wait()

    def exit(self, status):  # noqa: A003 (what it does: sys.exit's name)
        """End the process with ``status`` after its node has stopped (the main thread only).

        Python's own exit would tear the interpreter down first (a few tenths of
        a second with rclpy and numba loaded) and, early in that, give SIGINT
        and SIGTERM their default action back: a second signal then kills the
        process. So both signals are ignored from here on, the ``atexit``
        functions run, the output is flushed and the process ends at once.
        """
        for number in self.SIGNALS:
            signal.signal(number, signal.SIG_IGN)
        atexit._run_exitfuncs()
        exit_now(status)
