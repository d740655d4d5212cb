"""The fast engine's robot side and plants: each robot over one period, compiled.

What :func:`formation_lab.simulation.simulate` does in ``_advance`` through each
robot's :class:`~formation_robot.robot_side.RobotSide` (the sanity bound, the held
command and its freshness, the loops' bounds, the brake for good) and
:class:`~robot_sim_node.physics.RobotPhysics` (``step``, ``step_with_loop``), on the
fast engine's arrays (:mod:`formation_lab.fast_periods`) and with the same kernels.
A loop's state (the torque loop's estimate, the wheel-speed loop's integrators)
stays in local tuples over a period's substeps and goes back to the arrays at its
end: compiled, an array passed to a call costs reference counting, every substep.
"""

from formation_loops.kernel import kernel
from formation_controller.velocity_output import limit_set_point
from formation_loops.torque_law import stopping_torques
from formation_loops.torque_loop import torque_loop_step
from formation_robot.command_guard import command_fresh, torques_sane
from formation_robot.robot_side import bounded_brake
from robot_sim_node.physics import (
    STEP_OK, body_speeds, clip_torques, loop_substep, rk4_substep, state_status)
from robot_sim_node.wheel_speed_loop import pi_step, set_point_status, wheel_speed_set_points
from formation_lab.simulation import speeds_believable

#: How each robot's motors are driven (``Setup.drive``): held wheel torques, the
#: torque loop beside the motors, a wheel-speed loop on a velocity set point.
DRIVE_TORQUES, DRIVE_TORQUE_LOOP, DRIVE_VELOCITY = 0, 1, 2
#: Why a run ended early (the second of ``run_periods``' results); 0: it did not.
END_VIOLATION, END_NOT_FINITE, END_PHYSICS, END_SPEED = 1, 2, 3, 4


@kernel
def row5(a):
    """A 5-row as a tuple (the kernels' state layout)."""
    return a[0], a[1], a[2], a[3], a[4]


@kernel
def row7(a):
    """A 7-row as a tuple."""
    return a[0], a[1], a[2], a[3], a[4], a[5], a[6]


@kernel
def row8(a):
    """An 8-row as a tuple."""
    return a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]


@kernel
def row9(a):
    """A 9-row as a tuple (:data:`formation_controller.law_terms.SHARED_FIELDS`)."""
    return a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8]


@kernel
def accept(work, i, k, tau_right, tau_left):
    """Robot ``i``'s robot side accepted a command in period ``k``
    (:class:`formation_robot.command_guard.HeldCommand`): torques, or ``(0, 0)`` for
    a loop's set point."""
    work.has_held[i] = True
    work.held_k[i] = k
    work.held_tau[i, 0] = tau_right
    work.held_tau[i, 1] = tau_left


@kernel
def advance_all(setup, work, rec, k, t):
    """Every robot's plant over period ``k``, in id order; returns ``(end, robot)``:
    ``END_PHYSICS`` or ``END_SPEED`` and the robot's index if the run ends there."""
    for i in range(len(setup.ids)):
        end = advance(setup, work, rec, i, k, t)
        if end:
            return end, i
    return 0, -1


@kernel
def advance(setup, work, rec, i, k, t):
    """Robot ``i``'s plant over period ``k``, driven as its robot side drives it."""
    drive = setup.drive[i]
    fresh = command_fresh(work.has_held[i], work.held_k[i], k, setup.timeout)
    if drive == DRIVE_TORQUES:
        tau_right, tau_left = work.command[i, 0], work.command[i, 1]
        if torques_sane(setup.sanity[i], tau_right, tau_left):
            accept(work, i, k, tau_right, tau_left)
        elif fresh:
            tau_right, tau_left = work.held_tau[i, 0], work.held_tau[i, 1]
        else:
            tau_right, tau_left = 0.0, 0.0
        rec.applied[k, i, 0] = tau_right
        rec.applied[k, i, 1] = tau_left
        end = step_torques(setup, work, rec, i, tau_right, tau_left)
    else:
        if drive == DRIVE_VELOCITY:
            fresh = velocity_set_point(setup, work, i, k, t) or fresh
        end = step_loop(setup, work, rec, i, k, t, work.braking[i] or not fresh)
    if end:
        return end
    s = work.plant_state[i]
    v, w = body_speeds(setup.plant[i], s[3], s[4])
    if not speeds_believable(v, w, setup.max_speed, setup.max_yaw_rate):
        rec.info[0] = v
        rec.info[1] = w
        return END_SPEED
    return 0


