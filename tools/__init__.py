"""The workspace's developer tools, run from the checkout (``python -m tools.NAME``): set-up
and lock, the README's generated tables, the benchmarks, and the embedded environment's
``ros2`` stand-in (``tools/bin/ros2``: ROS 2 Jazzy from PyPI wheels has rclpy but no ``ros2``
command line, no ``launch`` and no rosbag2)."""
