# saip_controller parameters for --ros-args --params-file (units: J, W, N/m, N*m/rad, N*m*s/rad).
# Every parameter, its unit and range: README "Node saip_controller".
saip_controller:
  ros__parameters:
    e_max: 3.0
    p_max: 3.0
    stiffness_translational: [800.0, 800.0, 800.0]
    stiffness_rotational: [30.0, 30.0, 30.0]
    joint_damping: [10.0, 10.0, 5.0, 5.0, 1.0, 1.0, 0.1]
    tank_energy_initial: [4.0, 4.0, 4.0, 4.0, 4.0, 4.0, 4.0]
    tank_energy_max: [10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]
    tank_mode: smooth
    gravity_compensation: robot
    # Real time (README "Real-time settings"): CPU 1, beside the simulator on CPU 0.
    cpu_affinity: 1
