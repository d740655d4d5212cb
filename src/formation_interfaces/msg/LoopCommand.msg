# The controller's set point for the torque loop beside the motors
# (<ns>/robot_loop/command, torque_loop at: robot): the kinematic command of phase 2,
# from which the loop computes the torques (38) and updates Theta_hat.

# stamp: the instant it holds for (the odometry it was computed from).
std_msgs/Header header
# The trial time it holds for [s].
float64 t_s
# alpha_v [m/s], alpha_w [rad/s] and their derivatives [m/s^2, rad/s^2].
float64 alpha_v_mps
float64 alpha_w_radps
float64 alpha_v_dot_mps2
float64 alpha_w_dot_radps2
# kappa: the position-error term of (38) [m/s].
float64 kappa_x
float64 kappa_y
# phi_e: the heading error [rad].
float64 phi_e_rad
