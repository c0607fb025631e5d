# Table 6.1: a collision with the phantom; plain impedance control.
name: table6_1_impedance
description: Pose step at 0.5 s to a point behind the phantom's head; the tool hits it and presses.
duration: 3.0
sim: {scene_file: ../scene.yaml}
controller: {stiffness_translational: [300.0, 300.0, 300.0], energy_limit_enabled: false, power_limit_enabled: false, tanks_enabled: false}
events:
  - {t: 0.5, label: behind the phantom, pose: {xyz: [0.62, 0.0, 0.45], quat_xyzw: [-0.0, 0.999784, 0.0, 0.020795]}}
render_at: [peak_contact]