@kernel
def velocity_set_point(setup, work, i, k, t):
    """Robot ``i``'s velocity set point of period ``k``: the controller's limiter,
    then the wheel-speed loop takes it unless it is beyond the loop's bounds;
    returns whether it took it."""
    limiter = work.limiter[i]
    v, w, state = limit_set_point(setup.limits, setup.dt, row4(limiter), t,
                                  work.command[i, 2], work.command[i, 3])
    for c in range(4):
        limiter[c] = state[c]
    pi = setup.pi
    if set_point_status(v, w, pi[3], pi[4]) != 0:
        return False
    right, left = wheel_speed_set_points(setup.rb[i, 0], setup.rb[i, 1], v, w)
    work.wheel_set[i, 0] = right
    work.wheel_set[i, 1] = left
    accept(work, i, k, 0.0, 0.0)
    return True


@kernel
def row4(a):
    """A 4-row as a tuple."""
    return a[0], a[1], a[2], a[3]


@kernel
def step_torques(setup, work, rec, i, tau_right, tau_left):
    """:meth:`robot_sim_node.physics.RobotPhysics.step` of robot ``i`` under the held
    torques."""
    tau1, tau2, hits = clip_torques(setup.torque_limit[i], tau_right, tau_left)
    constants = row7(setup.plant[i])
    state = row5(work.plant_state[i])
    h = setup.h
    for _ in range(setup.substeps):
        state = rk4_substep(constants, state, tau1, tau2, h)
    if state_status(state) != STEP_OK:
        rec.info[0] = 0.0
        rec.info[1] = tau1
        rec.info[2] = tau2
        return END_PHYSICS
    for c in range(5):
        work.plant_state[i, c] = state[c]
    work.hits[i] += hits
    return 0


@kernel
def step_loop(setup, work, rec, i, k, t, braking):
    """:meth:`robot_sim_node.physics.RobotPhysics.step_with_loop` of robot ``i``, its
    loop (``braking``: the loop's brake) consulted every substep."""
    constants = row7(setup.plant[i])
    limit = setup.torque_limit[i]
    h = setup.h
    state = row5(work.plant_state[i])
    loop = loop_of(setup, work, i)
    gains = loop_gains(setup)
    hits = 0
    first = (0.0, 0.0)
    for n in range(setup.substeps):
        tau_right, tau_left, loop = loop_torques(gains, loop, t + n * h, constants, state,
                                                 braking)
        status, after, clipped = loop_substep(constants, limit, state, tau_right, tau_left, h)
        if n == 0:
            first = (tau_right, tau_left)
            rec.applied[k, i, 0] = tau_right
            rec.applied[k, i, 1] = tau_left
            if setup.drive[i] == DRIVE_TORQUE_LOOP:
                # With the torque loop at the robot the trace's torque is the loop's.
                rec.torque[k, i, 0] = tau_right
                rec.torque[k, i, 1] = tau_left
        if status != STEP_OK:
            physics_info(setup, work, rec, i, status, n, first, (tau_right, tau_left))
            return END_PHYSICS
        state = after
        hits += clipped
    keep_loop(work, i, loop)
    for c in range(5):
        work.plant_state[i, c] = state[c]
    work.hits[i] += hits
    return 0


@kernel
def physics_info(setup, work, rec, i, status, n, first, last):
    """What the report of a failed substep ``n`` needs (``rec.info``)."""
    s = work.plant_state[i]
    v, w = body_speeds(setup.plant[i], s[3], s[4])
    rec.info[0] = status
    rec.info[1] = n
    rec.info[2] = v
    rec.info[3] = w
    rec.info[4] = first[0]
    rec.info[5] = first[1]
    rec.info[6] = last[0]
    rec.info[7] = last[1]


