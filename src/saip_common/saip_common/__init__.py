"""What both nodes share: ``schema`` (parameters declared once, ROS-free), ``ros`` (a schema
bound to an rclpy node), ``hot_loop`` (the 1 kHz loop's rclpy helpers), ``cdr`` (the per-cycle
messages as bytes for raw take/publish, ROS-free), ``stamps`` (stamps as integer ns, ROS-free)."""

from saip_common.schema import ParameterError, ParamSpec, ParamType, Schema, param

__all__ = ["ParamSpec", "ParamType", "ParameterError", "Schema", "param"]
