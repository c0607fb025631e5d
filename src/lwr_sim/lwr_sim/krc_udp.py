"""lwr_sim as the KRC of FRI 1.0 over UDP: one ``tFriMsrData`` per cycle to the remote side,
``tFriCmdData`` back (`saip_common.fri_protocol`).

The node's `FriLink` keeps judging the link as over DDS (modes, quality, watchdog, limits);
this module only moves its data through datagrams, the way the real KRC does (public
description of friComm.h, shared/notes/lwr4plus-and-fri.md):

- the measurement carries the sequence counters, the interface state and statistics of the
  link (`FriLink.interface_statistics`), the measured joint positions and torques, the tool
  frame, the mass matrix M(q), the gravity torque G(q) and the tool Jacobian (all computed by
  MuJoCo from the world, `KrcModel`); the KRC's external-torque estimates and drive
  temperatures are not modelled and are sent as zeros;
- a command answers the measurement whose ``sendSeqCount`` it reflects; the simulated KRC
  runs joint impedance control with zero stiffness (pure torque control: ``jntPos`` unused,
  the normalized ``jntDamping`` scales with the stiffness and so has no effect), applies
  ``addJntTrq`` and adds gravity itself (``gravity_by_robot``). A command without the torque
  flag, with a stiffness, or that is not one valid datagram, is rejected by reason; one from
  another host than ``fri_remote_host`` is ignored and counted.
"""

from __future__ import annotations

import select
import socket
from collections.abc import Callable, Hashable
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from lwr_description import BASE_FRAME
from lwr_sim.fri import InterfaceStatistics, Mode, reported
from lwr_sim.sim_parameters import SimParameters
from lwr_sim.world import TOOL_SITE, JointSample, World
from saip_common import fri_protocol as fri
from saip_common.fri_protocol import CmdFlags, DatagramError
from saip_common.schema import ParameterError

Array = NDArray[np.float64]
RECV_BYTES = 65536  # any UDP datagram whole, so a wrong size is reported as it came
DRIVES_ON = 0x7F  # robot.power: one bit per drive


class KrcModel:
    """What the KRC computes from its model each cycle, here from the MuJoCo world: M(q) of the
    arm [kg*m^2], G(q) [N*m] (the torque that holds the arm against gravity), and the tool's
    geometric Jacobian in the base frame with friComm.h's rows X Y Z RZ RY RX."""

    def __init__(self, world: World) -> None:
        m = world.model
        joints = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in world.joint_names]
        self._world = world
        self._dofs = np.array([m.jnt_dofadr[j] for j in joints])
        self._site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, TOOL_SITE)
        # The arm's bodies: those of the kinematic tree the base belongs to (not the phantom's).
        root = m.body_rootid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, BASE_FRAME)]
        self._bodies = [b for b in range(1, m.nbody) if m.body_rootid[b] == root]
        self._full = np.zeros((m.nv, m.nv))
        # The arm's dofs and bodies as slices where they are contiguous (the usual scene:
        # the arm first), fancy indices otherwise: a slice is a view, ~1 µs cheaper a use.
        n = len(self._dofs)
        first = np.array_equal(self._dofs, np.arange(n))
        self._dof = slice(0, n) if first else self._dofs
        self._arm = (slice(0, n), slice(0, n)) if first else np.ix_(self._dofs, self._dofs)
        b0 = self._bodies[0]
        self._body = (slice(b0, b0 + len(self._bodies))
                      if self._bodies == list(range(b0, b0 + len(self._bodies)))
                      else self._bodies)
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        self._jac_com = np.zeros((3, m.nv))
        self._frame = np.zeros((3, 4))

    def mass_matrix(self) -> Array:
        m, d = self._world.model, self._world.data
        mujoco.mj_fullM(m, d, self._full)
        return self._full[self._arm]

    def gravity(self) -> Array:
        """G(q) = Σ_b m_b J_b(q)ᵀ(−g) over the arm's bodies (J_b at the body's centre of mass).

        While MuJoCo compensates gravity on every arm body (``gravity_by_robot``, drives on)
        that sum is its ``qfrc_gravcomp``, already computed for the step: taken from there (the
        sum costs ~30 µs of Python a cycle)."""
        m, d = self._world.model, self._world.data
        if (m.body_gravcomp[self._body] == 1.0).all():
            return d.qfrc_gravcomp[self._dof]
        force = np.zeros(m.nv)
        for b in self._bodies:
            mujoco.mj_jacBodyCom(m, d, self._jac_com, None, b)
            force -= m.body_mass[b] * (m.opt.gravity @ self._jac_com)
        return force[self._dof]

    def jacobian(self) -> Array:
        m, d = self._world.model, self._world.data
        mujoco.mj_jacSite(m, d, self._jacp, self._jacr, self._site)
        return np.concatenate((self._jacp[:, self._dof], self._jacr[::-1, self._dof]))

    def tool_frame(self) -> Array:
        """The tool frame [R | p] (3x4, row major, p in m) in the base frame; a buffer that the
        next call overwrites (the datagram copies it at once)."""
        position, rotation = self._world.tool_pose()
        self._frame[:, :3] = rotation
        self._frame[:, 3] = position
        return self._frame


class Command(NamedTuple):
    """A command datagram as the link judges it: the state it answers (None: none this KRC
    sent), the torque [N*m], or why it was rejected."""

    stamp: Hashable | None
    tau: Array | None
    reason: str | None

    @classmethod
    def rejected(cls, reason: str) -> Command:
        """A command that is not applied, with the reason the link counts and logs."""
        return cls(stamp=None, tau=None, reason=reason)


