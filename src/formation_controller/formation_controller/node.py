"""``formation_controller``: one robot's controller node.

Inputs (in the robot's namespace unless absolute): ``odom`` (its own state, in
``world_frame``: odometry in another frame is refused), ``/reference`` (the common
reference), ``radio/neighbour_states`` and ``radio/neighbour_broadcasts`` (what the
range relay lets it hear). Outputs: ``radio/broadcast`` (its state, reference and
phase-1 terms), its command to the robot (``cmd_wheel_torque`` by default; the
``output`` parameter of :mod:`formation_controller.command_output`, see
docs/real_robot.md) and ``internals`` (everything worth analysing). The module is
over 500 lines because both time modes' checks of every input (the first valid
message of a period, stamps, sizes, second publishers) sit beside the two phases
they feed; the law itself is in :mod:`formation_controller.law`.

Where the torque law runs is the parameter ``torque_loop.at``
(:mod:`formation_controller.realization`). ``controller``: phase 2 ends in the wheel
torques (38), sent on ``cmd_wheel_torque`` and held by the dynamics for the period.
``robot``: phase 2 ends in the kinematic command, sent instead on
``robot_loop/command``: one record ``t, alpha_v, alpha_w, alpha_v_dot, alpha_w_dot,
kappa_x, kappa_y, phi_e`` (:data:`formation_controller.robot_loop.FormationTorqueLoop.
COMMAND_FIELDS`), where ``t`` is the instant it holds for, the trial time of the
odometry it was computed from (in lockstep that is the period's instant); the loop beside the
motors computes (38) and Theta_hat from it (its ``tau`` and Theta_hat are then on
``robot_loop/internals``; the ones in ``internals`` are 0). With
``neighbour_prediction`` every neighbour's state and terms are advanced from their
stamp to the instant of use (:mod:`formation_controller.prediction`).

One control instant runs the two phases of :mod:`formation_controller.law`:

- lockstep: phase 1 runs once the robot has its own state, the reference and its
  neighbours' states of period k; phase 2 once their broadcasts of period k have
  arrived. Nothing stale is ever used, and the result is that of the centralized
  simulation bit for bit.
- realtime: the dynamics node's timer is the robot's clock; the controller runs
  both phases each time a new state of its own arrives, with the latest reference
  and neighbour broadcasts (each neighbour's state and terms come from the same
  broadcast, so they hold for the same instant, up to a period or two old).
  Triggering on the state rather than on a timer of its own keeps the loop delay
  to the transport time: with a second free-running timer, the odometry used was up
  to a period old and one trial in three diverged during the crossing. The own
  odometry is taken with a queue of one (``odom_qos``, :mod:`formation_controller.command_output`):
  states that pile up while the process is starved of CPU are skipped, not each run
  through the law late.

Stamps are held to the windows of :mod:`formation_common.stamps`; a relayed bundle
with more records than robots is refused undecoded.

Neighbours not heard this instant are remembered for ``neighbour_hold_s``
(:mod:`formation_controller.neighbours`): a lost message does not switch a potential
off, and a robot whose controller died (its dynamics still publish) is still avoided.

If the law cannot run (a neighbour within a_ij, or in realtime a reference older
than ``reference_timeout_s``), the controller commands the torques that bring v and
w to zero (:func:`formation_controller.torque_law.stopping_torques`), says so once per
episode, and runs the law again as soon as it can. In realtime, when its own state
is older than ``state_timeout_s`` it has no state to brake with: it commands zero
torque, so the robot coasts to rest under its damping, as its dynamics node does
when commands stop. With the velocity output the stopping command is the set point
``(0, 0)`` (within the acceleration limits), and without a state of its own that set
point at once: the robot's own velocity loop brakes. With the torque loop at the
robot, both cases send the command to stand still (every value 0): the loop, which
has the robot's own fresh state, then drives v and w to zero.

Time (:mod:`formation_common.trial_time`): in realtime the controller reads trial
times from the trial's start instant (``/trial/start_time``; until it has heard one,
from its estimate out of the reference's stamps, so a reference of any publisher
drives the law), and its own robot's odometry stamps through where that robot's
clock stands against its own, the smallest (arrival - stamp) of the messages it has
had (:class:`formation_common.trial_time.ClockOffset`), so a message handled late, by
a process short of CPU, does not set it back; the relay does the same for the
neighbours' states it relays. The instant of use of a run of the law
is the trial time its own state holds for: neighbours are advanced (prediction) or
remembered to it, and the broadcast, the internals and the loop's set point carry it,
rather than the latest reference's, which is up to a reference period older than
the state. The header of a wheel or velocity command carries the stamp of the
odometry it was computed from (the robot's ROS clock, what its driver times it out
by).
"""

