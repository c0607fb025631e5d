# Default scene of the simulated KUKA LWR 4+ (lwr_sim.scene.load_scene).
#
# Units: lengths m, angles rad, mass kg, stiffness N/m, damping N*s/m, time s; ratios and
# friction coefficients are dimensionless.
# Poses are in the robot base frame lwr_base_link (= the MuJoCo world frame, z up, the arm
# reaches forward along +x): xyz = position [m]; rpy = fixed-axis roll, pitch, yaw [rad].
# Box sizes are full extents (x, y, z) [m]; a sphere's size is [radius] [m].

table:                      # the arm stands on it; its top is the plane z = 0
  enabled: true
  pose: {xyz: [0.25, 0.0, -0.02], rpy: [0.0, 0.0, 0.0]}
  size: [1.2, 0.9, 0.04]

obstacles: []               # static boxes/spheres, e.g.
#  - {name: post, shape: box, pose: {xyz: [-0.4, 0.4, 0.3]}, size: [0.1, 0.1, 0.6]}

phantom:                    # a head on a neck: rigid sphere on a 3-axis spring to its anchor
  enabled: true
  shape: sphere             # sphere (head) | box (torso)
  size: [0.1]               # radius [m]: adult head breadth about 0.15-0.2 m
  pose: {xyz: [0.6, 0.0, 0.45], rpy: [0.0, 0.0, 0.0]}   # anchor = rest position of the centre;
                            # front surface at x = 0.5 m, reached by a forward reach at z ~ 0.45
  mass: 4.5                 # [kg] adult head, about 4-5 kg
  stiffness: 1000.0         # [N/m] neck suspension, per axis
  damping: 30.0             # [N*s/m] neck suspension, per axis (damping ratio ~0.22)
  contact_timeconst: 0.005  # [s] surface softness as MuJoCo's soft contact (solref); >= 2
                            # physics timesteps; about mass/(timeconst*dampratio)^2 = 1.8e5 N/m
  contact_dampratio: 1.0    # [1] surface damping ratio (1: critically damped, no bounce)
  friction: 0.5             # Coulomb coefficient of the surface
