# lwr_sim parameters for --ros-args --params-file. README "Node lwr_sim" lists them all.
lwr_sim:
  ros__parameters:
    clock_mode: realtime
    scene_file: config/scene.yaml
    gravity_by_robot: true
