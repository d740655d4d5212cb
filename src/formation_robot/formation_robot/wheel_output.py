"""What the ``robot_side`` node writes to a robot's ros2_control forward command
controller each motor period: :class:`WheelOutput`.

Two controllers take a differential robot's wheels (``output``):

- ``effort``: a JointGroupEffortController; the loop beside the motors
  (:class:`formation_loops.torque_loop.FormationTorqueLoop`) turns the set point and
  the robot's own state into wheel torques [N m] every motor period; its stop action
  is its brake, the torques that bring v and w to zero from that state;
- ``velocity``: a JointGroupVelocityController, whose own loop tracks wheel speeds
  [rad/s]: the set point's alphas, held to first order, as wheel speeds; its stop
  action is zero wheel speed.

Without a fresh state of its own the loop cannot brake: an effort controller then
gets zero torque (the robot coasts down under its damping), a velocity controller
zero speed. A forward command controller holds the last command it got, so what is
written last, when the node stops, is that same state-free action
(:meth:`WheelOutput.idle`).

The module imports neither rclpy nor message types.
"""

OUTPUTS = ('effort', 'velocity')

#: Below these the robot is at rest: a node told to stop brakes until then.
REST_SPEED_MPS = 0.01
REST_YAW_RATE_RADPS = 0.02


class WheelOutput:
    """The values ``(right, left)`` a robot side writes, per its ``output``.

    Parameters
    ----------
    output : {'effort', 'velocity'}
    loop : formation_loops.torque_loop.FormationTorqueLoop
        The loop beside the motors the set points are for.

    Raises
    ------
    ValueError
        For an output not in :data:`OUTPUTS`.
    """

    def __init__(self, output, loop):
        if output not in OUTPUTS:
            raise ValueError(f'output must be one of {OUTPUTS}, got {output!r}')
        self.output = output
        self.loop = loop

    @property
    def unit(self):
        return 'N m' if self.output == 'effort' else 'rad/s'

    @property
    def idle_action(self):
        """What :meth:`idle` does, in words."""
        return ('zero torque, the robot coasts' if self.output == 'effort'
                else 'zero wheel speed')

    def values(self, drive, t, state):
        """``(right, left)`` for :class:`formation_robot.robot_side.Drive` ``drive`` at
        the loop's time ``t`` [s] on the robot's own ``state``
        (:class:`formation_loops.robot_loop.LoopState`)."""
        if self.output == 'effort':
            return drive.loop(t, state)
        if drive.stopping:
            return 0.0, 0.0
        v, w = self.loop.velocities(t)
        r, b = self.loop.r, self.loop.b
        return (v + b * w) / r, (v - b * w) / r

    def idle(self):
        """``(right, left)`` without a state to act on: zero torque or zero speed."""
        return 0.0, 0.0


def at_rest(state):
    """Whether the robot of ``state`` (a LoopState) is at rest
    (:data:`REST_SPEED_MPS`, :data:`REST_YAW_RATE_RADPS`)."""
    return abs(state.v) < REST_SPEED_MPS and abs(state.w) < REST_YAW_RATE_RADPS
