"""``robot_side``: the node beside a real robot's motors.

One per robot, in the robot's namespace (``ros2 run formation_robot robot_side
--ros-args -r __ns:=/robot_1 --params-file params.yaml``), a lifecycle node like
every other of the project, realtime only. It hosts what the project's dynamics
node hosts for a simulated robot, for a plant that is not the project's (a real
robot's ros2_control, or another simulator serving the same interface):

- the loop beside the motors (``robot_loop.type``, default ``formation_torque``:
  the torque law (38) and the update of Theta_hat, section 7 of
  ``design/control_law.md``), stepped once per ``motor_period_s`` on the robot's
  newest odometry and the controller's newest set point, at once when the first
  odometry due in that period arrives (:class:`formation_common.period_grid.
  PeriodGrid`), and written at once. A timer of its own would step on a state up to
  a period old: at the paper's gains the velocity loop's delay margin in swap4's
  turns (|w| up to 6 rad/s) is about one 5 ms period (docs/real_robot.md), and a
  free-running 5 ms timer beside a 200 Hz plant diverged swap4 at t = 2 s. So
  ``motor_period_s`` is the plant's odometry period (default 0.005 s, 200 Hz),
  and the state a step uses is the odometry carried forward by its age plus half a
  motor period (``state_prediction``, :mod:`formation_robot.state_prediction`);
  a timer at that period is the watchdog of the odometry and brakes the robot to
  rest when the node is told to stop;
- the rules between the controller and the wheels
  (:class:`formation_robot.robot_side.RobotSide`): set points in order and within
  the loop's bounds, fresh for ``command_timeout_periods`` control periods, the stop
  gate (``safety_stop``, ``/e_stop``) and the brake for good once a second publisher
  is seen on its set-point topic or on its own motor topic;
- the robot's own proximity stop (``proximity_stop``, :mod:`formation_robot.proximity`):
  once a control period, on the robot's newest odometry and the neighbour states the
  range relay passes it (``radio/neighbour_states``), it brakes while a neighbour is
  inside ``a_ij`` (``pairs.a_m``) plus a margin grown by the speeds and the age of
  what it heard, whatever the law commands.

Inputs: ``odom`` (nav_msgs/Odometry in ``world_frame``, from the robot's driver,
taken best effort with a queue of one so that any publisher matches and only the
newest state is used), ``robot_loop/command`` (the controller's set points),
``safety_stop``, ``/e_stop``, ``/trial/start_time`` and ``radio/neighbour_states``.
It republishes the first
odometry due each control period on ``formation/odom`` (reliable, as a dynamics
node's ``odom``) for the nodes that run the formation (the controller, the range
relay, the runner): a driver's 200 Hz, taken by each of them, would cost the
formation about a core more here (docs/real_robot.md). Output, per ``output``
(:mod:`formation_robot.wheel_output`): wheel torques to a ros2_control
JointGroupEffortController on ``effort_topic`` (``effort_controller/commands``),
or wheel speeds to a JointGroupVelocityController on ``velocity_topic``
(``velocity_controller/commands``), std_msgs/Float64MultiArray in the order of
``joints``, published reliable, volatile, depth 1 (the newest command is the one
that counts, as in ros2_control's realtime buffer); and once per control period
``robot_loop/internals`` (the loop's torque and Theta_hat, on the trial's time).

Safe actions: no fresh set point, a stop, or a stranger on either topic: the
loop's brake (stopping torques from the robot's own state) or zero wheel speed. No
odometry for ``state_timeout_s``, or odometry that is not usable (another frame, a
non-finite value: refused and counted): zero torque (the robot coasts under its
damping) or zero wheel speed, said once. Deactivated, or told to stop (SIGINT),
the node brakes until the robot is at rest (at most ``settle_s``), then writes
that state-free action last, since a forward command controller holds the last
command it got.
"""

import math
import os
import sys
import time

from nav_msgs.msg import Odometry
from rclpy.event_handler import PublisherEventCallbacks
from std_msgs.msg import Bool, Float64MultiArray

