"""The controller's side of the robot interface: what odometry it takes and the
command it sends, per its ``output`` parameter (docs/real_robot.md).

- ``wheel_torque``: the torques of the law (38) as a JointState on
  ``cmd_wheel_torque``, for the project's simulated robot;
- ``effort``: the same torques as a Float64MultiArray on ``effort_topic``, in the
  joint order of a ros2_control JointGroupEffortController (``joints``), for a
  controller on the robot's own computer beside ros2_control;
- ``velocity``: the kinematic layer's ``alpha_v``, ``alpha_w`` as a TwistStamped on
  ``cmd_vel_topic``, within the limits of
  :mod:`formation_controller.velocity_output`, for a velocity-controlled robot
  (diff_drive_controller, or the dynamics node's ``input: velocity``).

The node stays thin: it declares :func:`parameters` and hands every command to
:meth:`CommandOutput.send`.
"""

from geometry_msgs.msg import TwistStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from formation_common import codecs, names
from formation_common.parameters import Param, ParameterError
from formation_common.qos import EXCHANGE_QOS, NEWEST_QOS, SENSOR_LATEST_QOS
from formation_controller.velocity_output import VelocityLimiter, VelocityLimitError, VelocityLimits

#: The subscriptions ``odom_qos`` offers: the project's exchange QoS (its dynamics
#: node publishes reliable, transient local), reliable and volatile with a queue of
#: one (only the newest state is worth a run of the law), or the same best effort
#: (REP-2003's sensor data: matches any publisher).
ODOM_QOS = {'exchange': EXCHANGE_QOS, 'latest': NEWEST_QOS, 'sensor': SENSOR_LATEST_QOS}
#: What an empty ``odom_qos`` means in each mode: lockstep takes every period's
#: state; realtime skips the states that queued up while the process was starved,
#: and takes them from any publisher, as a robot driver's may be best effort.
ODOM_QOS_OF_MODE = {'lockstep': 'exchange', 'realtime': 'sensor'}
#: How a velocity set point is stamped: with the stamp of the odometry it was computed
#: from (the instant it holds for), or with the node's ROS clock when it is sent.
STAMPS = ('state', 'now')


def parameters():
    """The parameters of the robot's side: its odometry and the command to it."""
    limits = VelocityLimits()
    return [
        Param('output', 'wheel_torque', f'command to the robot: one of {", ".join(names.OUTPUTS)}'),
        Param('world_frame', codecs.WORLD_FRAME,
              'frame_id odometry must carry; other odometry is refused'),
        Param('odom_qos', '', "QoS of the odom subscription: 'exchange' (reliable, "
                              "transient local, depth 100), 'latest' (reliable, volatile, a "
                              "queue of one), 'sensor' (the same, best effort: matches any "
                              "publisher) or '' (lockstep 'exchange', realtime 'sensor')"),
        Param('effort_topic', names.EFFORT_COMMANDS.name, 'output effort: the command topic'),
        Param('joints', list(codecs.WHEELS),
              "output effort: the effort controller's joints, in its order"),
        Param('wheel_joints', list(codecs.WHEELS),
              'output effort: the names of the right and of the left wheel joint'),
        Param('cmd_vel_topic', names.CMD_VEL.name, 'output velocity: the command topic'),
        Param('base_frame', '', 'output velocity: frame_id of the set point '
                                "(empty: '<namespace>/base_link')"),
        Param('command_stamp', 'state', "output velocity: stamp set points with the stamp of "
                                        "the odometry they were computed from ('state') or "
                                        "with the node's clock when sent ('now')"),
        Param('linear.x.max_velocity', limits.linear_velocity,
              'output velocity: largest |v| [m/s], 0 = none', low=0.0),
        Param('linear.x.max_acceleration', limits.linear_acceleration,
              'output velocity: largest |dv/dt| [m/s^2], 0 = none', low=0.0),
        Param('angular.z.max_velocity', limits.angular_velocity,
              'output velocity: largest |w| [rad/s], 0 = none', low=0.0),
        Param('angular.z.max_acceleration', limits.angular_acceleration,
              'output velocity: largest |dw/dt| [rad/s^2], 0 = none', low=0.0),
    ]


