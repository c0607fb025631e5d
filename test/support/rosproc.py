"""Start, watch and stop ROS 2 processes from tests, isolated from other tests and the host.

Why: end-to-end tests start real nodes. Each test process gets its own ROS_DOMAIN_ID
(derived from its pid, never 0) and localhost-only discovery, so parallel runs and leftover
processes never cross-talk. Starting and stopping processes is `saip_experiments.processes`' job
(re-exported here); this module adds the isolation and a graph probe.

Typical use::

    with ProcessGroup(tmp_path) as procs, GraphProbe() as graph:
        node = procs.start('talker', [*PYTHON_M, 'tools.ros2', 'run', 'pkg', 'talker'])
        graph.wait_for_publisher('/chatter')
        ...
        node.stop()
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Self

import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions

from saip_bringup.demo_set import PROFILES_VARIABLE, fastdds_profile
from saip_experiments import processes
from saip_experiments.processes import DEFAULT_TIMEOUT_S, RosProcess, WaitTimeoutError, wait_until

__all__ = [
    'PYTHON_M', 'REPO_ROOT', 'GraphProbe', 'ProcessGroup', 'RosProcess', 'WaitTimeoutError',
    'domain_id', 'isolate_this_process', 'isolation_vars', 'ros_env', 'run_command',
    'wait_until',
]

if TYPE_CHECKING:
    from collections.abc import Mapping, Sequence
    from types import TracebackType

    from rclpy.node import Node

REPO_ROOT = Path(__file__).resolve().parents[2]
PYTHON_M = (sys.executable, '-m')
"""Prefix of a command that runs a module with this interpreter: [*PYTHON_M, 'tools.ros2']."""


def domain_id() -> int:
    """This test process's ROS_DOMAIN_ID: 1..100, from the pid.

    A pytest-xdist worker (``make test`` runs three) takes the one after its parent's and its
    siblings' (``gw0``: parent + 1, ``gw1``: parent + 2...), so the workers of one run never
    share a domain, which two pids could.
    """
    worker = os.environ.get('PYTEST_XDIST_WORKER', '')
    if worker.startswith('gw') and worker[2:].isdigit():
        return 1 + (os.getppid() + 1 + int(worker[2:])) % 100
    return 1 + os.getpid() % 100


def isolation_vars() -> dict[str, str]:
    """The variables that isolate this test process's ROS graph."""
    return {
        'ROS_DOMAIN_ID': str(domain_id()),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'ROS_STATIC_PEERS': '',  # no unicast peer a calling shell may have named
        'RMW_IMPLEMENTATION': os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp'),
        # the workspace's transport, as env.sh sets it (test_recorder's stall test needs it)
        PROFILES_VARIABLE: fastdds_profile(os.environ, REPO_ROOT),
    }


def ros_env(extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment for a child: this one, isolated, repo root on PYTHONPATH, unbuffered."""
    env = dict(os.environ)
    env.update(isolation_vars())
    env['PYTHONUNBUFFERED'] = '1'
    env['PYTHONPATH'] = os.pathsep.join(
        p for p in (str(REPO_ROOT), os.environ.get('PYTHONPATH', '')) if p
    )
    env.update(extra or {})
    return env


def isolate_this_process() -> None:
    """Put the isolation variables into os.environ, for rclpy used inside the test process."""
    os.environ.update(isolation_vars())


def run_command(
    argv: Sequence[str], timeout_s: float = DEFAULT_TIMEOUT_S, env: Mapping[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    """Run a short-lived command to completion in the isolated environment, capturing output."""
    return subprocess.run(
        list(argv),
        env=ros_env(env),
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
        cwd=REPO_ROOT,
    )


class ProcessGroup(processes.ProcessGroup):
    """A process group whose children run in this test process's isolated ROS domain."""

    def __init__(self, log_dir: Path) -> None:
        super().__init__(log_dir, ros_env(), REPO_ROOT)


class GraphProbe:
    """An rclpy node in the test process, on its own context, to watch the isolated graph.

    Graph queries need no spinning: rmw keeps the graph cache up to date in its own threads.
    """

    def __init__(self) -> None:
        self.context = Context()
        self.node: Node | None = None

    def __enter__(self) -> Self:
        """Initialise rclpy on the isolated domain (no signal handlers: pytest keeps Ctrl-C)."""
        isolate_this_process()
        rclpy.init(
            context=self.context,
            domain_id=domain_id(),
            signal_handler_options=SignalHandlerOptions.NO,
        )
        self.node = rclpy.create_node(
            f'_test_probe_{os.getpid()}', context=self.context, start_parameter_services=False
        )
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        """Destroy the node and shut the context down."""
        if self.node is not None:
            self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def _node(self) -> Node:
        if self.node is None:
            msg = 'GraphProbe used outside its with block'
            raise RuntimeError(msg)
        return self.node

    def publishers(self, topic: str) -> int:
        """Number of publishers on topic."""
        return self._node().count_publishers(topic)

    def subscribers(self, topic: str) -> int:
        """Number of subscriptions on topic."""
        return self._node().count_subscribers(topic)

    def services(self) -> set[str]:
        """Names of the services in the graph."""
        return {name for name, _ in self._node().get_service_names_and_types()}

    def node_names(self) -> set[str]:
        """Names (without namespace) of the nodes in the graph."""
        return set(self._node().get_node_names())

    def wait_for_node(self, name: str, timeout_s: float = DEFAULT_TIMEOUT_S) -> None:
        """Wait until a node called name is in the graph."""
        wait_until(lambda: name in self.node_names(), f'node {name}', timeout_s)

    def wait_for_publisher(
        self, topic: str, count: int = 1, timeout_s: float = DEFAULT_TIMEOUT_S
    ) -> None:
        """Wait until topic has at least count publishers."""
        wait_until(lambda: self.publishers(topic) >= count, f'{count} publisher(s) on {topic}',
                   timeout_s)

    def wait_for_subscriber(
        self, topic: str, count: int = 1, timeout_s: float = DEFAULT_TIMEOUT_S
    ) -> None:
        """Wait until topic has at least count subscriptions."""
        wait_until(lambda: self.subscribers(topic) >= count, f'{count} subscriber(s) on {topic}',
                   timeout_s)

    def wait_for_service(self, service: str, timeout_s: float = DEFAULT_TIMEOUT_S) -> None:
        """Wait until service is offered."""
        wait_until(lambda: service in self.services(), f'service {service}', timeout_s)
