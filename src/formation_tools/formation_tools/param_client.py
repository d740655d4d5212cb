"""A client of a node's parameter services (rcl_interfaces), as ``ros2 param`` uses
them: :func:`list_names`, :func:`get_value`, :func:`set_value`, :func:`describe`.

Every call goes through :class:`formation_tools.lifecycle_client.ServiceCaller`
(the project's one service helper: the service awaited, the request sent again
while unanswered, all within one deadline). Values cross as rclpy turns them:
:func:`rclpy.parameter.get_parameter_value` reads a value typed on a command line
(YAML: ``0.3``, ``true``, ``[1, 2]``, ``lockstep``) and
:func:`rclpy.parameter.parameter_value_to_python` gives one back. The lines
printed are those of ``ros2 param`` (:func:`value_line`, :func:`description_lines`).
"""

import time

from rcl_interfaces.msg import Parameter, ParameterType
from rcl_interfaces.srv import (DescribeParameters, GetParameters, ListParameters,
                                SetParameters)
from rclpy.parameter import get_parameter_value, parameter_value_to_python

from formation_tools.lifecycle_client import ServiceCaller

#: What ``ros2 param`` calls each parameter type, singular and plural.
TYPE_WORDS = {
    ParameterType.PARAMETER_BOOL: ('boolean', 'Boolean value is', 'Boolean values are'),
    ParameterType.PARAMETER_INTEGER: ('integer', 'Integer value is', 'Integer values are'),
    ParameterType.PARAMETER_DOUBLE: ('double', 'Double value is', 'Double values are'),
    ParameterType.PARAMETER_STRING: ('string', 'String value is', 'String values are'),
    ParameterType.PARAMETER_BYTE_ARRAY: ('byte array', 'Byte values are', 'Byte values are'),
    ParameterType.PARAMETER_BOOL_ARRAY: ('boolean array', 'Boolean values are',
                                         'Boolean values are'),
    ParameterType.PARAMETER_INTEGER_ARRAY: ('integer array', 'Integer values are',
                                            'Integer values are'),
    ParameterType.PARAMETER_DOUBLE_ARRAY: ('double array', 'Double values are',
                                           'Double values are'),
    ParameterType.PARAMETER_STRING_ARRAY: ('string array', 'String values are',
                                           'String values are'),
}


class ParameterFailure(Exception):
    """A parameter that is not set, or a value the node refused (with its reason)."""


def _call(node, executor, fqn, srv_type, service, request, timeout):
    caller = ServiceCaller(node, executor, srv_type, f'{fqn}/{service}',
                           time.monotonic() + timeout)
    try:
        return caller.query(request)
    finally:
        caller.destroy()


def list_names(node, executor, fqn, timeout=5.0):
    """Every parameter name ``fqn`` has declared, sorted.

    Raises
    ------
    TimeoutError
        When the node offers no parameter services or does not answer in ``timeout``.
    """
    answer = _call(node, executor, fqn, ListParameters, 'list_parameters',
                   ListParameters.Request(depth=ListParameters.Request.DEPTH_RECURSIVE), timeout)
    return sorted(answer.result.names)


def get_value(node, executor, fqn, name, timeout=5.0):
    """The ``rcl_interfaces/ParameterValue`` of ``name`` on ``fqn``.

    Raises
    ------
    ParameterFailure
        When the node has no such parameter set.
    TimeoutError
        As :func:`list_names`.
    """
    values = _call(node, executor, fqn, GetParameters, 'get_parameters',
                   GetParameters.Request(names=[name]), timeout).values
    if not values or values[0].type == ParameterType.PARAMETER_NOT_SET:
        raise ParameterFailure('Parameter not set.')
    return values[0]


def value_line(value):
    """What ``ros2 param get`` prints of the ``ParameterValue`` ``value``."""
    _, one, many = TYPE_WORDS[value.type]
    python = parameter_value_to_python(value)
    words = many if isinstance(python, (list, tuple)) or hasattr(python, 'tolist') else one
    return f'{words}: {python}'


def set_value(node, executor, fqn, name, text, timeout=5.0):
    """Set ``name`` on ``fqn`` to the value ``text`` stands for (YAML, as on the
    ``ros2 param set`` command line).

    Raises
    ------
    ParameterFailure
        With the node's reason, when it refused the value.
    TimeoutError
        As :func:`list_names`.
    """
    request = SetParameters.Request(
        parameters=[Parameter(name=name, value=get_parameter_value(text))])
    result = _call(node, executor, fqn, SetParameters, 'set_parameters', request,
                   timeout).results[0]
    if not result.successful:
        raise ParameterFailure(result.reason or 'refused')


def describe(node, executor, fqn, name, timeout=5.0):
    """The ``rcl_interfaces/ParameterDescriptor`` of ``name`` on ``fqn``.

    Raises
    ------
    ParameterFailure
        When the node has no such parameter.
    TimeoutError
        As :func:`list_names`.
    """
    descriptors = _call(node, executor, fqn, DescribeParameters, 'describe_parameters',
                        DescribeParameters.Request(names=[name]), timeout).descriptors
    if not descriptors or descriptors[0].type == ParameterType.PARAMETER_NOT_SET:
        raise ParameterFailure(f'Parameter not set: {name}')
    return descriptors[0]


def description_lines(descriptor):
    """What ``ros2 param describe`` prints of ``descriptor``."""
    lines = [f'Parameter name: {descriptor.name}',
             f'  Type: {TYPE_WORDS.get(descriptor.type, ("unknown",))[0]}']
    if descriptor.description:
        lines.append(f'  Description: {descriptor.description}')
    constraints = []
    if descriptor.read_only:
        constraints.append('    Read only: true')
    if descriptor.dynamic_typing:
        constraints.append('    Dynamic typing: true')
    for ranges in (descriptor.integer_range, descriptor.floating_point_range):
        for each in ranges:
            constraints += [f'    Min value: {each.from_value}', f'    Max value: {each.to_value}']
            if each.step:
                constraints.append(f'    Step: {each.step}')
    if descriptor.additional_constraints:
        constraints.append(f'    Additional constraints: {descriptor.additional_constraints}')
    if constraints:
        lines += ['  Constraints:', *constraints]
    return lines
