"""Parameter schemas declared once: ``schema`` is ROS-free, ``ros`` binds a schema to a node."""

from saip_parameters.schema import ParameterError, ParamSpec, ParamType, Schema, param

__all__ = ["ParamSpec", "ParamType", "ParameterError", "Schema", "param"]
