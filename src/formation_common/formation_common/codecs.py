"""Every message <-> value conversion of the project: the one module that changes when
a message type changes (over 500 lines because it is that one module: the project's
own types and every standard one its nodes take).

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
a robot-side loop's set point and internals (``formation_interfaces/LoopCommand``:
:func:`loop_command_msg`, :func:`loop_command`; ``LoopInternals``:
:func:`loop_internals_msg`, :func:`loop_internals_from_msg`).

The formation's own topics, each of a ``formation_interfaces`` type with a
``std_msgs/Header`` (stamped with the instant it holds for on the publisher's ROS
clock, frame ``map``) and the trial time ``t_s`` it holds for:

- ``/reference`` (``ReferenceSample``: :func:`reference_to_msg`, :func:`reference_from_msg`);
- ``radio/broadcast`` (``Broadcast``: :func:`broadcast_msg`, :func:`broadcast_row`): the
  robot's state, its own reference ``q_id`` and the phase-1 terms of the law
  (:class:`formation_common.values.SharedTerms`); relayed in
  ``radio/neighbour_broadcasts`` (``NeighbourBroadcasts``: :func:`neighbour_broadcasts_msg`,
  :func:`broadcasts_from_msg`);
- ``radio/neighbour_states`` (``NeighbourStates``, from the range relay, one
  ``RobotState`` per neighbour heard, ascending id: :func:`neighbour_states_msg`,
  :func:`states_from_msg`), each neighbour's odometry at its ``t_s``;
- ``internals`` (``ControllerInternals``: :func:`internals_msg`,
  :func:`internals_from_msg`), one per control instant (with the torque loop at the
  robot its torques and Theta_hat are 0: the loop beside the motors owns them and
  publishes them on ``robot_loop/internals``).

A decoder refuses (:class:`MessageError`) a non-finite value, and a relayed array
longer than the number of robots before it decodes a single entry.

The safety path: the position the collision monitor takes from an Odometry
(:func:`position`), the stop states (``std_msgs/Bool``: :func:`stop_msg`), the
monitor's state (``formation_interfaces/MonitorState``: :func:`monitor_state_msg`),
which the trial runner reads back (:func:`stops_of_state`), and its status on
``/diagnostics`` for diagnostic tools (:func:`stops_status`).
"""

import functools
import importlib
import math

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from formation_interfaces.msg import (
    Broadcast, ControllerInternals, LoopCommand, LoopInternals, MonitorState, NeighbourBroadcasts,
    NeighbourStates, RobotStop)
from formation_interfaces.msg import ReferenceSample as ReferenceMsg
from formation_interfaces.msg import RobotState as RobotStateMsg
from geometry_msgs.msg import Point, TransformStamped, TwistStamped, Vector3
from rclpy.serialization import deserialize_message, serialize_message
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, Header
from tf2_msgs.msg import TFMessage

from formation_common import names
from formation_common.frames import yaw_from_quaternion, yaw_to_quaternion
from formation_common.values import ReferenceSample, RobotState, SharedTerms


class MessageError(ValueError):
    """A message whose values or size are not what its receiver takes."""


def message_type(topic):
    """The message class of a :class:`formation_common.names.Topic` (its ``type``,
    ``package/msg/Name``), so that a topic's type is named in one place."""
    package, kind, name = topic.type.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


# --- a robot, its wheels and its commands ---------------------------------------------

WORLD_FRAME = names.WORLD_FRAME
WHEELS = names.WHEEL_JOINTS
#: The values of a ``RobotState`` in ``radio/neighbour_states`` (a robot's odometry
#: as its neighbours hear it), in the order the relay keeps them as rows.
STATE_FIELDS = ('t', 'id', 'x', 'y', 'phi', 'v', 'w')
#: The ``LoopCommand`` field of each value a loop's ``COMMAND_FIELDS`` may name.
LOOP_COMMAND_FIELDS = {
    'alpha_v': 'alpha_v_mps', 'alpha_w': 'alpha_w_radps', 'alpha_v_dot': 'alpha_v_dot_mps2',
    'alpha_w_dot': 'alpha_w_dot_radps2', 'kappa_x': 'kappa_x', 'kappa_y': 'kappa_y',
    'phi_e': 'phi_e_rad'}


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
    return _frame(namespace, 'base_link')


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


