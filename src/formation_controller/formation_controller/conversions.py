"""Message <-> value conversions of the formation controller.

Its radio messages are record arrays (see :mod:`reference_generator.conversions`):

- ``radio/neighbour_states`` (from the range relay, one record per neighbour heard,
  ascending id): :data:`robot_sim_node.conversions.STATE_FIELDS`, each neighbour's
  odometry at time ``t``;
- ``radio/broadcast`` (one record) and ``radio/neighbour_broadcasts`` (relayed):
  :data:`BROADCAST_FIELDS`, the robot's state, its own reference ``q_id`` and the
  phase-1 terms of the law at time ``t`` (:class:`formation_controller.law.SharedTerms`);
- ``internals``: :data:`INTERNAL_FIELDS`, one record per control instant (with the
  torque loop at the robot its ``tau_*`` and ``theta_hat_*`` are 0: the loop beside
  the motors owns them and publishes them on ``robot_loop/internals``).

Its commands to the robot (parameter ``output``): the wheel-torque JointState of
:func:`robot_sim_node.conversions.wheel_command`, :func:`effort_msg` and
:func:`velocity_msg`.
"""

from geometry_msgs.msg import TwistStamped
from std_msgs.msg import Float64MultiArray

from formation_common.records import RecordError, pack_records, unpack_records
from robot_sim_node.conversions import STATE_FIELDS, stamp

from formation_controller.law import RobotState, SharedTerms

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


def effort_msg(joints, wheel_joints, tau_right, tau_left):
    """The torques [N m] as a ros2_control JointGroupEffortController takes them: one
    entry per name of ``joints`` (the controller's order), each the torque of the
    wheel ``wheel_joints`` (``[right, left]``) names; no layout, no stamp."""
    torque_of = dict(zip(wheel_joints, (tau_right, tau_left)))
    return Float64MultiArray(data=[torque_of[name] for name in joints])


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
