# Table 6.1: a collision with the phantom; SAIP, E_max 0.3 J, P_max 0.5 W.
# 6 s, not 3 s like the others: this slowest approach first touches the phantom at 3.57 s
# (offline), so 3 s ended just before the contact (issue #13's knife edge); 6 s leaves it
# 2.4 s of pressing.
name: table6_1_e03_p05
description: Pose step at 0.5 s to a point behind the phantom's head; the tool hits it and presses.
duration: 6.0
sim: {scene_file: ../scene.yaml}
controller: {stiffness_translational: [300.0, 300.0, 300.0], e_max: 0.3, p_max: 0.5}
events:
  - {t: 0.5, label: behind the phantom, pose: {xyz: [0.62, 0.0, 0.45], quat_xyzw: [-0.0, 0.999784, 0.0, 0.020795]}}
render_at: [peak_contact]