def transforms_msg(t, namespace, x, y, yaw, wheels):
    """The ``tf2_msgs/TFMessage`` of a robot's frames at ``t``: ``map -> <ns>/base_link``
    (the pose ``x, y, yaw``) and, for each of ``wheels`` ``[(link, (x, y, z), angle)]``,
    ``<ns>/base_link -> <ns>/<link>`` turned by its angle [rad] about its y axis (a
    wheel joint's axis)."""
    base = base_frame(namespace)
    out = [_transform(t, WORLD_FRAME, base, (x, y, 0.0), yaw_to_quaternion(yaw))]
    for link, origin, angle in wheels:
        half = 0.5 * angle
        out.append(_transform(t, base, _frame(namespace, link), origin,
                              (0.0, math.sin(half), 0.0, math.cos(half))))
    return TFMessage(transforms=out)


def static_transforms_msg(t, namespace, links):
    """The ``/tf_static`` ``TFMessage`` of the links fixed to a robot's base,
    ``[(link, (x, y, z))]``, stamped ``t``."""
    base = base_frame(namespace)
    return TFMessage(transforms=[_transform(t, base, _frame(namespace, link), origin,
                                            (0.0, 0.0, 0.0, 1.0)) for link, origin in links])


def _frame(namespace, link):
    """The frame of the robot in ``namespace``'s ``link`` (its namespace as prefix)."""
    prefix = namespace.strip('/')
    return f'{prefix}/{link}' if prefix else link


def _transform(t, parent, child, origin, rotation):
    msg = TransformStamped()
    msg.header.stamp = stamp(t)
    msg.header.frame_id = parent
    msg.child_frame_id = child
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = (
        float(value) for value in origin)
    q = msg.transform.rotation
    q.x, q.y, q.z, q.w = rotation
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


def loop_command_msg(t, fields, values, header_stamp=None):
    """The set point ``values`` (named ``fields``, a loop's ``COMMAND_FIELDS``) for a
    robot-side loop, holding from trial time ``t``: a ``LoopCommand``.

    Raises
    ------
    MessageError
        If ``fields`` names a value the message does not carry.
    """
    msg = LoopCommand(header=_header(t, header_stamp), t_s=float(t))
    for name, value in zip(_loop_command_names(fields), values):
        setattr(msg, name, float(value))
    return msg


def loop_command(msg, fields):
    """``(t, values)`` of a ``LoopCommand``, the values in the order of ``fields``.

    Raises
    ------
    MessageError
        If ``fields`` names a value the message does not carry (a loop that takes
        another set point), or a value is not finite.
    """
    values = tuple(getattr(msg, name) for name in _loop_command_names(fields))
    _finite('loop command', (msg.t_s, *values))
    return msg.t_s, values


def _loop_command_names(fields):
    try:
        return [LOOP_COMMAND_FIELDS[name] for name in fields]
    except KeyError as err:
        raise MessageError(f'{names.LOOP_COMMAND.type} carries {tuple(LOOP_COMMAND_FIELDS)}, '
                           f'not {err.args[0]!r}') from None


def loop_internals_msg(t, tau_right, tau_left, internals, header_stamp=None):
    """The ``LoopInternals`` of a robot-side loop: its torque at ``t`` and its
    ``internals`` (``{name: float}``): Theta_hat (``theta_hat_0`` ...) and
    ``estimate_restarts``, which the message names (0 for a loop without them); any
    other a loop has goes in ``names``/``values``."""
    msg = LoopInternals(header=_header(t, header_stamp), t_s=float(t),
                        tau_right_nm=float(tau_right), tau_left_nm=float(tau_left))
    # A loop without an estimate (not the paper's) sends zeros.
    theta = [internals.get(name, 0.0) for name in THETA_HAT_FIELDS]
    msg.theta_hat = [float(value) for value in theta]
    msg.estimate_restarts = int(internals.get('estimate_restarts', 0))
    other = [name for name in internals if name not in (*THETA_HAT_FIELDS, 'estimate_restarts')]
    msg.names = other
    msg.values = [float(internals[name]) for name in other]
    return msg


def loop_internals_from_msg(msg):
    """A ``LoopInternals`` as a dict: ``t``, ``tau_right``, ``tau_left``, the loop's
    values by name (Theta_hat as ``theta_hat_0`` ..., ``estimate_restarts``).

    Raises
    ------
    MessageError
        If the names and values of a loop's own do not pair up, or a value is not finite.
    """
    if len(msg.names) != len(msg.values):
        raise MessageError(f'loop internals: {len(msg.names)} names for {len(msg.values)} values')
    record = {'t': msg.t_s, 'tau_right': msg.tau_right_nm, 'tau_left': msg.tau_left_nm,
              **dict(zip(THETA_HAT_FIELDS, (float(v) for v in msg.theta_hat))),
              'estimate_restarts': float(msg.estimate_restarts),
              **dict(zip(msg.names, (float(v) for v in msg.values)))}
    _finite('loop internals', [record['t'], record['tau_right'], record['tau_left'],
                               *msg.values])
    return record


