"""lwr_sim as the KRC of FRI 1.0 (`lwr_sim.krc_udp`): the model data it sends agree with
Pinocchio, the measurement datagram carries the link's figures, and commands are judged as
the KRC does (torque flag, zero stiffness, the state they reflect, the sender's host)."""

from __future__ import annotations

import socket

import numpy as np
import pinocchio as pin
import pytest

from lwr_description import JOINT_ARMATURE, TOOL_FRAME, urdf_path
from lwr_sim.fri import FriLink, InterfaceStatistics, Mode
from lwr_sim.krc_udp import DRIVES_ON, KrcModel, KrcUdpLink
from lwr_sim.sim_parameters import SimParameters
from lwr_sim.world import World
from saip_common import fri_protocol as fri
from saip_common.schema import ParameterError


@pytest.fixture(scope="module")
def pin_model() -> pin.Model:
    model = pin.buildModelFromUrdf(str(urdf_path()))
    model.armature = np.asarray(JOINT_ARMATURE)
    return model


@pytest.mark.parametrize("gravity_by_robot", [True, False])
def test_m_g_and_the_tool_jacobian_are_pinocchios(pin_model: pin.Model,
                                                  gravity_by_robot: bool) -> None:
    world = World(SimParameters(gravity_by_robot=gravity_by_robot))
    model, data = KrcModel(world), pin_model.createData()
    rng = np.random.default_rng(15)
    tool = pin_model.getFrameId(TOOL_FRAME)
    for _ in range(5):
        q = rng.uniform(pin_model.lowerPositionLimit, pin_model.upperPositionLimit)
        world.reset(q)
        mass = pin.crba(pin_model, data, q)
        np.testing.assert_allclose(model.mass_matrix(), np.triu(mass) + np.triu(mass, 1).T,
                                   atol=1e-9)
        np.testing.assert_allclose(model.gravity(),
                                   pin.computeGeneralizedGravity(pin_model, data, q), atol=1e-9)
        pin.computeJointJacobians(pin_model, data, q)
        pin.updateFramePlacements(pin_model, data)
        j = pin.getFrameJacobian(pin_model, data, tool, pin.LOCAL_WORLD_ALIGNED)  # [v; ω]
        expected = np.vstack((j[:3], j[3:][::-1]))  # friComm.h rows X Y Z RZ RY RX
        np.testing.assert_allclose(model.jacobian(), expected, atol=1e-9)
        frame = model.tool_frame()
        placement = data.oMf[tool]
        np.testing.assert_allclose(frame, np.hstack((placement.rotation,
                                                     placement.translation[:, None])),
                                   atol=1e-9)


@pytest.fixture
def krc() -> tuple[KrcUdpLink, socket.socket, World]:
    remote = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    remote.bind(("127.0.0.1", 0))
    remote.settimeout(5.0)
    params = SimParameters(link="fri_udp", fri_remote_port=remote.getsockname()[1],
                           fri_krc_host="127.0.0.1")
    world = World(params)
    link = KrcUdpLink(params, world, warn=lambda _text: None)
    yield link, remote, world
    link.close()
    remote.close()


