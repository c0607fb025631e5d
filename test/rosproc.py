"""Start, watch and stop ROS 2 processes from tests, isolated from other tests and the host.

Why: end-to-end tests start real nodes. Each test process gets its own ROS_DOMAIN_ID
(derived from its pid, never 0) and localhost-only discovery, so parallel runs and leftover
processes never cross-talk; every process started is stopped (SIGINT, then SIGTERM, then
SIGKILL to its whole session) even when the test fails; waits poll a condition with a
generous timeout instead of sleeping and hoping, which matters on a loaded 2-core machine.

Typical use::

    with ProcessGroup(tmp_path) as procs, GraphProbe() as graph:
        node = procs.start('talker', [*PYTHON_M, 'harness.ros2', 'run', 'pkg', 'talker'])
        graph.wait_for_publisher('/chatter')
        ...
        node.stop()
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from contextlib import suppress
from pathlib import Path
from typing import TYPE_CHECKING, Self, TypeVar

import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping, Sequence
    from types import TracebackType

    from rclpy.node import Node

REPO_ROOT = Path(__file__).resolve().parents[1]
PYTHON_M = (sys.executable, '-m')
"""Prefix of a command that runs a module with this interpreter: [*PYTHON_M, 'harness.ros2']."""
DEFAULT_TIMEOUT_S = 30.0
STOP_TIMEOUT_S = 10.0
T = TypeVar('T')


class WaitTimeoutError(TimeoutError):
    """A condition did not become true in time; the message says which."""


def domain_id() -> int:
    """This test process's ROS_DOMAIN_ID: 1..100, from the pid."""
    return 1 + os.getpid() % 100


def isolation_vars() -> dict[str, str]:
    """The variables that isolate this test process's ROS graph."""
    return {
        'ROS_DOMAIN_ID': str(domain_id()),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'RMW_IMPLEMENTATION': os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp'),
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


def wait_until(
    condition: Callable[[], T], what: str, timeout_s: float = DEFAULT_TIMEOUT_S
) -> T:
    """Poll condition until it returns something truthy, and return that."""
    deadline = time.monotonic() + timeout_s
    while True:
        result = condition()
        if result:
            return result
        if time.monotonic() > deadline:
            msg = f'timed out after {timeout_s} s waiting for {what}'
            raise WaitTimeoutError(msg)
        time.sleep(0.05)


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


class RosProcess:
    """A started process; its stdout and stderr go to one log file."""

    def __init__(self, name: str, popen: subprocess.Popen[bytes], log_path: Path) -> None:
        self.name = name
        self.popen = popen
        self.log_path = log_path

    @property
    def pid(self) -> int:
        """Process id."""
        return self.popen.pid

    def running(self) -> bool:
        """Whether the process has not exited yet."""
        return self.popen.poll() is None

    def output(self) -> str:
        """Everything the process printed so far."""
        return self.log_path.read_text(errors='replace')

    def send(self, sig: signal.Signals) -> None:
        """Send sig to the process (not to its children)."""
        if self.running():
            self.popen.send_signal(sig)

    def wait(self, timeout_s: float = STOP_TIMEOUT_S) -> int:
        """Wait for the exit code; the timeout error shows the process's output."""
        try:
            return self.popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            msg = f'{self.name} still running after {timeout_s} s; output:\n{self.output()}'
            raise WaitTimeoutError(msg) from None

    def stop(self, timeout_s: float = STOP_TIMEOUT_S) -> int:
        """SIGINT, then SIGTERM, then SIGKILL, each given timeout_s; return the exit code."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            self.send(sig)
            with suppress(subprocess.TimeoutExpired):
                return self.popen.wait(timeout=timeout_s)
        return self.kill()

    def kill(self) -> int:
        """SIGKILL the process's whole session (it was started as a session leader)."""
        with suppress(ProcessLookupError):
            os.killpg(self.popen.pid, signal.SIGKILL)
        return self.popen.wait(timeout=STOP_TIMEOUT_S)

    def wait_for_output(self, text: str, timeout_s: float = DEFAULT_TIMEOUT_S) -> None:
        """Wait until the process has printed text; fail early if it exits without."""

        def seen() -> bool:
            if text in self.output():
                return True
            if not self.running():
                msg = f'{self.name} exited ({self.popen.returncode}) before printing {text!r}:\n'
                raise WaitTimeoutError(msg + self.output())
            return False

        wait_until(seen, f'{self.name} to print {text!r}', timeout_s)


class ProcessGroup:
    """Starts processes and, on exit, stops every one still running (last started first)."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.processes: list[RosProcess] = []

    def start(
        self, name: str, argv: Sequence[str], env: Mapping[str, str] | None = None
    ) -> RosProcess:
        """Start argv as a new session in the isolated environment, logging to log_dir."""
        log_path = self.log_dir / f'{name}.log'
        with log_path.open('wb') as log:
            popen = subprocess.Popen(
                list(argv),
                env=ros_env(env),
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                cwd=REPO_ROOT,
                start_new_session=True,
            )
        process = RosProcess(name, popen, log_path)
        self.processes.append(process)
        return process

    def stop_all(self) -> None:
        """Stop every process, then SIGKILL anything left in their sessions."""
        for process in reversed(self.processes):
            try:
                process.stop()
            finally:
                with suppress(ProcessLookupError):
                    os.killpg(process.pid, signal.SIGKILL)

    def __enter__(self) -> Self:
        """Return the group."""
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        """Stop everything started."""
        self.stop_all()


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
