"""Per-call cost of the per-cycle messages, rclpy's way against saip_common.cdr's: µs per call.

A script that prints figures, not a timed test. For a 7-joint sensor_msgs/JointState,
saip_msgs/TorqueCommand and saip_msgs/SaipState it times, in this process, with the collector
off (as in the nodes' hot loops, `saip_common.hot_loop.GcPacer`):

- ``rclpy.serialization.serialize_message`` / ``deserialize_message`` against the codec's
  ``encode`` and ``decode`` (the fast path: the expected names) and the general decoder:
  the mean over ``--calls`` calls, best and median of ``--repeat`` such batches;
- for a SaipState of one real step of the controller core: the message filled as the node did
  before ~/state went raw (`state_values` written field by field into a preallocated message,
  as the former ``fill_state``) and ``serialize_message``, against ``state_values`` and
  `StampedEncoder.encode`; and each part alone;
- through one publisher and one subscription of this process (wait set + take, as
  `saip_common.hot_loop.HotSubscription`): ``take_message(type, False)`` against
  ``take_message(type, True)`` + decode, and ``publish(msg)`` after writing the message's
  arrays (as lwr_sim does) against ``publish(encode(...))``: p50/p99 of single calls.

It measures the installed packages (``make setup`` after an edit). It needs ROS
(``source env.sh``) and runs on its own ROS domain, localhost only. Usage:

    python -m tools.bench_cdr [--calls 20000] [--repeat 7] [--messages 5000]
"""

from __future__ import annotations

import argparse
import gc
import os
import time
from array import array
from collections.abc import Callable
from pathlib import Path

import numpy as np
import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

import saip_common.cdr
from lwr_description import urdf_path
from saip_common.cdr import (
    Field,
    JointStateDecoder,
    JointStateEncoder,
    StampedEncoder,
    TorqueCommandDecoder,
    TorqueCommandEncoder,
    decode_joint_state,
    decode_torque_command,
)
from saip_controller.core import (
    RobotModel,
    SaipController,
    SaipOutput,
    SaipParameters,
    SaipTarget,
)
from saip_controller.messages import pose_values, state_values
from saip_msgs.msg import SaipState, TorqueCommand

