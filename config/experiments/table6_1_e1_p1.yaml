# Table 6.1: a collision with the phantom; SAIP, E_max 1 J, P_max 1 W.
name: table6_1_e1_p1
description: Pose step at 0.5 s to a point behind the phantom's head; the tool hits it and presses.
duration: 3.0
sim: {scene_file: ../scene.yaml}
controller: {stiffness_translational: [300.0, 300.0, 300.0], e_max: 1.0, p_max: 1.0}
events:
  - {t: 0.5, label: behind the phantom, pose: {xyz: [0.62, 0.0, 0.45], quat_xyzw: [-0.0, 0.999784, 0.0, 0.020795]}}
render_at: [peak_contact]
