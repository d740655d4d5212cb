# What the torque loop beside the motors publishes of itself once per control period
# (<ns>/robot_loop/internals).

std_msgs/Header header
# The trial time of its torque [s].
float64 t_s
# Its wheel torques at t_s [N m].
float64 tau_right_nm
float64 tau_left_nm
# Its estimate Theta_hat (equation 38).
float64[6] theta_hat
# How often the estimate was restarted since the trial began.
uint32 estimate_restarts
# The internals of a loop other than the paper's torque loop (loaded by name), by name.
string[] names
float64[] values
