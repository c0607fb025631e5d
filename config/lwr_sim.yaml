# lwr_sim parameters for --ros-args --params-file. README "Node lwr_sim" lists them all.
lwr_sim:
  ros__parameters:
    clock_mode: realtime
    scene_file: config/scene.yaml
    gravity_by_robot: true
    # Real time (README "Real-time settings"): the simulator's threads on CPU 0, the
    # controller's on CPU 1, both under SCHED_FIFO 50 (the default) where permitted.
    cpu_affinity: 0
