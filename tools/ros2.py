"""A ``ros2`` command stand-in for the embedded environment (ROS 2 Jazzy from PyPI wheels).

Why: the wheels have no ros2cli, yet the project documents ``ros2 run``, ``ros2 param`` and
``ros2 bag`` commands. With ``tools/bin`` on PATH (env.sh does it in embedded mode) the same
command lines work; a system ROS keeps its real ``ros2``. Only these verbs exist::

    ros2 run PKG EXE [ARGS...]            exec <prefix>/lib/PKG/EXE, as ros2run finds it
    ros2 param get NODE NAME              "Double value is: 5.0" ...
    ros2 param set NODE NAME VALUE        VALUE parsed as YAML, like ros2param
    ros2 param list NODE
    ros2 param describe NODE NAME...
    ros2 bag record ...                   saip_tools record (ros2 run saip_tools record -h)
    ros2 bag info PATH                    rosbags' view of a bag
    ros2 topic list|info|echo|hz|pub ...  tools.ros2_topic (its docstring lists the options)
    ros2 service call NAME TYPE [VALUES]  tools.ros2_service

Messages follow ros2cli's. One deliberate difference: a failed ``param set`` exits 1 (ros2cli
prints the failure to stderr but exits 0), so scripts should check the printed result to
behave the same in both environments.
"""

from __future__ import annotations

import argparse
import os
import sys
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import rclpy
from ament_index_python.packages import PackageNotFoundError, get_package_prefix
from rcl_interfaces.msg import Parameter, ParameterType
from rclpy.parameter import get_parameter_value
from rclpy.parameter_client import AsyncParameterClient
from rosbags.rosbag2 import Reader

from saip_tools.record import main as record_main
from tools.ros2_service import ServiceError
from tools.ros2_service import service as service_main
from tools.ros2_topic import TopicError
from tools.ros2_topic import topic as topic_main

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    from rcl_interfaces.msg import ParameterDescriptor, ParameterValue
    from rclpy.node import Node
    from rclpy.task import Future

USAGE = """\
usage: ros2 <verb> ... (embedded-environment shim: tools/ros2.py)
verbs:
  run PKG EXE [ARGS...]
  param get NODE NAME | param set NODE NAME VALUE | param list NODE
  param describe NODE NAME...
  bag record (TOPIC... | -a) [-o OUT] [-s mcap|sqlite3] [--use-sim-time] | bag info PATH
  topic list [-t] [-c] | topic info TOPIC [-v]
  topic echo TOPIC [TYPE] [--once] [--field F] [--no-arr] [--no-str] [-l N | -f] [--flow-style]
  topic hz TOPIC [-w WINDOW] | topic pub TOPIC TYPE [VALUES] [-r RATE] [-1 | -t N] [-w N]
  service call SERVICE TYPE [VALUES] [--timeout S]
Other ros2 verbs need a system ROS 2 installation."""
EXIT_FAILURE = 1
EXIT_USAGE = 2


class ShimError(Exception):
    """A command failed; the message is printed to stderr, as ros2cli does."""


class UsageError(ShimError):
    """The command line is not one the shim knows."""


# --- run -----------------------------------------------------------------------------------


def find_executable(package: str, executable: str) -> Path:
    """<prefix>/lib/<package>/<executable>, the prefix found through AMENT_PREFIX_PATH."""
    try:
        prefix = get_package_prefix(package)
    except PackageNotFoundError:
        msg = f"Package '{package}' not found"
        raise ShimError(msg) from None
    path = Path(prefix) / 'lib' / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        msg = f'No executable found (no executable file {path})'
        raise ShimError(msg)
    return path


def run(argv: Sequence[str]) -> int:
    """Replace this process by the executable, passing every remaining argument unchanged."""
    if len(argv) < 2:
        msg = 'usage: ros2 run PKG EXE [ARGS...]'
        raise UsageError(msg)
    path = find_executable(argv[0], argv[1])
    os.execv(path, [str(path), *argv[2:]])
    return EXIT_FAILURE  # not reached: execv returns only by raising


# --- param ---------------------------------------------------------------------------------


def absolute_node_name(name: str) -> str:
    """'talker' -> '/talker', as ros2node does."""
    return name if name.startswith('/') else f'/{name}'


def call(node: Node, future: Future, timeout_s: float) -> Any:
    """Spin until future is done; its result (a service response), or a ShimError."""
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout_s)
    if not future.done():
        msg = f'no response from the parameter service within {timeout_s} s'
        raise ShimError(msg)
    result = future.result()
    if result is None:
        msg = f'Exception while calling service: {future.exception()}'
        raise ShimError(msg)
    return result


