"""Every message <-> value conversion of the project: the one module that changes when
a message type changes.

Nodes, the runner's tools and the tests convert here and nowhere else; what they
convert to are plain values (:mod:`formation_common.values`, tuples, floats).

Time and frames. Stamps are ``builtin_interfaces/Time`` of the trial time [s]
(:func:`stamp`, :func:`seconds`). Poses are in the common world frame ``map`` (the
simulation's ground truth, REP-105); a robot's body frame is
``<namespace>/base_link`` (x forward, z up, REP-103). Wheels are named, never
indexed: ``right_wheel_joint`` is wheel 1, whose speed is ``(v + b w) / r``;
``left_wheel_joint`` is wheel 2.

A robot and its dynamics: ``odom`` (``nav_msgs/Odometry``: :func:`odometry`,
:func:`planar_state`), ``joint_states`` (:func:`wheel_states`) and the commands:
wheel torques (``sensor_msgs/JointState`` effort: :func:`wheel_command`,
:func:`torques`), a ros2_control joint group's command (:func:`joint_group_msg`), a body velocity
(``geometry_msgs/TwistStamped``: :func:`velocity_msg`, :func:`velocity_command`), or
a robot-side loop's set point and internals (records: :func:`loop_command_msg`,
:func:`loop_command`, :func:`loop_internals_msg`, :func:`loop_internals_from_msg`).

The record topics (``std_msgs/Float64MultiArray`` laid out by
:mod:`formation_common.records`):

- ``/reference``: one record of :data:`REFERENCE_FIELDS`, the reference sample;
- ``radio/neighbour_states`` (from the range relay, one record per neighbour heard,
  ascending id): :data:`STATE_FIELDS`, each neighbour's odometry at time ``t``;
- ``radio/broadcast`` (one record) and ``radio/neighbour_broadcasts`` (relayed):
  :data:`BROADCAST_FIELDS`, the robot's state, its own reference ``q_id`` and the
  phase-1 terms of the law at time ``t`` (:class:`formation_common.values.SharedTerms`);
- ``internals``: :data:`INTERNAL_FIELDS`, one record per control instant (with the
  torque loop at the robot its ``tau_*`` and ``theta_hat_*`` are 0: the loop beside
  the motors owns them and publishes them on ``robot_loop/internals``, whose
  records start with :data:`LOOP_INTERNAL_FIELDS`).

The safety path: the position the collision monitor takes from an Odometry
(:func:`position`), the stop states (``std_msgs/Bool``: :func:`stop_msg`), the
monitor's state (``formation_interfaces/MonitorState``: :func:`monitor_state_msg`),
which the trial runner reads back (:func:`stops_of_state`), and its status on
``/diagnostics`` for diagnostic tools (:func:`stops_status`).
"""

import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from formation_interfaces.msg import MonitorState, RobotStop
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray

from formation_common import names
from formation_common.frames import yaw_from_quaternion, yaw_to_quaternion
from formation_common.records import RecordError, pack_records, record_fields, unpack_records
from formation_common.values import ReferenceSample, RobotState, SharedTerms


# --- a robot, its wheels and its commands ---------------------------------------------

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
    joints = list(msg.name)
    if sorted(joints) != sorted(WHEELS) or len(msg.effort) != len(joints):
        raise CommandError(f'wheel command must name {list(WHEELS)} with one effort each, '
                           f'got names {joints} and {len(msg.effort)} efforts')
    effort = dict(zip(joints, msg.effort))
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


# --- the radio and the controller's internals -----------------------------------------

BROADCAST_FIELDS = ('t', 'id', 'x', 'y', 'phi', 'v', 'w', 'x_ref', 'y_ref', 'omega_x', 'omega_y',
                    'omega_dot_x', 'omega_dot_y', 'alpha_phi', 'alpha_v', 'alpha_v_dot',
                    'phi_e_a_omega_x', 'phi_e_a_omega_y')
INTERNAL_FIELDS = (
    't', 'phi_e', 'alpha_phi', 'alpha_v', 'alpha_v_dot', 'alpha_w', 'alpha_w_dot',
    'omega_x', 'omega_y', 'omega_dot_x', 'omega_dot_y', 'kappa_x', 'kappa_y', 'v_e', 'w_e',
    'goal', 'beta_sum', 'lyapunov_share', 'tau_right', 'tau_left',
    'theta_hat_0', 'theta_hat_1', 'theta_hat_2', 'theta_hat_3', 'theta_hat_4', 'theta_hat_5',
    'neighbours_heard', 'neighbours_remembered', 'neighbour_age_s')