# One domain of its own (as tools.bench), set before rclpy.init reads it.
os.environ.update({"ROS_DOMAIN_ID": str(101 + os.getpid() % 100),
                   "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})

NAMES = tuple(f"lwr_arm_{i}_joint" for i in range(7))
FRAME_ID = "world"
WAIT_NS = 1_000_000_000


def batch_us(call: Callable[[], object], calls: int, repeat: int) -> tuple[float, float]:
    """Mean µs per call over `calls` calls: the best and the median of `repeat` batches."""
    means = []
    for _ in range(repeat):
        start = time.perf_counter_ns()
        for _ in range(calls):
            call()
        means.append((time.perf_counter_ns() - start) / calls * 1e-3)
    return min(means), float(np.median(means))


def codec_lines(calls: int, repeat: int) -> list[str]:
    """serialize/deserialize against encode/decode, per message type."""
    rng = np.random.default_rng(0)
    q, qd, tau = rng.uniform(-1.0, 1.0, (3, len(NAMES)))
    state = JointState(name=list(NAMES), position=array("d", q), velocity=array("d", qd),
                       effort=array("d", tau))
    state.header.frame_id = FRAME_ID
    command = TorqueCommand(name=list(NAMES), effort=array("d", tau))
    state_encoder, command_encoder = JointStateEncoder(NAMES, FRAME_ID), TorqueCommandEncoder(NAMES)
    state_bytes, command_bytes = state_encoder.encode(0, 0, q, qd, tau), command_encoder.encode(
        0, 0, tau)
    state_decoder, command_decoder = JointStateDecoder(NAMES), TorqueCommandDecoder(NAMES)
    cases = {
        "JointState": [
            ("rclpy serialize_message", lambda: serialize_message(state)),
            ("cdr JointStateEncoder.encode", lambda: state_encoder.encode(1, 2, q, qd, tau)),
            ("rclpy deserialize_message", lambda: deserialize_message(state_bytes, JointState)),
            ("cdr JointStateDecoder.decode", lambda: state_decoder.decode(state_bytes)),
            ("cdr decode_joint_state (general)", lambda: decode_joint_state(state_bytes)),
        ],
        "TorqueCommand": [
            ("rclpy serialize_message", lambda: serialize_message(command)),
            ("cdr TorqueCommandEncoder.encode", lambda: command_encoder.encode(1, 2, tau)),
            ("rclpy deserialize_message",
             lambda: deserialize_message(command_bytes, TorqueCommand)),
            ("cdr TorqueCommandDecoder.decode", lambda: command_decoder.decode(command_bytes)),
            ("cdr decode_torque_command (general)",
             lambda: decode_torque_command(command_bytes)),
        ],
    }
    lines = []
    for kind, ops in cases.items():
        lines.append(f"{kind}, 7 joints ({calls} calls x {repeat}): best / median µs per call")
        for label, call in ops:
            best, median = batch_us(call, calls, repeat)
            lines.append(f"  {label:38s} {best:6.2f} / {median:6.2f}")
    return lines


def saip_output() -> tuple[SaipOutput, np.ndarray]:
    """One step of the real core from a moving state towards a pose 0.2 rad away; its target."""
    model = RobotModel(urdf_path())
    q = np.array([0.3, 0.5, -0.2, 1.2, 0.1, -0.6, 0.2])
    H_d0 = model.compute(q + 0.2, np.zeros(7)).H_t0
    out = SaipController(model, SaipParameters()).step(q, np.full(7, 0.3), SaipTarget(H_d0),
                                                       1e-3)
    return out, H_d0


class StateMessage:
    """A SaipState built once and written in place each cycle, as the node did before ~/state
    went raw: sequences assigned as lists, nested messages primitive by primitive."""

    def __init__(self, frame_id: str) -> None:
        self.msg = SaipState(name=list(NAMES))
        self.msg.header.frame_id = frame_id
        self._leaves = {name: leaves(getattr(self.msg, name)) for name, kind in
                        SaipState.get_fields_and_field_types().items() if "/" in kind}

    def fill(self, sec: int, nanosec: int, fields: dict[str, Field]) -> SaipState:
        """The message stamped (sec, nanosec) with `fields` by name."""
        msg = self.msg
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        for name, value in fields.items():
            parts = self._leaves.get(name)
            if parts is None:
                setattr(msg, name, value)
                continue
            for (owner, attribute), item in zip(parts, value, strict=True):  # type: ignore[arg-type]
                setattr(owner, attribute, item)
        return msg


def leaves(msg: object) -> list[tuple[object, str]]:
    """(message, attribute) of each primitive of a nested message, depth first in field order."""
    found = []
    for name, kind in msg.get_fields_and_field_types().items():  # type: ignore[attr-defined]
        found += leaves(getattr(msg, name)) if "/" in kind else [(msg, name)]
    return found


def state_lines(calls: int, repeat: int) -> list[str]:
    """~/state's cycle: fill the message + serialize_message against state_values + encode."""
    out, H_d0 = saip_output()
    target_pose = pose_values(H_d0)  # once per target, in both ways
    message, encoder = StateMessage(FRAME_ID), StampedEncoder(SaipState, NAMES, FRAME_ID)

    def fields() -> dict[str, Field]:
        values = state_values(out)
        values["target_pose"], values["compute_time"] = target_pose, 1e-4
        return values

    values = fields()
    filled = message.fill(1, 2, values)
    ops = [
        ("fill message + serialize_message", lambda: serialize_message(message.fill(1, 2,
                                                                                 fields()))),
        ("state_values + StampedEncoder.encode", lambda: encoder.encode(1, 2, fields())),
        ("  state_values (in both)", fields),
        ("  fill message", lambda: message.fill(1, 2, values)),
        ("  serialize_message", lambda: serialize_message(filled)),
        ("  StampedEncoder.encode", lambda: encoder.encode(1, 2, values)),
    ]
    lines = [f"SaipState, 7 joints ({calls} calls x {repeat}): best / median µs per call"]
    for label, call in ops:
        best, median = batch_us(call, calls, repeat)
        lines.append(f"  {label:38s} {best:6.2f} / {median:6.2f}")
    return lines


def percentiles(samples_ns: list[int]) -> str:
    """p50 / p99 in µs."""
    p50, p99 = np.percentile(np.array(samples_ns) * 1e-3, (50, 99))
    return f"{p50:6.2f} / {p99:6.2f}"


class Loopback:
    """A publisher and a subscription on one topic of this process; wait set + take."""

    def __init__(self, node: Node, msg_type: type, topic: str) -> None:
        self.msg_type = msg_type
        self.pub = node.create_publisher(msg_type, topic, 10)
        self.sub = node.create_subscription(msg_type, topic, lambda _: None, 10)
        self._handle = self.sub.handle
        self._wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, node.context.handle)
        deadline = time.monotonic() + 10.0
        while not self.pub.get_subscription_count():
            if time.monotonic() > deadline:
                raise RuntimeError(f"{topic}: the subscription never matched")
            time.sleep(0.01)

    def wait(self) -> None:
        """Until a message is ready to take."""
        self._wait_set.clear_entities()
        self._wait_set.add_subscription(self._handle)
        self._wait_set.wait(WAIT_NS)

    def take_ns(self, raw: bool, decode: Callable[[bytes], object] | None = None) -> int:
        """One take (and decode of the raw bytes) of a message already waited for; its ns."""
        start = time.perf_counter_ns()
        taken = self._handle.take_message(self.msg_type, raw)
        if taken is None:
            raise RuntimeError("nothing to take after the wait")
        if decode is not None:
            decode(taken[0])
        return time.perf_counter_ns() - start


def measure(loop: Loopback, publish: Callable[[], None], raw: bool,
            decode: Callable[[bytes], object] | None, messages: int) -> str:
    """publish and take `messages` messages one at a time: the figures of each call."""
    pub_ns, take_ns = [], []
    for _ in range(messages):
        start = time.perf_counter_ns()
        publish()
        pub_ns.append(time.perf_counter_ns() - start)
        loop.wait()
        take_ns.append(loop.take_ns(raw, decode))
    return f"    publish {percentiles(pub_ns)}   take {percentiles(take_ns)}"


def take_lines(node: Node, messages: int) -> list[str]:
    """Take as an object against raw take + decode; publish(msg) against publish(bytes)."""
    rng = np.random.default_rng(1)
    q, qd, tau = rng.uniform(-1.0, 1.0, (3, len(NAMES)))
    # The messages built once and written in place, as lwr_sim and saip_controller do.
    state = JointState(name=list(NAMES))
    state.header.frame_id = FRAME_ID
    views = []
    for field in ("position", "velocity", "effort"):
        setattr(state, field, array("d", bytes(8 * len(NAMES))))
        views.append(np.frombuffer(getattr(state, field)))
    command = TorqueCommand(name=list(NAMES), effort=array("d", bytes(8 * len(NAMES))))
    effort = np.frombuffer(command.effort)
    state_encoder, command_encoder = JointStateEncoder(NAMES, FRAME_ID), TorqueCommandEncoder(NAMES)
    states = Loopback(node, JointState, f"bench_cdr_state_{os.getpid()}")
    commands = Loopback(node, TorqueCommand, f"bench_cdr_command_{os.getpid()}")

    def publish_state() -> None:
        state.header.stamp.sec = 1
        views[0][:], views[1][:], views[2][:] = q, qd, tau
        states.pub.publish(state)

    def publish_command() -> None:
        command.header.stamp.sec = 1
        effort[:] = tau
        commands.pub.publish(command)

    cases = [
        ("JointState publish(msg), take_message(False)", states, publish_state, False, None),
        ("JointState publish(bytes), take_message(True) + decode", states,
         lambda: states.pub.publish(state_encoder.encode(1, 0, q, qd, tau)), True,
         JointStateDecoder(NAMES).decode),
        ("TorqueCommand publish(msg), take_message(False)", commands, publish_command, False,
         None),
        ("TorqueCommand publish(bytes), take_message(True) + decode", commands,
         lambda: commands.pub.publish(command_encoder.encode(1, 0, tau)), True,
         TorqueCommandDecoder(NAMES).decode),
    ]
    lines = [f"Through a subscription of this process ({messages} messages each): "
             "p50 / p99 µs per call"]
    for label, loop, publish, raw, decode in cases:
        lines += [f"  {label}", measure(loop, publish, raw, decode, messages)]
    return lines


def main() -> None:
    """Print the codec's and the subscription's figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=20000, help="calls per batch")
    parser.add_argument("--repeat", type=int, default=7, help="batches per figure")
    parser.add_argument("--messages", type=int, default=5000, help="messages per loopback")
    args = parser.parse_args()

    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = Node(f"bench_cdr_{os.getpid()}", context=context, start_parameter_services=False)
    gc.collect()
    gc.disable()
    try:
        lines = (codec_lines(args.calls, args.repeat) + state_lines(args.calls, args.repeat)
                 + take_lines(node, args.messages))
    finally:
        gc.enable()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    codec = Path(saip_common.cdr.__file__).resolve()
    print("\n".join(lines))
    print(f"  load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; "
          f"codec: {codec}")


if __name__ == "__main__":
    main()
