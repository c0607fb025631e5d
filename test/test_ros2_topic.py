"""`ros2 topic list | info | echo | hz | pub` of the embedded stand-in, against real processes.

Why: these are the first commands a ROS user types. They must take ros2cli's command lines,
print the messages' content in ros2cli's layout, and fail with a reason and exit code 1. The
publishers here are the stand-in's own `ros2 topic pub`, so pub and echo check each other,
and a subscription in the test process checks what pub really sent.
"""

from __future__ import annotations

import re
import signal
import time
from typing import TYPE_CHECKING

import pytest
import yaml
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor

from support.rosproc import PYTHON_M, GraphProbe, ProcessGroup, run_command, wait_until
from tools.ros2 import main as ros2_main

if TYPE_CHECKING:
    import subprocess
    from collections.abc import Iterator
    from pathlib import Path

STATES = '/probe/joint_states'
SAIP = '/probe/state'
STATE_VALUES = {
    'header': {'stamp': {'sec': 3, 'nanosec': 5}, 'frame_id': 'lwr_base_link'},
    'name': ['a1', 'a2'], 'position': [0.5, -1.25], 'velocity': [], 'effort': [],
}
PUB_RATE_HZ = 20


def ros2(*args: str) -> subprocess.CompletedProcess[str]:
    """Run the stand-in to completion in the isolated environment. A fresh process imports
    rclpy and discovers the graph: on a loaded machine that took over 30 s once (clean-clone
    CI), so each call may take 90 s; what is asserted is its output, not its speed."""
    return run_command([*PYTHON_M, 'tools.ros2', *args], timeout_s=90.0)


def ros2_argv(*args: str) -> list[str]:
    return [*PYTHON_M, 'tools.ros2', *args]


def ros2_here(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """The stand-in's entry point called in this (isolated) process: exit code, stdout,
    stderr. For the failures, which need no second process and would each pay its start."""
    code = ros2_main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope='module')