import math
import sys
import time

from nav_msgs.msg import Odometry
from std_msgs.msg import Float64MultiArray

from rclpy.clock import Clock, ClockType

from formation_controller import command_output, conversions
from formation_controller.baselines import (
    CONTROLLER_TYPES, PAPER_LAW, BaselineController, baseline_parameters, gains_from_parameters)
from formation_controller.law import (
    ControlOutput, ControllerGains, LawError, RobotController, RobotState, known_lyapunov_share)
from formation_controller.prediction import advance_terms
from formation_controller.realization import TORQUE_LOOP_SITES
from formation_controller.robot_loop import FormationTorqueLoop, command_values
from formation_controller.torque_law import stopping_torques
from formation_controller.neighbours import SPEED_BOUND_MPS, NeighbourMemory
from formation_common import names
from formation_common.records import RecordError
from reference_generator.conversions import reference_from_msg
from formation_common.executor import run_node
from formation_common.lifecycle import ProjectNode
from formation_common.parameters import Param, ParameterError, declare
from formation_common.qos import EXCHANGE_QOS, input_qos
from formation_common.stamps import StampWindow, period_refusal, relayed_refusal
from formation_common.trial_time import ClockOffset
from robot_sim_node import conversions as sim_conversions


#: The kinematic command of a robot told to stand still: every value 0.
STAND_STILL = (0.0,) * len(FormationTorqueLoop.COMMAND_FIELDS)


