"""What ``ros2 param get`` and ``describe`` print (formation_tools.param_client), for
values and descriptors as a node's services return them; the services themselves
are exercised against a running trial in test_ros2."""

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.parameter import get_parameter_value

from formation_tools.param_client import description_lines, value_line


def test_values_print_as_ros2_param_get_prints_them():
    assert value_line(get_parameter_value('0.5')) == 'Double value is: 0.5'
    assert value_line(get_parameter_value('3')) == 'Integer value is: 3'
    assert value_line(get_parameter_value('true')) == 'Boolean value is: True'
    assert value_line(get_parameter_value('lockstep')) == 'String value is: lockstep'
    assert value_line(get_parameter_value('[1.0, 2.5]')) == 'Double values are: [1.0, 2.5]'
    assert value_line(get_parameter_value('[a, b]')) == "String values are: ['a', 'b']"


def test_descriptors_print_type_description_read_only_and_range():
    lines = description_lines(ParameterDescriptor(
        name='robot_id', type=ParameterType.PARAMETER_INTEGER, description='the robot',
        read_only=True, integer_range=[IntegerRange(from_value=1, to_value=9, step=1)]))
    assert lines == ['Parameter name: robot_id', '  Type: integer', '  Description: the robot',
                     '  Constraints:', '    Read only: true', '    Min value: 1',
                     '    Max value: 9', '    Step: 1']
    lines = description_lines(ParameterDescriptor(
        name='k', type=ParameterType.PARAMETER_DOUBLE,
        floating_point_range=[FloatingPointRange(from_value=0.0, to_value=2.0)]))
    assert lines == ['Parameter name: k', '  Type: double', '  Constraints:',
                     '    Min value: 0.0', '    Max value: 2.0']
    assert description_lines(ParameterDescriptor(name='x', type=ParameterType.PARAMETER_BOOL)) \
        == ['Parameter name: x', '  Type: boolean']
