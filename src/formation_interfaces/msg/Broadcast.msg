# What a robot's controller broadcasts after phase 1 of a control period
# (<ns>/radio/broadcast): its state, its reference point and the phase-1 terms its
# neighbours' phase 2 needs (design/control_law.md, section 7).

# stamp: the instant it holds for; frame_id: the world frame.
std_msgs/Header header
# The sender's state (its id, the trial time t_s of the instant).
RobotState state
# Its reference point q_od + l_i [m].
float64 x_ref_m
float64 y_ref_m
# Omega_i and its time derivative [m/s, m/s^2].
float64 omega_x
float64 omega_y
float64 omega_dot_x
float64 omega_dot_y
# alpha_phi [rad], alpha_v [m/s] and alpha_v_dot [m/s^2].
float64 alpha_phi_rad
float64 alpha_v_mps
float64 alpha_v_dot_mps2
# phi_e a_Omega (its two components), the coupling term of (33).
float64 phi_e_a_omega_x
float64 phi_e_a_omega_y
