"""Typed errors of the SAIP math core; each names the offending value.

Invalid parameters raise `ParameterError` of the shared schema package (re-exported here), so
the node and the core refuse a value with one and the same reason.
"""

from __future__ import annotations

from saip_common.schema import ParameterError

__all__ = ["InputError", "ModelError", "ParameterError", "SaipError"]


class SaipError(Exception):
    """Base class of every error raised by `saip_controller.core`."""


class InputError(SaipError, ValueError):
    """A per-cycle input (state, target, time step) has the wrong shape or is not finite.

    Attributes:
        name: input name (``q``, ``qd``, ``H_d0``, ``dt`` ...).
        value: the rejected value.
        reason: why it was rejected.
    """

    def __init__(self, name: str, value: object, reason: str) -> None:
        super().__init__(f"input {name!r} = {value!r}: {reason}")
        self.name = name
        self.value = value
        self.reason = reason


class ModelError(SaipError):
    """The robot description cannot be used (missing file, joint or frame)."""
