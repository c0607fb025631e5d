"""The project's ROS tools a user runs with ``ros2 run saip_tools ...``: ``record`` (a rosbag2
bag recorder, the embedded environment's ``ros2 bag record``), ``lossy_relay`` (drops a share
of the loop's messages, to see what a lossy link does), ``send_pose`` and ``send_joints`` (one
setpoint from the command line, confirmed by the controller's ``~/state``)."""
