# Fig. 6.1: a setpoint step under E_max and P_max (SAIP: limits and tanks on).
name: fig6_01_limits
description: Pose step of ~0.2 m at 0.5 s; E_max 1 J and P_max 1 W are lower than the step asks.
duration: 3.0
sim: {scene_file: ../scene.yaml}
controller: {e_max: 1.0, p_max: 1.0}
events:
  - {t: 0.5, label: step, pose: {xyz: [0.45, -0.25, 0.40], quat_xyzw: [-0.0, 0.999784, 0.0, 0.020795]}}