def states_from_msg(msg, max_rows):
    """``[(t, id, RobotState)]`` of a state message of at most ``max_rows`` records
    (the number of robots of the trial).

    Raises
    ------
    RecordError
        On more records than ``max_rows`` (refused before any is decoded), a wrong
        layout, a non-finite value or a non-integer id.
    """
    out = []
    for t, rid, x, y, phi, v, w in unpack_records(msg, STATE_FIELDS, max_rows=max_rows):
        out.append((t, _robot_id(rid), RobotState(x, y, phi, v, w)))
    return out


def broadcast_msg(t, state, reference, shared):
    """A robot's broadcast of time ``t``: its RobotState, ``(x_ref, y_ref)`` and SharedTerms."""
    s = shared
    return pack_records(BROADCAST_FIELDS, [(
        t, s.id, state.x, state.y, state.phi, state.v, state.w, *reference, *s.omega,
        *s.omega_dot, s.alpha_phi, s.alpha_v, s.alpha_v_dot, *s.phi_e_a_omega)])


def broadcasts_from_msg(msg, max_rows):
    """``[(t, RobotState, (x_ref, y_ref), SharedTerms)]`` of a broadcast message of at
    most ``max_rows`` records (the number of robots of the trial).

    Raises
    ------
    RecordError
        On more records than ``max_rows`` (refused before any is decoded), a wrong
        layout, a non-finite value or a non-integer id.
    """
    out = []
    for (t, rid, x, y, phi, v, w, xr, yr, ox, oy, odx, ody, aphi, av, avd, pex,
         pey) in unpack_records(msg, BROADCAST_FIELDS, max_rows=max_rows):
        out.append((t, RobotState(x, y, phi, v, w), (xr, yr),
                    SharedTerms(_robot_id(rid), (ox, oy), (odx, ody), aphi, av, avd, (pex, pey))))
    return out


def internals_msg(t, local, out, theta_hat_used, lyapunov_share, neighbour_age, remembered):
    """One record of the controller's internals at time ``t``; ``neighbour_age`` [s] is
    how much older than ``t`` the oldest neighbour broadcast used was (0 for none), and
    ``remembered`` how many of the neighbours used were not heard this instant."""
    sh = local.shared
    return pack_records(INTERNAL_FIELDS, [(
        t, local.phi_e, sh.alpha_phi, sh.alpha_v, sh.alpha_v_dot, out.alpha_w, out.alpha_w_dot,
        *sh.omega, *sh.omega_dot, *out.kappa, *out.varpi_e, local.goal, local.beta_sum,
        lyapunov_share, out.tau_right, out.tau_left, *theta_hat_used, len(local.pairs),
        remembered, neighbour_age)])


def internals_from_msg(msg):
    """The internals record of ``msg`` as a dict keyed by :data:`INTERNAL_FIELDS`."""
    rows = unpack_records(msg, INTERNAL_FIELDS, max_rows=1)
    if len(rows) != 1:
        raise RecordError(f'an internals message holds one record, got {len(rows)}')
    return dict(zip(INTERNAL_FIELDS, rows[0]))


def joint_group_msg(joints, wheel_joints, right, left):
    """The wheels' values as a ros2_control forward command controller takes them
    (JointGroupEffortController: torques [N m]; JointGroupVelocityController: speeds
    [rad/s]): one entry per name of ``joints`` (the controller's order), each the value
    of the wheel ``wheel_joints`` (``[right, left]``) names; no layout, no stamp."""
    value_of = dict(zip(wheel_joints, (right, left)))
    return Float64MultiArray(data=[float(value_of[name]) for name in joints])


def loop_state(msg, r, b):
    """The :class:`formation_loops.robot_loop.LoopState` fields ``(x, y, phi, v, w,
    omega_right, omega_left)`` of an Odometry message, the wheel speeds [rad/s] from
    the body twist of a robot of wheel radius ``r`` and half axle ``b`` [m] (rolling
    without slip: ``omega = (v +- b w) / r``)."""
    _, x, y, yaw, v, w = planar_state(msg)
    return x, y, yaw, v, w, (v + b * w) / r, (v - b * w) / r


def velocity_msg(t, frame_id, v, w):
    """A body velocity set point: ``linear.x`` = ``v`` [m/s], ``angular.z`` = ``w``
    [rad/s] in ``frame_id`` (the robot's base frame), stamped ``t`` [s]."""
    msg = TwistStamped()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = frame_id
    msg.twist.linear.x = v
    msg.twist.angular.z = w
    return msg