def with_parameter_client(
    node_name: str, timeout_s: float, action: Callable[[Node, AsyncParameterClient], int]
) -> int:
    """Run action with a parameter client of node_name on a short-lived hidden node."""
    rclpy.init()
    try:
        node = rclpy.create_node(
            f'_ros2_shim_{os.getpid()}', start_parameter_services=False, enable_rosout=False
        )
        client = AsyncParameterClient(node, absolute_node_name(node_name))
        if not client.wait_for_services(timeout_sec=timeout_s):
            msg = 'Node not found'
            raise ShimError(msg)
        return action(node, client)
    finally:
        rclpy.try_shutdown()


def value_label(value: ParameterValue) -> tuple[str, object]:
    """ros2param get's label and value for a ParameterValue."""
    labels = {
        ParameterType.PARAMETER_BOOL: ('Boolean value is:', 'bool_value'),
        ParameterType.PARAMETER_INTEGER: ('Integer value is:', 'integer_value'),
        ParameterType.PARAMETER_DOUBLE: ('Double value is:', 'double_value'),
        ParameterType.PARAMETER_STRING: ('String value is:', 'string_value'),
        ParameterType.PARAMETER_BYTE_ARRAY: ('Byte values are:', 'byte_array_value'),
        ParameterType.PARAMETER_BOOL_ARRAY: ('Boolean values are:', 'bool_array_value'),
        ParameterType.PARAMETER_INTEGER_ARRAY: ('Integer values are:', 'integer_array_value'),
        ParameterType.PARAMETER_DOUBLE_ARRAY: ('Double values are:', 'double_array_value'),
        ParameterType.PARAMETER_STRING_ARRAY: ('String values are:', 'string_array_value'),
    }
    kind = value.type
    if kind not in labels:
        msg = f"Unknown parameter type '{kind}'"
        raise ShimError(msg)
    label, field = labels[kind]
    return label, getattr(value, field)


def param_get(args: argparse.Namespace) -> int:
    """Print one parameter's value as ros2 param get does."""
    def action(node: Node, client: AsyncParameterClient) -> int:
        response = call(node, client.get_parameters([args.name]), args.timeout)
        values = response.values
        if not values:
            msg = 'Parameter not set'
            raise ShimError(msg)
        if values[0].type == ParameterType.PARAMETER_NOT_SET:
            print('Parameter not set.')
        else:
            print(*value_label(values[0]))
        return 0

    return with_parameter_client(args.node, args.timeout, action)


def param_set(args: argparse.Namespace) -> int:
    """Set one parameter from a YAML-parsed string; print the result as ros2 param set does."""
    parameter = Parameter(name=args.name, value=get_parameter_value(string_value=args.value))

    def action(node: Node, client: AsyncParameterClient) -> int:
        response = call(node, client.set_parameters([parameter]), args.timeout)
        result = response.results[0]
        suffix = f': {result.reason}' if result.reason else ''
        if result.successful:
            print(f'Set parameter successful{suffix}')
            return 0
        print(f'Setting parameter failed{suffix}', file=sys.stderr)
        return EXIT_FAILURE

    return with_parameter_client(args.node, args.timeout, action)


def param_list(args: argparse.Namespace) -> int:
    """Print the node's parameter names, sorted and indented, as ros2 param list NODE does."""

    def action(node: Node, client: AsyncParameterClient) -> int:
        response = call(node, client.list_parameters(), args.timeout)
        for name in sorted(response.result.names):
            print(f'  {name}')
        return 0

    return with_parameter_client(args.node, args.timeout, action)


TYPE_NAMES = (
    'not set', 'boolean', 'integer', 'double', 'string', 'byte array', 'boolean array',
    'integer array', 'double array', 'string array',
)
"""ros2param's names of rcl_interfaces/ParameterType 0..9."""


def print_descriptor(d: ParameterDescriptor) -> None:
    """One descriptor in ros2 param describe's layout."""
    print('Parameter name:', d.name)
    print('  Type:', TYPE_NAMES[d.type])
    if d.description:
        print('  Description:', d.description)
    print('  Constraints:')
    if d.read_only:
        print('    Read only: true')
    ranges = [*d.floating_point_range, *d.integer_range]
    if ranges:
        print('    Min value:', ranges[0].from_value)
        print('    Max value:', ranges[0].to_value)
        if ranges[0].step:
            print('    Step:', ranges[0].step)
    if d.additional_constraints:
        print('    Additional constraints:', d.additional_constraints)


