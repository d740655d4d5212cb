"""A velocity-controlled robot as the centralized simulation runs it: the controller's
speed limiter and the simulated robot's wheel-speed loop, in the order the two nodes
run them."""

from formation_controller.velocity_output import VelocityLimiter, VelocityLimits
from formation_loops.robot_loop import load_robot_loop
from robot_sim_node.wheel_speed_loop import NAME as VELOCITY_LOOP


class VelocityRobot:
    """A velocity-controlled robot as the centralized simulation runs it: the
    controller node's ``limiter``, and the dynamics node's velocity ``loop``
    (:data:`robot_sim_node.wheel_speed_loop.NAME`, default gains), which the robot's
    :class:`~formation_robot.robot_side.RobotSide` hosts on the plant: the same
    arithmetic in the same order as the two nodes.

    Parameters
    ----------
    r, b : float
        Wheel radius and half axle [m] (the loop's own knowledge of its robot).
    period : float
        The control period [s].
    substeps : int
        Integration substeps per period, one loop step each.
    """

    def __init__(self, r, b, period, substeps):
        self.limiter = VelocityLimiter(VelocityLimits(), period)
        loop_class = load_robot_loop(VELOCITY_LOOP)
        self.loop = loop_class({name: default for name, (default, _) in
                                loop_class.PARAMETERS.items()}, r, b, period / substeps)