def _robot_id(value):
    if value != int(value) or value < 0:
        raise RecordError(f'robot id {value} is not a non-negative integer')
    return int(value)


# --- the reference --------------------------------------------------------------------

REFERENCE_FIELDS = tuple(ReferenceSample.__dataclass_fields__)


def reference_to_msg(sample):
    """One reference sample as a one-record message."""
    return pack_records(REFERENCE_FIELDS, [[getattr(sample, f) for f in REFERENCE_FIELDS]])


def reference_from_msg(msg):
    """The :class:`ReferenceSample` of a reference message.

    Raises
    ------
    RecordError
        If the message is not one finite reference record with ``u > 0``.
    """
    rows = unpack_records(msg, REFERENCE_FIELDS, max_rows=1)
    if len(rows) != 1:
        raise RecordError(f'a reference message holds one record, got {len(rows)}')
    sample = ReferenceSample(*rows[0])
    if not sample.u > 0.0:
        raise RecordError(f'reference speed u = {sample.u} is not > 0')
    return sample


# --- the safety path ------------------------------------------------------------------

def position(msg):
    """``(frame, stamp [s], x, y, v)`` of an Odometry message: its header's frame and
    stamp, its position and its forward speed (twist ``linear.x``)."""
    point = msg.pose.pose.position
    return (msg.header.frame_id, seconds(msg.header.stamp), point.x, point.y,
            msg.twist.twist.linear.x)


def stop_msg(stopped):
    """The ``std_msgs/Bool`` of a stop state: True stops, False releases."""
    return Bool(data=bool(stopped))


def status_name(fqn):
    """The name of the stops status of the monitor node ``fqn``."""
    return fqn + names.STOPS_STATUS_SUFFIX


def stops_status(fqn, monitor):
    """The ``DiagnosticStatus`` of a :class:`formation_safety.stops.StopMonitor`: ERROR
    while any robot is held stopped (by the monitor or the e-stop), one value per
    stop in force with its reason, and the monitor's two thresholds."""
    values = [KeyValue(key=names.STOP_KEY_FORMAT.format(id=rid), value=reason)
              for rid, reason in sorted(monitor.stopped.items())]
    if monitor.e_stop_since is not None:
        values.append(KeyValue(key=names.E_STOP_KEY,
                               value=E_STOP_REASON.format(t=monitor.e_stop_since)))
    held = [value.key for value in values]
    return DiagnosticStatus(
        level=DiagnosticStatus.ERROR if held else DiagnosticStatus.OK, name=status_name(fqn),
        message=f'stopped: {", ".join(held)}' if held else 'no robot stopped',
        values=values + [KeyValue(key='clearance_m', value=f'{monitor.clearance_m:g}'),
                         KeyValue(key='odom_timeout_s', value=f'{monitor.odom_timeout_s:g}')])


#: The reason of the e-stop, at the monitor's trial time ``t`` [s].
E_STOP_REASON = 'engaged at t = {t:.3f} s: every robot is stopped'


def monitor_state_msg(monitor, since, stamp_ns):
    """The ``formation_interfaces/MonitorState`` of a :class:`formation_safety.stops.
    StopMonitor`: each stop in force with its reason and ``since[robot id]`` [ns, ROS
    time], and the e-stop's (``since['e_stop']``), stamped ``stamp_ns``."""
    msg = MonitorState(stops=[RobotStop(id=rid, reason=reason, clearance_m=math.nan,
                                        since=time_of_ns(since.get(rid, stamp_ns)))
                              for rid, reason in sorted(monitor.stopped.items())],
                       e_stop=monitor.e_stop_since is not None)
    if msg.e_stop:
        msg.e_stop_since = time_of_ns(since.get(names.E_STOP_KEY, stamp_ns))
        msg.e_stop_reason = E_STOP_REASON.format(t=monitor.e_stop_since)
    msg.header.stamp = time_of_ns(stamp_ns)
    msg.header.frame_id = WORLD_FRAME
    return msg


def stops_of_state(msg):
    """``{key: reason}`` of the stops a MonitorState ``msg`` holds in force
    (``robot_<id>``, ``e_stop``)."""
    found = {names.STOP_KEY_FORMAT.format(id=stop.id): stop.reason for stop in msg.stops}
    if msg.e_stop:
        found[names.E_STOP_KEY] = msg.e_stop_reason
    return found


def diagnostics(status):
    """A ``DiagnosticArray`` of the one ``status`` (its stamp left to the caller)."""
    return DiagnosticArray(status=[status])
