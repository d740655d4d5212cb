# Everything worth analysing of one robot's law at one control instant
# (<ns>/internals). With the torque loop at the robot the torques and Theta_hat are 0
# here: the loop owns them (LoopInternals).

std_msgs/Header header
# The trial time of the instant [s].
float64 t_s
# phi_e [rad], alpha_phi [rad], alpha_v [m/s], alpha_v_dot [m/s^2], alpha_w [rad/s],
# alpha_w_dot [rad/s^2].
float64 phi_e_rad
float64 alpha_phi_rad
float64 alpha_v_mps
float64 alpha_v_dot_mps2
float64 alpha_w_radps
float64 alpha_w_dot_radps2
# Omega_i and its derivative, kappa_i.
float64 omega_x
float64 omega_y
float64 omega_dot_x
float64 omega_dot_y
float64 kappa_x
float64 kappa_y
# The velocity errors v_e [m/s], w_e [rad/s].
float64 v_error_mps
float64 w_error_radps
# The goal term, the sum of the pair potentials beta_ij, and this robot's share of
# the Lyapunov function (gamma_i + beta_i / 2 + phi_e^2 / 2).
float64 goal
float64 beta_sum
float64 lyapunov_share
# The wheel torques [N m] and the estimate Theta_hat the torques used.
float64 tau_right_nm
float64 tau_left_nm
float64[6] theta_hat
# How many neighbours the law used, how many of them were remembered (not heard
# this instant), and how much older than t_s the oldest information used was [s].
uint32 neighbours_heard
uint32 neighbours_remembered
float64 neighbour_age_s
