"""Running a planner node as a process: spin it, stop it in order, exit with a status.

``main`` starts rclpy and the node (a start-up value that breaks its rule ends
the start with exit status 2), makes it ready (the unmanaged node) or lets its
lifecycle do so (``managed``), then ``serve`` spins it until SIGINT or SIGTERM
(``signals``) and stops it in order.
"""

import sys
import threading
import traceback

import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.exceptions import ParameterException
from rclpy.executors import MultiThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos_overriding_options import InvalidQosOverridesError
from rclpy.signals import SignalHandlerOptions

from .node import ClimbPlannerNode, STOP_TIMEOUT
from .node_parameters import StartupError
from .signals import exit_now, StopSignals
from .. import precompile
from ..malloc import keep_freed_memory

#: Exit status of a start refused for a parameter value (as the CLI's invalid input).
EXIT_INVALID_PARAMETER = 2


def serve(node, stop):
    """Spin ``node`` until ``stop`` is set, then stop it in order.

    ``stop`` has ``wait()`` and ``set()``: an ``signals.StopSignals`` or a
    ``threading.Event``.

    The executor spins in a thread of its own, one ``spin_once`` at a time
    until told to stop: a guard condition of the node wakes it for that. (No
    ``spin_until_future_complete``: in rclpy 7.1 it adds a done-callback to its
    future at every wake, and a node spinning for months would grow without
    bound.) The calling thread only waits on ``stop``. Stopping (the line
    ``stopping``, logged at INFO when it begins): no new
    callbacks are dispatched, the callbacks of the node still running (a plan)
    get up to STOP_TIMEOUT s to finish, then the executor is shut down. The
    caller destroys the node afterwards: never while an executor thread may
    still use it.

    Returns
    -------
    (int, bool)
        Exit status (1 when the executor failed) and whether the node was idle
        when it stopped.
    """
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(node)
    spinning = True
    wake = node.create_guard_condition(lambda: None, MutuallyExclusiveCallbackGroup())
    failed = []

    def spin():
        try:
            while spinning and executor.context.ok():
                executor.spin_once()
        except BaseException:       # a broken executor must stop the process, not hang it
            node.get_logger().fatal(traceback.format_exc())
            failed.append(True)
        stop.set()                  # also when rclpy was shut down from outside

    spinner = threading.Thread(target=spin, name='executor')
    spinner.start()
    try:
        stop.wait()
        node.get_logger().info('stopping')
    finally:
        spinning = False
        wake.trigger()
        spinner.join()
        idle = node.close(STOP_TIMEOUT)
        if idle:
            # rclpy 7.1's shutdown skips its wait for the callbacks already handed to its
            # threads, and destroys the guard condition they trigger when they end ("The
            # following exception was never retrieved: cannot use Destroyable"). Let them
            # run out first: each finds the node closed and does nothing.
            pool = getattr(executor, '_executor', None)
            if pool is not None:
                pool.shutdown(wait=True)
        executor.shutdown()
        node.destroy_guard_condition(wake)
    return (1 if failed else 0), idle


def _abandon_start(node):
    """Return what a stop during compilation does: end the helper, the node, then the process."""
    def abandon():
        precompile.stop_helper()
        node.destroy_node()
        rclpy.try_shutdown()
        exit_now()
    return abandon


def main(args=None, signals=None, make=None):
    """Run the node until SIGINT or SIGTERM; return the exit status (0 after a signal).

    ``signals`` is the ``signals.StopSignals`` the console script installed first
    thing (one is installed here otherwise). The start: rclpy and the node with
    its parameters (a start-up value that breaks its rule ends it here with
    exit status 2, before any compiling); then the kernels, during which a
    stop ends the process at once (``_abandon_start``); then ``make_ready``. A stop
    during the other steps is acted on when the step ends.

    ``make(signals)`` builds a managed node instead (``managed``): it spins
    from its start, its transitions make it ready, and a stop takes it to
    finalized (``finish``) before it is destroyed.
    """
    if signals is None:
        signals = StopSignals()
        keep_freed_memory()
        signals.watch()
    if not signals.phase(None):
        return 0
    node = None
    status, idle = 0, True
    try:
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
            node = ClimbPlannerNode() if make is None else make(signals)
        except (StartupError, ParameterException, InvalidQosOverridesError,
                _rclpy.RCLError) as error:
            rclpy.logging.get_logger('climb_planner').fatal(
                'start refused: ' + ' '.join(str(error).split()))
            return EXIT_INVALID_PARAMETER
        if make is None:
            if signals.phase(_abandon_start(node)):
                precompile.precompile(log=node.get_logger().info)
            if not signals.phase(None):
                return 0
            node.make_ready()
        status, idle = serve(node, signals)
        if idle:
            node.finish()
    finally:
        if node is not None:
            if not idle:
                node.get_logger().warning(
                    f'stopping with a plan still running after {STOP_TIMEOUT:g} s')
            node.destroy_node()
        rclpy.try_shutdown()
    if not idle:
        # A worker thread is still solving; its result has nowhere to go, and
        # waiting for it would hold up the exit.
        exit_now(status)
    return status


if __name__ == '__main__':
    sys.exit(main())
