"""Test and run harness for the SAIP workspace: thin stand-ins for ROS 2 tools.

The embedded environment (ROS 2 Jazzy from PyPI wheels) has rclpy but no `ros2` command
line, no `launch` and no rosbag2; the modules here give the thinnest equivalents, so that
the documented commands work the same with a system ROS 2 and in the embedded venv.
"""
