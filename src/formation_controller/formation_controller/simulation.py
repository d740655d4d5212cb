"""Centralized simulation: every robot in one process, exact synchronous information.

Each control period ``k`` (time ``k * control_period_s``, from the integer) runs
the same per-robot code the distributed nodes run: phase 1 for every robot from
the states it hears, phase 2 from its neighbours' phase-1 terms, then each robot's
true wheel-level physics integrated over the period under the held torque. A robot
hears another through the range relay's link model
(:class:`robot_sim_node.radio.RadioLinks`): while the true distance is within the
receiver's communication radius, and, given a lossy or delayed radio, with the same
seeded losses and whole-period delays as a lockstep trial; neighbours are taken in
ascending id order, and each robot remembers the
broadcasts it heard as the controller nodes do (:mod:`formation_controller.neighbours`):
one not heard is bridged while it cannot have left the range, and forgotten once it
may have. Each controller
sees its heading as the distributed controllers do, through the quaternion of its
odometry. A robot with ``output: velocity`` is driven as its two nodes drive it
(:class:`formation_controller.velocity_output.VelocityRobot`): the limited
``alpha_v``, ``alpha_w`` into its own wheel-speed loop. With ``neighbour_prediction``
the states and terms of a delayed link or of the memory are advanced to the instant
of use (:mod:`formation_controller.prediction`).

A command a robot refuses is handled as its dynamics node handles it in lockstep
(:mod:`robot_sim_node.command_guard`): a wheel torque beyond the robot's
``torque_sanity_bound`` and a kinematic command beyond its loop's bounds
(:class:`~formation_controller.robot_loop.FormationTorqueLoop`) are not applied; the
robot applies the last command it accepted while that is fresh, then zero torque
(with the loop: the loop brakes). The trace keeps what the law commanded.

Where the torque loop runs (``torque_loop.at``, :mod:`formation_controller.realization`):

- ``controller``: phase 2 gives the wheel torques, held over the period (the
  single-rate law; Theta_hat advances once per period in the controller);
- ``robot``: phase 2 gives the kinematic command, which each robot's
  :class:`~formation_controller.robot_loop.FormationTorqueLoop` holds to first
  order; the loop is consulted inside the physics integration, once per substep of
  ``torque_loop.period_s``, and Theta_hat lives in it. The trace's torque of a
  period is then the loop's torque at its start, its Theta_hat the loop's estimate
  there.
"""

import math

import numpy as np

from formation_controller.baselines import BaselineController, is_baseline
from formation_controller.law import RobotController, RobotState, known_lyapunov_share
from formation_controller.neighbours import NeighbourMemory
from formation_controller.prediction import advance_terms
from formation_controller.realization import loop_config
from formation_controller.robot_loop import FormationTorqueLoop, command_values
from formation_controller.trace import Trace
from formation_controller.velocity_output import VelocityRobot
from formation_common.robot_loop import RobotLoopError
from robot_sim_node.command_guard import HeldCommand, torque_refusal
from robot_sim_node.frames import measured_yaw
from robot_sim_node.physics import PhysicsError, RobotPhysics
from robot_sim_node.radio import RadioLinks


class SimulationDiverged(Exception):
    """Raised inside :func:`simulate` to end a run early; carries the report."""

    def __init__(self, robot, t_s, reason):
        super().__init__(f'robot {robot} at t = {t_s:.3f} s: {reason}')
        self.report = {'robot': robot, 't_s': t_s, 'reason': reason}


def make_controllers(scenario):
    """One :class:`RobotController` per robot of ``scenario``, in id order (a
    :class:`~formation_controller.baselines.BaselineController` for a baseline type)."""
    if is_baseline(scenario.controller):
        return [BaselineController(spec.id, spec.offset, scenario.controller)
                for spec in scenario.robots]
    return [RobotController(spec.id, spec.offset, scenario.controller, spec.physical.r,
                            spec.physical.b, spec.theta_hat0) for spec in scenario.robots]


def make_memories(scenario):
    """One :class:`NeighbourMemory` per robot of ``scenario``, in id order. Only the
    broadcast rule applies here: every robot's controller runs."""
    out = []
    for spec in scenario.robots:
        pairs = {}
        for other in scenario.robots:
            if other.id != spec.id:
                pc = scenario.pair(spec.id, other.id)
                pairs[other.id] = (pc.a, pc.b)
        out.append(NeighbourMemory(pairs, scenario.neighbour_hold_s, scenario.neighbour_hold_s,
                                   comm_radius=spec.comm_radius,
                                   speed_bound=scenario.neighbour_speed_bound_mps,
                                   predict=scenario.neighbour_prediction))
    return out