def odom_qos(p, mode):
    """The QoS profile of the odom subscription that ``p['odom_qos']`` names (empty:
    the one of ``mode``).

    Raises
    ------
    ParameterError
        For a name that is not one of :data:`ODOM_QOS`.
    """
    name = p['odom_qos'] or ODOM_QOS_OF_MODE[mode]
    if name not in ODOM_QOS:
        raise ParameterError(f"odom_qos must be one of {tuple(ODOM_QOS)} or '', "
                             f"got {p['odom_qos']!r}")
    return ODOM_QOS[name]


class CommandOutput:
    """The command publisher of one controller node, in the form its ``output`` names.

    Parameters
    ----------
    node : formation_common.lifecycle.ProjectNode
        The controller node (configured: its ``period`` is set).
    p : dict
        Its declared parameters, :func:`parameters` among them.

    Raises
    ------
    ParameterError
        For an unknown output or stamp, joints that do not name the two wheels, or
        a negative velocity limit.
    """

    def __init__(self, node, p):
        self.output = p['output']
        if self.output not in names.OUTPUTS:
            raise ParameterError(f'output must be one of {names.OUTPUTS}, got {self.output!r}')
        self._node = node
        self._limiter = None
        if self.output == 'wheel_torque':
            self.publisher = node.publisher(JointState, names.CMD_WHEEL_TORQUE.name, EXCHANGE_QOS)
        elif self.output == 'effort':
            self._joints = list(p['joints'])
            self._wheel_joints = list(p['wheel_joints'])
            if len(self._wheel_joints) != 2 or sorted(self._joints) != sorted(self._wheel_joints):
                raise ParameterError(f'joints {self._joints} must name each of wheel_joints '
                                     f'{self._wheel_joints} (right, left) once')
            self.publisher = node.publisher(Float64MultiArray, p['effort_topic'], EXCHANGE_QOS)
        else:
            if p['command_stamp'] not in STAMPS:
                raise ParameterError(f'command_stamp must be one of {STAMPS}, '
                                     f"got {p['command_stamp']!r}")
            self._stamp_now = p['command_stamp'] == 'now'
            self._base_frame = p['base_frame'] or codecs.base_frame(node.get_namespace())
            try:
                self._limiter = VelocityLimiter(VelocityLimits(
                    p['linear.x.max_velocity'], p['linear.x.max_acceleration'],
                    p['angular.z.max_velocity'], p['angular.z.max_acceleration']), node.period)
            except VelocityLimitError as err:
                raise ParameterError(str(err)) from None
            self.publisher = node.publisher(TwistStamped, p['cmd_vel_topic'], EXCHANGE_QOS)

    def send(self, t, tau_right, tau_left, velocity=(0.0, 0.0)):
        """Send the command of time ``t`` [s]: the torques [N m], or the set point
        ``velocity`` ``(v, w)`` within the limits (``(0, 0)``: stop)."""
        if self.output == 'wheel_torque':
            self.publisher.publish(codecs.wheel_command(t, tau_right, tau_left))
        elif self.output == 'effort':
            self.publisher.publish(codecs.joint_group_msg(self._joints, self._wheel_joints,
                                                          tau_right, tau_left))
        else:
            v, w = self._limiter.limit(t, *velocity)
            stamp_t = self._node.get_clock().now().nanoseconds * 1e-9 if self._stamp_now else t
            self.publisher.publish(codecs.velocity_msg(stamp_t, self._base_frame, v, w))

    def stop_without_state(self, t):
        """Send the stop of a controller that has no state of its own at ``t``: zero
        torque, or the set point ``(0, 0)`` at once (nothing to ramp down from; the
        robot's own velocity loop brakes)."""
        if self._limiter is not None:
            self._limiter.reset(t)
        self.send(t, 0.0, 0.0)
