"""Centralized simulation: every robot in one process, exact synchronous information.

Each control period ``k`` (time ``k * control_period_s``, from the integer) feeds
every robot's :class:`~formation_controller.runtime.ControllerRuntime`, the object a
controller node runs, the events a lockstep node gets (its state, the reference, the
states it hears, then its neighbours' broadcasts), so that the phases, the neighbour
memory and the stop rules are those of the nodes by construction; then each robot's
true wheel-level physics is integrated over the period under the held torque. A
robot its runtime stops (a neighbour within ``a_ij``, a non-finite command) ends the
run there as diverged. A robot
hears another through the range relay's link model
(:class:`formation_network.radio.RadioLinks`): while the true distance is within the
receiver's communication radius, and, given a lossy or delayed radio, with the same
seeded losses and whole-period delays as a lockstep trial; neighbours are taken in
ascending id order, and each robot remembers the
broadcasts it heard as the controller nodes do (:mod:`formation_controller.neighbours`):
one not heard is bridged while it cannot have left the range, and forgotten once it
may have. Each controller
sees its heading as the distributed controllers do, through the quaternion of its
odometry. A robot with ``output: velocity`` is driven as its two nodes drive it
(:class:`formation_lab.velocity_robot.VelocityRobot`): the limited
``alpha_v``, ``alpha_w`` into its own wheel-speed loop. With ``neighbour_prediction``
the states and terms of a delayed link or of the memory are advanced to the instant
of use (:mod:`formation_controller.prediction`).

What happens beside each robot's motors is a lockstep
:class:`~formation_robot.robot_side.RobotSide`, the object its dynamics node runs: a
wheel torque beyond the robot's ``torque_sanity_bound`` and a set point beyond its
loop's bounds (:class:`~formation_loops.torque_loop.FormationTorqueLoop`, the
wheel-speed loop) are not applied; the robot applies the last command it accepted
while that is fresh, then zero torque (with a loop: the loop brakes). The trace keeps
what the law commanded.

Where the torque loop runs (``torque_loop.at``, :mod:`formation_controller.realization`):

- ``controller``: phase 2 gives the wheel torques, held over the period (the
  single-rate law; Theta_hat advances once per period in the controller);
- ``robot``: phase 2 gives the kinematic command, which each robot's
  :class:`~formation_loops.torque_loop.FormationTorqueLoop` holds to first
  order; the loop is consulted inside the physics integration, once per substep of
  ``torque_loop.period_s``, and Theta_hat lives in it. The trace's torque of a
  period is then the loop's torque at its start, its Theta_hat the loop's estimate
  there.
"""

import math

import numpy as np

from formation_loops.kernel import kernel
from formation_controller.baselines import BASELINE_STOPPING_GAINS, BaselineController, is_baseline
from formation_controller.law import RobotController, RobotState
from formation_controller.neighbours import NeighbourMemory
from formation_controller.realization import loop_config
from formation_loops.torque_loop import FormationTorqueLoop
from formation_controller.runtime import (
    Broadcast, ControllerRuntime, Internals, LoopCommand, Refusal, RuntimeConfig, Stopped,
    WheelCommand)
from formation_lab.trace import Trace
from formation_lab.velocity_robot import VelocityRobot
from formation_robot.command_guard import COMMAND_TIMEOUT_PERIODS
from formation_common.frames import measured_yaw
from robot_sim_node.physics import PhysicsError, RobotPhysics
from formation_network.radio import RadioLinks
from formation_robot.robot_side import RobotSide


class SimulationDiverged(Exception):
    """Raised inside :func:`simulate` to end a run early; carries the report. A run
    its controller stopped (:class:`~formation_controller.runtime.Stopped`) says the
    stop's ``kind`` too (``'safety violation'``: a neighbour within ``a_ij``)."""

    def __init__(self, robot, t_s, reason, kind=None):
        super().__init__(f'robot {robot} at t = {t_s:.3f} s: {reason}')
        self.report = {'robot': robot, 't_s': t_s, 'reason': reason}
        if kind is not None:
            self.report['kind'] = kind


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


def make_runtimes(scenario):
    """One lockstep :class:`~formation_controller.runtime.ControllerRuntime` per robot
    of ``scenario`` (id order): the controller side a controller node runs."""
    gains = getattr(scenario.controller, 'L_diag', BASELINE_STOPPING_GAINS)
    return [ControllerRuntime(ctrl, memory, RuntimeConfig(
        'lockstep', scenario.control_period_s, scenario.torque_loop.at_robot,
        (gains, spec.physical.r, spec.physical.b)))
        for spec, ctrl, memory in zip(scenario.robots, make_controllers(scenario),
                                      make_memories(scenario))]