def make_loops(scenario):
    """One :class:`FormationTorqueLoop` per robot of ``scenario`` (id order), stepped
    once per physics substep; None when the torque loop runs in the controller."""
    if not scenario.torque_loop.at_robot:
        return None
    h = scenario.control_period_s / scenario.substeps
    return [FormationTorqueLoop(
        loop_config(spec, scenario.controller, scenario.control_period_s), spec.physical.r,
        spec.physical.b, h) for spec in scenario.robots]


def make_radio(scenario, delay_s=0.0, loss_probability=0.0, seed=0):
    """The lockstep link model of ``scenario``'s range relay with these radio settings."""
    return RadioLinks({spec.id: spec.comm_radius for spec in scenario.robots}, delay_s,
                      loss_probability, seed, period=scenario.control_period_s)


def simulate(scenario, progress=None, progress_every_s=10.0, radio=None):
    """Run ``scenario`` to its end, or until it diverges.

    Parameters
    ----------
    scenario : formation_controller.scenario.Scenario
    progress : callable, optional
        Called as ``progress(t_s, min_clearance_m, max_position_error_m)`` every
        ``progress_every_s`` of trial time.
    progress_every_s : float
    radio : robot_sim_node.radio.RadioLinks, optional
        Lockstep link model (:func:`make_radio`); default: no loss, no delay.

    Returns
    -------
    Trace
        Every period recorded; ``diverged`` is set when the run stopped early (a
        non-finite or physically absurd value, or two robots within ``a_ij``).
        No recorded value is ever NaN.
    """
    specs = scenario.robots
    n_rob = len(specs)
    n_rows = scenario.n_periods + 1
    dt = scenario.control_period_s
    substeps = scenario.substeps
    controllers = make_controllers(scenario)
    memories = make_memories(scenario)
    loops = make_loops(scenario)
    radio = radio if radio is not None else make_radio(scenario)
    sent = {}
    held = [HeldCommand() for _ in specs]
    plants = [RobotPhysics(spec.physical, *spec.initial_pose, torque_limit=spec.torque_limit)
              for spec in specs]
    drives = [VelocityRobot(spec.physical.r, spec.physical.b, dt, substeps)
              if spec.output == 'velocity' else None for spec in specs]
    mbar = [spec.physical.mbar() for spec in specs]
    theta_true = np.array([spec.physical.true_theta() for spec in specs])
    # phi_II (37) is the paper's law's; a baseline has none (NaN in the trace).
    inv_gamma = (None if is_baseline(scenario.controller)
                 else [1.0 / g for g in scenario.controller.gamma_diag])
    radius = np.array([spec.safety_radius for spec in specs])
    limits = scenario.divergence

    shape = (n_rows, n_rob)
    rec = {name: np.zeros(shape) for name in
           ('x', 'y', 'yaw', 'v', 'w', 'x_ref', 'y_ref', 'phi_e')}
    heading_ref = np.zeros(n_rows)
    lyapunov = np.zeros(n_rows)
    theta_hat = np.zeros((n_rows, n_rob, 6))
    torque = np.zeros((n_rows, n_rob, 2))
    applied = np.zeros((n_rows, n_rob, 2))
    progress_every = max(1, round(progress_every_s / dt))

    diverged = None
    rows = 0
    for k in range(n_rows):
        t = k * dt
        try:
            lyap, row = _period(scenario, k, specs, controllers, memories, (loops, held),
                                plants, radio, sent, mbar, theta_true, inv_gamma)
        except SimulationDiverged as stop:
            diverged = stop.report
            break
        ref, states, locals_, outs, used = row
        for n, (st, loc) in enumerate(zip(states, locals_)):
            rec['x'][k, n] = st.x
            rec['y'][k, n] = st.y
            rec['yaw'][k, n] = plants[n].state.phi
            rec['v'][k, n] = st.v
            rec['w'][k, n] = st.w
            rec['x_ref'][k, n] = ref.x + specs[n].offset[0]
            rec['y_ref'][k, n] = ref.y + specs[n].offset[1]
            rec['phi_e'][k, n] = loc.phi_e
            theta_hat[k, n] = used[n]
            if loops is None:
                torque[k, n] = (outs[n].tau_right, outs[n].tau_left)
        heading_ref[k] = ref.phi
        lyapunov[k] = lyap
        rows = k + 1
        if progress is not None and k % progress_every == 0:
            progress(t, *progress_figures(rec['x'][k], rec['y'][k], rec['x_ref'][k],
                                          rec['y_ref'][k], radius))
        if k == n_rows - 1:
            if loops is not None:
                # The torque the loops would command at the trial's last instant.
                torque[k] = [_loop_torques(loop, guard, k)(t, plant.loop_state())
                             for loop, guard, plant in zip(loops, held, plants)]
            break
        try:
            applied[k] = _advance(plants, outs, (loops, drives, locals_, held), specs, k, dt,
                                  substeps, limits)
        except SimulationDiverged as stop:
            diverged = stop.report
            break
        if loops is not None:
            torque[k] = applied[k]

    return Trace(
        robot_ids=tuple(spec.id for spec in specs), safety_radius=radius,
        t=np.arange(rows) * dt,
        **{name: values[:rows] for name, values in rec.items()},
        heading_ref=heading_ref[:rows], theta_hat=theta_hat[:rows], theta_true=theta_true,
        torque=torque[:rows], lyapunov=lyapunov[:rows],
        lyapunov_applies=inv_gamma is not None and all(
            spec.physical.d11 == spec.physical.d22 for spec in specs),
        torque_limit_hits=np.array([plant.torque_limit_hits for plant in plants]),
        sample_every=scenario.sample_every, diverged=diverged, applied_torque=applied[:rows])


