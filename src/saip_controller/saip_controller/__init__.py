"""SAIP controller for the KUKA LWR 4+: the ROS-free math core (`core`) and the rclpy node."""
