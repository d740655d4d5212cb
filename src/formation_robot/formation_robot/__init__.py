"""What runs beside a robot's motors: the robot-side runtime (command freshness and
holding, braking, the stop gate, the sanity bounds, the hosted RobotLoop)."""
