"""The loops beside a robot's motors and the math both sides of a robot share: the torque
law (38) and its stopping torques, the RobotLoop interface with its loader by name,
and the formation torque loop. Plain Python, no ROS."""
