"""``formation_controller``: one robot's controller node.

Inputs (in the robot's namespace unless absolute): ``odom`` (its own state, in
``world_frame``: odometry in another frame is refused; ``odometry_topic`` names
another, as an external plant's ``formation/odom`` from its robot side, the newest
of a fast driver's odometry once per control period), ``/reference`` (the common
reference), ``radio/neighbour_states`` and ``radio/neighbour_broadcasts`` (what the
range relay lets it hear). Outputs: ``radio/broadcast`` (its state, reference and
phase-1 terms), its command to the robot (``cmd_wheel_torque`` by default; the
``output`` parameter of :mod:`formation_controller.command_output`, see
docs/real_robot.md) and ``internals`` (everything worth analysing).

The node is thin: what it decides (the phases, the first valid message of a
lockstep period, the neighbour memory, the stop rules, the command) is
:class:`formation_controller.runtime.ControllerRuntime`'s, the object the
centralized simulation drives too. The node decodes each message
(:mod:`formation_common.codecs`), refuses what only a node can judge (the odometry's
frame, a non-finite state, a relayed array too long, the realtime stamp windows, second
publishers), reads trial times off its clocks, hands the event to the runtime and
sends what it returns.

Where the torque law runs is the parameter ``torque_loop.at``
(:mod:`formation_controller.realization`). ``controller``: phase 2 ends in the wheel
torques (38), sent on ``cmd_wheel_torque`` and held by the dynamics for the period.
``robot``: phase 2 ends in the kinematic command, sent instead on
``robot_loop/command`` (``formation_interfaces/LoopCommand``: ``alpha_v, alpha_w,
alpha_v_dot, alpha_w_dot, kappa_x, kappa_y, phi_e``, :data:`formation_loops.torque_loop.
FormationTorqueLoop.COMMAND_FIELDS`), whose ``t_s`` is the instant it holds for, the trial time of the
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
- realtime: the robot's odometry is its clock; the controller runs both phases
  once per control period, on the first state of its own due
  (:meth:`formation_controller.runtime.ControllerRuntime.due`: a driver publishing
  at 200 Hz does not run the law at 200 Hz), with the latest reference and
  neighbour broadcasts (each neighbour's state and terms come from the same
  broadcast, so they hold for the same instant, up to a period or two old).
  Triggering on the state rather than on a timer of its own keeps the loop delay
  to the transport time: with a second free-running timer, the odometry used was up
  to a period old and one trial in three diverged during the crossing. The own
  odometry is taken with a queue of one (``odom_qos``, :mod:`formation_controller.command_output`):
  states that pile up while the process is starved of CPU are skipped, not each run
  through the law late.

Stamps are held to the windows of :mod:`formation_common.stamps`; a relayed bundle
with more entries than robots is refused undecoded.

Neighbours not heard this instant are remembered for ``neighbour_hold_s``
(:mod:`formation_controller.neighbours`): a lost message does not switch a potential
off, and a robot whose controller died (its dynamics still publish) is still avoided.

If the law cannot run (a neighbour within a_ij, or in realtime a reference older
than ``reference_timeout_s``), the controller commands the torques that bring v and
w to zero (:func:`formation_loops.torque_law.stopping_torques`), says so once per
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

from rclpy.clock import Clock, ClockType

from formation_common import codecs, names
from formation_common.executor import run_node
from formation_common.health import PeriodLateness
from formation_common.lifecycle import ProjectNode
from formation_common.parameters import (
    ODOMETRY_TOPIC, Param, ParameterError, declare, odometry_topic)
from formation_common.qos import EXCHANGE_QOS, input_qos
from formation_common.stamps import StampWindow
from formation_common.trial_time import ClockOffset
from formation_controller import command_output
from formation_controller.baselines import (
    CONTROLLER_TYPES, PAPER_LAW, BaselineController, baseline_parameters, gains_from_parameters)
from formation_controller.law import ControllerGains, LawError, RobotController, RobotState
from formation_controller.neighbours import SPEED_BOUND_MPS, NeighbourMemory
from formation_controller.realization import TORQUE_LOOP_SITES
from formation_loops.torque_loop import FormationTorqueLoop
from formation_controller.runtime import (
    STAND_STILL, Broadcast, ControllerRuntime, Internals, Log, LoopCommand, NoStateCommand,
    Refusal, RuntimeConfig, WheelCommand)


#: The topic of each input the runtime refuses but the own odometry
#: (``odometry_topic``).
TOPIC_OF = {'reference': names.REFERENCE.name, 'states': names.NEIGHBOUR_STATES.name,
            'broadcasts': names.NEIGHBOUR_BROADCASTS.name}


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
            ODOMETRY_TOPIC,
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
        self._odometry = odometry_topic(p)
        self._topic_of = {**TOPIC_OF, 'own': self._odometry}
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
        # A relayed bundle holds at most one entry of each robot (all have pairs).
        self._max_records = len(self._pairs) + 1
        try:
            self._gains = ControllerGains(p['gains.k0'], p['gains.k_phi'], tuple(p['gains.L_diag']),
                                          tuple(p['gains.gamma_diag']), p['gains.p'])
            law = self._law(p)
            memory = NeighbourMemory(self._pairs, p['neighbour_hold_s'], p['neighbour_silent_s'],
                                     comm_radius=self._comm_radius(p['comm_radius_m']),
                                     speed_bound=p['neighbour_speed_bound_mps'],
                                     predict=p['neighbour_prediction'])
        except LawError as err:
            raise ParameterError(str(err)) from None
        self.runtime = ControllerRuntime(law, memory, RuntimeConfig(
            self.mode, self.period, self._at_robot,
            # What the stopping torques need, whichever law runs (a baseline knows neither).
            (self._gains.L_diag, p['wheel_radius_m'], p['half_axle_m']),
            p['reference_timeout_s'], p['state_timeout_s']))
        # Realtime: the trial's start instant (and, until it is heard, its estimate from
        # the reference's stamps), and the dynamics node's clock, as seen here.
        self.follow_trial_start()
        self._reference_clock = ClockOffset()
        self._own_clock = ClockOffset()
        # The own odometry's (ROS time) and the reference's (its own time) last stamps,
        # and the relayed records' (trial times, which a pause moves).
        self._stamps = StampWindow()
        self._relayed_stamps = StampWindow()
        self._watchdog = None
        self._pub_broadcast = self.publisher(codecs.message_type(names.BROADCAST),
                                             names.BROADCAST.name, EXCHANGE_QOS)
        self._world_frame = p['world_frame']
        if self._at_robot:
            if p['output'] != 'wheel_torque':
                raise ParameterError(
                    f"torque_loop.at 'robot' sends the kinematic command on "
                    f"{names.LOOP_COMMAND.name} to the loop beside the motors; output "
                    f"{p['output']!r} needs torque_loop.at 'controller'")
            self._output = None
            self._pub_cmd = self.publisher(codecs.message_type(names.LOOP_COMMAND), names.LOOP_COMMAND.name,
                                           EXCHANGE_QOS)
        else:
            self._output = command_output.CommandOutput(self, p)
            self._pub_cmd = self._output.publisher
        self._pub_internals = self.publisher(codecs.message_type(names.INTERNALS),
                                             names.INTERNALS.name, EXCHANGE_QOS)
        self.subscribe(Odometry, self._odometry, self._on_odom,
                       command_output.odom_qos(p, self.mode), sole=True)
        self.subscribe(codecs.message_type(names.REFERENCE), names.REFERENCE.name, self._on_reference,
                       input_qos(self.mode, 'newest'), sole=True)
        for topic, callback in ((names.NEIGHBOUR_STATES, self._on_states),
                                (names.NEIGHBOUR_BROADCASTS, self._on_broadcasts)):
            self.subscribe_bounded(topic, self._max_records, callback,
                                   input_qos(self.mode, 'stream'), sole=True)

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
            self.lateness = PeriodLateness(self.period, 'law')
            # Own states drive the law; this checks, on the steady clock, that they
            # still come.
            self._watchdog = self.create_timer(
                self.runtime.state_timeout_s * 0.5, self._check_own_state,
                clock=Clock(clock_type=ClockType.STEADY_TIME))

    def deactivate(self):
        if self._watchdog is not None:
            self.destroy_timer(self._watchdog)
            self._watchdog = None

    def status_values(self):
        rt = self.runtime
        values = [('theta_hat', ' '.join(f'{v:.4g}' for v in rt.law.theta_hat)),
                  ('neighbours heard', ' '.join(str(kn.neighbour.id) for kn in rt.known
                                                if kn.source == 'heard') or 'none'),
                  ('neighbours remembered', ' '.join(str(kn.neighbour.id) for kn in rt.known
                                                     if kn.source != 'heard') or 'none'),
                  ('stopped', rt.stopped_reason or 'no')]
        if self.mode == 'realtime':
            values += [('reference timeout [s]', f'{rt.reference_timeout_s:g}'),
                       ('state timeout [s]', f'{rt.state_timeout_s:g}')]
        else:
            values.append(('period', str(rt.k)))
        return values

    def parameters_changed(self, values):
        if 'reference_timeout_s' in values:
            self.runtime.reference_timeout_s = values['reference_timeout_s']
        if 'state_timeout_s' in values:
            self.runtime.state_timeout_s = values['state_timeout_s']

    # Callbacks decode, check what only a node can (frames, clocks, realtime stamps)
    # and hand the rest to the runtime.

    def _on_odom(self, msg):
        if msg.header.frame_id != self._world_frame:
            self.reject(self._odometry, f'odometry in frame {msg.header.frame_id!r}, not in the '
                                         f'world frame {self._world_frame!r}')
            return
        t, x, y, yaw, v, w = codecs.planar_state(msg)
        if not all(math.isfinite(value) for value in (t, x, y, yaw, v, w)):
            self.reject(self._odometry, f'non-finite state ({x}, {y}, {yaw}, {v}, {w})')
            return
        own = RobotState(x, y, yaw, v, w)
        if self.mode == 'lockstep':
            self._feed('own', (t, own))
        elif self._admitted(self._odometry, t):
            self._own_clock.hear(self.get_clock().now().nanoseconds, t)
            self._feed('own', (self._instant_of(t), t, own))

    def _on_reference(self, msg):
        try:
            ref = codecs.reference_from_msg(msg)
        except codecs.MessageError as err:
            self.reject(names.REFERENCE.name, str(err))
            return
        if self.mode == 'realtime':
            if not self._admitted(names.REFERENCE.name, ref.t):
                return
            age = self.runtime.reference_age(time.monotonic())
            before = self._start_ns()
            if age is not None and age > self.runtime.reference_timeout_s:
                # The reference was stale (paused, or its generator restarted): the
                # estimate of the start instant is learnt anew, the pause having shifted it.
                self._reference_clock = ClockOffset()
            self._reference_clock.hear(self.get_clock().now().nanoseconds, ref.t)
            if not self.trial_start.known and before is not None:
                moved = self._start_ns() - before
                if moved > 0:
                    self.trial_time_moved(moved * 1e-9)
        self._feed('reference', (ref.t, ref))

    def _on_states(self, msg):
        self._on_bundle(msg, codecs.states_from_msg, 'states', names.NEIGHBOUR_STATES.name,
                        lambda record: record[1])

    def _on_broadcasts(self, msg):
        self._on_bundle(msg, codecs.broadcasts_from_msg, 'broadcasts',
                        names.NEIGHBOUR_BROADCASTS.name, lambda record: record[3].id)

    def _on_bundle(self, msg, parse, what, topic, sender):
        try:
            records = parse(msg, self._max_records)
        except codecs.MessageError as err:
            self.reject(topic, str(err))
            return
        # Realtime: each sender's stamps to its last (in lockstep the runtime holds them
        # to the period). A relayed state's t is the instant it held for on the trial's
        # time (the relay reads each robot's stamps through where its clock stands, as
        # a broadcast's t is its sender's instant).
        if self.mode == 'realtime':
            refused = self._relayed_stamps.admit(
                {(topic, sender(rec)): rec[0] for rec in records},
                self.get_clock().now().nanoseconds * 1e-9, in_order=False)
            if refused:
                self.reject(topic, refused)
                return
        self._feed(what, records)

    def trial_time_moved(self, shift_s):
        self._relayed_stamps.shift(shift_s)
        self.runtime.trial_time_moved(shift_s)

    def _admitted(self, topic, t):
        """Realtime: whether a stamp ``t`` of ``topic`` is in order and not ahead."""
        refused = self._stamps.admit({topic: t}, self.get_clock().now().nanoseconds * 1e-9)
        if refused:
            self.reject(topic, refused)
        return not refused

    def _check_own_state(self):
        self._feed('tick', None)

    def _feed(self, what, value):
        """Hand one event to the runtime and send what it returns."""
        if not self._pub_cmd.is_activated:
            return
        for item in self.runtime.handle(time.monotonic(), what, value):
            self._send(item)

    def _send(self, item):
        if isinstance(item, Broadcast):
            self._pub_broadcast.publish(codecs.broadcast_msg(
                item.t, item.state, item.reference, item.shared, self.stamp_of(item.t)))
        elif isinstance(item, WheelCommand):
            self._output.send(item.stamp, item.tau_right, item.tau_left, item.velocity)
        elif isinstance(item, LoopCommand):
            self._publish_loop_command(item.t, item.values)
        elif isinstance(item, NoStateCommand):
            if self._at_robot:
                self._publish_loop_command(item.stamp, STAND_STILL)
            else:
                self._output.stop_without_state(item.stamp)
        elif isinstance(item, Internals):
            if self.lateness is not None:
                self.lateness.ran(time.monotonic())
            self._pub_internals.publish(codecs.internals_msg(
                item.t, item.local, item.out, item.theta_hat_used, item.lyapunov_share,
                item.neighbour_age, item.remembered, self.stamp_of(item.t)))
        elif isinstance(item, Refusal):
            self.reject(self._topic_of[item.what], item.reason)
        elif isinstance(item, Log):
            self._log(item)

    def _log(self, item):
        t = item.t
        if t is None and item.level == 'error' and self.mode == 'realtime':
            t = self._trial_time_now()
        text = item.text if t is None else f't = {t:.3f} s: {item.text}'
        # One call per severity: rclpy refuses two severities from one call site.
        logger = self.get_logger()
        if item.level == 'info':
            logger.info(text)
        elif item.level == 'warning' and item.throttle:
            logger.warning(text, throttle_duration_sec=5.0)
        elif item.level == 'warning':
            logger.warning(text)
        else:
            logger.error(text)

    def _publish_loop_command(self, t, values):
        self._pub_cmd.publish(codecs.loop_command_msg(t, FormationTorqueLoop.COMMAND_FIELDS,
                                                      values, self.stamp_of(t)))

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


def main(args=None):
    """Entry point of ``ros2 run formation_controller formation_controller``."""
    return run_node(FormationControllerNode, args)


if __name__ == '__main__':
    sys.exit(main())
