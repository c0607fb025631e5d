# Fig. 6.9: u_1 = 0 (hard cut) when H_1 <= eps; A1's tank starts nearly empty.
name: fig6_09_hard
description: A1's tank starts at 0.15 J (eps 0.05 J); a step that needs A1 drains it.
duration: 3.0
sim: {scene_file: ../scene.yaml}
controller: {e_max: 3.0, p_max: 3.0, tank_mode: hard, tank_energy_initial: [0.15, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]}
events:
  - {t: 0.5, label: step, pose: {xyz: [0.30, -0.30, 0.45], quat_xyzw: [-0.0, 0.999784, 0.0, 0.020795]}}