from formation_common import codecs, names
from formation_common.executor import run_node
from formation_common.health import PeriodLateness
from formation_common.lifecycle import ProjectNode
from formation_common.parameters import Param, ParameterError, declare
from formation_common.period_grid import PeriodGrid
from formation_common.qos import (
    E_STOP_LISTEN_QOS, EXCHANGE_QOS, NEWEST_QOS, SENSOR_LATEST_QOS, input_qos)
from formation_common.sources import Source
from formation_loops.robot_loop import LoopState, RobotLoopError
from formation_robot.command_guard import REALTIME_TIMEOUT_PERIODS, TORQUE_SANITY_BOUND_NM
from formation_robot.loop_parameters import declare_robot_loop, proximity_parameters, \
    proximity_stop
from formation_robot.proximity import hold as hold_proximity, move_trial_time
from formation_robot.robot_side import RobotSide
from formation_robot.state_prediction import StatePredictor
from formation_robot.wheel_output import OUTPUTS, WheelOutput, at_rest

#: The loop the node hosts unless told otherwise.
DEFAULT_LOOP = 'formation_torque'


class RobotSideNode(ProjectNode):
    """Lifecycle node around :class:`formation_robot.robot_side.RobotSide`; see the
    module docstring."""

    def __init__(self, **kwargs):
        super().__init__(names.ROBOT_SIDE_NODE, **kwargs)
        self._timer = None
        self._settle_until = None

    def parameters(self):
        return [
            Param('robot_id', 0, 'robot id', low=0),
            Param('motor_period_s', 0.005, 'period of the loop beside the motors [s]',
                  low=0.0, positive=True),
            Param('output', 'effort', f'what the robot takes: one of {", ".join(OUTPUTS)} '
                                      '(a ros2_control JointGroupEffortController or '
                                      'JointGroupVelocityController)'),
            Param('effort_topic', names.EFFORT_COMMANDS.name, 'output effort: the command topic'),
            Param('velocity_topic', names.VELOCITY_COMMANDS.name,
                  'output velocity: the command topic'),
            Param('joints', list(codecs.WHEELS),
                  "the forward command controller's joints, in its order"),
            Param('wheel_joints', list(codecs.WHEELS),
                  'the names of the right and of the left wheel joint'),
            Param('wheel_radius_m', 0.15, 'wheel radius r [m]', low=0.0, positive=True),
            Param('half_axle_m', 0.75, 'half the wheel separation b [m]', low=0.0,
                  positive=True),
            Param('world_frame', codecs.WORLD_FRAME,
                  'frame_id odometry must carry; other odometry is refused'),
            Param('command_timeout_periods', REALTIME_TIMEOUT_PERIODS,
                  'a set point older than this many control periods makes the loop brake',
                  low=1, read_only=False),
            Param('state_timeout_s', 0.1, 'odometry older than this gives zero torque '
                                          '(output velocity: zero wheel speed) [s]',
                  low=0.0, positive=True, read_only=False),
            Param('settle_s', 2.0, 'deactivated or stopped: the longest it brakes the robot '
                                   'to rest before the last, state-free command [s]',
                  low=0.0),
            Param('robot_loop.type', DEFAULT_LOOP,
                  'the loop beside the motors, by its entry-point name'),
            Param('thread_priority', 50,
                  'SCHED_FIFO priority of every thread of the process at configure, as '
                  "ros2_control's controller manager asks for its loop (0: the normal "
                  'scheduler; refused by the system: a warning, and it runs as it is)',
                  low=0, high=99),
            Param('proximity_stop', True,
                  "the robot's own proximity stop on the neighbour states it hears "
                  '(formation_robot.proximity)'),
            Param('pairs.ids', [-1], 'ids of the robots this one may meet (the proximity stop)'),
            Param('pairs.a_m', [0.0], 'a_ij for each of pairs.ids [m]', low=0.0),
            *proximity_parameters(),
            Param('state_prediction', True,
                  'carry the odometry forward by its age plus half a motor period '
                  '(formation_robot.state_prediction); off for a noisy odometry'),
        ]

    def configure(self):
        p = declare(self, self.parameters())
        if self.mode != 'realtime':
            raise ParameterError("robot_side drives a plant in real time: mode must be "
                                 "'realtime' (a lockstep trial's robots are its dynamics nodes)")
        if len(p['wheel_joints']) != 2 or sorted(p['joints']) != sorted(p['wheel_joints']):
            raise ParameterError(f"joints {list(p['joints'])} must name each of wheel_joints "
                                 f"{list(p['wheel_joints'])} (right, left) once")
        self._id = p['robot_id']
        self._r, self._b = p['wheel_radius_m'], p['half_axle_m']
        self._world_frame = p['world_frame']
        self._joints, self._wheel_joints = list(p['joints']), list(p['wheel_joints'])
        self._motor_period = p['motor_period_s']
        self._state_timeout_s = p['state_timeout_s']
        self._settle_s = p['settle_s']
        loop = self._make_loop(p['robot_loop.type'])
        self._output = WheelOutput(p['output'], loop)
        self.side = RobotSide(self.mode, self.period, TORQUE_SANITY_BOUND_NM,
                              p['command_timeout_periods'], loop)
        self._state = None
        self._state_received = None
        self._state_stale = False
        self._internals_grid = PeriodGrid(self.period)
        if p['thread_priority']:
            self._ask_realtime(p['thread_priority'])
        self._grid = PeriodGrid(self._motor_period)
        self.lateness = PeriodLateness(self._motor_period, 'loop step')
        self._predictor = StatePredictor(self._r, self._b) if p['state_prediction'] else None
        self.follow_trial_start()
        self._proximity = proximity_stop(p) if p['proximity_stop'] else None
        if self._proximity is not None:
            self.subscribe_bounded(names.NEIGHBOUR_STATES, len(self._proximity.a_m) + 1,
                                   self._on_neighbours, input_qos(self.mode, 'newest'))
        self._motor_topic = p['effort_topic'] if p['output'] == 'effort' else p['velocity_topic']
        # Not a lifecycle publisher: deactivated, the node still brakes the robot to rest.
        self._motor = self.create_publisher(
            Float64MultiArray, self._motor_topic, NEWEST_QOS,
            event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))
        self._internals = self.publisher(codecs.message_type(names.LOOP_INTERNALS),
                                         names.LOOP_INTERNALS.name, EXCHANGE_QOS)
        # The formation's nodes take the robot's state at the control rate, as from a
        # dynamics node: at the driver's rate they would take 4 times the CPU for it.
        self._formation_odom = self.publisher(Odometry, names.FORMATION_ODOM.name, EXCHANGE_QOS)
        self._formation_grid = PeriodGrid(self.period)
        own = f'{self.get_namespace().rstrip("/")}/{names.ROBOT_SIDE_NODE}'
        self.sources.add(self._motor_topic, Source(own, motor=True))
        self._command_topic = names.LOOP_COMMAND.name
        self.subscribe(codecs.message_type(names.LOOP_COMMAND), self._command_topic,
                       self._on_command, input_qos(self.mode, 'newest'))
        self.sources.add(self._command_topic, Source(
            f'{self.get_namespace().rstrip("/")}/{names.CONTROLLER_NODE}', motor=True))
        self.subscribe(Odometry, names.ODOM.name, self._on_odom, SENSOR_LATEST_QOS,
                       sole=True, inactive=True)
        for topic, qos in ((names.SAFETY_STOP.name, input_qos(self.mode, 'stop')),
                           (names.E_STOP.name, E_STOP_LISTEN_QOS)):
            # A stop is heeded in every state: it must hold when the node is activated.
            self.subscribe(Bool, topic, lambda msg, name=self.resolve_topic_name(topic):
                           self._on_stop(name, msg), qos, inactive=True)
        self.get_logger().info(
            f'robot {self._id}: {p["robot_loop.type"]!r} every {self._motor_period * 1e3:g} ms '
            f'to {self.resolve_topic_name(self._motor_topic)} ({p["output"]}, joints '
            f'{self._joints})')

    def _ask_realtime(self, priority):
        """SCHED_FIFO ``priority`` for every thread of the process (the middleware's
        too, which exist by now): on a busy machine the loop's state and commands must
        not wait for a CPU (docs/real_robot.md)."""
        try:
            for task in os.listdir('/proc/self/task'):
                os.sched_setscheduler(int(task), os.SCHED_FIFO, os.sched_param(priority))
        except (OSError, AttributeError) as err:
            self.get_logger().warning(f'robot {self._id}: no realtime priority ({err}): the '
                                      'loop runs under the normal scheduler')
            return
        self.get_logger().info(f'robot {self._id}: SCHED_FIFO priority {priority}')

    def _make_loop(self, name):
        """The loop ``name`` with its parameters declared (``robot_loop.<name>``)."""
        return declare_robot_loop(
            self, name, self._r, self._b, self._motor_period,
            check=lambda cls: None if hasattr(cls, 'velocities') else (
                f'robot loop {name!r} gives no velocity set point (velocities), which '
                'output velocity needs'))

    def activate(self):
        self._settle_until = None
        if self._timer is None:
            self._timer = self.create_timer(self._motor_period, self._tick)

    def deactivate(self):
        self._start_settling()

    def before_stop(self, executor):
        """Told to stop: brake the robot to rest (spinning ``executor``), then write the
        state-free action last."""
        if self._owned is None or self._timer is None:
            return
        self._start_settling()
        deadline = time.monotonic() + self._settle_s + 1.0
        while self._timer is not None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=self._motor_period)

    def cleanup(self):
        if self._timer is not None:
            self._write(self._output.idle())
            self._timer = None

    def status_values(self):
        side = self.side
        age = (None if self._state_received is None
               else time.monotonic() - self._state_received)
        return [('output', f'{self._output.output} on {self._motor_topic}'),
                ('motor period [s]', f'{self._motor_period:g}'),
                ('command timeout [s]', f'{side.timeout_periods * self.period:g}'),
                ('odometry age [s]', 'none yet' if age is None else f'{age:.3f}'),
                ('braking for a second publisher', str(side.braking and not side.diverged)),
                ('loop diverged', side.diverged or 'no'),
                ('stopped by', ', '.join(sorted(side.stopped_by)) or 'none'),
                ('set point stale', str(side.coasting)),
                *([(names.PROXIMITY_STOP_KEY, self._proximity.last or names.PROXIMITY_NEVER)]
                  if self._proximity is not None else []),
                ('settling', str(self._settle_until is not None))]

    def parameters_changed(self, values):
        if 'command_timeout_periods' in values:
            self.side.timeout_periods = values['command_timeout_periods']
        if 'state_timeout_s' in values:
            self._state_timeout_s = values['state_timeout_s']

    # Inputs.

    def _on_odom(self, msg):
        if msg.header.frame_id != self._world_frame:
            self.reject(names.ODOM.name, f'odometry in frame {msg.header.frame_id!r}, not in '
                                         f'the world frame {self._world_frame!r}')
            return
        values = codecs.loop_state(msg, self._r, self._b)
        if not all(map(math.isfinite, values)):
            self.reject(names.ODOM.name, f'non-finite state {values}')
            return
        self._state = LoopState(*values)
        self._state_received = time.monotonic()
        stamp = codecs.seconds(msg.header.stamp)
        if self._predictor is not None:
            self._predictor.take(stamp, self._state)
        # The loop steps at once on the first state due each motor period: a timer of
        # its own would use a state up to a period old (see the module docstring).
        if (self.active and self._settle_until is None
                and self._grid.due(stamp)):
            self._step()
        if self._formation_grid.due(stamp):
            if self._formation_odom.is_activated:
                self._formation_odom.publish(msg)
            if self._proximity is not None and self.trial_start.known:
                self._check_proximity()

    def _on_neighbours(self, msg):
        try:
            self._proximity.hear_states(
                codecs.states_from_msg(msg, len(self._proximity.a_m) + 1))
        except codecs.MessageError as err:
            self.reject(names.NEIGHBOUR_STATES.name, str(err))

    def _check_proximity(self):
        """Once a control period: the proximity stop on the robot's newest state."""
        now = self.trial_start.trial_time(self.get_clock().now().nanoseconds)
        st = self._state
        for said in hold_proximity(self._proximity, self.side, now, st.x, st.y, st.v):
            self._say(*said)

    def _on_command(self, msg):
        try:
            t, values = codecs.loop_command(msg, self.side.loop.COMMAND_FIELDS)
        except codecs.MessageError as err:
            self.reject(self._command_topic, str(err))
            return
        if not self.trial_start.known:
            self.reject(self._command_topic, f'no trial start instant heard on '
                                             f'{names.TRIAL_START.name} yet: the loop brakes')
            return
        if not self.side.braking:
            self.sources.look(self._command_topic)
        # Realtime, the loop keeps the ROS clock's time, which a pause does not move
        # back as it moves the trial's (lockstep: the two are one).
        at = self.trial_start.ros_ns(t) * 1e-9 if self.mode == 'realtime' else None
        refused, _ = self.side.command(self._now(), t, values, at)
        if refused:
            self.reject(self._command_topic, refused)

    def trial_time_moved(self, shift_s):
        move_trial_time(self.side, self._proximity, shift_s)

    def _on_stop(self, topic, msg):
        said = self.side.stop(topic, msg.data)
        if said is not None:
            self._say(*said)

    def second_publisher(self, found):
        if not found.source.motor:
            return super().second_publisher(found)
        self.side.braking = True
        return f'robot {self._id} brakes from now to the end of the trial'

    # The motor period.

    def _tick(self):
        """Every motor period: the settling brake, or the stale-state action."""
        state = self._fresh_state()
        if self._settle_until is not None:
            self._settle(state)
        elif state is None:
            self._write(self._output.idle())

    def _step(self):
        """One loop step on the newest state, written at once."""
        self.lateness.ran(time.monotonic())
        now_ns = self.get_clock().now().nanoseconds
        drive, said = self.side.drive(now_ns * 1e-9)
        if said is not None:
            self._say(*said)
        t = self.trial_start.trial_time(now_ns) if self.trial_start.known else 0.0
        loop_t = now_ns * 1e-9 if self.mode == 'realtime' else t
        internals = self.side.loop.internals()
        state = self._state if self._predictor is None else self._predictor.at(
            now_ns * 1e-9, self._motor_period)
        try:
            right, left = self._output.values(drive, loop_t, state)
        except RobotLoopError as err:
            self.get_logger().error(f'robot {self._id}: the loop failed at t = {t:.3f} s: '
                                    f'{err}; it brakes', throttle_duration_sec=1.0)
            right, left = self._output.values(self.side.stop_drive(), loop_t, state)
        said = self.side.divergence_news()
        if said is not None:
            self._say(*said)
        self._write((right, left))
        self._publish_internals(t, right, left, internals)

    def _fresh_state(self):
        """The newest odometry, or None (said once) when it is older than
        ``state_timeout_s`` or none came yet."""
        fresh = (self._state_received is not None and
                 time.monotonic() - self._state_received <= self._state_timeout_s)
        if fresh == self._state_stale:
            self._state_stale = not fresh
            if fresh:
                self.get_logger().info(f'robot {self._id}: odometry fresh again')
            else:
                self.get_logger().warning(
                    f'robot {self._id}: no odometry for {self._state_timeout_s:g} s: '
                    f'{self._output.idle_action}')
        return self._state if fresh else None

    def _publish_internals(self, t, right, left, internals):
        """The loop's internals once per control period (on the trial's time; the
        output velocity's are its wheel speeds)."""
        if (not self.trial_start.known or not self._internals.is_activated
                or not self._internals_grid.due(t)):
            return
        self._internals.publish(codecs.loop_internals_msg(t, right, left, internals,
                                                          self.stamp_of(t)))

    def _start_settling(self):
        if self._timer is not None and self._settle_until is None:
            self._settle_until = time.monotonic() + self._settle_s

    def _settle(self, state):
        """Brake to rest, then write the state-free action once and stop ticking."""
        if state is not None and not at_rest(state) and time.monotonic() < self._settle_until:
            self._write(self._output.values(self.side.stop_drive(), 0.0, state))
            return
        self._write(self._output.idle())
        self.destroy_timer(self._timer)
        self._timer = None
        self._say('info', f'stopped: {self._output.idle_action}')

    def _write(self, values):
        self._motor.publish(codecs.joint_group_msg(self._joints, self._wheel_joints, *values))

    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _say(self, level, text):
        self.say(level, f'robot {self._id}: {text}')

def main(args=None):
    """Entry point of ``ros2 run formation_robot robot_side``."""
    return run_node(RobotSideNode, args)


if __name__ == '__main__':
    sys.exit(main())
