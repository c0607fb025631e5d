# Fig. 6.3: periodic motion of A1 with the phantom in the path; plain impedance control (limits and tanks off).
name: fig6_03_periodic_collision_impedance
description: A1 moves to -0.5 rad, the phantom is put where the tool passes, then A1 swings through it.
duration: 5.0
sim: {scene_file: ../scene.yaml}
controller: {e_max: 1.0, p_max: 1.0, energy_limit_enabled: false, power_limit_enabled: false, tanks_enabled: false, feedforward_enabled: true}
events:
  - {t: 0.5, label: A1 to -0.5, joints: {positions: [-0.5, 0.0, 0.0, 1.9, 0.0, -1.2, 0.0]}}
  - {t: 1.5, label: phantom in the path, phantom: {xyz: [0.438, -0.044, 0.50]}}
references:
  - {kind: joint_sine, start: 2.0, stop: 5.0, frequency: 0.4, period: 0.01,
     center: [-0.5, 0.0, 0.0, 1.9, 0.0, -1.2, 0.0], amplitude: [-0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}
render_at: [peak_contact]
