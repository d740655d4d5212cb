"""A plant that is not the project's dynamics node, for the tests of external plants:
the contract a real robot's ros2_control (or another simulator) meets, and nothing
else of the project.

    python tests/external_plant.py SCENARIO [--rate-hz 200]

One plain rclpy node (``/test_plant``) for every robot of SCENARIO: for each, it
takes ``<ns>/effort_controller/commands`` (std_msgs/Float64MultiArray,
``[right, left]`` wheel torques [N m], rclpy's default QoS, as a forward command
controller subscribes), and at each tick of ``--rate-hz`` integrates the robot's
wheel physics (:class:`robot_sim_node.physics.RobotPhysics`, the same equations as
the project's plant) over the time since the last tick under the torques it applied
then, takes the newest command for the next (as ros2_control's read, update, write
cycle does), and publishes
``<ns>/odom`` (frame ``map``, child ``<ns>/base_link``, pose of the axle midpoint,
twist in the body frame, stamped with its ROS clock) with rclpy's default QoS. It
starts at the scenario's initial pose and stands still until the first command.
It asks for realtime priority (SCHED_FIFO 50) and runs without it where refused.
"""

import argparse
import math
import os
import sys

import rclpy
from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from formation_lab.scenario import load_scenario
from robot_sim_node.physics import RobotPhysics

#: The longest step it integrates at once [s] (a tick that comes very late).
MAX_STEP_S = 0.05
#: Its SCHED_FIFO priority (ros2_control's controller manager asks for 50).
PRIORITY = 50


def yaw_quaternion(yaw):
    return 0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)


class RobotPlant:
    """One robot's plant: its newest effort command, its physics, its odometry."""

    def __init__(self, node, spec, namespace):
        self.physics = RobotPhysics(spec.physical, *spec.initial_pose)
        self.torques = (0.0, 0.0)
        self.newest = self.torques
        self.child = namespace.strip('/') + '/base_link'
        self.odom = node.create_publisher(Odometry, f'{namespace}/odom', 10)
        node.create_subscription(Float64MultiArray, f'{namespace}/effort_controller/commands',
                                 self._on_effort, 10)

    def _on_effort(self, msg):
        if len(msg.data) == 2 and all(map(math.isfinite, msg.data)):
            self.newest = (msg.data[0], msg.data[1])

    def step(self, dt, now):
        if dt > 0.0:
            self.physics.step(*self.torques, dt, max(1, math.ceil(dt / 0.001)))
        # A command that came during the tick drives the next one, not the past.
        self.torques = self.newest
        st = self.physics.state
        msg = Odometry()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 10**9)
        msg.header.frame_id = 'map'
        msg.child_frame_id = self.child
        msg.pose.pose.position.x = st.x
        msg.pose.pose.position.y = st.y
        q = msg.pose.pose.orientation
        q.x, q.y, q.z, q.w = yaw_quaternion(st.phi)
        msg.twist.twist.linear.x = self.physics.v
        msg.twist.twist.angular.z = self.physics.w
        self.odom.publish(msg)


class TestPlants(Node):
    """Every robot's plant, stepped by one timer (one node: the wait set of one node
    costs the least here)."""

    def __init__(self, scenario, rate_hz):
        super().__init__('test_plant', start_parameter_services=False)
        self._plants = [RobotPlant(self, spec, scenario.robot_names.namespace(spec.id))
                        for spec in scenario.robots]
        self._last = self.get_clock().now().nanoseconds
        self.create_timer(1.0 / rate_hz, self._tick)

    def _tick(self):
        now = self.get_clock().now().nanoseconds
        dt = min((now - self._last) * 1e-9, MAX_STEP_S)
        self._last = now
        for plant in self._plants:
            plant.step(dt, now)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('scenario')
    parser.add_argument('--rate-hz', type=float, default=200.0)
    args = parser.parse_args(argv)
    scenario = load_scenario(args.scenario)
    try:
        # It stands for hardware, whose physics never waits for a CPU: realtime
        # priority where the machine grants it (before rclpy's threads exist, so that
        # they inherit it).
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(PRIORITY))
    except (OSError, AttributeError) as err:
        print(f'external_plant: no realtime priority ({err}); running as it is', flush=True)
    rclpy.init()
    executor = SingleThreadedExecutor()
    executor.add_node(TestPlants(scenario, args.rate_hz))
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0


if __name__ == '__main__':
    sys.exit(main())
