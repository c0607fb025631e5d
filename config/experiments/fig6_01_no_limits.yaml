# Fig. 6.1, comparison: the same step with the energy and power limiters off.
name: fig6_01_no_limits
description: Pose step of ~0.2 m at 0.5 s; E_max 1 J and P_max 1 W are lower than the step asks.
duration: 3.0
sim: {scene_file: ../scene.yaml}
controller: {e_max: 1.0, p_max: 1.0, energy_limit_enabled: false, power_limit_enabled: false}
events:
  - {t: 0.5, label: step, pose: {xyz: [0.45, -0.25, 0.40], quat_xyzw: [-0.0, 0.999784, 0.0, 0.020795]}}