def _period(scenario, k, specs, controllers, memories, loops_held, plants, radio, sent, mbar,
            theta_true, inv_gamma):
    """Both phases for every robot in period ``k``; returns phi_II and the row.

    ``sent`` keeps ``{period: {id: (RobotState, SharedTerms)}}`` of the periods a
    delayed link may still deliver. ``loops_held`` is ``(loops, held)``: with
    ``loops``, phase 2 hands each loop its kinematic command instead of computing
    torques, and each robot's :class:`HeldCommand` in ``held`` notes the periods of
    the commands its loop accepted.
    """
    loops, held = loops_held
    dt = scenario.control_period_s
    t = k * dt
    ref = scenario.reference.sample(t)
    states = [RobotState(p.state.x, p.state.y, measured_yaw(p.state.phi), p.v, p.w)
              for p in plants]
    radio.decide(k, {spec.id: (st.x, st.y) for spec, st in zip(specs, states)})
    sent[k] = {spec.id: [st, None] for spec, st in zip(specs, states)}
    locals_ = []
    known_by_robot = []
    deliveries = []
    for spec, ctrl, memory, me in zip(specs, controllers, memories, states):
        delivered = radio.deliveries(spec.id, k)
        deliveries.append(delivered)
        heard = {j: (k_sent * dt, sent[k_sent][j][0]) for j, k_sent in delivered}
        known, _ = memory.select(t, me, heard)
        known_by_robot.append(known)
        try:
            locals_.append(ctrl.phase1(me, ref, [kn.neighbour for kn in known]))
        except ArithmeticError as err:
            raise SimulationDiverged(spec.id, t, f'safety violation: {err}') from None
        sent[k][spec.id][1] = locals_[-1].shared
    outs = []
    used = []
    lyap = 0.0
    for n, (ctrl, loc, known) in enumerate(zip(controllers, locals_, known_by_robot)):
        period_of = dict(deliveries[n])
        terms = [_heard_terms(sent[period_of[kn.neighbour.id]][kn.neighbour.id][1], kn)
                 if kn.terms is None else kn.terms for kn in known]
        if loops is None:
            out, theta_used = ctrl.phase2(loc, terms, dt)
            if not (math.isfinite(out.tau_right) and math.isfinite(out.tau_left)):
                raise SimulationDiverged(specs[n].id, t, 'non-finite torque command')
            varpi_e = out.varpi_e
        else:
            out = ctrl.kinematic(loc, terms)
            values = command_values(out)
            if not all(map(math.isfinite, values)):
                raise SimulationDiverged(specs[n].id, t, 'non-finite kinematic command')
            try:
                loops[n].set_command(t, values)
                held[n].accept(k, True)
            except RobotLoopError:
                # Refused (beyond the loop's bounds): the loop keeps the set point it had.
                pass
            theta_used = loops[n].theta_hat
            varpi_e = (loc.state.v - out.alpha_v, loc.state.w - out.alpha_w)
        outs.append(out)
        used.append(theta_used)
        if inv_gamma is None:
            lyap = math.nan
        else:
            lyap += robot_lyapunov(known_lyapunov_share(loc), varpi_e, theta_used, mbar[n],
                                   theta_true[n], inv_gamma)
        for j, k_sent in deliveries[n]:
            memories[n].hear_broadcast(k_sent * dt, *sent[k_sent][j])
    keep_from = k - radio.max_delay_periods
    for old in [p for p in sent if p < keep_from]:
        del sent[old]
    radio.forget_before(k + 1)
    return lyap, (ref, states, locals_, outs, used)


