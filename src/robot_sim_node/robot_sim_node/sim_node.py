"""``robot_sim``: one robot's true wheel-level physics, stepped by a thin node.

Lockstep: the state of period 0 goes out on the first ``/clock`` tick; every wheel
command stamped for the current period advances the physics by one period and
publishes the next state. Realtime: a timer advances the physics by one period
under the last command and publishes; a command older than
``command_timeout_periods`` periods (default 10: 200 ms at 50 Hz, wide of the
100+ ms scheduling hiccups seen on 2 cores) is dropped for zero torque (the robot coasts
down under its damping), with one log line when that starts and one when fresh
commands return. A command that names the wheels wrongly or carries a non-finite
torque is refused with a log line and never reaches the physics (lockstep waits
for a good one).

With ``input: velocity`` the node is a velocity-controlled robot instead: it takes
``geometry_msgs/TwistStamped`` set points (``linear.x``, ``angular.z``) on
``cmd_vel_topic``, refused and timed out exactly as the torques are, and its own
loop (``velocity_loop``, loaded by name through
:func:`formation_common.robot_loop.load_robot_loop`; default
:class:`robot_sim_node.wheel_speed_loop.WheelSpeedPI`, parameters
``robot_loop.<name>``) turns the latest set point into wheel torques every
integration substep. A stale set point makes that loop brake v and w to zero.

Off by default, for measuring live robustness: seeded noise on the published
odometry (``odometry_noise.*``, see :mod:`robot_sim_node.odometry_noise` for what
is noisy), and ``clock_offset_s``, added to the stamp of everything the node
publishes (``odom`` and ``joint_states``): the robot's clock runs that far ahead of
the trial's. Realtime only; lockstep time is one clock by construction.
"""

import sys

from geometry_msgs.msg import TwistStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from nav_msgs.msg import Odometry

from formation_common import names
from formation_common.executor import run_node
from formation_common.lifecycle import ProjectNode
from formation_common.parameters import Param, declare
from formation_common.qos import EXCHANGE_QOS
from formation_common.robot_loop import load_robot_loop
from robot_sim_node import conversions, wheel_speed_loop
from robot_sim_node.odometry_noise import OdometryNoise
from robot_sim_node.physics import PhysicalParams, PhysicsError, RobotPhysics, substeps_for

