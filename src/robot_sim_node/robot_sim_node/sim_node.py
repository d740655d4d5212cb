"""``robot_sim``: one robot's true wheel-level physics, stepped by a thin node.

Lockstep: the state of period 0 goes out on the first ``/clock`` tick; every wheel
command stamped for the current period advances the physics by one period and
publishes the next state. Realtime: a timer advances the physics by one period
under the last command and publishes; period k of the robot is ``k * period`` after
the node's activation (its physics time), and the header of its odometry and
joint_states carries that instant on the node's ROS clock. A tick that comes late (a process starved of CPU misses
timer ticks) integrates every period that is due by then, publishing each, so the
robot's physics keeps up with the wall clock as a real robot's does. A command older than
``command_timeout_periods`` periods (default in realtime
:data:`formation_robot.command_guard.REALTIME_TIMEOUT_PERIODS`, 4: 80 ms at 50 Hz, so
a controller starved of CPU stops its robot) is dropped for zero torque (the robot coasts
down under its damping), with one log line when that starts and one when fresh
commands return. A command that names the wheels wrongly or carries a non-finite
torque is refused with a log line and never reaches the physics (lockstep waits
for a good one); so is, in realtime, one stamped further after the last accepted
than the time since it came plus :data:`formation_common.stamps.AHEAD_LIMIT_S`.

A wheel torque beyond ``torque_sanity_bound_nm`` (default
:data:`formation_robot.command_guard.TORQUE_SANITY_BOUND_NM`, above the physical
``torque_limit_nm``, which clips) is refused and reported too, and so is a set point
its robot-side loop refuses (beyond the loop's own bounds): the robot applies the
last command it accepted instead, and its stale-command action once that is older
than ``command_timeout_periods``. In lockstep the refused command's period then goes
on under that command, as the centralized simulation runs it
(:mod:`formation_robot.command_guard`), so a law that commands something absurd does
not stall the trial.

The command topic has one trusted publisher, the robot's controller: a second one
(seen in the ROS graph: every command is first a count of the topic's publishers,
and :class:`formation_common.source_guard.SourceGuard` looks every second) makes the
robot brake from then to the end of the trial, zero torque or the loop's brake
below, whatever it is commanded (ERROR on ``/diagnostics``).

A loop beside the motors (:mod:`formation_loops.robot_loop`, loaded by name from
its entry-point group: this package never imports the package that offers it, and
its parameters are declared as ``robot_loop.<name>``) can take the place of held
torques; it is consulted every physics substep on the robot's own current state and
the latest set point, and a stale set point (realtime, older than
``command_timeout_periods``, or none yet) makes it brake v and w to zero from that
state, logged like the coasting above. Two take that place:

- ``input: velocity``: the node is a velocity-controlled robot. It takes
  ``geometry_msgs/TwistStamped`` set points (``linear.x``, ``angular.z``) on
  ``cmd_vel_topic``, refused and timed out exactly as the torques are, and its own
  ``velocity_loop`` (default :class:`robot_sim_node.wheel_speed_loop.WheelSpeedPI`)
  tracks them.
- ``robot_loop.type`` set (e.g. ``formation_torque``, the torque law at the robot):
  it takes the loop's set points on ``robot_loop/command`` instead of wheel torques
  (``cmd_wheel_torque`` is then not subscribed); the loop period is the substep,
  ``control_period_s / substeps``. Each period it publishes ``robot_loop/internals``
  (the loop's torque at the period's start and its internals at that instant) before
  the state. A set point's ``t`` is the trial time of the state it was computed from
  (:mod:`formation_common.trial_time`), which the node turns into its physics time
  through the trial's start instant; before it has heard one, set points are refused
  and the loop brakes. The loop's internals are on the trial's time too.

Realtime, the robot's own proximity stop (``proximity_stop``, default on;
:mod:`formation_robot.proximity`) is checked every tick on the physics' state and
the neighbour states the relay passes it (``radio/neighbour_states``): it holds the
stop gate below while a neighbour is inside ``a_ij`` (``pairs.a_m``) plus a margin
grown by the speeds and the age of what it heard; a tick that finds the physics
more than :data:`LAG_WARNING_S` behind the wall clock says so.

A stop outranks every command: while True holds on the robot's ``safety_stop`` (the
collision monitor's, :mod:`formation_safety.node`) or on ``/e_stop`` (anybody's),
each period is integrated under zero torque (with a loop beside the motors: the
loop's brake, v and w to zero from the robot's own state), whatever the controller
sends; in lockstep the period still steps when its command comes, so the trial's
time goes on. The node says so once when a stop starts and once when it is released
(a False on the same topic; the two are independent, and both must be released).

Off by default, for measuring live robustness: seeded noise on the published
odometry (``odometry_noise.*``, see :mod:`robot_sim_node.odometry_noise` for what
is noisy), and ``clock_offset_s``, added to the stamp of everything the node
publishes (``odom`` and ``joint_states``): the robot's clock runs that far ahead of
the other nodes'. Realtime only; lockstep time is one clock by construction.

The rules between the commands and the wheels (order, bounds, freshness, the stop
gate, the brake for good) are :class:`formation_robot.robot_side.RobotSide`'s, the
object the centralized simulation runs too; the node decodes commands, hands them
to it and applies the :class:`~formation_robot.robot_side.Drive` it gives to the
physics (:mod:`robot_sim_node.physics`).
"""

