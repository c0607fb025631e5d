"""Tests of the embedded `ros2` shim (tools/ros2.py) against real processes.

Why: documented commands (`ros2 run`, `ros2 param get/set`, `ros2 bag info`; `ros2 topic` in
test_ros2_topic.py) must behave
as with ros2cli: same output lines, failures reported with their reason and a non-zero exit.
Run as a script, this file is the node with declared parameters that the tests query.
"""

from __future__ import annotations

import os
import signal
import sys
from typing import TYPE_CHECKING

import pytest
import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from std_srvs.srv import SetBool

from saip_tools.record import BAG_VERSION, node_name
from support.rosproc import PYTHON_M, REPO_ROOT, GraphProbe, ProcessGroup, run_command

if TYPE_CHECKING:
    import subprocess
    from collections.abc import Iterator
    from pathlib import Path

PARAM_NODE = 'shim_param_node'
GAIN_RANGE = FloatingPointRange(from_value=0.0, to_value=10.0, step=0.0)


def toggled(request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
    response.success, response.message = request.data, f'data was {request.data}'
    return response


def param_node_main() -> None:
    """A node declaring ranged doubles 'gain' (only read by tests) and 'limit', and 'weights',
    and serving '~/toggle' (std_srvs/SetBool: success = data)."""
    rclpy.init()
    node = rclpy.create_node(PARAM_NODE)
    node.create_service(SetBool, '~/toggle', toggled)
    for name in ('gain', 'limit'):
        node.declare_parameter(
            name, 5.0, ParameterDescriptor(description=f'test {name}',
                                           floating_point_range=[GAIN_RANGE])
        )
    node.declare_parameter('weights', [0.5, 0.5])
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def ros2(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """Run `python -m tools.ros2 ARGS` in the isolated environment."""
    return run_command([*PYTHON_M, 'tools.ros2', *args], env=env)


@pytest.fixture(scope='module')
def param_node(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The parameter node, running, with its parameter services discovered."""
    with ProcessGroup(tmp_path_factory.mktemp('param_node')) as procs, GraphProbe() as graph:
        procs.start('param_node', [sys.executable, __file__])
        graph.wait_for_service(f'/{PARAM_NODE}/set_parameters')
        yield PARAM_NODE


def test_service_call_prints_the_request_and_the_response_as_ros2cli(param_node: str) -> None:
    result = ros2('service', 'call', f'/{param_node}/toggle', 'std_srvs/srv/SetBool',
                  '{data: true}')
    assert result.returncode == 0, result.stderr
    assert result.stdout.removeprefix('waiting for service to become available...\n') == (
        'requester: making request: std_srvs.srv.SetBool_Request(data=True)\n\n'
        'response:\n'
        "std_srvs.srv.SetBool_Response(success=True, message='data was True')\n\n")
    unknown = ros2('service', 'call', f'/{param_node}/toggle', 'std_srvs/srv/SetBool',
                   '{dat: true}')
    assert unknown.returncode == 1 and unknown.stderr.startswith('Failed to populate field: dat')
    absent = ros2('service', 'call', '/nobody/serves', 'std_srvs/srv/Trigger', '--timeout', '0.5')
    assert absent.returncode == 1
    assert absent.stderr == 'service /nobody/serves not available after 0.5 s\n'


def test_param_get_prints_the_declared_double(param_node: str) -> None:
    result = ros2('param', 'get', param_node, 'gain')
    assert (result.returncode, result.stdout) == (0, 'Double value is: 5.0\n'), result.stderr


def test_param_set_changes_the_value(param_node: str) -> None:
    result = ros2('param', 'set', f'/{param_node}', 'limit', '7.5')
    assert (result.returncode, result.stdout) == (0, 'Set parameter successful\n'), result.stderr
    assert ros2('param', 'get', param_node, 'limit').stdout == 'Double value is: 7.5\n'


def test_param_set_parses_yaml_lists(param_node: str) -> None:
    assert ros2('param', 'set', param_node, 'weights', '[1.0, 2.0]').returncode == 0
    result = ros2('param', 'get', param_node, 'weights')
    assert result.stdout == "Double values are: array('d', [1.0, 2.0])\n"


def test_param_set_out_of_range_fails_with_the_reason(param_node: str) -> None:
    before = ros2('param', 'get', param_node, 'limit').stdout
    result = ros2('param', 'set', param_node, 'limit', '20.0')
    assert result.returncode == 1
    assert result.stdout == ''
    assert result.stderr.startswith('Setting parameter failed: ')
    assert 'range' in result.stderr
    assert ros2('param', 'get', param_node, 'limit').stdout == before


def test_param_list_and_describe(param_node: str) -> None:
    listed = ros2('param', 'list', param_node).stdout.splitlines()
    assert {'  gain', '  limit', '  weights', '  use_sim_time'} <= set(listed)
    assert listed == sorted(listed)
    described = ros2('param', 'describe', param_node, 'gain').stdout.splitlines()
    assert described == [
        'Parameter name: gain',
        '  Type: double',
        '  Description: test gain',
        '  Constraints:',
        '    Min value: 0.0',
        '    Max value: 10.0',
    ]


def test_param_get_of_a_missing_node_fails() -> None:
    result = ros2('param', 'get', 'no_such_node', 'gain', '--timeout', '1')
    assert (result.returncode, result.stderr) == (1, 'Node not found\n')


def test_run_of_a_missing_executable_or_package_fails_clearly() -> None:
    missing_exe = ros2('run', 'std_msgs', 'no_such_exe')
    assert missing_exe.returncode == 1
    assert missing_exe.stderr.startswith('No executable found')
    assert 'lib/std_msgs/no_such_exe' in missing_exe.stderr
    missing_pkg = ros2('run', 'no_such_pkg', 'talker')
    assert (missing_pkg.returncode, missing_pkg.stderr) == (1, "Package 'no_such_pkg' not found\n")


def fake_package(prefix: Path) -> None:
    """An ament prefix with package 'fakepkg' whose executable prints its pid and arguments."""
    (prefix / 'share/ament_index/resource_index/packages').mkdir(parents=True)
    (prefix / 'share/ament_index/resource_index/packages/fakepkg').touch()
    exe = prefix / 'lib/fakepkg/hello'
    exe.parent.mkdir(parents=True)
    exe.write_text('#!/bin/sh\necho "pid=$$"\nfor a in "$@"; do echo "arg=$a"; done\nexit 3\n')
    exe.chmod(0o755)


def test_run_through_the_wrapper_execs_the_executable_with_all_arguments(tmp_path: Path) -> None:
    fake_package(tmp_path / 'prefix')
    env = {
        'AMENT_PREFIX_PATH': os.pathsep.join([str(tmp_path / 'prefix'),
                                              os.environ.get('AMENT_PREFIX_PATH', '')]),
        'PATH': os.pathsep.join([os.path.dirname(sys.executable), os.environ['PATH']]),
    }
    argv = [str(REPO_ROOT / 'tools/bin/ros2'), 'run', 'fakepkg', 'hello', 'a b',
            '--ros-args', '-p', 'gain:=2.0']
    with ProcessGroup(tmp_path) as procs:
        process = procs.start('hello', argv, env=env)
        assert process.wait() == 3
    assert process.output().splitlines() == [
        f'pid={process.pid}', 'arg=a b', 'arg=--ros-args', 'arg=-p', 'arg=gain:=2.0',
    ]


def test_unknown_verb_names_the_shim_and_its_verbs() -> None:
    result = ros2('launch', 'saip_controller', 'demo.launch.py')
    assert result.returncode == 2
    assert 'unknown verb: launch' in result.stderr
    assert 'embedded' in result.stderr
    for verb in ('run PKG EXE', 'param get', 'param set', 'bag record', 'bag info', 'topic list',
                 'topic echo', 'topic hz', 'topic pub', 'topic info'):
        assert verb in result.stderr


@pytest.mark.parametrize('stop', [signal.SIGINT, signal.SIGTERM])
def test_bag_record_through_the_wrapper_finalises_on_signal(
    tmp_path: Path, stop: signal.Signals
) -> None:
    env = {'PATH': os.pathsep.join([os.path.dirname(sys.executable), os.environ['PATH']])}
    argv = [str(REPO_ROOT / 'tools/bin/ros2'), 'bag', 'record', '-o', str(tmp_path / 'bag'),
            '/chatter']
    with ProcessGroup(tmp_path) as procs, GraphProbe() as graph:
        recorder = procs.start('recorder', argv, env=env)
        graph.wait_for_node(node_name(recorder.pid))
        recorder.send(stop)
        assert recorder.wait() == 0, recorder.output()
    assert (tmp_path / 'bag' / 'metadata.yaml').exists()
    assert '/chatter: never discovered' in recorder.output()


def test_bag_info_shows_counts_and_types(tmp_path: Path) -> None:
    typestore = get_typestore(Stores.ROS2_JAZZY)
    string = typestore.types['std_msgs/msg/String']
    bag = tmp_path / 'bag'
    with Writer(bag, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection('/chatter', 'std_msgs/msg/String', typestore=typestore)
        for i in range(3):
            writer.write(conn, 10**9 * (i + 1), typestore.serialize_cdr(string(f'{i}'),
                                                                       'std_msgs/msg/String'))
    result = ros2('bag', 'info', str(bag))
    assert result.returncode == 0, result.stderr
    assert 'Duration:          2.000000000s' in result.stdout
    assert 'Messages:          3' in result.stdout
    assert ('Topic: /chatter | Type: std_msgs/msg/String | Count: 3 | '
            'Serialization Format: cdr') in result.stdout


if __name__ == '__main__':
    param_node_main()
