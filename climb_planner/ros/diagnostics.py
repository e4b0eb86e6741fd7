"""The planner's health on /diagnostics, and the check of the bytes its topics carry.

``PlannerHealth`` keeps the outcome of the last request and the counts, as the
DiagnosticStatus ``<fully qualified node name>: planner``; ``cdr_mismatches``
checks at start that the active RMW reads the bytes ``messages`` and ``cdr``
write as their message objects.
"""

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from rclpy.serialization import deserialize_message, serialize_message

from . import messages
from .messages import _with_unit, failure_reason, stamp_text
from ..numerics.result import ClimbSolution, ClimbStatus


class PlannerHealth:
    """The planner's DiagnosticStatus: the outcome of its last plan and its counts.

    Level OK (no plan yet, or the last plan converged), WARN (the last plan did
    not converge: unreachable, stalled, ...) or ERROR (the last request met an
    internal error). An invalid request is the caller's error: it is counted as
    refused but leaves the level as it was.
    """

    def __init__(self):
        self.served = 0
        self.refused = 0
        self.level = DiagnosticStatus.OK
        self.message = 'no plan yet'
        self.last = {}          # key -> text, of the last request that reached the solver
        self.plan = {}          # plan number and stamp of the last published plan
        self.notes = {}         # key -> text: how the node runs (e.g. its kernels)

    def record(self, settings, solution, plan, error=None):
        """Note one answered request.

        Parameters
        ----------
        settings : dict or None
            ``solve_climb`` keywords of the request (None: it was invalid).
        solution : ClimbSolution or None
        plan : (int, builtin_interfaces/Time) or None
            Number and stamp of the plan published for it.
        error : str, optional
            The reason of an internal error.
        """
        if plan is None:
            self.refused += 1
        else:
            self.served += 1
            self.plan = {'plan': str(plan[0]), 'stamp': stamp_text(plan[1])}
        if error is not None:
            self.level, self.message = DiagnosticStatus.ERROR, error
        elif solution is not None:
            self.level, self.message = ((DiagnosticStatus.OK, f'plan {plan[0]} converged')
                                        if solution.converged
                                        else (DiagnosticStatus.WARN, failure_reason(solution)))
        if settings is not None:
            self.last = {_with_unit(name): str(value) for name, value in settings.items()}
        if solution is not None:
            self.last.update({'status': solution.status.value,
                              'iterations': str(solution.iterations),
                              'steps used': str(solution.nodes),
                              'error_estimate': repr(float(solution.error_estimate)),
                              'solve_time [s]': repr(float(solution.solve_time_s)),
                              'gamma(0) [rad]': repr(float(solution.gamma[0]))})

    def fields(self, name, hardware_id):
        """Return the DiagnosticStatus ``name`` as (level, name, message, hardware_id, values).

        ``level`` is an int, ``values`` a list of (key, value): what
        ``diagnostics_message`` and ``status`` build.
        """
        values = {'plans served': str(self.served), 'plans refused': str(self.refused),
                  **self.notes, **self.plan, **self.last}
        return self.level[0], name, self.message, hardware_id, list(values.items())

    def status(self, name, hardware_id):
        """Return the DiagnosticStatus ``name`` (e.g. '/<node>: planner') as a message."""
        return diagnostics_message(Time(), [self.fields(name, hardware_id)]).status[0]


def diagnostics_message(stamp, statuses):
    """Return a diagnostic_msgs/DiagnosticArray of ``PlannerHealth.fields`` tuples."""
    message = DiagnosticArray(status=[
        DiagnosticStatus(level=bytes((level,)), name=name, message=text,
                         hardware_id=hardware_id,
                         values=[KeyValue(key=key, value=value) for key, value in values])
        for level, name, text, hardware_id, values in statuses])
    message.header.stamp = stamp
    return message


def cdr_mismatches():
    """Return the topics whose ``*_bytes`` the active RMW does not read as their objects.

    Each topic's writer is checked on a small message (odd lengths, a non-ASCII
    frame id): its bytes must be as long as the RMW's own
    serialisation of the message object and deserialise to that object. An
    empty list: the bytes are what this RMW sends.
    """
    t = np.array([0.0, 0.25, 1.0])
    sample = ClimbSolution(t=t, h=1000.0 * t + 1.5, gamma=0.3 - t, V=900.0 + t, x=2.0 * t,
                           converged=True, status=ClimbStatus.CONVERGED, message='',
                           iterations=1, residual=0.0, update=0.0)
    stamp = Time(sec=1_700_000_001, nanosec=999_999_937)
    pairs = {'~/trajectory': (messages.trajectory_bytes(sample, 1),
                              messages.trajectory_message(sample, 1)),
             '~/path': (messages.path_bytes(sample, stamp, 'carte_\u00e9', 2),
                        messages.path_message(sample, stamp, 'carte_\u00e9', 2))}
    mismatches = []
    for topic, (data, message) in pairs.items():
        try:
            same = (len(data) == len(serialize_message(message))
                    and deserialize_message(data, type(message)) == message)
        except Exception:       # bytes the RMW cannot read at all
            same = False
        if not same:
            mismatches.append(topic)
    return mismatches
