"""The node's parameters at work: declared with their rules, checked, read once per change.

``PlannerParameters`` is the part of the planner node (``node``) that declares
every parameter of ``parameters.DECLARED_PARAMETERS`` with its range, checks
each value by its rule at start-up and at runtime (``parameters.check``), takes
an integer or a number's text given for a double as that double, and reads the
values a plan uses once after each change (``_current_settings``).
"""

from typing import NamedTuple

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.parameter import Parameter

from . import parameters
from .parameters import AIRCRAFT_PARAMETERS, AIRCRAFT_PREFIX, DECLARED_PARAMETERS
from .parameters import DOUBLE_PARAMETERS, SOLVER_PARAMETERS
from ..numerics.model import AircraftParameters

#: What a start-up refusal says of where the value came from.
_STARTUP_ORIGIN = 'given at start-up (-p, --params-file or launch)'


class StartupError(Exception):
    """A start-up parameter value breaks its rule; the message is the one line to print."""


class _Settings(NamedTuple):
    """The node's parameters as a plan uses them."""

    solver: dict                    # solve_climb keywords (parameters.SOLVER_PARAMETERS)
    aircraft: AircraftParameters
    frame_id: str
    path_max_poses: int
    warm_start: bool


def _number(parameter):
    """Return an INTEGER parameter's value, or a STRING one's number, as a float; else None."""
    if parameter.type_ == Parameter.Type.INTEGER:
        return float(parameter.value)
    if parameter.type_ == Parameter.Type.STRING:
        try:
            return float(parameter.value)
        except ValueError:
            return None
    return None


class PlannerParameters:
    """The parameter side of the planner node (a mixin of ``node.ClimbPlannerNode``).

    It reads the node's ``_managed`` flag and keeps its state in the node's
    ``_changes`` (parameter changes so far), ``_settings`` (the values read
    after that many) and ``_refusals`` (a managed node's refused start-up
    values), which the node's constructor creates.
    """

    def _declare_parameters(self):
        """Declare every parameter; refuse a start-up value that breaks its rule (StartupError).

        An integer given for a double parameter (``-p initial_altitude:=1000``)
        is taken as that double, as a request's fields are. Start-up values for
        names this node does not have are reported, not refused: one params
        file often serves many nodes. A managed node keeps the default of a
        refused value instead, and its ``configure`` fails until the
        parameter is set (``_refuse``).
        """
        # rclpy's start-up values by name (Node keeps them there for declare_parameter;
        # without it, rclpy's own type check refuses an integer for a double).
        given = getattr(self, '_parameter_overrides', {})
        for name in DOUBLE_PARAMETERS & given.keys():
            given[name] = self._as_doubles([given[name]])[0]
        refusals = {}                   # kept once declared (a declaration counts as a change)
        for name, (default, description, ranges) in DECLARED_PARAMETERS.items():
            if name in given:
                value, expected = given[name], Parameter.Type.from_parameter_value(default)
                if value.type_ != expected:
                    refusals[name] = (f'parameter {name} must be of type '
                                      f'{expected.name.lower()}, got {value.value!r} '
                                      f'({value.type_.name.lower()}), {_STARTUP_ORIGIN}')
                elif not (result := self._check_parameters([value])).successful:
                    refusals[name] = f'parameter {name}: {result.reason}, {_STARTUP_ORIGIN}'
                if name in refusals:
                    self._refuse(given, name, refusals[name])
            self.declare_parameter(name, default,
                                   ParameterDescriptor(description=description, **ranges))
        for name in sorted(name for name in given if not self.has_parameter(name)):
            self.get_logger().warning(f'start-up parameter {name!r} is not a parameter of '
                                      'this node: ignored')
        self._refusals = refusals

    def _refuse(self, given, name, reason):
        """Refuse a start-up value: StartupError, or (managed) the default until it is set."""
        if not self._managed:
            raise StartupError(reason)
        self.get_logger().error(reason + '; configure fails until it is set')
        del given[name]

    def _as_doubles(self, parameter_list):
        """Take an integer or a number's text given for a double parameter as that double.

        (A pre-set callback.) The text: ``ros2 param set ... 1e-9`` and ``ros2
        param load`` of ``1.0e-10`` send these as strings (ros2/ros2cli#834);
        a text that is not a number stays a string, which rclpy refuses.
        """
        return [Parameter(p.name, Parameter.Type.DOUBLE, value)
                if p.name in DOUBLE_PARAMETERS and (value := _number(p)) is not None else p
                for p in parameter_list]

    def _parameters_changed(self, parameter_list):
        """Count a change of parameters: the next plan reads them again.

        A value set for a parameter whose start-up value was refused (managed)
        lifts that refusal.
        """
        self._changes += 1
        for parameter in parameter_list:
            self._refusals.pop(parameter.name, None)

    def _current_settings(self):
        """Return the _Settings of the parameters, read again only after they changed.

        (Reading them costs ~50 us a plan.) A change while they are read bumps
        the count again, so the next plan reads them afresh.
        """
        changes = self._changes
        if self._settings is None or self._settings[0] != changes:
            self._settings = (changes, _Settings(
                {name: self.get_parameter(name).value for name in SOLVER_PARAMETERS},
                AircraftParameters(**{name[len(AIRCRAFT_PREFIX):]: self.get_parameter(name).value
                                      for name in AIRCRAFT_PARAMETERS}),
                self.get_parameter('frame_id').value,
                self.get_parameter('path_max_poses').value,
                self.get_parameter('warm_start').value))
        return self._settings[1]

    def _check_parameters(self, parameter_list):
        """Refuse a value of this node's own parameters that breaks its rule.

        rclpy checks declared types and ranges, refuses undeclared names (all
        but the empty one, which slips through its check: refused here), and
        rules on its own parameters (use_sim_time, qos_overrides.*, ...).
        """
        for parameter in parameter_list:
            try:
                if parameter.name not in DECLARED_PARAMETERS:
                    if not self.has_parameter(parameter.name):
                        raise ValueError(f'undeclared parameter {parameter.name!r}')
                elif parameter.type_ == Parameter.Type.NOT_SET:
                    raise ValueError(f'{parameter.name} cannot be unset')
                else:
                    parameters.check(parameter.name, parameter.value)
            except ValueError as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)