class FormationControllerNode(ProjectNode):
    """Lifecycle node around :class:`formation_controller.law.RobotController`."""

    def __init__(self, **kwargs):
        super().__init__(names.CONTROLLER_NODE, **kwargs)
        self._watchdog = None

    def parameters(self):
        return [
            Param('robot_id', 0, 'robot id', low=0),
            Param('offset_m', [0.0, 0.0], 'formation offset l_i [m]', length=2),
            Param('wheel_radius_m', 0.15, 'wheel radius r [m]', low=0.0, positive=True),
            Param('half_axle_m', 0.75, 'half the wheel separation b [m]', low=0.0, positive=True),
            Param('gains.k0', 0.9, 'position gain k0 < 1 / (2 u_od_max)', low=0.0, positive=True),
            Param('gains.k_phi', 1.0, 'heading gain k_i', low=0.0, positive=True),
            Param('gains.L_diag', [20.0, 20.0], 'diagonal of L_i', low=0.0, positive=True, length=2),
            Param('gains.gamma_diag', [2.0] * 6, 'diagonal of Gamma_i', low=0.0, positive=True,
                  length=6),
            Param('gains.p', 3, 'bump function order p >= 3', low=3),
            Param('controller.type', PAPER_LAW,
                  f"the law: {', '.join(CONTROLLER_TYPES)} (docs/baselines.md)"),
            *[Param(name, default, 'gain of a baseline (docs/baselines.md)', low=0.0,
                    positive=True) for name, default in baseline_parameters().items()],
            Param('theta_hat0', [0.0] * 6, 'initial estimate of Theta', length=6),
            Param('pairs.ids', [-1], 'ids of the robots this one may interact with'),
            Param('pairs.a_m', [0.0], 'a_ij for each of pairs.ids [m]', low=0.0),
            Param('pairs.b_m', [0.0], 'b_ij for each of pairs.ids [m]', low=0.0),
            Param('neighbour_hold_s', 3.0, 'how long a neighbour no longer heard is remembered [s]',
                  low=0.0, positive=True),
            Param('comm_radius_m', 0.0,
                  'Rc_i: this robot hears robots at most this far away [m] (0: the largest '
                  'pairs.b_m); a neighbour that may have left it since it was last heard '
                  'is forgotten', low=0.0),
            Param('neighbour_speed_bound_mps', SPEED_BOUND_MPS,
                  'the fastest a neighbour is taken to move between hearings [m/s]',
                  low=0.0, positive=True),
            Param('neighbour_silent_s', 0.25,
                  'realtime: a neighbour whose broadcasts lag its relayed state by more than '
                  'this counts as one without a controller [s]', low=0.0, positive=True),
            Param('reference_timeout_s', 0.5,
                  'realtime: a reference older than this stops the robot [s]', low=0.0,
                  positive=True, read_only=False),
            Param('state_timeout_s', 0.5,
                  'realtime: an own state older than this gives zero torque [s]', low=0.0,
                  positive=True, read_only=False),
            *command_output.parameters(),
            Param('torque_loop.at', 'controller',
                  "where the torque law runs: 'controller' (wheel torques on cmd_wheel_torque) "
                  "or 'robot' (the kinematic command on robot_loop/command)"),
            Param('neighbour_prediction', False,
                  'advance neighbours from their stamp to the instant of use'),
        ]

    def _comm_radius(self, value):
        """``Rc_i`` from the ``comm_radius_m`` parameter: the largest ``b_ij`` for 0,
        which never overstates the range (``b_ij <= Rc_i``), so the memory's range
        test then forgets a neighbour sooner, never later."""
        largest_b = max((b for _, b in self._pairs.values()), default=0.0)
        if value == 0.0:
            # A robot without pairs remembers nobody: any positive range will do.
            return largest_b or 1.0
        if value < largest_b:
            raise ParameterError(f'comm_radius_m = {value:g} m is less than the largest '
                                 f'pairs.b_m, {largest_b:g} m: b_ij <= Rc_i (21)')
        return value

    def configure(self):
        p = declare(self, self.parameters())
        self._stopped_reason = None
        self._violation = None
        if p['torque_loop.at'] not in TORQUE_LOOP_SITES:
            raise ParameterError(f"torque_loop.at must be one of {TORQUE_LOOP_SITES}, "
                                 f"got {p['torque_loop.at']!r}")
        self._at_robot = p['torque_loop.at'] == 'robot'
        ids = [int(j) for j in p['pairs.ids'] if j != -1]
        if not len(ids) == len(p['pairs.a_m']) == len(p['pairs.b_m']) and ids:
            raise ParameterError('pairs.ids, pairs.a_m and pairs.b_m must have the same length')
        self._pairs = {}
        for j, a, b in zip(ids, p['pairs.a_m'], p['pairs.b_m']):
            if not 0.0 < a < b:
                raise ParameterError(f'pair with robot {j}: need 0 < a_ij < b_ij, got {a}, {b}')
            self._pairs[j] = (a, b)
        # A relayed bundle holds at most one record of each robot (all have pairs).
        self._max_records = len(self._pairs) + 1
        try:
            self._gains = ControllerGains(p['gains.k0'], p['gains.k_phi'], tuple(p['gains.L_diag']),
                                          tuple(p['gains.gamma_diag']), p['gains.p'])
            self._ctrl = self._law(p)
            # What the stopping torques need, whichever law runs (a baseline knows neither).
            self._wheel_geometry = (p['wheel_radius_m'], p['half_axle_m'])
        except LawError as err:
            raise ParameterError(str(err)) from None
        self._id = p['robot_id']
        self._memory = NeighbourMemory(self._pairs, p['neighbour_hold_s'], p['neighbour_silent_s'],
                                       comm_radius=self._comm_radius(p['comm_radius_m']),
                                       speed_bound=p['neighbour_speed_bound_mps'],
                                       predict=p['neighbour_prediction'])
        self._known = None
        self._reference_timeout_ns = p['reference_timeout_s'] * 1e9
        self._state_timeout_ns = p['state_timeout_s'] * 1e9
        self._reference_received_ns = None
        # Realtime: the trial's start instant (and, until it is heard, its estimate from
        # the reference's stamps), and the dynamics nodes' clocks, as seen here.
        self.follow_trial_start()
        self._reference_clock = ClockOffset()
        self._own_clock = ClockOffset()
        self._state_received_ns = None
        self._stamps = StampWindow()
        self._command_t = 0.0
        self._watchdog = None
        self._own = {}
        self._ref = {}
        self._heard_states = {}
        self._heard_broadcasts = {}
        self._k = 0
        self._local = None
        self._pub_broadcast = self.publisher(Float64MultiArray, names.BROADCAST.name, EXCHANGE_QOS)
        self._world_frame = p['world_frame']
        if self._at_robot:
            if p['output'] != 'wheel_torque':
                raise ParameterError(
                    f"torque_loop.at 'robot' sends the kinematic command on "
                    f"{names.LOOP_COMMAND.name} to the loop beside the motors; output "
                    f"{p['output']!r} needs torque_loop.at 'controller'")
            self._output = None
            self._pub_cmd = self.publisher(Float64MultiArray, names.LOOP_COMMAND.name,
                                           EXCHANGE_QOS)
        else:
            self._output = command_output.CommandOutput(self, p)
            self._pub_cmd = self._output.publisher
        self._pub_internals = self.publisher(Float64MultiArray, names.INTERNALS.name, EXCHANGE_QOS)
        self.subscribe(Odometry, names.ODOM.name, self._on_odom,
                       command_output.odom_qos(p, self.mode), sole=True)
        self.subscribe(Float64MultiArray, names.REFERENCE.name, self._on_reference,
                       input_qos(self.mode, 'newest'), sole=True)
        for topic, callback in ((names.NEIGHBOUR_STATES.name, self._on_states),
                                (names.NEIGHBOUR_BROADCASTS.name, self._on_broadcasts)):
            self.subscribe(Float64MultiArray, topic, callback, input_qos(self.mode, 'stream'),
                           sole=True)

    def _law(self, p):
        """The paper's law, or the baseline ``controller.type`` names (velocity output only)."""
        kind = p['controller.type']
        if kind == PAPER_LAW:
            return RobotController(p['robot_id'], tuple(p['offset_m']), self._gains,
                                   p['wheel_radius_m'], p['half_axle_m'], p['theta_hat0'])
        if kind not in CONTROLLER_TYPES:
            raise ParameterError(f'controller.type must be one of {CONTROLLER_TYPES}, got {kind!r}')
        if p['output'] != 'velocity' or p['torque_loop.at'] != 'controller':
            raise ParameterError(f'controller.type {kind!r} is a kinematic baseline: it needs '
                                 "output 'velocity' and torque_loop.at 'controller'")
        return BaselineController(p['robot_id'], tuple(p['offset_m']),
                                  gains_from_parameters(kind, p))

    def activate(self):
        if self.mode == 'realtime':
            # Own states drive the law; this checks, on the steady clock, that they
            # still come.
            self._watchdog = self.create_timer(
                self._state_timeout_ns * 0.5e-9, self._check_own_state,
                clock=Clock(clock_type=ClockType.STEADY_TIME))

    def deactivate(self):
        if self._watchdog is not None:
            self.destroy_timer(self._watchdog)
            self._watchdog = None

    def status_values(self):
        known = self._known or []
        values = [('theta_hat', ' '.join(f'{v:.4g}' for v in self._ctrl.theta_hat)),
                  ('neighbours heard', ' '.join(str(kn.neighbour.id) for kn in known
                                                if kn.source == 'heard') or 'none'),
                  ('neighbours remembered', ' '.join(str(kn.neighbour.id) for kn in known
                                                     if kn.source != 'heard') or 'none'),
                  ('stopped', self._stopped_reason or 'no')]
        if self.mode == 'realtime':
            values += [('reference timeout [s]', f'{self._reference_timeout_ns * 1e-9:g}'),
                       ('state timeout [s]', f'{self._state_timeout_ns * 1e-9:g}')]
        else:
            values.append(('period', str(self._k)))
        return values

    def parameters_changed(self, values):
        if 'reference_timeout_s' in values:
            self._reference_timeout_ns = values['reference_timeout_s'] * 1e9
        if 'state_timeout_s' in values:
            self._state_timeout_ns = values['state_timeout_s'] * 1e9

    # Callbacks only store what arrived, keyed by period in lockstep.

    def _store(self, topic, store, t, value):
        """Keep ``value`` of time ``t``; False (and refused) if it is out of order or,
        in lockstep, a second, different value for its period (the first is kept:
        which came from the trusted source cannot be told, and a later one must not
        replace what the law may already have used)."""
        if self.mode == 'lockstep':
            # What is stamped for period k comes only once this robot has finished
            # k - 1 (its command starts the exchange that leads to it).
            refused = period_refusal(t, self._k, self.period)
            if refused:
                self.reject(topic, refused)
                return False
            if not self._first_of_period(topic, store, self._k, value):
                return False
            self._step_lockstep()
        else:
            refused = self._stamps.admit({topic: t}, self.get_clock().now().nanoseconds * 1e-9)
            if refused:
                self.reject(topic, refused)
                return False
            store['latest'] = (t, value)
        return True

    def _on_odom(self, msg):
        if msg.header.frame_id != self._world_frame:
            self.reject(names.ODOM.name, f'odometry in frame {msg.header.frame_id!r}, not in the '
                                         f'world frame {self._world_frame!r}')
            return
        t, x, y, yaw, v, w = sim_conversions.planar_state(msg)
        if not all(math.isfinite(value) for value in (t, x, y, yaw, v, w)):
            self.reject(names.ODOM.name, f'non-finite state ({x}, {y}, {yaw}, {v}, {w})')
            return
        stored = self._store(names.ODOM.name, self._own, t, RobotState(x, y, yaw, v, w))
        if stored and self.mode == 'realtime':
            self._state_received_ns = time.monotonic_ns()
            self._own_clock.hear(self.get_clock().now().nanoseconds, t)
            self._step_realtime()

    def _on_reference(self, msg):
        try:
            ref = reference_from_msg(msg)
        except RecordError as err:
            self.reject(names.REFERENCE.name, str(err))
            return
        if self._store(names.REFERENCE.name, self._ref, ref.t, ref):
            now_ns = self.get_clock().now().nanoseconds
            if (self._reference_received_ns is not None
                    and now_ns - self._reference_received_ns > self._reference_timeout_ns):
                # The reference was stale (paused, or its generator restarted): the
                # estimate of the start instant is learnt anew, the pause having shifted it.
                self._reference_clock = ClockOffset()
            self._reference_received_ns = now_ns
            self._reference_clock.hear(now_ns, ref.t)

    def _on_states(self, msg):
        self._on_bundle(msg, conversions.states_from_msg, self._heard_states,
                        names.NEIGHBOUR_STATES.name)

    def _on_broadcasts(self, msg):
        self._on_bundle(msg, conversions.broadcasts_from_msg, self._heard_broadcasts,
                        names.NEIGHBOUR_BROADCASTS.name)

    def _on_bundle(self, msg, parse, store, topic):
        try:
            records = parse(msg, self._max_records)
        except RecordError as err:
            self.reject(topic, str(err))
            return
        # Held to the period (lockstep), or each sender's stamps to their last (realtime).
        senders = [rec[1] if store is self._heard_states else rec[3].id for rec in records]
        refused = (relayed_refusal([rec[0] for rec in records], self._k * self.period,
                                   0.5 * self.period) if self.mode == 'lockstep' else
                   self._stamps.admit({(topic, j): rec[0] for j, rec in zip(senders, records)},
                                      self.get_clock().now().nanoseconds * 1e-9, in_order=False))
        if refused:
            self.reject(topic, refused)
            return
        # In lockstep the relay completes a round only once this robot's own part of
        # it is in (its odometry for the states, its broadcast for the broadcasts),
        # and that comes after this controller finished the previous period: a
        # bundle always belongs to the current period, even when its records are
        # older (a delayed link) or absent (an empty bundle: nobody heard).
        if self.mode == 'lockstep':
            if self._first_of_period(topic, store, self._k, records):
                self._step_lockstep()
        elif store is self._heard_states:
            # A relayed state's t is the instant it held for on the trial's time (the
            # relay reads each robot's stamps through where that robot's clock stands,
            # as a broadcast's t is its sender's instant).
            for t_j, j, state in records:
                self._memory.hear_state(t_j, j, state)
        else:
            for sent, state, _, shared in records:
                self._memory.hear_broadcast(sent, state, shared)

    def _first_of_period(self, topic, store, k, value):
        """Lockstep: keep ``value`` as period ``k``'s in ``store`` unless that period
        has one already; a different one is refused (an identical one is a repeat)."""
        kept = store.get(k)
        if kept is None:
            store[k] = value
            return True
        if kept != value:
            self.reject(topic, f'a second, different message for t = {k * self.period:.3f} s '
                               '(the first is kept)')
        return False

    # The law.

    def _heard_now(self, records):
        heard = {}
        for sent, j, state in records:
            if j in self._pairs:
                # The relayed odometry's stamp went through nanoseconds: the period's
                # instant k * period is what it stands for, as everywhere in lockstep.
                heard[j] = (self.period_index(sent) * self.period, state)
            else:
                self.get_logger().warning(f'heard robot {j}, which has no pair constants: ignored',
                                          throttle_duration_sec=5.0)
        return heard

    def _select(self, t, own, heard=None):
        self._known, forgotten = self._memory.select(t, own, heard)
        for j in forgotten:
            self.get_logger().warning(
                f't = {t:.3f} s: robot {j} not heard for {self._memory.hold_s:g} s while '
                'within interaction distance: forgotten')
        return [kn.neighbour for kn in self._known]

    def _step_lockstep(self):
        """Advance the current period as far as what has arrived allows."""
        k = self._k
        t = k * self.period
        if not self._pub_cmd.is_activated:
            return
        own, ref = self._own.get(k), self._ref.get(k)
        if own is None or ref is None:
            return
        if self._local is None:
            if k not in self._heard_states:
                return
            neighbours = self._select(t, own, self._heard_now(self._heard_states[k]))
            self._local = self._phase1(t, own, ref, neighbours)
        if k not in self._heard_broadcasts:
            return
        bundle = self._heard_broadcasts[k]
        now = {shared.id: (sent, shared) for sent, _, _, shared in bundle}
        self._phase2(t, own, now)
        for sent, state, _, shared in bundle:
            self._memory.hear_broadcast(sent, state, shared)
        for store in (self._own, self._ref, self._heard_states, self._heard_broadcasts):
            store.pop(k, None)
        self._k = k + 1
        self._local = None
        # The next period's own state may already be here.
        self._step_lockstep()

    def _step_realtime(self):
        if 'latest' not in self._own or 'latest' not in self._ref:
            return
        own, ref = self._own['latest'][1], self._ref['latest'][1]
        # Neighbours are taken to the instant the own state holds for (predicted, or
        # state and terms from one broadcast, which hold for the same instant).
        instant = self._instant_of(self._own['latest'][0])
        age_ns = self.get_clock().now().nanoseconds - self._reference_received_ns
        if age_ns > self._reference_timeout_ns:
            self._stop(instant, own, 'stale reference',
                       f'the reference is older than {self._reference_timeout_ns * 1e-9:g} s')
            return
        self._local = self._phase1(instant, own, ref, self._select(instant, own))
        self._phase2(instant, own, {})
        self._local = None

    def _check_own_state(self):
        if self._state_received_ns is None or not self._pub_cmd.is_activated:
            return
        age_ns = time.monotonic_ns() - self._state_received_ns
        if age_ns <= self._state_timeout_ns:
            return
        if self._stopped_reason != 'stale state':
            self.get_logger().error(
                f't = {self._trial_time_now():.3f} s: no state of its own for '
                f'{age_ns * 1e-9:.3f} s (state_timeout_s = {self._state_timeout_ns * 1e-9:g}); '
                'commanding zero torque')
            self._stopped_reason = 'stale state'
        # Stamped as the last command: a later stamp would make the dynamics node
        # refuse, as out of order, the law's next command (stamped with its reference).
        if self._at_robot:
            self._command_loop(self._command_t, STAND_STILL)
        else:
            self._output.stop_without_state(self._command_t)

    def _command(self, t, tau_right, tau_left, velocity=(0.0, 0.0)):
        self._command_t = t
        self._output.send(t, tau_right, tau_left, velocity)

    def _command_loop(self, t, values):
        self._command_t = t
        self._pub_cmd.publish(sim_conversions.loop_command_msg(
            t, FormationTorqueLoop.COMMAND_FIELDS, values))

    def _own_stamp(self, t):
        """The header stamp of a command computed at trial time ``t``: realtime, the
        stamp of the own state it was computed from (the robot's ROS clock, what a
        driver times a command out by); lockstep, ``t`` itself."""
        return self._own['latest'][0] if self.mode == 'realtime' else t

    def _start_ns(self):
        """Realtime: the trial's start instant [ns, this node's ROS clock], as heard on
        ``/trial/start_time``; until it is, its estimate from the reference's stamps (the
        least arrival - t seen), so a reference from any publisher can drive the law."""
        if self.trial_start.known:
            return self.trial_start.start_ns
        return self._reference_clock.offset_ns

    def _trial_time(self, ros_ns):
        """Realtime: the trial time [s] at ``ros_ns`` [ns, this node's ROS clock], or
        None before the start instant is known."""
        start = self._start_ns()
        return None if start is None else (ros_ns - start) * 1e-9

    def _trial_time_now(self):
        """Realtime: the trial time [s] now (0 before the start instant is known)."""
        now = self._trial_time(self.get_clock().now().nanoseconds)
        return 0.0 if now is None else now

    def _instant_of(self, t_own):
        """Realtime: the trial time [s] at which an own state stamped ``t_own`` (the
        dynamics node's clock) held."""
        return self._trial_time(self._own_clock.local(t_own))

    def _phase1(self, t, own, ref, neighbours):
        try:
            local = self._ctrl.phase1(own, ref, neighbours)
            self._violation = None
        except ArithmeticError as err:
            # The law cannot run; the robot stops (phase 2), but still broadcasts
            # the terms it has without neighbours so the others' exchange goes on.
            self._violation = f'safety violation: {err}'
            local = self._ctrl.phase1(own, ref, [])
        lx, ly = self._ctrl.offset
        self._pub_broadcast.publish(
            conversions.broadcast_msg(t, own, (ref.x + lx, ref.y + ly), local.shared))
        return local

    def _phase2(self, t, own, heard_terms):
        """Phase 2 with ``heard_terms`` ``{j: (sent, SharedTerms)}`` of this instant for
        the neighbours heard now, remembered terms for the others."""
        local = self._local
        if self._violation is not None:
            self._stop(t, own, 'safety violation', self._violation)
            return
        try:
            # Heard this instant: the round-2 terms, advanced like the state.
            terms = [kn.terms if kn.terms is not None else advance_terms(
                heard_terms[kn.neighbour.id][1], kn.ahead) for kn in self._known]
            if self._at_robot:
                command = self._ctrl.kinematic(local, terms)
                used = (0.0,) * 6
                out = ControlOutput(
                    tau_right=0.0, tau_left=0.0, theta_hat_dot=used, alpha_w=command.alpha_w,
                    alpha_w_dot=command.alpha_w_dot, kappa=command.kappa,
                    varpi_e=(own.v - command.alpha_v, own.w - command.alpha_w))
            else:
                out, used = self._ctrl.phase2(local, terms, self.period)
        except KeyError as err:
            self._stop(t, own, 'missing terms', f'no terms from neighbour {err.args[0]} this period')
            return
        except LawError as err:
            self._stop(t, own, 'law error', str(err))
            return
        sent = command_values(command) if self._at_robot else (
            out.tau_right, out.tau_left, local.shared.alpha_v, out.alpha_w)
        if not all(map(math.isfinite, (*sent, *self._ctrl.theta_hat))):
            # Never to the robot (the law met an absurd state or terms, or diverged), and
            # the estimate stays the one it had: the step is not taken.
            if not self._at_robot:
                self._ctrl.theta_hat = used
            self._stop(t, own, 'law error', f'the law gave a non-finite command {sent} or '
                                            'estimate')
            return
        if self._stopped_reason is not None:
            self.get_logger().info('law running again')
            self._stopped_reason = None
        if self._at_robot:
            self._command_loop(t, command_values(command))
        else:
            self._command(self._own_stamp(t), out.tau_right, out.tau_left,
                          (local.shared.alpha_v, out.alpha_w))
        age = max((kn.age for kn in self._known), default=0.0)
        remembered = sum(kn.source != 'heard' for kn in self._known)
        self._pub_internals.publish(conversions.internals_msg(
            t, local, out, used, known_lyapunov_share(local), age, remembered))

    def _stop(self, t, own, kind, detail):
        """Command the stopping torques (or, to the loop at the robot, standing
        still); log once per episode of one ``kind``."""
        if kind != self._stopped_reason:
            self.get_logger().error(f't = {t:.3f} s: {detail}; commanding v, w -> 0')
            self._stopped_reason = kind
        if self._at_robot:
            self._command_loop(t, STAND_STILL)
            return
        tau_right, tau_left = stopping_torques(own.v, own.w, self._gains.L_diag,
                                               *self._wheel_geometry)
        self._command(self._own_stamp(t), tau_right, tau_left)


def main(args=None):
    """Entry point of ``ros2 run formation_controller formation_controller``."""
    return run_node(FormationControllerNode, args)


if __name__ == '__main__':
    sys.exit(main())