def publishers(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """A JointState and a SaipState published at 20 Hz by `ros2 topic pub`, discovered."""
    with ProcessGroup(tmp_path_factory.mktemp('pub')) as procs, GraphProbe() as graph:
        procs.start('states', ros2_argv('topic', 'pub', '-r', str(PUB_RATE_HZ), '-n', 'probe_pub',
                                        STATES, 'sensor_msgs/msg/JointState',
                                        yaml.safe_dump(STATE_VALUES)))
        procs.start('saip', ros2_argv('topic', 'pub', '-r', str(PUB_RATE_HZ), SAIP,
                                      'saip_msgs/msg/SaipState',
                                      '{e_max: 1.5, name: [a1], tank_energy: [0.25]}'))
        graph.wait_for_publisher(STATES)
        graph.wait_for_publisher(SAIP)
        yield


def echoed(stdout: str) -> list[str]:
    """The messages of echo's output, each without its `---` line."""
    assert stdout.endswith('---\n'), stdout
    return stdout.split('---\n')[:-1]


def listed(option: str, expected: set[str]) -> list[str]:
    """`ros2 topic list [option]`'s lines once they include expected: discovery by a fresh
    process takes its time on a loaded machine (a system ROS' daemon would already know)."""
    def attempt() -> list[str] | None:
        result = ros2('topic', 'list', *([option] if option else []))
        assert result.returncode == 0, result.stderr
        lines = result.stdout.splitlines()
        return lines if expected <= set(lines) else None

    return wait_until(attempt, f'ros2 topic list {option} to show {expected}', 60.0)


@pytest.mark.usefixtures('publishers')
def test_list_names_the_topics_sorted_with_their_types() -> None:
    expected = {f'{STATES} [sensor_msgs/msg/JointState]', f'{SAIP} [saip_msgs/msg/SaipState]'}
    lines = listed('-t', expected)
    assert lines == sorted(lines)
    assert not any(line.startswith('/_') for line in lines)  # hidden topics only on request
    plain = listed('', {STATES, SAIP})
    assert not any(' ' in line for line in plain)

    def agreed() -> bool:
        """-c counts what a listing shows. Each is a fresh process whose discovery may still
        be finding topics (one CI run listed 3 and then counted 4), so until the two agree."""
        names = listed('', {STATES, SAIP})
        return int(ros2('topic', 'list', '-c').stdout) == len(names)

    wait_until(agreed, 'ros2 topic list -c to count what ros2 topic list shows', 90.0)


@pytest.mark.usefixtures('publishers')
def test_info_counts_the_endpoints_and_verbose_shows_each(
    capsys: pytest.CaptureFixture[str],
) -> None:
    result = ros2('topic', 'info', STATES)
    assert (result.returncode, result.stdout) == (0, (
        'Type: sensor_msgs/msg/JointState\nPublisher count: 1\nSubscription count: 0\n'
    )), result.stderr
    verbose = ros2('topic', 'info', '-v', STATES).stdout
    assert verbose.startswith('Type: sensor_msgs/msg/JointState\n\nPublisher count: 1\n\n')
    assert 'Node name: probe_pub\n' in verbose
    assert 'Endpoint type: PUBLISHER\n' in verbose
    assert '  Reliability: RELIABLE\n' in verbose
    missing = ros2_here(capsys, 'topic', 'info', '/no_such_topic', '--spin-time', '0.2')
    assert missing == (1, '', "Unknown topic '/no_such_topic'\n")


@pytest.mark.usefixtures('publishers')
def test_echo_once_prints_the_message_content_as_yaml() -> None:
    result = ros2('topic', 'echo', '--once', STATES)
    assert result.returncode == 0, result.stderr
    messages = echoed(result.stdout)
    assert len(messages) == 1
    assert yaml.safe_load(messages[0]) == STATE_VALUES
    typed = ros2('topic', 'echo', '--once', STATES, 'sensor_msgs/msg/JointState')
    assert typed.stdout == result.stdout


@pytest.mark.usefixtures('publishers')
def test_echo_field_prints_that_field_as_ros2cli() -> None:
    # a non-message field is printed as Python prints it, exactly as ros2cli does
    position = ros2('topic', 'echo', '--once', STATES, '--field', 'position')
    assert position.stdout == "array('d', [0.5, -1.25])\n---\n", position.stderr
    frame = ros2('topic', 'echo', '--once', STATES, '--field', 'header.frame_id')
    assert frame.stdout == 'lwr_base_link\n---\n'
    stamp = ros2('topic', 'echo', '--once', STATES, '--field', 'header.stamp')
    assert stamp.stdout == 'sec: 3\nnanosec: 5\n---\n'
    e_max = ros2('topic', 'echo', '--once', SAIP, '--field', 'e_max')
    assert e_max.stdout == '1.5\n---\n'
    wrong = ros2('topic', 'echo', '--once', STATES, '--field', 'header.frame')
    assert wrong.returncode == 1
    assert wrong.stderr.startswith("Invalid field 'header.frame': ")


@pytest.mark.usefixtures('publishers')
def test_echo_no_arr_replaces_arrays_by_their_type_and_length() -> None:
    result = ros2('topic', 'echo', '--once', '--no-arr', SAIP)
    fields = yaml.safe_load(echoed(result.stdout)[0])
    assert fields['e_max'] == 1.5
    assert fields['name'] == '<sequence type: string, length: 1>'
    assert fields['tank_energy'] == '<sequence type: double, length: 1>'
    assert not any(isinstance(v, list) for v in fields.values())


def test_echo_of_an_unknown_topic_without_a_type_fails(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert ros2_here(capsys, 'topic', 'echo', '/nobody_publishes', '--spin-time', '0.2') == (
        1, '', 'Could not determine the type for the passed topic\n')


@pytest.mark.usefixtures('publishers')
def test_hz_reports_a_rate_consistent_with_its_gaps(tmp_path: Path) -> None:
    with ProcessGroup(tmp_path) as procs:
        hz = procs.start('hz', ros2_argv('topic', 'hz', STATES))
        wait_until(lambda: hz.output().count('average rate:') >= 2, 'two hz reports', 30.0)
        hz.send(signal.SIGINT)
        assert hz.wait() == 0, hz.output()
    reports = re.findall(r'average rate: (\d+\.\d{3})\n\tmin: (\d+\.\d{3})s max: (\d+\.\d{3})s '
                         r'std dev: (\d+\.\d{5})s window: (\d+)\n', hz.output())
    assert len(reports) >= 2, hz.output()
    for rate, low, high, _std, window in (map(float, r) for r in reports):
        assert window >= 2
        # the mean gap lies between the shortest and the longest (3-decimal rounding aside)
        assert low - 5e-4 <= 1.0 / rate <= high + 5e-4
        assert 0 < rate <= 1.5 * PUB_RATE_HZ  # never faster than what is published


def receive(graph: GraphProbe, topic: str, count: int, publish: list[str], tmp_path: Path
            ) -> tuple[list[PoseStamped], str]:
    """Subscribe in this process, run `ros2 topic pub ...` to completion, and return the
    messages received (waiting for count of them) and pub's output."""
    node = graph.node
    assert node is not None
    received: list[PoseStamped] = []
    node.create_subscription(PoseStamped, topic, received.append, 10)
    executor = SingleThreadedExecutor(context=graph.context)
    executor.add_node(node)
    with ProcessGroup(tmp_path) as procs:
        pub = procs.start('pub', ros2_argv('topic', 'pub', *publish))
        deadline = time.monotonic() + 30.0
        while len(received) < count and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert pub.wait(timeout_s=30.0) == 0, pub.output()
    for _ in range(5):  # nothing more arrives after pub exited
        executor.spin_once(timeout_sec=0.05)
    executor.remove_node(node)
    return received, pub.output()


def test_pub_once_sends_the_yaml_values_and_stamps_auto_headers(tmp_path: Path) -> None:
    values = ('{header: auto, pose: {position: {x: 0.45, y: -0.2, z: 0.45}, '
              'orientation: {x: 0.0, y: 1.0, z: 0.0, w: 0.0}}}')
    with GraphProbe() as graph:
        received, output = receive(graph, '/probe/target', 1, [
            '--once', '/probe/target', 'geometry_msgs/msg/PoseStamped', values], tmp_path)
    assert len(received) == 1
    pose = received[0].pose
    assert (pose.position.x, pose.position.y, pose.position.z) == (0.45, -0.2, 0.45)
    assert (pose.orientation.x, pose.orientation.y, pose.orientation.w) == (0.0, 1.0, 0.0)
    stamp = received[0].header.stamp
    assert stamp.sec > 0  # `auto`: stamped with the publisher's clock
    assert output.splitlines()[:3] == [
        'Waiting for at least 1 matching subscription(s)...',
        'publisher: beginning loop',
        f'publishing #1: {received[0]!r}',
    ]


def test_pub_times_sends_exactly_that_many(tmp_path: Path) -> None:
    with GraphProbe() as graph:
        received, output = receive(graph, '/probe/counted', 3, [
            '-t', '3', '-r', '50', '/probe/counted', 'geometry_msgs/msg/PoseStamped',
            '{header: {frame_id: lwr_base_link}}'], tmp_path)
    assert [m.header.frame_id for m in received] == ['lwr_base_link'] * 3
    assert [line.split(':')[0] for line in output.splitlines() if line.startswith('publishing')
            ] == ['publishing #1', 'publishing #2', 'publishing #3']


@pytest.mark.parametrize(('args', 'error'), [
    (('/x', 'std_msgs/msg/Float64', '[1.0]'),
     'The passed value needs to be a dictionary in YAML format'),
    (('/x', 'std_msgs/msg/Float64', '{dat: 1.0}'),
     'Failed to populate field: dat: no such field in std_msgs/msg/Float64 (fields: data)'),
    (('/x', 'std_msgs/msg/Float64', '{data: fast}'),
     "Failed to populate field: data: expected double, got 'fast'"),
    (('/x', 'std_msgs/Float6', '{}'), "no Python class for 'std_msgs/msg/Float6'"),
])
def test_pub_refuses_values_that_do_not_fit_before_publishing(
    capsys: pytest.CaptureFixture[str], args: tuple[str, ...], error: str
) -> None:
    code, out, err = ros2_here(capsys, 'topic', 'pub', '--once', *args)
    assert code == 1
    assert err.startswith(error), err
    assert 'publishing' not in out
