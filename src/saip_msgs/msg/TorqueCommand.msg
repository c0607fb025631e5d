# Joint torque command from the controller to the robot (the FRI "additional torque" tau_FRI).
#
# header.stamp echoes the stamp of the sensor_msgs/JointState this command answers, so the
# robot side can measure the round-trip latency and match the command to its cycle.
# Gravity is NOT included when the robot compensates it (gravity_by_robot on the simulator,
# as the KUKA KRC does under FRI).

std_msgs/Header header

# Joint names, in the order of the effort array (matched by name, not position).
string[] name

# Commanded joint torques [N*m].
float64[] effort