# --- the radio and the controller's internals -----------------------------------------

BROADCAST_FIELDS = ('t', 'id', 'x', 'y', 'phi', 'v', 'w', 'x_ref', 'y_ref', 'omega_x', 'omega_y',
                    'omega_dot_x', 'omega_dot_y', 'alpha_phi', 'alpha_v', 'alpha_v_dot',
                    'phi_e_a_omega_x', 'phi_e_a_omega_y')
#: The fields of a ``Broadcast`` after its ``state``, in the order of
#: :data:`BROADCAST_FIELDS`.
_BROADCAST_TERMS = ('x_ref_m', 'y_ref_m', 'omega_x', 'omega_y', 'omega_dot_x', 'omega_dot_y',
                    'alpha_phi_rad', 'alpha_v_mps', 'alpha_v_dot_mps2', 'phi_e_a_omega_x',
                    'phi_e_a_omega_y')
THETA_HAT_FIELDS = tuple(f'theta_hat_{n}' for n in range(6))
INTERNAL_FIELDS = (
    't', 'phi_e', 'alpha_phi', 'alpha_v', 'alpha_v_dot', 'alpha_w', 'alpha_w_dot',
    'omega_x', 'omega_y', 'omega_dot_x', 'omega_dot_y', 'kappa_x', 'kappa_y', 'v_e', 'w_e',
    'goal', 'beta_sum', 'lyapunov_share', 'tau_right', 'tau_left', *THETA_HAT_FIELDS,
    'neighbours_heard', 'neighbours_remembered', 'neighbour_age_s')
#: The ``ControllerInternals`` field of each of :data:`INTERNAL_FIELDS` but Theta_hat
#: (the array ``theta_hat``).
_INTERNAL_NAMES = {
    't': 't_s', 'phi_e': 'phi_e_rad', 'alpha_phi': 'alpha_phi_rad', 'alpha_v': 'alpha_v_mps',
    'alpha_v_dot': 'alpha_v_dot_mps2', 'alpha_w': 'alpha_w_radps',
    'alpha_w_dot': 'alpha_w_dot_radps2', 'omega_x': 'omega_x', 'omega_y': 'omega_y',
    'omega_dot_x': 'omega_dot_x', 'omega_dot_y': 'omega_dot_y', 'kappa_x': 'kappa_x',
    'kappa_y': 'kappa_y', 'v_e': 'v_error_mps', 'w_e': 'w_error_radps', 'goal': 'goal',
    'beta_sum': 'beta_sum', 'lyapunov_share': 'lyapunov_share', 'tau_right': 'tau_right_nm',
    'tau_left': 'tau_left_nm', 'neighbours_heard': 'neighbours_heard',
    'neighbours_remembered': 'neighbours_remembered', 'neighbour_age_s': 'neighbour_age_s'}


def _state_msg(row):
    """The ``RobotState`` of a row ``(t, id, x, y, phi, v, w)``."""
    t, rid, x, y, phi, v, w = row
    return RobotStateMsg(id=int(rid), t_s=float(t), x_m=float(x), y_m=float(y),
                         heading_rad=float(phi), speed_mps=float(v), yaw_rate_radps=float(w))


def _state_row(msg):
    """``(t, id, x, y, phi, v, w)`` of a ``RobotState``.

    Raises
    ------
    MessageError
        If a value is not finite.
    """
    row = (msg.t_s, msg.id, msg.x_m, msg.y_m, msg.heading_rad, msg.speed_mps, msg.yaw_rate_radps)
    _finite(f'state of robot {msg.id}', row)
    return row


#: The longest frame id [characters] the size bound of a relayed array allows for.
MAX_FRAME_CHARS = 256