def _heard_terms(terms, known):
    """The round-2 terms of a neighbour heard this instant, advanced like its state."""
    return advance_terms(terms, known.ahead)


def robot_lyapunov(known_share, varpi_e, theta_hat, mbar, theta_true, inv_gamma):
    """Robot ``i``'s term of phi_II (37): its known share plus
    ``(varpi_e^T Mbar varpi_e + Theta_tilde^T Gamma^-1 Theta_tilde) / 2`` with the true values."""
    ve, we = varpi_e
    return (known_share + 0.5 * (mbar[0] * ve * ve + mbar[1] * we * we)
            + 0.5 * sum((th - hat) ** 2 * ig for th, hat, ig in zip(theta_true, theta_hat, inv_gamma)))


def _advance(plants, outs, drives, specs, k, dt, substeps, limits):
    """Every robot's physics over period ``k``. ``drives`` is ``(loops, velocity,
    locals_, held)``: with ``loops`` each robot's torque loop is consulted every
    substep (or brakes, its command stale); otherwise a robot with a
    :class:`VelocityRobot` in ``velocity`` takes the period's ``alpha_v`` (of its
    phase-1 terms in ``locals_``) and ``alpha_w``, and the others hold the torques of
    ``outs``, those within the sanity bound, else the last accepted (``held``).
    Returns every robot's torques of the period's first substep (those held, for
    the robots driven by torques), before any limit."""
    loops, velocity, locals_, held = drives
    t, t_next = k * dt, (k + 1) * dt
    first = []
    for n, (spec, plant) in enumerate(zip(specs, plants)):
        try:
            if loops is not None:
                first.append(plant.step_with_loop(_loop_torques(loops[n], held[n], k), t, dt,
                                                  substeps))
            elif velocity[n] is not None:
                first.append(velocity[n].advance(plant, t, locals_[n].shared.alpha_v,
                                                 outs[n].alpha_w, dt, substeps))
            else:
                tau = (outs[n].tau_right, outs[n].tau_left)
                if torque_refusal(spec.torque_sanity_bound, *tau) is None:
                    held[n].accept(k, tau)
                first.append(held[n].at(k) or _ZERO_TORQUE)
                plant.step(*first[-1], dt, substeps)
        except PhysicsError as err:
            raise SimulationDiverged(spec.id, t_next, str(err)) from None
        reason = absurd_speed(plant.v, plant.w, limits)
        if reason:
            raise SimulationDiverged(spec.id, t_next, reason)
    return first


#: What a robot whose command is stale applies: no torque (it coasts under its damping).
_ZERO_TORQUE = (0.0, 0.0)


def _loop_torques(loop, held, k):
    """What the robot-side ``loop`` runs in period ``k``: its torques while its last
    accepted command is fresh, else its brake."""
    return loop.torques if held.at(k) else loop.brake


def absurd_speed(v, w, limits):
    """Why ``v`` [m/s] and ``w`` [rad/s] count as diverged under ``limits``, or None."""
    if not abs(v) <= limits.max_speed_mps:
        return f'speed {v:.4g} m/s beyond {limits.max_speed_mps} m/s'
    if not abs(w) <= limits.max_yaw_rate_radps:
        return f'yaw rate {w:.4g} rad/s beyond {limits.max_yaw_rate_radps} rad/s'
    return None


def progress_figures(x, y, x_ref, y_ref, radius):
    """Minimum pairwise clearance [m] (inf for one robot) and largest tracking error [m]."""
    clearance = math.inf
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            clearance = min(clearance, math.hypot(x[i] - x[j], y[i] - y[j]) - radius[i] - radius[j])
    error = max(math.hypot(x[i] - x_ref[i], y[i] - y_ref[i]) for i in range(len(x)))
    return clearance, error
