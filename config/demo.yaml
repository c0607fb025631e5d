# The main job (`make demo`): reach, collide with the human phantom, lower E_max live, return.
# Times are simulated seconds since lwr_sim started; poses in lwr_base_link [m]; a pose
# without quat_xyzw keeps the tool's orientation. Parameters are the nodes' own (README).
name: demo
description: >
  The arm reaches a pose beside the phantom, then is sent to a pose behind the phantom's head
  so that it collides with it; E_max is lowered live while it presses; then it returns.
duration: 11.0
sim:
  scene_file: scene.yaml
controller:
  e_max: 3.0          # [J]
  p_max: 3.0          # [W]
events:
  - {t: 0.5, label: reach, pose: {xyz: [0.40, -0.30, 0.45]}}
  - {t: 3.0, label: behind the phantom, pose: {xyz: [0.80, 0.0, 0.45]}}
  - {t: 6.0, label: e_max 1 J, set: {e_max: 1.0}}
  - {t: 8.5, label: return, pose: {xyz: [0.35, -0.30, 0.50]}}
render_at: [peak_contact]
