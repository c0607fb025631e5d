# Fig. 6.3: periodic motion of A1 with the phantom in the path; SAIP (E_max 1.5 J, P_max 1 W, tanks on).
# E_max 1.5 J as in Fig. 6.2: the reference swing carries up to 1.10 J of kinetic energy (0.31 J without rotors).
name: fig6_03_periodic_collision_saip
description: A1 moves to -0.5 rad, the phantom is put where the tool passes, then A1 swings through it.
duration: 5.0
sim: {scene_file: ../scene.yaml}
controller: {e_max: 1.5, p_max: 1.0, feedforward_enabled: true}
events:
  - {t: 0.5, label: A1 to -0.5, joints: {positions: [-0.5, 0.0, 0.0, 1.9, 0.0, -1.2, 0.0]}}
  - {t: 1.5, label: phantom in the path, phantom: {xyz: [0.438, -0.044, 0.50]}}
references:
  - {kind: joint_sine, start: 2.0, stop: 5.0, frequency: 0.4, period: 0.01,
     center: [-0.5, 0.0, 0.0, 1.9, 0.0, -1.2, 0.0], amplitude: [-0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}
render_at: [peak_contact]
