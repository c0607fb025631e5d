"""Start, watch and stop the project's processes: nodes, recorder, tools.

Why: the demo, the experiments and the end-to-end tests all start the real node executables
as separate processes, exactly as ``ros2 run`` does, and must stop every one of them, even
when something fails: SIGINT first (a clean rclpy shutdown, a finalized bag), then SIGTERM,
then SIGKILL to the process's whole session. Waits poll a condition with a timeout instead of
sleeping and hoping, which matters on a loaded 2-core machine.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from contextlib import suppress
from pathlib import Path
from typing import TYPE_CHECKING, Self, TypeVar

from ament_index_python.packages import PackageNotFoundError, get_package_prefix

from saip_bringup.demo_set import PROFILES_VARIABLE, fastdds_profile, installed_share

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping, Sequence
    from types import TracebackType

DEFAULT_TIMEOUT_S = 30.0
RT_PRIORITY = 50  # SCHED_FIFO priority of the real-time nodes (below the kernel's IRQ threads)
# The recorder's: below the loop ends, above everything under normal scheduling, so that it
# is never starved for long beside two SCHED_FIFO processes.
RECORDER_RT_PRIORITY = 40
# Where the real-time runs put the processes: the loop ends as `saip_bringup.demo_set` has it
# (docs/performance.md: both on one CPU would spare a cross-CPU wake-up per message, but their
# hand-offs on one CPU cost more here), and the recorder on the simulator's CPU, below it:
# each message it is sent wakes it, and there the wake never interrupts the controller, and
# the simulator's own publishes wake it on their CPU ("The recorder's share of the latency").
STOP_TIMEOUT_S = 10.0
T = TypeVar("T")


class WaitTimeoutError(TimeoutError):
    """A condition did not become true in time; the message says which."""


def wait_until(
    condition: Callable[[], T], what: str, timeout_s: float = DEFAULT_TIMEOUT_S,
    poll_s: float = 0.05,
) -> T:
    """Poll condition every poll_s until it returns something truthy, and return that."""
    deadline = time.monotonic() + timeout_s
    while True:
        result = condition()
        if result:
            return result
        if time.monotonic() > deadline:
            msg = f'timed out after {timeout_s} s waiting for {what}'
            raise WaitTimeoutError(msg)
        time.sleep(poll_s)


def apply_workspace_dds_defaults() -> None:
    """What env.sh gives the processes started from it, also for a caller that did not source
    it, unless the caller set its own: DDS discovery on this host only (a run commands an arm,
    and no other machine on the network should find its topics), and config/fastdds.xml's
    transport (a shared-memory port sized for a stalled reader, whose overflow loses best-effort
    samples and puts reliable ones late on a bag's timeline)."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ[PROFILES_VARIABLE] = fastdds_profile(os.environ, installed_share())


SHM_DIR = Path("/dev/shm")  # where Fast DDS keeps its shared-memory ports and segments
PORT_PREFIX = "fastrtps_port"
PORT_SETTLE_S = 10.0  # a port file younger than this may belong to a participant starting up


def clean_stale_shared_memory(shm_dir: Path = SHM_DIR) -> list[str]:
    """Remove the shared-memory ports and segments that killed Fast DDS processes left; the
    names of the ports removed beyond ``fastdds shm clean``'s.

    Why: a new participant reuses a leftover port of its number as it is, with the capacity
    and the health-check timeout of the process that created it, not config/fastdds.xml's; a
    512-message port from a killed run then overflows again, and one with Fast DDS' default
    health check blocks a publish for 333 ms (docs/performance.md, "The recorder's transport",
    "A third of a second"). ``fastdds shm clean`` removes only the ports whose reader lock no
    live process holds; here it left the port files of killed runs, without reader locks, for
    days. `remove_unmapped_ports` takes those."""
    fastdds = shutil.which("fastdds")
    if fastdds is not None:
        subprocess.run([fastdds, "shm", "clean"], capture_output=True, check=False, timeout=60)
    return remove_unmapped_ports(shm_dir)


def remove_unmapped_ports(shm_dir: Path = SHM_DIR) -> list[str]:
    """Remove every Fast DDS port file in ``shm_dir`` that no live process has mapped or open
    (from /proc) and that is older than `PORT_SETTLE_S` (a participant starting meanwhile may
    not have mapped its own yet); the reader locks (``_el``, ``_sl``) and the named mutexes
    stay, as they are ``fastdds shm clean``'s."""
    in_use = _ports_in_use()
    settled = time.time() - PORT_SETTLE_S
    removed = []
    for port in sorted(shm_dir.glob(f"{PORT_PREFIX}*")):
        if port.name.endswith(("_el", "_sl")) or str(port.resolve()) in in_use:
            continue
        with suppress(FileNotFoundError):
            if port.stat().st_mtime < settled:
                port.unlink()
                removed.append(port.name)
    return removed


def _ports_in_use() -> set[str]:
    """Paths of the Fast DDS port files some live process maps or holds open."""
    in_use: set[str] = set()
    for proc in Path("/proc").glob("[0-9]*"):
        with suppress(OSError):  # gone meanwhile, or not ours to read
            in_use.update(line.split(maxsplit=5)[-1] for line in
                          (proc / "maps").read_text().splitlines() if PORT_PREFIX in line)
        fds: list[Path] = []
        with suppress(OSError):
            fds = list((proc / "fd").iterdir())
        for fd in fds:
            with suppress(OSError):  # closed meanwhile
                target = os.readlink(fd)
                if PORT_PREFIX in target:
                    in_use.add(target)
    return in_use


def installed_executable(package: str, name: str | None = None) -> str:
    """The file ``ros2 run PACKAGE NAME`` starts (NAME: PACKAGE by default), found as ros2 run
    finds it: in the sourced install that holds PACKAGE."""
    try:
        path = Path(get_package_prefix(package)) / "lib" / package / (name or package)
    except PackageNotFoundError as exc:
        raise FileNotFoundError(f"package {package} is not installed: run `make setup` and "
                                "source env.sh") from exc
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run `make setup` first")
    return str(path)


def rt_permitted() -> bool:
    """Whether this process may start children under SCHED_FIFO (root or CAP_SYS_NICE)."""
    chrt = shutil.which("chrt")
    return chrt is not None and subprocess.run(
        [chrt, "-f", "1", "true"], capture_output=True, check=False).returncode == 0


def rt_prefix(cpu: int | None, rt: bool, priority: int = RT_PRIORITY) -> list[str]:
    """``chrt -f P taskset -c CPU`` in front of a command (nothing without --rt)."""
    if not rt:
        return []
    prefix = ["chrt", "-f", str(priority)]
    if cpu is None or cpu not in os.sched_getaffinity(0):  # a CPU outside our cpuset: no pin
        return prefix
    return [*prefix, "taskset", "-c", str(cpu)]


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

    def __init__(
        self, log_dir: Path, env: Mapping[str, str] | None = None, cwd: Path | None = None
    ) -> None:
        self.log_dir = log_dir
        self.env = dict(os.environ if env is None else env)
        self.cwd = cwd
        self.processes: list[RosProcess] = []

    def start(
        self, name: str, argv: Sequence[str], env: Mapping[str, str] | None = None
    ) -> RosProcess:
        """Start argv as a new session (environment: the group's plus env), logging to log_dir."""
        log_path = self.log_dir / f'{name}.log'
        with log_path.open('wb') as log:
            popen = subprocess.Popen(
                list(argv),
                env={**self.env, **(env or {})},
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                cwd=self.cwd,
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