@functools.lru_cache(maxsize=None)
def size_bound(topic, entries):
    """The most bytes a serialized ``radio/neighbour_states`` or
    ``radio/neighbour_broadcasts`` message (``topic``) of ``entries`` entries takes,
    with frame ids of :data:`MAX_FRAME_CHARS` characters."""
    header = Header(frame_id='x' * MAX_FRAME_CHARS)
    if topic == names.NEIGHBOUR_STATES:
        msg = NeighbourStates(header=header, states=[RobotStateMsg()] * entries)
    elif topic == names.NEIGHBOUR_BROADCASTS:
        msg = NeighbourBroadcasts(header=header, broadcasts=[Broadcast(header=header)] * entries)
    else:
        raise ValueError(f'no size bound for {topic.name}')
    return len(serialize_message(msg))


def bounded_message(data, topic, entries):
    """The ``topic`` message (:func:`size_bound`) serialized in ``data``, of at most
    ``entries`` entries: ``data`` longer than they take is refused before it is
    deserialized (rclpy's deserialization of a stranger's million values would take
    a second of the receiver's time).

    Raises
    ------
    MessageError
        If ``data`` is longer than :func:`size_bound` allows.
    """
    bound = size_bound(topic, entries)
    if len(data) > bound:
        raise MessageError(f'{len(data)} bytes, more than the {bound} that {entries} entries '
                           'take: refused undecoded')
    return deserialize_message(data, message_type(topic))


def _bounded(items, max_rows, what):
    if len(items) > max_rows:
        raise MessageError(f'{what}: {len(items)} entries, at most {max_rows} expected')
    return items


def neighbour_states_msg(rows, header_stamp=None):
    """The ``NeighbourStates`` of the relay's rows ``(t, id, x, y, phi, v, w)``
    (:data:`STATE_FIELDS`), one per neighbour heard."""
    return NeighbourStates(header=_header(0.0, header_stamp), states=[_state_msg(r) for r in rows])


def states_from_msg(msg, max_rows):
    """``[(t, id, RobotState)]`` of a ``NeighbourStates`` of at most ``max_rows``
    entries (the number of robots of the trial).

    Raises
    ------
    MessageError
        On more entries than ``max_rows`` (refused before any is decoded) or a
        non-finite value.
    """
    out = []
    for state in _bounded(msg.states, max_rows, names.NEIGHBOUR_STATES.name):
        t, rid, x, y, phi, v, w = _state_row(state)
        out.append((t, rid, RobotState(x, y, phi, v, w)))
    return out


def broadcast_msg(t, state, reference, shared, header_stamp=None):
    """A robot's ``Broadcast`` of time ``t``: its RobotState, ``(x_ref, y_ref)`` and
    SharedTerms."""
    s = shared
    msg = Broadcast(header=_header(t, header_stamp),
                    state=_state_msg((t, s.id, state.x, state.y, state.phi, state.v, state.w)))
    for name, value in zip(_BROADCAST_TERMS, (*reference, *s.omega, *s.omega_dot, s.alpha_phi,
                                              s.alpha_v, s.alpha_v_dot, *s.phi_e_a_omega)):
        setattr(msg, name, float(value))
    return msg


def broadcast_row(msg):
    """The values of a ``Broadcast`` in the order of :data:`BROADCAST_FIELDS` (what
    the relay keeps and hands on).

    Raises
    ------
    MessageError
        If a value is not finite.
    """
    terms = tuple(getattr(msg, name) for name in _BROADCAST_TERMS)
    _finite(f'broadcast of robot {msg.state.id}', terms)
    return (*_state_row(msg.state), *terms)


def neighbour_broadcasts_msg(broadcasts, header_stamp=None):
    """The ``NeighbourBroadcasts`` of ``Broadcast`` messages, each as its sender sent it."""
    return NeighbourBroadcasts(header=_header(0.0, header_stamp), broadcasts=list(broadcasts))


def broadcasts_from_msg(msg, max_rows):
    """``[(t, RobotState, (x_ref, y_ref), SharedTerms)]`` of a ``NeighbourBroadcasts``
    of at most ``max_rows`` entries (the number of robots of the trial).

    Raises
    ------
    MessageError
        On more entries than ``max_rows`` (refused before any is decoded) or a
        non-finite value.
    """
    out = []
    for cast in _bounded(msg.broadcasts, max_rows, names.NEIGHBOUR_BROADCASTS.name):
        (t, rid, x, y, phi, v, w, xr, yr, ox, oy, odx, ody, aphi, av, avd, pex,
         pey) = broadcast_row(cast)
        out.append((t, RobotState(x, y, phi, v, w), (xr, yr),
                    SharedTerms(rid, (ox, oy), (odx, ody), aphi, av, avd, (pex, pey))))
    return out


