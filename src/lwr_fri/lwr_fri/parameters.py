"""The parameter schemas of the remote side of FRI 1.0 (`saip_common.schema`): names, types,
defaults, units, bounds; the README tables are generated from them.

`FriEndpointParameters` is the endpoint's set (`lwr_fri.endpoint`), declared by both remote
sides: ``lwr_fri`` and ``saip_controller`` with ``link:=fri_udp``. `FriParameters` is the
``lwr_fri`` node's: the endpoint's and what its bridge to the topics adds."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from saip_common.fri_protocol import DEFAULT_REMOTE_PORT
from saip_common.schema import ParamType, Schema, param

_D, _I, _S = ParamType.DOUBLE, ParamType.INTEGER, ParamType.STRING


def _param(*args: Any, read_only: bool = True, **kw: Any) -> Any:
    """A schema field; the sockets are fixed at start-up unless marked."""
    return param(*args, read_only=read_only, **kw)


@dataclass(frozen=True)
class FriEndpointParameters:
    """A validated snapshot of the endpoint's parameters (construction validates)."""

    listen_host: str = _param(
        "0.0.0.0", _S, "", "Local address to receive the KRC's datagrams on; 0.0.0.0: every "
        "interface.")
    listen_port: int = _param(
        DEFAULT_REMOTE_PORT, _I, "", "Local UDP port the KRC sends to (FRI's default 49938, "
        "set on the KRC side too: README).", minimum=1, maximum=65535)
    krc_host: str = _param(
        "127.0.0.1", _S, "", "Host (name or IPv4 address) of the KRC: datagrams from any other "
        "address are ignored and counted. The answers go to the address each measurement came "
        "from. 127.0.0.1: lwr_sim (link fri_udp) on this machine.")
    krc_port: int = _param(
        0, _I, "", "UDP port the KRC sends from; 0: any port of krc_host.",
        minimum=0, maximum=65535)
    status_decimation: int = _param(
        10, _I, "cycles", "Publish /lwr_sim/link_status every this many measurements.",
        minimum=1, maximum=100000, read_only=False)

    def __post_init__(self) -> None:
        ENDPOINT_SCHEMA.check(self)


@dataclass(frozen=True)
class FriParameters(FriEndpointParameters):
    """A validated snapshot of the lwr_fri parameters (construction validates)."""

    answer_timeout: float = _param(
        0.0, _D, "s", "Longest wait for the torque_command answering a measurement; none by "
        "then: no answer is sent (the KRC bridges the cycle or stops). 0: the KRC's "
        "desiredCmdSampleTime of that datagram (one cycle). A lockstep simulator needs its "
        "lockstep_timeout here.", minimum=0.0, maximum=60.0, read_only=False)
    diagnostics_period: float = _param(
        1.0, _D, "s", "Publish the datagram counters on /diagnostics this often.",
        minimum=0.1, maximum=60.0)

    def __post_init__(self) -> None:
        SCHEMA.check(self)


#: The endpoint's schema (both remote sides).
ENDPOINT_SCHEMA: Schema[FriEndpointParameters] = Schema(FriEndpointParameters)
#: The lwr_fri node's schema: specs in declaration order, validation, README table.
SCHEMA: Schema[FriParameters] = Schema(FriParameters)