def make_robot_sides(scenario, loops, velocity):
    """One lockstep :class:`~formation_robot.robot_side.RobotSide` per robot of
    ``scenario`` (id order), hosting its torque loop (``loops``), the wheel-speed
    loop of its :class:`VelocityRobot` (``velocity``), or neither (wheel torques)."""
    out = []
    for n, spec in enumerate(scenario.robots):
        loop = (loops[n] if loops is not None else
                velocity[n].loop if velocity[n] is not None else None)
        out.append(RobotSide('lockstep', scenario.control_period_s, spec.torque_sanity_bound,
                             COMMAND_TIMEOUT_PERIODS, loop))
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
    scenario : formation_lab.scenario.Scenario
    progress : callable, optional
        Called as ``progress(t_s, min_clearance_m, max_position_error_m)`` every
        ``progress_every_s`` of trial time.
    progress_every_s : float
    radio : formation_network.radio.RadioLinks, optional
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
    runtimes = make_runtimes(scenario)
    loops = make_loops(scenario)
    radio = radio if radio is not None else make_radio(scenario)
    sent = {}
    plants = [RobotPhysics(spec.physical, *spec.initial_pose, torque_limit=spec.torque_limit)
              for spec in specs]
    drives = [VelocityRobot(spec.physical.r, spec.physical.b, dt, substeps)
              if spec.output == 'velocity' else None for spec in specs]
    sides = make_robot_sides(scenario, loops, drives)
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
            lyap, row = _period(scenario, k, specs, runtimes, (loops, sides), plants, radio, sent,
                                mbar, theta_true, inv_gamma)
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
                torque[k] = [side.drive_of_period(k).loop(t, plant.loop_state())
                             for side, plant in zip(sides, plants)]
            break
        try:
            applied[k] = _advance(plants, outs, (drives, locals_, sides), specs, k, dt,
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


def _period(scenario, k, specs, runtimes, loops_sides, plants, radio, sent, mbar, theta_true,
            inv_gamma):
    """Period ``k`` of every robot's controller runtime, fed as a controller node is fed
    in lockstep; returns phi_II and the row.

    ``sent`` keeps ``{period: {id: (RobotState, SharedTerms)}}`` of the periods a
    delayed link may still deliver. ``loops_sides`` is ``(loops, sides)``: with
    ``loops``, each robot's :class:`~formation_robot.robot_side.RobotSide` in ``sides``
    takes its kinematic command for its loop, or refuses it as the dynamics node
    does. A robot the runtime stops (a neighbour within ``a_ij``, a non-finite
    command) ends the run as diverged there.
    """
    loops, sides = loops_sides
    dt = scenario.control_period_s
    t = k * dt
    ref = scenario.reference.sample(t)
    states = [RobotState(p.state.x, p.state.y, measured_yaw(p.state.phi), p.v, p.w)
              for p in plants]
    radio.decide(k, {spec.id: (st.x, st.y) for spec, st in zip(specs, states)})
    sent[k] = {spec.id: [st, None] for spec, st in zip(specs, states)}
    deliveries = [radio.deliveries(spec.id, k) for spec in specs]
    for spec, runtime, me, delivered in zip(specs, runtimes, states, deliveries):
        _fed(runtime, spec, t, 'own', (t, me))
        _fed(runtime, spec, t, 'reference', (t, ref))
        heard = [(k_sent * dt, j, sent[k_sent][j][0]) for j, k_sent in delivered]
        broadcast, = _fed(runtime, spec, t, 'states', heard, Broadcast)
        sent[k][spec.id][1] = broadcast.shared
    locals_, outs, used = [], [], []
    lyap = 0.0
    for n, (spec, runtime, delivered) in enumerate(zip(specs, runtimes, deliveries)):
        bundle = [(k_sent * dt, *_state_and_terms(sent[k_sent][j])) for j, k_sent in delivered]
        done = _fed(runtime, spec, t, 'broadcasts', bundle, LoopCommand, WheelCommand, Internals)
        internals = done[-1]
        if loops is not None:
            # Refused (beyond the loop's bounds), the loop keeps the set point it had.
            sides[n].command(t, t, done[0].values)
            theta_used = loops[n].theta_hat
        else:
            theta_used = internals.theta_hat_used
        locals_.append(internals.local)
        outs.append(internals.out)
        used.append(theta_used)
        if inv_gamma is None:
            lyap = math.nan
        else:
            lyap += robot_lyapunov(internals.lyapunov_share, internals.out.varpi_e, theta_used,
                                   mbar[n], theta_true[n], inv_gamma)
    keep_from = k - radio.max_delay_periods
    for old in [p for p in sent if p < keep_from]:
        del sent[old]
    radio.forget_before(k + 1)
    return lyap, (ref, states, locals_, outs, used)


def _state_and_terms(sent):
    """A broadcast record's ``(RobotState, reference, SharedTerms)`` from what was sent
    (the reference point is not the controller's to read)."""
    state, terms = sent
    return state, None, terms


def _fed(runtime, spec, t, what, value, *kinds):
    """What ``runtime`` returns to the event ``what``, of the ``kinds`` expected (logs
    left out); a stop ends the run as diverged."""
    out = []
    for item in runtime.handle(t, what, value):
        if isinstance(item, Stopped):
            raise SimulationDiverged(spec.id, t, item.detail, item.kind)
        if isinstance(item, Refusal):
            raise RuntimeError(f'robot {spec.id} refused its own {what} at t = {t:.3f} s: '
                               f'{item.reason}')
        if isinstance(item, kinds):
            out.append(item)
    return out


@kernel
def robot_lyapunov(known_share, varpi_e, theta_hat, mbar, theta_true, inv_gamma):
    """Robot ``i``'s term of phi_II (37): its known share plus
    ``(varpi_e^T Mbar varpi_e + Theta_tilde^T Gamma^-1 Theta_tilde) / 2`` with the true values."""
    ve, we = varpi_e
    misfit = 0.0
    for n in range(6):
        gap = theta_true[n] - theta_hat[n]
        misfit += gap * gap * inv_gamma[n]
    return known_share + 0.5 * (mbar[0] * ve * ve + mbar[1] * we * we) + 0.5 * misfit


def _advance(plants, outs, drives, specs, k, dt, substeps, limits):
    """Every robot's physics over period ``k``. ``drives`` is ``(velocity, locals_,
    sides)``: each robot's :class:`~formation_robot.robot_side.RobotSide` in ``sides``
    takes its command (a robot with a :class:`VelocityRobot` in ``velocity``: the
    period's limited ``alpha_v`` of its phase-1 terms in ``locals_`` and ``alpha_w``;
    the others without a loop: the torques of ``outs``; with the torque loop at the
    robot the command came in phase 2) and gives what the motors apply, as the
    dynamics node applies it. Returns every robot's torques of the period's first
    substep, before any limit."""
    velocity, locals_, sides = drives
    t, t_next = k * dt, (k + 1) * dt
    first = []
    for n, (spec, plant, side) in enumerate(zip(specs, plants, sides)):
        if velocity[n] is not None:
            _, drive = side.command(t, t, velocity[n].limiter.limit(
                t, locals_[n].shared.alpha_v, outs[n].alpha_w))
        elif side.loop is None:
            _, drive = side.command(t, t, (outs[n].tau_right, outs[n].tau_left))
        else:
            drive = side.drive_of_period(k)
        try:
            if drive.loop is None:
                first.append(drive.torques)
                plant.step(*drive.torques, dt, substeps)
            else:
                first.append(plant.step_with_loop(drive.loop, t, dt, substeps))
        except PhysicsError as err:
            raise SimulationDiverged(spec.id, t_next, str(err)) from None
        side.advanced()
        reason = absurd_speed(plant.v, plant.w, limits)
        if reason:
            raise SimulationDiverged(spec.id, t_next, reason)
    return first


def absurd_speed(v, w, limits):
    """Why ``v`` [m/s] and ``w`` [rad/s] count as diverged under ``limits``, or None
    (:func:`speeds_believable`)."""
    if speeds_believable(v, w, limits.max_speed_mps, limits.max_yaw_rate_radps):
        return None
    if not abs(v) <= limits.max_speed_mps:
        return f'speed {v:.4g} m/s beyond {limits.max_speed_mps} m/s'
    if not abs(w) <= limits.max_yaw_rate_radps:
        return f'yaw rate {w:.4g} rad/s beyond {limits.max_yaw_rate_radps} rad/s'
    return None


@kernel
def speeds_believable(v, w, max_speed, max_yaw_rate):
    """Whether ``v`` [m/s] and ``w`` [rad/s] are within the divergence limits (a NaN
    is not)."""
    return abs(v) <= max_speed and abs(w) <= max_yaw_rate


def progress_figures(x, y, x_ref, y_ref, radius):
    """Minimum pairwise clearance [m] (inf for one robot) and largest tracking error [m]."""
    clearance = math.inf
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            clearance = min(clearance, math.hypot(x[i] - x[j], y[i] - y[j]) - radius[i] - radius[j])
    error = max(math.hypot(x[i] - x_ref[i], y[i] - y_ref[i]) for i in range(len(x)))
    return clearance, error
