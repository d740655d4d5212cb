# One robot's state as the radio carries it: the pose of its axle midpoint P0 in the
# world frame and its body-frame speeds, at one instant.

# The sender: its robot id.
uint32 id
# The trial time the state holds for [s].
float64 t_s
float64 x_m
float64 y_m
float64 heading_rad
# v [m/s] and w [rad/s] in the body frame.
float64 speed_mps
float64 yaw_rate_radps