@kernel
def loop_of(setup, work, i):
    """Robot ``i``'s loop as a tuple: ``(command, t_k, theta_hat, theta_hat0, wheel
    set points, PI state, braking for good, r, b, sanity bound, wheel-speed loop?)``."""
    return (row7(work.loop_cmd[i]), work.loop_tk[i], row6(work.loop_theta[i]),
            row6(setup.theta0[i]), (work.wheel_set[i, 0], work.wheel_set[i, 1]),
            row8(work.pi_state[i]), work.braking[i], setup.rb[i, 0], setup.rb[i, 1],
            setup.sanity[i], setup.drive[i] == DRIVE_VELOCITY)


@kernel
def keep_loop(work, i, loop):
    """Robot ``i``'s loop state back into the arrays."""
    theta, pi_state = loop[2], loop[5]
    for c in range(6):
        work.loop_theta[i, c] = theta[c]
    for c in range(8):
        work.pi_state[i, c] = pi_state[c]
    work.braking[i] = loop[6]


@kernel
def row6(a):
    """A 6-row as a tuple."""
    return a[0], a[1], a[2], a[3], a[4], a[5]


@kernel
def loop_gains(setup):
    """What every robot's loop knows of the scenario: ``(wheel-speed loop's kp, ki,
    torque limit), L diagonal, Gamma diagonal, hold [s], substep [s]``. A tuple: passed
    to a call every substep, the scenario's arrays would be reference-counted each
    time."""
    pi, l_diag, gamma = setup.pi, setup.l_diag, setup.gamma
    return ((pi[0], pi[1], pi[2]), (l_diag[0], l_diag[1]),
            (gamma[0], gamma[1], gamma[2], gamma[3], gamma[4], gamma[5]), setup.loop_hold,
            setup.h)


@kernel
def loop_torques(gains, loop, t, constants, state, braking):
    """The torques a robot side gives at ``t`` on the plant ``state`` (x, y, phi,
    omega_right, omega_left) from its ``loop`` (:func:`loop_of`): the loop's, or with
    ``braking`` the loop's brake held to the sanity bound; torques beyond the bound
    make the robot brake for good (:class:`formation_robot.robot_side.RobotSide`).
    Returns ``(tau_right, tau_left, loop)``."""
    command, t_k, theta, theta0, set_points, pi_state, for_good, r, b, bound, velocity = loop
    pi, l_diag, gamma, hold, h = gains
    v, w = body_speeds(constants, state[3], state[4])
    if velocity:
        tau_right, tau_left, pi_state = pi_step(pi[0], pi[1], pi[2],
                                                (0.0, 0.0) if braking else set_points, t,
                                                state[3], state[4], pi_state)
    elif braking:
        tau_right, tau_left = stopping_torques(v, w, l_diag, r, b)
    else:
        _, tau_right, tau_left, theta = torque_loop_step(
            command, t_k, hold, t, v, w, state[2], l_diag, gamma, r, b, theta, h, theta0)
    if not braking and not torques_sane(bound, tau_right, tau_left):
        for_good = True
        braking = True
        if velocity:
            tau_right, tau_left, pi_state = pi_step(pi[0], pi[1], pi[2], (0.0, 0.0), t,
                                                    state[3], state[4], pi_state)
        else:
            tau_right, tau_left = stopping_torques(v, w, l_diag, r, b)
    if braking:
        tau_right, tau_left = bounded_brake(bound, tau_right, tau_left)
    return tau_right, tau_left, (command, t_k, theta, theta0, set_points, pi_state, for_good,
                                 r, b, bound, velocity)


@kernel
def last_loop_torques(setup, work, rec, k, t):
    """The torque the loops would command at the trial's last instant (the trace's
    last row)."""
    for i in range(len(setup.ids)):
        fresh = command_fresh(work.has_held[i], work.held_k[i], k, setup.timeout)
        loop = loop_of(setup, work, i)
        tau_right, tau_left, loop = loop_torques(loop_gains(setup), loop, t, row7(setup.plant[i]),
                                                 row5(work.plant_state[i]),
                                                 work.braking[i] or not fresh)
        rec.torque[k, i, 0] = tau_right
        rec.torque[k, i, 1] = tau_left