import sys
import time

from geometry_msgs.msg import TwistStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from nav_msgs.msg import Odometry
from std_msgs.msg import Bool, String

from formation_common import codecs, names
from formation_common.executor import run_node
from formation_common.health import PHYSICS_TICK, PeriodLateness
from formation_common.lifecycle import ProjectNode
from formation_common.parameters import Param, declare
from formation_common.qos import E_STOP_LISTEN_QOS, EXCHANGE_QOS, LATCHED_QOS, input_qos
from formation_loops.robot_loop import RobotLoopError
from formation_common.sources import Source
from robot_sim_node import wheel_speed_loop
from formation_robot.proximity import hold as hold_proximity, move_trial_time
from formation_robot.command_guard import (
    COMMAND_TIMEOUT_PERIODS, REALTIME_TIMEOUT_PERIODS, TORQUE_SANITY_BOUND_NM, check_sanity_bound,
    timeout_periods)
from robot_sim_node.odometry_noise import OdometryNoise
from robot_sim_node.physics import PhysicalParams, PhysicsError, RobotPhysics, substeps_for
from formation_robot.loop_parameters import declare_robot_loop, proximity_parameters, \
    proximity_stop
from formation_robot.robot_side import RobotSide
from robot_sim_node.frames import RobotFrames
from robot_sim_node.urdf import robot_urdf

#: What the simulated robot takes (its ``input`` parameter).
INPUTS = ('wheel_torque', 'velocity')
#: Realtime: a tick that finds the physics this far behind the wall clock [s] says so
#: (once per episode; the largest lag is on /diagnostics): the process is short of
#: CPU, and what it integrates late is the machine's, not the law's.
LAG_WARNING_S = 0.2

PHYSICAL = (('r', 'wheel radius [m]', True), ('b', 'half the wheel separation [m]', True),
            ('a', 'axle midpoint P0 to centre of mass [m]', False),
            ('mc', 'body mass [kg]', True), ('mw', 'wheel-with-motor mass [kg]', True),
            ('Ic', 'body inertia about the vertical axis [kg m^2]', False),
            ('Iw', 'wheel inertia about its axis [kg m^2]', False),
            ('Im', 'wheel inertia about a diameter [kg m^2]', False),
            ('d11', 'damping of the right wheel [N m s]', False),
            ('d22', 'damping of the left wheel [N m s]', False))


