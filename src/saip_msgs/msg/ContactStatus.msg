# What the simulated arm does to the human phantom, once a cycle (ground truth of the sim).

std_msgs/Header header

uint32 robot_contacts              # contacts between the arm and anything else
float64 phantom_power              # power the arm delivers into the phantom, cycle mean [W]
float64 phantom_energy             # its integral since the last reset [J]
geometry_msgs/Vector3 phantom_displacement  # phantom centre from its anchor [m]
