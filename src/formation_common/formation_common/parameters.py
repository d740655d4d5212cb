"""Declared parameters: descriptors with ranges, read-only structure, values checked
with one clear reason when refused."""

import math
import re
from dataclasses import dataclass

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

from formation_common import names


class ParameterError(ValueError):
    """A parameter value that a node refuses at configuration."""


@dataclass(frozen=True)
class Param:
    """A parameter to declare: name, default (its type is the parameter's type), meaning.

    ``low``/``high`` become the descriptor's inclusive range (numbers and number
    arrays are checked element by element at configuration); ``positive`` refuses
    zero as well; ``read_only`` marks structure that must not change while running;
    ``finite=False`` lets NaN stand for "not set".
    """

    name: str
    default: object
    description: str
    low: float | None = None
    high: float | None = None
    positive: bool = False
    read_only: bool = True
    length: int | None = None
    finite: bool = True


#: The robots' namespaces, for a node that reaches into them from outside (the relay,
#: the clock, the collision monitor, the markers).
NAMESPACE_FORMAT = Param(names.ROBOT_NAMESPACE_PARAM, names.ROBOT_NAMESPACE_FORMAT,
                         "each robot's namespace, {id} its id")

#: The odometry a node that runs the formation reads (the controller, the relay),
#: relative to each robot's namespace: ``odom``, or with an external plant the robot
#: side's ``formation/odom`` at the control rate (:func:`odometry_topic`).
ODOMETRY_TOPIC = Param(names.ODOMETRY_TOPIC_PARAM, names.ODOM.name,
                       "the robot's odometry, relative to its namespace: 'odom', or "
                       f"'{names.FORMATION_ODOM.name}' (its robot side's, at the control rate)")
_RELATIVE_TOPIC = re.compile(r'[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*')


def odometry_topic(values):
    """The declared ``values``' ``odometry_topic``, checked: a topic name relative to
    the robot's namespace.

    Raises
    ------
    ParameterError
        For an absolute, private or malformed name.
    """
    topic = values[ODOMETRY_TOPIC.name]
    if not _RELATIVE_TOPIC.fullmatch(topic):
        raise ParameterError(f'{ODOMETRY_TOPIC.name} must be a topic name relative to the '
                             f"robot's namespace (as 'odom' or '{names.FORMATION_ODOM.name}'), "
                             f'got {topic!r}')
    return topic


def robot_names(values):
    """The :class:`formation_common.names.RobotNames` of the declared ``values``'
    ``robot_namespace_format``, checked.

    Raises
    ------
    ParameterError
        For a format that cannot name the robots (:func:`formation_common.names.
        namespace_format_refusal`).
    """
    refused = names.namespace_format_refusal(values[NAMESPACE_FORMAT.name])
    if refused:
        raise ParameterError(refused)
    return names.RobotNames(values[NAMESPACE_FORMAT.name])


def declare(node, params, check_values=True):
    """Declare those of ``params`` that ``node`` has not declared yet, and return
    ``{name: value}``, checked (``check_values``; else ``{}``).

    A value the descriptor refuses (out of its range, or of another type) is kept
    with a descriptor that admits it, so that the check, not rclpy, refuses it with
    its reason, and the node can say so at configure rather than fail to start.

    Raises
    ------
    ParameterError
        Naming the parameter, for a value out of range, of the wrong type or
        length, or not finite.
    """
    values = {}
    for spec in params:
        if not node.has_parameter(spec.name):
            _declare(node, spec)
        if check_values:
            values[spec.name] = check(spec, node.get_parameter(spec.name).value)
    return values


def _declare(node, spec):
    descriptor = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
    if spec.low is not None or spec.high is not None:
        scalar = spec.default[0] if isinstance(spec.default, list) and spec.default else spec.default
        if isinstance(scalar, int) and not isinstance(scalar, bool):
            descriptor.integer_range = [IntegerRange(
                from_value=int(spec.low if spec.low is not None else -2**62),
                to_value=int(spec.high if spec.high is not None else 2**62), step=0)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(spec.low if spec.low is not None else -1e300),
                to_value=float(spec.high if spec.high is not None else 1e300), step=0.0)]
    try:
        node.declare_parameter(spec.name, spec.default, descriptor)
    except (InvalidParameterValueException, InvalidParameterTypeException):
        node.declare_parameter(spec.name, spec.default, ParameterDescriptor(
            description=spec.description, read_only=spec.read_only, dynamic_typing=True))
    if not spec.read_only and hasattr(node, 'tunable'):
        node.tunable[spec.name] = spec


def check(spec, value):
    """``value`` of the parameter ``spec`` if it keeps the rule (an integer stands
    for a float); else ParameterError naming the parameter and the reason."""
    items = list(value) if isinstance(value, (list, tuple)) or hasattr(value, 'tolist') else None
    have, want = _kind(value), _kind(spec.default)
    if have != want and not (want in (float, (float,)) and have in (int, (int,))) and not (
            isinstance(have, tuple) and isinstance(want, tuple) and not (have and want)):
        raise ParameterError(f'{spec.name} must be {_KIND_TEXT.get(want, "")}, '
                             f'got {str(value)[:40]!r}')
    if items is not None and spec.length is not None and len(items) != spec.length:
        raise ParameterError(f'{spec.name} must have {spec.length} entries, got {len(items)}')
    for item in (items if items is not None else [value]):
        if spec.finite and isinstance(item, float) and not math.isfinite(item):
            raise ParameterError(f'{spec.name} must be finite, got {item}')
        if isinstance(item, (int, float)) and not isinstance(item, bool):
            if spec.low is not None and item < spec.low or spec.high is not None and item > spec.high:
                raise ParameterError(
                    f'{spec.name} = {item} is outside [{spec.low}, {spec.high}]')
            if spec.positive and not item > 0:
                raise ParameterError(f'{spec.name} must be > 0, got {item}')
    return items if items is not None else value


def _kind(value):
    """The parameter type of ``value``: a scalar type, or a 1-tuple for an array."""
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        items = list(value)
        return (_kind(items[0]),) if items else ()
    return bool if isinstance(value, bool) else int if isinstance(value, int) else \
        float if isinstance(value, float) else str if isinstance(value, str) else type(value)


_KIND_TEXT = {bool: 'a bool', int: 'an integer', float: 'a number', str: 'a string',
              (bool,): 'a bool array', (int,): 'an integer array', (float,): 'a number array',
              (str,): 'a string array'}