def test_the_measurement_carries_the_state_and_the_link_figures(krc) -> None:
    link, remote, world = krc
    params = SimParameters()
    fri_link = FriLink(params, world.joint_limits)
    sample = world.advance(np.zeros(7))
    for k in range(3):
        fri_link.state_sent((0, k), k * 0.001)
        link.prepare((0, k * 1_000_000), k * 0.001, sample,
                     fri_link.interface_statistics(), braking=True)
        link.send()
        msr = fri.decode_msr(remote.recv(65536))
        assert int(msr["head"]["sendSeqCount"]) == k + 1
        assert float(msr["intf"]["timestamp"]) == pytest.approx(k * 0.001)
    assert int(msr["intf"]["state"]) == fri.FriState.MONITOR
    assert int(msr["intf"]["quality"]) == fri.FriQuality.UNACCEPTABLE
    assert int(msr["robot"]["power"]) == 0 and int(msr["robot"]["control"]) == 3
    assert float(msr["intf"]["desiredCmdSampleTime"]) == pytest.approx(0.001)
    np.testing.assert_allclose(msr["data"]["msrJntPos"], sample.q, atol=1e-6)
    np.testing.assert_allclose(msr["data"]["msrJntTrq"], sample.tau_msr, rtol=1e-6)
    np.testing.assert_allclose(msr["data"]["gravity"], KrcModel(world).gravity(), rtol=1e-6)
    # every link figure is the link's, not a default of the datagram: distinct values each
    figures = InterfaceStatistics(mode=Mode.COMMAND, quality=fri.FriQuality.OK,
                                  answer_rate=0.97, latency=4e-4, jitter=1e-4, miss_rate=0.03,
                                  miss_counter=12)
    link.prepare((0, 3_000_000), 0.003, sample, figures, braking=False)
    link.send()
    msr = fri.decode_msr(remote.recv(65536))
    assert int(msr["intf"]["state"]) == fri.FriState.COMMAND
    assert int(msr["intf"]["quality"]) == fri.FriQuality.OK
    assert int(msr["robot"]["power"]) == DRIVES_ON
    stat = msr["intf"]["stat"]
    assert [float(stat[k]) for k in ("answerRate", "latency", "jitter", "missRate")] == \
        pytest.approx([0.97, 4e-4, 1e-4, 0.03], rel=1e-6)  # float32 on the wire
    assert int(stat["missCounter"]) == 12


def _command(refl: int, flags: fri.CmdFlags, tau: np.ndarray, stiffness: float = 0.0) -> bytes:
    record = fri.new_cmd()
    record["head"]["sendSeqCount"], record["head"]["reflSeqCount"] = 9, refl
    record["cmd"]["cmdFlags"] = flags
    record["cmd"]["addJntTrq"] = tau
    record["cmd"]["jntStiffness"] = stiffness
    return record.tobytes()


def test_commands_are_judged_as_the_krc_does(krc) -> None:
    link, remote, world = krc
    fri_link = FriLink(SimParameters(), world.joint_limits)
    sample = world.advance(np.zeros(7))
    link.prepare(("state", 1), 0.0, sample, fri_link.interface_statistics(), braking=True)
    link.send()
    remote.recv(65536)
    tau = np.arange(7.0)
    torque = fri.CmdFlags.JNTTRQ | fri.CmdFlags.JNTSTIFF | fri.CmdFlags.JNTDAMP
    ok = link.decode(_command(1, torque, tau))
    assert ok.stamp == ("state", 1) and ok.reason is None and np.array_equal(ok.tau, tau)
    assert link.decode(_command(77, torque, tau)).stamp is None  # reflects no state sent
    assert "JNTTRQ" in link.decode(_command(1, fri.CmdFlags.JNTPOS, tau)).reason
    assert "jntStiffness" in link.decode(_command(1, torque, tau, stiffness=100.0)).reason
    assert "wrong_size" in link.decode(_command(1, torque, tau)[:-2]).reason
    assert "not_finite" in link.decode(_command(1, torque, np.full(7, np.nan))).reason


def test_datagrams_from_another_host_are_ignored_and_counted(krc) -> None:
    link, remote, _world = krc
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stranger.bind(("127.0.0.2", 0))
    stranger.sendto(_command(1, fri.CmdFlags.JNTTRQ, np.zeros(7)), link.local_address)
    assert link.take(1.0) is None and link.foreign == 1
    remote.sendto(b"\x00" * 10, link.local_address)
    assert link.take(1.0) == b"\x00" * 10  # the remote side's host: handed on (then judged)
    stranger.close()


def test_a_host_that_does_not_resolve_is_a_parameter_error() -> None:
    params = SimParameters(link="fri_udp", fri_remote_host="no-such-host.invalid")
    with pytest.raises(ParameterError) as info:
        KrcUdpLink(params, World(params))
    assert info.value.name == "fri_remote_host"
