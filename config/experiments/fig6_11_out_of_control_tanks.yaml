# Fig. 6.11: manipulator out of control: a faulty upper layer (negative damping on every joint), tanks_enabled: true.
# The joints have a small Coulomb friction, 1 % of each axis' torque limit (lwr_sim
# joint_friction; the LWR's harmonic drives have at least that): once the tanks stop feeding
# the faulty joints, friction is what brings the arm to rest, as on the real robot; with ideal
# joints it would coast with the energy it was given until a joint stop.
# The power limit is off in both variants, as the fault sits below it in the thesis: since
# #16 the step's last layer clamps the power sent to P_max, which would contain the fault by
# itself (at 3 W) and hide what the tanks do.
name: fig6_11_out_of_control_tanks
description: A step at 0.5 s; at 0.8 s the fault fixture adds +d_i qd_i on every joint.
duration: 3.0
sim: {scene_file: ../scene.yaml, joint_friction: [1.76, 1.76, 1.0, 1.0, 1.0, 0.38, 0.38]}
controller: {e_max: 3.0, p_max: 3.0, power_limit_enabled: false, tanks_enabled: true, tank_energy_initial: [0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3]}
events:
  - {t: 0.5, label: step, pose: {xyz: [0.45, -0.25, 0.40], quat_xyzw: [-0.0, 0.999784, 0.0, 0.020795]}}
  - {t: 0.8, label: fault, set: {fault_negative_damping: [25.0, 25.0, 12.0, 12.0, 3.0, 3.0, 0.3]}}
