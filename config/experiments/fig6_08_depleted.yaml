# Fig. 6.8: a depleted energy tank (A1) keeps the arm from reaching the setpoint.
# The arm starts leaning out, nearly stretched (A2 1.2 rad, A3 0.15 rad), and the setpoint is its
# pose turned 1.2 rad about the base axis: with the arm stretched only A1 can make that rotation
# (E1 is not parallel to A1 once A2 tilts the upper arm; bending the elbow shortens the reach).
# From the upright start (A2 = 0) E1 would turn the forearm about the same vertical axis as A1
# and reach the setpoint without A1: no experiment for a depleted A1.
name: fig6_08_depleted
description: A1's tank starts at 0.15 J (eps 0.05 J); a rotation of the stretched arm about the base axis, which needs A1, drains it.
duration: 3.0
sim: {scene_file: ../scene.yaml, initial_joint_positions: [0.0, 1.2, 0.0, 0.15, 0.0, -0.2, 0.0]}
controller: {e_max: 3.0, p_max: 3.0, tank_mode: smooth, tank_energy_initial: [0.15, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]}
events:
  - {t: 0.5, label: turn about the base axis, joints: {positions: [1.2, 1.2, 0.0, 0.15, 0.0, -0.2, 0.0]}}
