"""The controller node's ``comm_radius_m``, in-process: a radius below the largest
``b_ij`` is refused at configure with the reason (``b_ij <= Rc_i``, eq. 21); one at
or above it, and the default 0 (the largest ``b_ij``), are taken."""

import pytest
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter

from formation_controller.node import FormationControllerNode

PAIRS = [Parameter('robot_id', value=1), Parameter('pairs.ids', value=[2, 3]),
         Parameter('pairs.a_m', value=[1.0, 1.0]), Parameter('pairs.b_m', value=[4.0, 5.0])]


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx, args=['--ros-args', '-r', '__ns:=/robot_1'])
    yield ctx
    rclpy.shutdown(context=ctx)


def configured(context, radius):
    """The node's primary state after configure with ``comm_radius_m = radius``, and
    the radius its neighbour memory tests against (None if refused)."""
    node = FormationControllerNode(context=context, parameter_overrides=[
        *PAIRS, Parameter('comm_radius_m', value=radius)])
    try:
        node.trigger_configure()
        runtime = getattr(node, 'runtime', None)
        return node.lifecycle_state, runtime and runtime.memory.comm_radius
    finally:
        node.destroy_node()


@pytest.mark.parametrize('radius, radius_used', [(0.0, 5.0), (5.0, 5.0), (7.5, 7.5)])
def test_a_radius_at_or_above_the_largest_b_is_taken(context, radius, radius_used):
    assert configured(context, radius) == ('inactive', radius_used)


def test_a_radius_below_the_largest_b_is_refused(context):
    assert configured(context, 4.5) == ('unconfigured', None)
