# Fig. 6.13: joint E1 (J3) virtually shut down by its tank.
# H_3 starts at 0.6 J: the step before the fault takes about 0.45 J from J3's tank (the
# drives' rotor inertia included), so the fault finds it with about 0.17 J and drains it.
# The joints have a small Coulomb friction, 1 % of each axis' torque limit (lwr_sim
# joint_friction; the LWR's harmonic drives have at least that): once the tanks stop feeding
# the faulty joints, friction is what brings the arm to rest, as on the real robot; with ideal
# joints it would coast with the energy it was given until a joint stop.
name: fig6_13_j3_shut_down
description: A step at 0.5 s; at 0.8 s the fault fixture adds +12 qd_3 on J3 (E1) only.
duration: 3.0
sim: {scene_file: ../scene.yaml, joint_friction: [1.76, 1.76, 1.0, 1.0, 1.0, 0.38, 0.38]}
controller: {e_max: 3.0, p_max: 3.0, tanks_enabled: true, tank_energy_initial: [2.0, 2.0, 0.6, 2.0, 2.0, 2.0, 2.0]}
events:
  - {t: 0.5, label: step, pose: {xyz: [0.45, -0.25, 0.40], quat_xyzw: [-0.0, 0.999784, 0.0, 0.020795]}}
  - {t: 0.8, label: J3 fault, set: {fault_negative_damping: [0.0, 0.0, 12.0, 0.0, 0.0, 0.0, 0.0]}}
