# The common reference q_od and its derivatives at one instant (the reference
# generator's /reference; design/control_law.md, section 2). Planar: every z is 0.

# stamp: the instant it holds for (ROS time: the trial's start instant plus t_s);
# frame_id: the world frame (map).
std_msgs/Header header
# The trial time it holds for [s].
float64 t_s

# q_od [m], its velocity [m/s], acceleration [m/s^2] and jerk [m/s^3].
geometry_msgs/Point position
geometry_msgs/Vector3 velocity
geometry_msgs/Vector3 acceleration
geometry_msgs/Vector3 jerk

# phi_od = atan2(vy, vx) in (-pi, pi] [rad], and its first two derivatives
# [rad/s, rad/s^2].
float64 heading_rad
float64 heading_rate_radps
float64 heading_acceleration_radps2

# u_od = |q_od_dot| > 0 [m/s], and its first two derivatives [m/s^2, m/s^3].
float64 speed_mps
float64 speed_rate_mps2
float64 speed_acceleration_mps3