def internals_msg(t, local, out, theta_hat_used, lyapunov_share, neighbour_age, remembered,
                  header_stamp=None):
    """The ``ControllerInternals`` at time ``t``; ``neighbour_age`` [s] is how much older
    than ``t`` the oldest neighbour broadcast used was (0 for none), and ``remembered``
    how many of the neighbours used were not heard this instant."""
    sh = local.shared
    values = dict(zip(INTERNAL_FIELDS, (
        t, local.phi_e, sh.alpha_phi, sh.alpha_v, sh.alpha_v_dot, out.alpha_w, out.alpha_w_dot,
        *sh.omega, *sh.omega_dot, *out.kappa, *out.varpi_e, local.goal, local.beta_sum,
        lyapunov_share, out.tau_right, out.tau_left, *theta_hat_used, len(local.pairs),
        remembered, neighbour_age)))
    return internals_record_msg(values, header_stamp)


def internals_record_msg(record, header_stamp=None):
    """The ``ControllerInternals`` of a dict keyed by :data:`INTERNAL_FIELDS` (what
    :func:`internals_from_msg` returns)."""
    msg = ControllerInternals(header=_header(record['t'], header_stamp),
                              theta_hat=[float(record[name]) for name in THETA_HAT_FIELDS])
    for name, field in _INTERNAL_NAMES.items():
        setattr(msg, field, int(record[name]) if name.startswith('neighbours_')
                else float(record[name]))
    return msg


def internals_from_msg(msg):
    """A ``ControllerInternals`` as a dict of floats keyed by :data:`INTERNAL_FIELDS`."""
    record = {name: float(getattr(msg, field)) for name, field in _INTERNAL_NAMES.items()}
    record.update(zip(THETA_HAT_FIELDS, (float(v) for v in msg.theta_hat)))
    _finite('controller internals', list(record.values()))
    return {name: record[name] for name in INTERNAL_FIELDS}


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


def _header(t, header_stamp):
    """A header in the world frame stamped ``header_stamp`` (a ``Time``; None: the
    trial time ``t`` itself, what lockstep's /clock reads at it, or 0 for a ``t`` that
    is not finite, which its receiver refuses)."""
    if header_stamp is None:
        header_stamp = stamp(t) if math.isfinite(t) else Time()
    return Header(stamp=header_stamp, frame_id=WORLD_FRAME)


def _finite(what, values):
    bad = [value for value in values if not math.isfinite(value)]
    if bad:
        raise MessageError(f'{what}: {len(bad)} of {len(values)} values not finite '
                           f'(first: {bad[0]:g})')


# --- the reference --------------------------------------------------------------------

REFERENCE_FIELDS = tuple(ReferenceSample.__dataclass_fields__)


def reference_to_msg(sample, header_stamp=None):
    """The ``formation_interfaces/ReferenceSample`` of a reference sample."""
    s = sample
    return ReferenceMsg(
        header=_header(s.t, header_stamp), t_s=float(s.t),
        position=Point(x=float(s.x), y=float(s.y)), velocity=Vector3(x=float(s.vx), y=float(s.vy)),
        acceleration=Vector3(x=float(s.ax), y=float(s.ay)), jerk=Vector3(x=float(s.jx), y=float(s.jy)),
        heading_rad=float(s.phi), heading_rate_radps=float(s.phi_dot),
        heading_acceleration_radps2=float(s.phi_ddot), speed_mps=float(s.u),
        speed_rate_mps2=float(s.u_dot), speed_acceleration_mps3=float(s.u_ddot))


def reference_from_msg(msg):
    """The :class:`ReferenceSample` of a ``formation_interfaces/ReferenceSample``.

    Raises
    ------
    MessageError
        If a value is not finite, or the speed ``u`` is not > 0.
    """
    sample = ReferenceSample(
        msg.t_s, msg.position.x, msg.position.y, msg.velocity.x, msg.velocity.y,
        msg.acceleration.x, msg.acceleration.y, msg.jerk.x, msg.jerk.y, msg.heading_rad,
        msg.heading_rate_radps, msg.heading_acceleration_radps2, msg.speed_mps,
        msg.speed_rate_mps2, msg.speed_acceleration_mps3)
    _finite('reference', [getattr(sample, f) for f in REFERENCE_FIELDS])
    if not sample.u > 0.0:
        raise MessageError(f'reference speed u = {sample.u} is not > 0')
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