class RobotSimNode(ProjectNode):
    """Lifecycle node around :class:`robot_sim_node.physics.RobotPhysics`."""

    def __init__(self, **kwargs):
        super().__init__(names.SIM_NODE, **kwargs)
        self._timer = None
        self._lag_s = 0.0
        self._worst_lag_s = 0.0

    def parameters(self):
        return [
            Param('robot_id', 0, 'robot id', low=0),
            Param('initial_pose', [0.0, 0.0, 0.0], 'initial [x, y, yaw] in map [m, m, rad]',
                  length=3),
            Param('torque_limit_nm', 0.0, 'per-wheel torque limit [N m]; 0 = none', low=0.0),
            Param('torque_sanity_bound_nm', TORQUE_SANITY_BOUND_NM,
                  'per-wheel sanity bound [N m], above torque_limit_nm: a wheel command '
                  'beyond it is refused and the last accepted one applied', low=0.0,
                  positive=True),
            Param('integration_step_s', 0.001, 'largest RK4 substep [s]', low=0.0, positive=True),
            Param('command_timeout_periods', 0,
                  'realtime: a command older than this many periods gives zero torque '
                  '(with a robot loop: the loop brakes); lockstep: the most periods the last '
                  'accepted command stands in for refused ones; 0: the mode\'s default '
                  f'({REALTIME_TIMEOUT_PERIODS} realtime, {COMMAND_TIMEOUT_PERIODS} lockstep)',
                  low=0, read_only=False),
            Param('proximity_stop', True,
                  "realtime: the robot's own proximity stop on the neighbour states it hears "
                  '(formation_robot.proximity); never in lockstep'),
            Param('pairs.ids', [-1], 'ids of the robots this one may meet (the proximity stop)'),
            Param('pairs.a_m', [0.0], 'a_ij for each of pairs.ids [m]', low=0.0),
            *proximity_parameters(),
            Param('robot_loop.type', '',
                  "loop beside the motors, by its entry-point name; '' = held wheel torques "
                  'from cmd_wheel_torque'),
            *(Param(f'physical.{name}', 1.0, text, low=0.0, positive=strict)
              for name, text, strict in PHYSICAL),
            Param('input', 'wheel_torque', "what the robot takes: 'wheel_torque' (JointState "
                  "torques on cmd_wheel_torque) or 'velocity' (TwistStamped set points on "
                  'cmd_vel_topic, tracked by its own velocity_loop)'),
            Param('cmd_vel_topic', names.CMD_VEL.name, 'input velocity: the set point topic'),
            Param('velocity_loop', wheel_speed_loop.NAME,
                  'input velocity: the robot loop (entry-point name) tracking the set point'),
            Param('odometry_noise.position_std_m', 0.0, 'std dev of x and y on odom [m]', low=0.0),
            Param('odometry_noise.heading_std_rad', 0.0, 'std dev of the heading on odom [rad]',
                  low=0.0),
            Param('odometry_noise.speed_std_mps', 0.0, 'std dev of v on odom [m/s]', low=0.0),
            Param('odometry_noise.yaw_rate_std_radps', 0.0, 'std dev of w on odom [rad/s]',
                  low=0.0),
            Param('odometry_noise.seed', 0, 'seed of the odometry noise (with robot_id)'),
            Param('clock_offset_s', 0.0,
                  'realtime: added to the stamps of odom and joint_states [s]'),
            Param('publish_tf', True,
                  "/tf of the robot's frames with every odometry (map -> <ns>/base_link, its "
                  'wheels) and /tf_static of its caster; false where something else publishes '
                  'them'),
        ]

    def configure(self):
        p = declare(self, self.parameters())
        self._started = False
        self._start_ns = None
        if p['input'] not in INPUTS:
            raise ValueError(f"input must be one of {INPUTS}, got {p['input']!r}")
        if self.mode == 'lockstep' and p['clock_offset_s'] != 0.0:
            raise ValueError('clock_offset_s must be 0 in lockstep, where every node runs on '
                             '/clock')
        self._bound = check_sanity_bound(p['torque_sanity_bound_nm'],
                                         p['torque_limit_nm'] or None)
        try:
            params = PhysicalParams(**{name: p[f'physical.{name}'] for name, _, _ in PHYSICAL})
            x, y, yaw = p['initial_pose']
            self._plant = RobotPhysics(params, x, y, yaw,
                                       torque_limit=p['torque_limit_nm'] or None)
        except PhysicsError as err:
            raise ValueError(str(err)) from None
        self._substeps = substeps_for(self.period, p['integration_step_s'])
        self._loop = None
        self._loop_internals = None
        self._command_topic = names.CMD_WHEEL_TORQUE.name
        if p['input'] == 'velocity':
            if p['robot_loop.type']:
                raise ValueError('robot_loop.type is for input wheel_torque: a velocity-'
                                 'controlled robot runs its own velocity_loop')
            self._loop = self._make_loop(p['velocity_loop'], params)
            self._command_topic = p['cmd_vel_topic']
        elif p['robot_loop.type']:
            self._loop = self._make_loop(p['robot_loop.type'], params)
            self._command_topic = names.LOOP_COMMAND.name
        self._noise = OdometryNoise(*(p[f'odometry_noise.{name}'] for name in (
            'position_std_m', 'heading_std_rad', 'speed_std_mps', 'yaw_rate_std_radps',
            'seed')), p['robot_id'])
        self._clock_offset_ns = round(p['clock_offset_s'] * 1e9)
        self._period_ns = round(self.period * 1e9)
        self._ns = self.get_namespace()
        self._odom = self.publisher(Odometry, names.ODOM.name, EXCHANGE_QOS)
        self._wheels = self.publisher(JointState, names.JOINT_STATES.name, EXCHANGE_QOS)
        self._description = self.publisher(String, names.ROBOT_DESCRIPTION.name, LATCHED_QOS)
        self._urdf = robot_urdf(params)
        self._frames = RobotFrames(self, self._ns, params, self.mode) if p['publish_tf'] else None
        command_qos = input_qos(self.mode, 'newest')
        if self._loop is None:
            self.subscribe(JointState, self._command_topic, self._on_command, command_qos)
        elif p['input'] == 'velocity':
            self.subscribe(TwistStamped, self._command_topic, self._on_velocity, command_qos)
        else:
            self._loop_internals = self.publisher(codecs.message_type(names.LOOP_INTERNALS),
                                                  names.LOOP_INTERNALS.name, EXCHANGE_QOS)
            self.subscribe(codecs.message_type(names.LOOP_COMMAND), self._command_topic,
                           self._on_loop_command, command_qos)
            # Its set points and internals are on the trial's time.
            self.follow_trial_start()
        self._proximity = None
        if self.mode == 'realtime' and p['proximity_stop']:
            self._proximity = proximity_stop(p)
            if self._loop_internals is None:
                self.follow_trial_start()
            self.subscribe_bounded(names.NEIGHBOUR_STATES, len(self._proximity.a_m) + 1,
                                   self._on_neighbours, input_qos(self.mode, 'newest'))
        # The command reaches the motors: from its controller alone.
        self._command_fqn = self.resolve_topic_name(self._command_topic)
        self.sources.add(self._command_topic, Source(
            f'{self.get_namespace().rstrip("/")}/{names.CONTROLLER_NODE}', motor=True))
        if self.mode == 'lockstep':
            self.subscribe(Clock, names.CLOCK.name, self._on_clock, EXCHANGE_QOS, sole=True)
        self._id = p['robot_id']
        self.side = RobotSide(self.mode, self.period, self._bound,
                              timeout_periods(self.mode, p['command_timeout_periods']), self._loop)
        for topic, qos in ((names.SAFETY_STOP.name, input_qos(self.mode, 'stop')),
                           (names.E_STOP.name, E_STOP_LISTEN_QOS)):
            # A stop is heeded in every state: it must hold when the node is activated.
            self.subscribe(Bool, topic, lambda msg, name=self.resolve_topic_name(topic):
                           self._on_stop(name, msg), qos, inactive=True)

    def _make_loop(self, name, params):
        """The robot-side loop ``name`` with its parameters declared, one step per
        physics substep."""
        loop = declare_robot_loop(self, name, params.r, params.b, self.period / self._substeps)
        self.get_logger().info(f'robot loop {name!r} ({type(loop).__name__}) every '
                               f'{loop.period_s * 1e3:g} ms')
        return loop

    def activate(self):
        self._description.publish(String(data=self._urdf))
        if self._frames is not None:
            self._frames.publish_static(self.get_clock().now().to_msg())
        if self.mode == 'realtime':
            # Activated again after a pause, the robot goes on from the period it
            # stopped at (its time does not count the pause).
            self._start_ns = self.get_clock().now().nanoseconds - self.side.k * self._period_ns
            self._publish_state()
            self.lateness = PeriodLateness(self.period, PHYSICS_TICK)
            self._timer = self.create_timer(self.period, self._tick)

    def deactivate(self):
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None

    def status_values(self):
        side = self.side
        values = [('period', str(side.k)),
                  ('command timeout [s]', f'{side.timeout_periods * self.period:g}'),
                  ('braking for a second publisher', str(side.braking and not side.diverged)),
                  ('loop diverged', side.diverged or 'no'),
                  ('stopped by', ', '.join(sorted(side.stopped_by)) or 'none')]
        if self.mode == 'realtime':
            values.append(('coasting (command stale)', str(side.coasting)))
            values.append(('largest physics lag [s]', f'{self._worst_lag_s:.3f}'))
            if self._proximity is not None:
                values.append((names.PROXIMITY_STOP_KEY, self._proximity.last or names.PROXIMITY_NEVER))
        return values

    def parameters_changed(self, values):
        if 'command_timeout_periods' in values:
            self.side.timeout_periods = timeout_periods(self.mode, values['command_timeout_periods'])

    def _on_clock(self, msg):
        if not self._started and self._is_active():
            self._started = True
            self._publish_state()

    def _on_command(self, msg):
        try:
            t, tau_right, tau_left = codecs.torques(msg)
        except codecs.CommandError as err:
            self.reject(self._command_topic, str(err))
            return
        self._take(t, (tau_right, tau_left))

    def _on_velocity(self, msg):
        try:
            t, v, w = codecs.velocity_command(msg)
        except codecs.CommandError as err:
            self.reject(self._command_topic, str(err))
            return
        self._take(t, (v, w))

    def _on_loop_command(self, msg):
        try:
            t, values = codecs.loop_command(msg, self._loop.COMMAND_FIELDS)
        except codecs.MessageError as err:
            self.reject(self._command_topic, str(err))
            return
        at = self._physics_time(t)
        if at is None:
            self.reject(self._command_topic, f'no trial start instant heard on '
                                             f'{names.TRIAL_START.name} yet: the loop brakes')
            return
        self._take(t, values, at)

    def trial_time_moved(self, shift_s):
        move_trial_time(self.side, self._proximity, shift_s)

    def _on_neighbours(self, msg):
        try:
            self._proximity.hear_states(
                codecs.states_from_msg(msg, len(self._proximity.a_m) + 1))
        except codecs.MessageError as err:
            self.reject(names.NEIGHBOUR_STATES.name, str(err))

    def _check_proximity(self):
        """Realtime: the proximity stop on the robot's state now, each change said."""
        now = self._trial_time(self.side.k)
        if now is not None:
            for said in hold_proximity(self._proximity, self.side, now, self._plant.state.x,
                                       self._plant.state.y, self._plant.v):
                self._say(*said)

    def _on_stop(self, topic, msg):
        """A stop (True) or its release (False) on ``topic``; each change said once."""
        said = self.side.stop(topic, msg.data)
        if said is not None:
            self._say(*said)

    def _say(self, level, text):
        self.say(level, f'robot {self._id}: {text}')

    def second_publisher(self, found):
        if not found.source.motor:
            return super().second_publisher(found)
        # From now on the robot brakes, whatever it is commanded.
        self.side.braking = True
        return f'robot {self._id} brakes ({self.side.stale_action}) from now to the end of the trial'

    def _take(self, t, value, at=None):
        """A command stamped ``t``, to the robot side (the loop at its physics time
        ``at``); lockstep, the period goes on under what the robot side gives.

        Every command is first a look at the command topic's publishers (a count,
        cheap): a second publisher there is seen before its first command is applied.
        """
        if not self.side.braking:
            self.sources.look(self._command_topic)
        refused, drive = self.side.command(self._now(), t, value, at)
        if refused:
            self.reject(self._command_topic, refused)
        if drive is not None and self._is_active():
            self._advance(drive)

    def _now(self):
        """The node's clock [s], what the robot side times commands by."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _tick(self):
        """Realtime: every period due by now, under the command the robot has."""
        if not self._is_active():
            return
        self.lateness.ran(time.monotonic())
        due = (self.get_clock().now().nanoseconds - self._start_ns) // self._period_ns
        self._note_lag((due - self.side.k - 1) * self.period)
        drive, said = self.side.drive(self._now())
        if said is not None:
            self._say(*said)
        while self.side.k < due and self._advance(drive):
            pass
        if self._proximity is not None:
            self._check_proximity()

    def _note_lag(self, lag):
        """Realtime: the physics is ``lag`` [s] behind the wall clock at a tick."""
        if lag > LAG_WARNING_S and self._lag_s <= LAG_WARNING_S:
            self.get_logger().warning(
                f'robot {self._id}: physics {lag:.3f} s behind the wall clock (this process is '
                'short of CPU): it integrates the periods due under the command it has')
        self._lag_s = lag
        self._worst_lag_s = max(self._worst_lag_s, lag)

    def _advance(self, drive):
        """One period of physics under ``drive``; False if the physics stopped."""
        t = self.side.k * self.period
        try:
            if drive.loop is None:
                tau_right, tau_left = drive.torques
                self._plant.step(tau_right, tau_left, self.period, self._substeps)
            else:
                internals = self._loop.internals()
                tau_right, tau_left = self._plant.step_with_loop(drive.loop, t, self.period,
                                                                 self._substeps)
        except (PhysicsError, RobotLoopError) as err:
            self.get_logger().error(f'robot {self._id}: physics stopped at '
                                    f't = {t:.3f} s: {err}')
            return False
        said = self.side.divergence_news()
        if said is not None:
            self._say(*said)
        if self._loop_internals is not None:
            self._publish_loop_internals(tau_right, tau_left, internals)
        self.side.advanced()
        self._publish_state(tau_right, tau_left)
        return True

    def _publish_loop_internals(self, tau_right, tau_left, internals):
        """The loop's internals of the period, on the trial's time (once it is known)."""
        t = self._trial_time(self.side.k)
        if t is not None:
            self._loop_internals.publish(
                codecs.loop_internals_msg(t, tau_right, tau_left, internals, self.stamp_of(t)))

    def _physics_time(self, t):
        """The physics time [s] (``k * period`` at period k) of trial time ``t`` [s]:
        ``t`` in lockstep; realtime, through the trial's start instant and this node's
        (None before the trial's is heard)."""
        if self.mode == 'lockstep':
            return t
        start = self.trial_start.ros_ns(t)
        return None if start is None else (start - self._start_ns) * 1e-9

    def _trial_time(self, k):
        """The trial time [s] period ``k`` starts at (None before the trial's start
        instant is heard)."""
        if self.mode == 'lockstep':
            return k * self.period
        return self.trial_start.trial_time(self._start_ns + k * self._period_ns)

    def _stamp(self):
        """The header stamp of the current period's state: its instant on this node's
        ROS clock (realtime: plus ``clock_offset_s``; lockstep: ``k * period`` of /clock)."""
        if self.mode == 'lockstep':
            return self.side.k * self.period
        return codecs.time_of_ns(self._start_ns + self.side.k * self._period_ns
                                      + self._clock_offset_ns)

    def _publish_state(self, tau_right=0.0, tau_left=0.0):
        plant = self._plant
        st = plant.state
        t = self._stamp()
        x, y, phi, v, w = self._noise.measure(st.x, st.y, st.phi, plant.v, plant.w)
        self._odom.publish(codecs.odometry(t, self._ns, x, y, phi, v, w))
        if self._frames is not None:
            self._frames.publish(t, x, y, phi, plant.wheel_angles)
        self._wheels.publish(codecs.wheel_states(t, plant.wheel_angles, st.omega_right,
                                                      st.omega_left, tau_right, tau_left))

    def _is_active(self):
        return self._odom.is_activated


def main(args=None):
    """Entry point of ``ros2 run robot_sim_node robot_sim``."""
    return run_node(RobotSimNode, args)


if __name__ == '__main__':
    sys.exit(main())