#: What the simulated robot takes (its ``input`` parameter).
INPUTS = ('wheel_torque', 'velocity')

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
        self._plant = None
        self._k = 0
        self._command = None
        self._started = False
        self._timer = None

    def configure(self):
        p = declare(self, [
            Param('robot_id', 0, 'robot id', low=0),
            Param('initial_pose', [0.0, 0.0, 0.0], 'initial [x, y, yaw] in map [m, m, rad]',
                  length=3),
            Param('torque_limit_nm', 0.0, 'per-wheel torque limit [N m]; 0 = none', low=0.0),
            Param('integration_step_s', 0.001, 'largest RK4 substep [s]', low=0.0, positive=True),
            Param('command_timeout_periods', 10,
                  'realtime: a command older than this many periods gives zero torque', low=1,
                  read_only=False),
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
        ])
        if p['input'] not in INPUTS:
            raise ValueError(f"input must be one of {INPUTS}, got {p['input']!r}")
        if self.mode == 'lockstep' and p['clock_offset_s'] != 0.0:
            raise ValueError('clock_offset_s must be 0 in lockstep, where every node runs on '
                             '/clock')
        try:
            params = PhysicalParams(**{name: p[f'physical.{name}'] for name, _, _ in PHYSICAL})
            x, y, yaw = p['initial_pose']
            self._plant = RobotPhysics(params, x, y, yaw,
                                       torque_limit=p['torque_limit_nm'] or None)
        except PhysicsError as err:
            raise ValueError(str(err)) from None
        self._substeps = substeps_for(self.period, p['integration_step_s'])
        self._loop = None
        self._command_topic = names.CMD_WHEEL_TORQUE.name
        if p['input'] == 'velocity':
            self._loop = self._velocity_loop(p['velocity_loop'], params)
            self._command_topic = p['cmd_vel_topic']
        self._noise = OdometryNoise(*(p[f'odometry_noise.{name}'] for name in (
            'position_std_m', 'heading_std_rad', 'speed_std_mps', 'yaw_rate_std_radps',
            'seed')), p['robot_id'])
        self._clock_offset = p['clock_offset_s']
        self._ns = self.get_namespace()
        self._odom = self.publisher(Odometry, names.ODOM.name, EXCHANGE_QOS)
        self._wheels = self.publisher(JointState, names.JOINT_STATES.name, EXCHANGE_QOS)
        if self._loop is None:
            self.subscribe(JointState, self._command_topic, self._on_command, EXCHANGE_QOS)
        else:
            self.subscribe(TwistStamped, self._command_topic, self._on_velocity, EXCHANGE_QOS)
        if self.mode == 'lockstep':
            self.subscribe(Clock, names.CLOCK.name, self._on_clock, EXCHANGE_QOS)
        self._id = p['robot_id']
        self._timeout_ns = p['command_timeout_periods'] * self.period * 1e9
        self._received_ns = None
        self._command_t = None
        self._coasting = False

    def _velocity_loop(self, name, params):
        """The robot loop ``name``, its parameters declared as ``robot_loop.<name>``."""
        loop_class = load_robot_loop(name)
        config = declare(self, [Param(f'robot_loop.{key}', default, text)
                                for key, (default, text) in loop_class.PARAMETERS.items()])
        return loop_class({key.removeprefix('robot_loop.'): value for key, value in config.items()},
                          params.r, params.b, self.period / self._substeps)

    def activate(self):
        if self.mode == 'realtime':
            self._publish_state()
            self._timer = self.create_timer(self.period, self._step)

    def deactivate(self):
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None

    def parameters_changed(self, values):
        if 'command_timeout_periods' in values:
            self._timeout_ns = values['command_timeout_periods'] * self.period * 1e9

    def _on_clock(self, msg):
        if not self._started and self._is_active():
            self._started = True
            self._publish_state()

    def _on_command(self, msg):
        try:
            t, tau_right, tau_left = conversions.torques(msg)
        except conversions.CommandError as err:
            self.reject(self._command_topic, str(err))
            return
        self._take(t, (tau_right, tau_left))

    def _on_velocity(self, msg):
        try:
            t, v, w = conversions.velocity_command(msg)
        except conversions.CommandError as err:
            self.reject(self._command_topic, str(err))
            return
        self._take(t, (v, w))

    def _take(self, t, command):
        """Keep a checked command (torques, or the loop's set point) of stamp ``t``."""
        if self.mode == 'lockstep':
            if self.period_index(t) != self._k:
                self.reject(self._command_topic, f'command for t = {t:.3f} s, but the period '
                                                 f'now is t = {self._k * self.period:.3f} s')
                return
            self._command = command
            self._step()
        else:
            if self._command_t is not None and t < self._command_t:
                self.reject(self._command_topic, f'stamp t = {t:.3f} s is older than the last, '
                                                 f'{self._command_t:.3f} s')
                return
            self._command = command
            self._command_t = t
            self._received_ns = self.get_clock().now().nanoseconds

    def _step(self):
        if not self._is_active() or (self.mode == 'lockstep' and self._command is None):
            return
        if self.mode == 'lockstep':
            command, fresh = self._command, True
            self._command = None
        else:
            command, fresh = self._command, self._command_fresh()
        try:
            tau_right, tau_left = self._actuate(command, fresh)
        except PhysicsError as err:
            self.get_logger().error(f'robot {self._id}: physics stopped at '
                                    f't = {self._k * self.period:.3f} s: {err}')
            return
        self._k += 1
        self._publish_state(tau_right, tau_left)

    def _actuate(self, command, fresh):
        """Step the physics over the current period; returns the torques applied (of
        its first substep, under a loop)."""
        if self._loop is None:
            tau_right, tau_left = command if fresh else (0.0, 0.0)
            self._plant.step(tau_right, tau_left, self.period, self._substeps)
            return tau_right, tau_left
        t = self._k * self.period
        if fresh:
            self._loop.set_command(t, command)
        return self._plant.step_with_loop(self._loop.torques if fresh else self._loop.brake, t,
                                          self.period, self._substeps)

    def _command_fresh(self):
        """Realtime: whether the last command is recent enough to act on."""
        fresh = (self._received_ns is not None and
                 self.get_clock().now().nanoseconds - self._received_ns <= self._timeout_ns)
        if fresh == self._coasting and self._received_ns is not None:
            if fresh:
                self.get_logger().info(f'robot {self._id}: commands fresh again')
            else:
                action = ('zero torque, coasting' if self._loop is None else
                          'the velocity loop brakes v and w to zero')
                self.get_logger().warning(
                    f'robot {self._id}: no command for {self._timeout_ns * 1e-9:.3f} s: {action}')
            self._coasting = not fresh
        return fresh

    def _publish_state(self, tau_right=0.0, tau_left=0.0):
        plant = self._plant
        st = plant.state
        t = self._k * self.period + self._clock_offset
        x, y, phi, v, w = self._noise.measure(st.x, st.y, st.phi, plant.v, plant.w)
        self._odom.publish(conversions.odometry(t, self._ns, x, y, phi, v, w))
        self._wheels.publish(conversions.wheel_states(t, st.omega_right, st.omega_left,
                                                      tau_right, tau_left))

    def _is_active(self):
        return self._odom.is_activated


def main(args=None):
    """Entry point of ``ros2 run robot_sim_node robot_sim``."""
    return run_node(RobotSimNode, args)


if __name__ == '__main__':
    sys.exit(main())
