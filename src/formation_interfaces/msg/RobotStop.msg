# One stop in force, as the collision monitor holds it.

# The robot stopped.
uint32 id
# Why, in words (a clearance below the threshold, a robot's odometry missing, ...).
string reason
# The other robot of the pair, 0 when the stop is not about a pair.
uint32 other_id
# The clearance that stopped it [m] (NaN when not about a pair).
float64 clearance_m
# When it was engaged (ROS time of the monitor).
builtin_interfaces/Time since