class KrcUdpLink:
    """The KRC's socket: sends the measurement of each cycle, takes the remote side's answers."""

    def __init__(self, params: SimParameters, world: World,
                 warn: Callable[[str], None] = print) -> None:
        self._warn = warn
        self._remote = _address("fri_remote_host", params.fri_remote_host, params.fri_remote_port)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind(_address("fri_krc_host", params.fri_krc_host, params.fri_krc_port))
        except OSError as exc:
            self._sock.close()
            raise ParameterError("fri_krc_port", params.fri_krc_port,
                                 f"cannot bind {params.fri_krc_host}:{params.fri_krc_port}: "
                                 f"{exc}") from exc
        self.local_address: tuple[str, int] = self._sock.getsockname()
        # Waits go through select(), whose timeout has microseconds: poll() and epoll take
        # whole milliseconds (rounded up), so a wait until the cycle's slot overshot it by up
        # to a cycle, and a quarter of the answers came after a late state's deadline.
        self._sock.setblocking(False)
        self._readable = [self._sock]
        self._model = KrcModel(world)
        self._msr = fri.MsrWriter(params.cycle_time, fri.FriControl.JNT_IMP)
        self._data = {name: self._msr.data[where] for name, where in fri.DATA_SLICES.items()}
        self._buf = bytearray(RECV_BYTES)
        self._view = memoryview(self._buf)
        self._seq = 0  # sendSeqCount: every datagram counts, across ~/reset as on the KRC
        self._stamps: dict[int, Hashable] = {}  # sendSeqCount -> stamp, the last cycles only
        self.foreign = 0  # datagrams from another host than the remote side's
        self._last_refl = 0

    def close(self) -> None:
        self._sock.close()

    def prepare(self, stamp: Hashable, t: float, sample: JointSample,
                stats: InterfaceStatistics, braking: bool) -> None:
        """Build the measurement datagram of the state ``stamp`` at simulated time ``t`` [s];
        `send` sends it. Apart, so that the KRC's own work (its model) is done before the
        cycle's slot, not between the slot and the send (`LwrSimNode._prepare_datagram`)."""
        seq = self._seq = (self._seq + 1) & 0xFFFF
        self._stamps[seq] = stamp
        self._stamps.pop((seq - 1000) & 0xFFFF, None)
        self._msr.set_interface(
            seq, self._last_refl, t,
            fri.FriState.COMMAND if stats.mode is Mode.COMMAND else fri.FriState.MONITOR,
            stats.quality, stats.answer_rate, reported(stats.latency), reported(stats.jitter),
            stats.miss_rate, stats.miss_counter, 0 if braking else DRIVES_ON)
        data, frame = self._data, self._model.tool_frame().ravel()
        data["msrJntPos"][:] = data["cmdJntPos"][:] = sample.q
        data["msrCartPos"][:] = data["cmdCartPos"][:] = frame
        data["msrJntTrq"][:] = sample.tau_msr
        data["jacobian"][:] = self._model.jacobian().ravel()
        data["massMatrix"][:] = self._model.mass_matrix().ravel()
        data["gravity"][:] = self._model.gravity()

    def send(self) -> None:
        """Send the datagram `prepare` built."""
        self._sock.sendto(self._msr.tobytes(), self._remote)

    def take(self, timeout_s: float) -> bytes | None:
        """The next datagram from the remote side's host, waiting up to ``timeout_s`` [s]
        (at most 0.1 s, so that a stop is seen); None if none came. Others are counted."""
        if not select.select(self._readable, (), (), min(max(timeout_s, 0.0), 0.1))[0]:
            return None
        try:
            n, sender = self._sock.recvfrom_into(self._buf)
        except OSError as exc:  # nothing after all, or a socket error the kernel queued
            if not isinstance(exc, BlockingIOError):
                self._warn(f"receive failed: {exc}")
            return None
        if sender[0] != self._remote[0]:
            self.foreign += 1
            self._warn(f"datagram from {sender[0]}:{sender[1]} ignored: not the remote side "
                       f"({self._remote[0]}); {self.foreign} so far")
            return None
        return bytes(self._view[:n])

    def decode(self, raw: bytes) -> Command:
        """Judge one command datagram (see the module docstring)."""
        try:
            cmd = fri.read_cmd(raw)
        except DatagramError as exc:
            return Command.rejected(str(exc))
        if CmdFlags.JNTTRQ not in cmd.cmd_flags:
            return Command.rejected(f"cmdFlags 0x{int(cmd.cmd_flags):04x} without JNTTRQ")
        if CmdFlags.JNTSTIFF in cmd.cmd_flags and cmd.jnt_stiffness.any():
            return Command.rejected("jntStiffness must be 0: the simulated KRC does pure "
                                    "torque control (joint impedance with zero stiffness)")
        self._last_refl = cmd.send_seq
        return Command(stamp=self._stamps.get(cmd.refl_seq), tau=cmd.add_jnt_trq, reason=None)


def _address(name: str, host: str, port: int) -> tuple[str, int]:
    """(IPv4 address, port) of a host parameter; a name that does not resolve is refused."""
    try:
        return socket.gethostbyname(host), port
    except OSError as exc:
        raise ParameterError(name, host, f"not a resolvable host: {exc}") from exc
