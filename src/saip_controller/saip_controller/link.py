"""Which remote side feeds the controller node's cycle: its one parameter, `LINK_SCHEMA`.

- ``dds`` (default): ``joint_states`` in, ``torque_command`` out, over DDS, to ``lwr_sim`` or
  to ``lwr_fri`` in front of a KRC.
- ``fri_udp``: the node is the remote side of FRI 1.0 itself (`lwr_fri.endpoint`, with the
  endpoint's parameters of `lwr_fri.parameters`): each measurement datagram of the KRC (real,
  or ``lwr_sim`` with ``link:=fri_udp``) is stepped and answered in the same cycle, with no
  DDS round trip in the loop, as ros2_control runs a hardware interface in the controllers'
  process. ``joint_states`` and ``torque_command`` are then published for observers only.
"""

from __future__ import annotations

from dataclasses import dataclass

from saip_common.schema import ParameterError, ParamType, Schema, param
from saip_controller.core import GravityCompensation, SaipParameters

LINKS = ("dds", "fri_udp")


@dataclass(frozen=True)
class LinkParameters:
    """A validated snapshot of the link parameter (construction validates)."""

    link: str = param(
        "dds", ParamType.STRING, "", "The link to the robot: dds (joint_states in, "
        "torque_command out) or fri_udp (this node answers the KRC's FRI 1.0 datagrams itself, "
        "with the endpoint parameters of lwr_fri; README).", allowed=LINKS,
        read_only=True)

    def __post_init__(self) -> None:
        LINK_SCHEMA.check(self)


#: The schema: specs, validation, README table.
LINK_SCHEMA: Schema[LinkParameters] = Schema(LinkParameters)


def require_gravity_by_robot(p: SaipParameters) -> None:
    """Over FRI the KRC adds its own gravity model to ``addJntTrq``: a command holding Ĝ too
    would compensate gravity twice. Refused at start-up and at run time."""
    if p.gravity_compensation is not GravityCompensation.ROBOT:
        raise ParameterError("gravity_compensation", p.gravity_compensation.value,
                             "link fri_udp: the KRC compensates gravity, so must be 'robot'")
