# The collision monitor's state: every stop in force (published on change and once a
# second while active).

std_msgs/Header header
RobotStop[] stops
# Whether /e_stop holds every robot stopped, since when, and that in words (with the
# monitor's trial time).
bool e_stop
builtin_interfaces/Time e_stop_since
string e_stop_reason