def param_describe(args: argparse.Namespace) -> int:
    """Print the descriptors of the named parameters."""

    def action(node: Node, client: AsyncParameterClient) -> int:
        response = call(node, client.describe_parameters(args.names), args.timeout)
        for descriptor in response.descriptors:
            print_descriptor(descriptor)
        return 0

    return with_parameter_client(args.node, args.timeout, action)


def param_parser() -> argparse.ArgumentParser:
    """Parser of `ros2 param get|set|list|describe`."""
    parser = argparse.ArgumentParser(prog='ros2 param')
    verbs = parser.add_subparsers(dest='verb', required=True)
    for verb, handler, extra in (
        ('get', param_get, ('name',)),
        ('set', param_set, ('name', 'value')),
        ('list', param_list, ()),
        ('describe', param_describe, ()),
    ):
        sub = verbs.add_parser(verb)
        sub.set_defaults(handler=handler)
        sub.add_argument('node', help='node name')
        for name in extra:
            sub.add_argument(name)
        if verb == 'describe':
            sub.add_argument('names', nargs='+', metavar='name')
        sub.add_argument(
            '--timeout', type=float, default=5.0, metavar='S',
            help='wait S seconds for the node\'s parameter services (default 5)',
        )
    return parser


def param(argv: Sequence[str]) -> int:
    """Dispatch `ros2 param ...`."""
    args = param_parser().parse_args(argv)
    return args.handler(args)


# --- bag -----------------------------------------------------------------------------------


def stamp(ns: int) -> str:
    """Nanoseconds since the epoch as ros2 bag info shows them."""
    when = datetime.fromtimestamp(ns / 1e9, tz=UTC).astimezone()
    sec, nsec = divmod(ns, 10**9)
    return f'{when:%b %d %Y %H:%M:%S}.{nsec:09d} ({sec}.{nsec:09d})'


def bag_info(path: Path) -> int:
    """Print duration, time range, message counts and types per topic of a bag."""
    if not path.exists():
        msg = f"Bag path '{path}' does not exist"
        raise ShimError(msg)
    with Reader(path) as reader:
        files = [path] if path.is_file() else sorted([*path.glob('*.mcap'), *path.glob('*.db3')])
        # rosbags' end_time and duration count one past the last message; ros2 bag info does not
        first, last = reader.start_time, reader.end_time - 1
        duration = last - first if reader.message_count else 0
        print(f'Files:             {", ".join(f.name for f in files)}')
        print(f'Duration:          {duration / 1e9:.9f}s')
        if reader.message_count:
            print(f'Start:             {stamp(first)}')
            print(f'End:               {stamp(last)}')
        print(f'Messages:          {reader.message_count}')
        print(f'ROS Distro:        {reader.ros_distro}')
        print('Topic information:')
        for conn in reader.connections:
            print(
                f'  Topic: {conn.topic} | Type: {conn.msgtype} | Count: {conn.msgcount} | '
                f'Serialization Format: {conn.ext.serialization_format}'
            )
    return 0


def bag(argv: Sequence[str]) -> int:
    """Dispatch `ros2 bag record|info`."""
    if argv[:1] == ['record']:
        return record_main(argv[1:])
    if argv[:1] == ['info'] and len(argv) == 2:
        return bag_info(Path(argv[1]))
    msg = f'unsupported: ros2 bag {" ".join(argv) or "(no verb)"}'
    raise UsageError(msg)


def topic(argv: Sequence[str]) -> int:
    """Dispatch `ros2 topic ...` (tools.ros2_topic)."""
    try:
        return topic_main(argv)
    except TopicError as err:
        raise ShimError(str(err)) from None
    except KeyboardInterrupt:  # Ctrl-C while still discovering: a quiet stop, as the verbs'
        return 0


def service(argv: Sequence[str]) -> int:
    """Dispatch `ros2 service call` (tools.ros2_service)."""
    try:
        return service_main(argv)
    except ServiceError as err:
        raise ShimError(str(err)) from None


VERBS: dict[str, Callable[[Sequence[str]], int]] = {
    'run': run, 'param': param, 'bag': bag, 'topic': topic, 'service': service,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: 0 on success, 1 when the command failed, 2 for an unknown command."""
    args = list(sys.argv[1:] if argv is None else argv)
    if args[:1] in (['-h'], ['--help']):
        print(USAGE)
        return 0
    try:
        if not args or args[0] not in VERBS:
            msg = f'unknown verb: {args[0] if args else "(none)"}'
            raise UsageError(msg)
        return VERBS[args[0]](args[1:])
    except UsageError as err:
        print(f'{err}\n{USAGE}', file=sys.stderr)
        return EXIT_USAGE
    except ShimError as err:
        print(err, file=sys.stderr)
        return EXIT_FAILURE


if __name__ == '__main__':
    sys.exit(main())
