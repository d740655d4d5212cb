# What the range relay lets one robot hear in the first round of a control period
# (<ns>/radio/neighbour_states): the states of the robots within its communication
# radius, ascending id, each as its odometry had it.

# stamp: when the relay sent it; frame_id: the world frame.
std_msgs/Header header
RobotState[] states
