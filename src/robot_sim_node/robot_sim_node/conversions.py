"""Message <-> value conversions of the simulated robot (and of its world).

Frames follow REP-105: poses are in the common world frame ``map`` (the
simulation's ground truth), the body frame is ``<namespace>/base_link`` (x forward,
z up, REP-103). Wheels are named, never indexed: ``right_wheel_joint`` is wheel 1,
whose speed is ``(v + b w) / r``; ``left_wheel_joint`` is wheel 2.
"""

import math

from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from formation_common import names
from formation_common.records import RecordError, pack_records, record_fields, unpack_records
from robot_sim_node.frames import yaw_from_quaternion, yaw_to_quaternion

WORLD_FRAME = names.WORLD_FRAME
WHEELS = names.WHEEL_JOINTS
#: Record layout of ``radio/neighbour_states``: a robot's odometry as its neighbours
#: hear it (see :mod:`formation_common.records` for the record form).
STATE_FIELDS = ('t', 'id', 'x', 'y', 'phi', 'v', 'w')
#: The first fields of a ``robot_loop/internals`` record; the loop's own follow.
LOOP_INTERNAL_FIELDS = ('t', 'tau_right', 'tau_left')


class CommandError(ValueError):
    """A wheel command that names the wheels wrongly or carries bad values."""


def stamp(t):
    """``builtin_interfaces/Time`` of a time ``t`` [s] (>= 0), or ``t`` itself if it is
    one already."""
    if isinstance(t, Time):
        return t
    return time_of_ns(round(t * 1e9))


def time_of_ns(nanoseconds):
    """``builtin_interfaces/Time`` of ``nanoseconds`` (an int, >= 0), exactly."""
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def seconds(time_msg):
    """The time [s] of a ``builtin_interfaces/Time``."""
    return time_msg.sec + time_msg.nanosec * 1e-9


def base_frame(namespace):
    """The body frame of the robot in ``namespace`` (``/robot_1`` -> ``robot_1/base_link``)."""
    prefix = namespace.strip('/')
    return f'{prefix}/base_link' if prefix else 'base_link'


def odometry(t, namespace, x, y, yaw, v, w):
    """``nav_msgs/Odometry`` of a planar state: pose in ``map``, twist in the body frame."""
    msg = Odometry()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = base_frame(namespace)
    msg.pose.pose.position.x = x
    msg.pose.pose.position.y = y
    q = msg.pose.pose.orientation
    q.x, q.y, q.z, q.w = yaw_to_quaternion(yaw)
    msg.twist.twist.linear.x = v
    msg.twist.twist.angular.z = w
    return msg


def planar_state(msg):
    """``(t, x, y, yaw, v, w)`` of an Odometry message; yaw in [-pi, pi]."""
    pose = msg.pose.pose
    q = pose.orientation
    return (seconds(msg.header.stamp), pose.position.x, pose.position.y,
            yaw_from_quaternion(q.x, q.y, q.z, q.w), msg.twist.twist.linear.x,
            msg.twist.twist.angular.z)


def wheel_states(t, angles, omega_right, omega_left, tau_right, tau_left):
    """``sensor_msgs/JointState`` of the wheels: angles ``(right, left)`` [rad], speeds
    [rad/s] and applied torques [N m]."""
    msg = JointState()
    msg.header.stamp = stamp(t)
    msg.name = list(WHEELS)
    msg.position = [float(angles[0]), float(angles[1])]
    msg.velocity = [omega_right, omega_left]
    msg.effort = [tau_right, tau_left]
    return msg


def wheel_command(t, tau_right, tau_left):
    """The torque command for the period starting at ``t``: JointState ``effort`` [N m]."""
    msg = JointState()
    msg.header.stamp = stamp(t)
    msg.name = list(WHEELS)
    msg.effort = [tau_right, tau_left]
    return msg


def torques(msg):
    """``(t, tau_right, tau_left)`` of a wheel command, looked up by wheel name.

    Raises
    ------
    CommandError
        If a wheel is missing or named twice, efforts do not match names, or a
        torque is not finite.
    """
    names = list(msg.name)
    if sorted(names) != sorted(WHEELS) or len(msg.effort) != len(names):
        raise CommandError(f'wheel command must name {list(WHEELS)} with one effort each, '
                           f'got names {names} and {len(msg.effort)} efforts')
    effort = dict(zip(names, msg.effort))
    tau_right, tau_left = effort[WHEELS[0]], effort[WHEELS[1]]
    if not (math.isfinite(tau_right) and math.isfinite(tau_left)):
        raise CommandError(f'non-finite wheel torque ({tau_right}, {tau_left})')
    return seconds(msg.header.stamp), tau_right, tau_left


def velocity_command(msg):
    """``(t, v, w)`` of a ``geometry_msgs/TwistStamped`` set point: ``linear.x`` [m/s]
    and ``angular.z`` [rad/s] in the body frame; the other components are ignored, as
    diff_drive_controller ignores them.

    Raises
    ------
    CommandError
        If ``v`` or ``w`` is not finite.
    """
    v, w = msg.twist.linear.x, msg.twist.angular.z
    if not (math.isfinite(v) and math.isfinite(w)):
        raise CommandError(f'non-finite velocity set point (v, w) = ({v}, {w})')
    return seconds(msg.header.stamp), v, w


def loop_command_msg(t, fields, values):
    """The set point ``values`` (named ``fields``) for a robot-side loop, holding from
    trial time ``t``: one record of ``('t', *fields)``."""
    return pack_records(('t', *fields), [(t, *values)])


def loop_command(msg, fields):
    """``(t, values)`` of a loop command whose record must name exactly ``fields``.

    Raises
    ------
    RecordError
        On another layout (a command meant for another loop), not one record, or a
        non-finite value.
    """
    rows = unpack_records(msg, ('t', *fields), max_rows=1)
    if len(rows) != 1:
        raise RecordError(f'a loop command holds one record, got {len(rows)}')
    return rows[0][0], rows[0][1:]


def loop_internals_msg(t, tau_right, tau_left, internals):
    """One ``robot_loop/internals`` record: the loop's torque at ``t`` and its
    ``internals`` (``{name: float}``)."""
    return pack_records((*LOOP_INTERNAL_FIELDS, *internals),
                        [(t, tau_right, tau_left, *internals.values())])


def loop_internals_from_msg(msg):
    """The record of a ``robot_loop/internals`` message as a dict by field name.

    Raises
    ------
    RecordError
        If it does not start with :data:`LOOP_INTERNAL_FIELDS`, is not one record or
        holds a non-finite value.
    """
    fields = record_fields(msg)
    if fields[:len(LOOP_INTERNAL_FIELDS)] != LOOP_INTERNAL_FIELDS:
        raise RecordError(f'loop internals must start with {LOOP_INTERNAL_FIELDS}, got {fields}')
    rows = unpack_records(msg, fields, max_rows=1)
    if len(rows) != 1:
        raise RecordError(f'a loop internals message holds one record, got {len(rows)}')
    return dict(zip(fields, rows[0]))
