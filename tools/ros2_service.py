"""``ros2 service call`` of the embedded ``ros2`` stand-in (tools/ros2.py).

Why: the nodes offer services (``/lwr_sim/pause``, ``/saip_controller/reset_tanks``, ...) that
the README calls with ros2cli's command line; the wheels have no ros2cli. Output as ros2cli's
``ros2 service call`` prints it: the request and the response as Python shows them. Like
ros2cli it waits for the service as long as it takes, unless ``--timeout`` says otherwise.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import TYPE_CHECKING, Any

import rclpy

from saip_tools.record import TypeResolutionError, import_message_class
from tools.message_yaml import MessageFieldError, set_message_fields
from tools.ros2_topic import TopicError, parse_values

if TYPE_CHECKING:
    from collections.abc import Sequence

WAIT_STEP_S = 0.1  # how often the wait for the service looks at the clock


class ServiceError(Exception):
    """The call failed; the message is printed to stderr, as ros2cli does."""


def service_class(srvtype: str) -> Any:
    """The generated class of 'pkg/srv/Name' (or 'pkg/Name'), with Request and Response."""
    parts = srvtype.split('/')
    if len(parts) == 2:  # ros2cli accepts the short form
        parts = [parts[0], 'srv', parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] != 'srv':
        msg = 'The passed service type is invalid'
        raise ServiceError(msg)
    try:
        srv = import_message_class('/'.join(parts))
    except TypeResolutionError:
        msg = 'The passed service type is invalid'
        raise ServiceError(msg) from None
    if not (hasattr(srv, 'Request') and hasattr(srv, 'Response')):
        msg = 'The passed type is not a service'
        raise ServiceError(msg)
    return srv


def service_call(args: argparse.Namespace) -> int:
    """Fill the request from the YAML values, call once, print request and response."""
    srv = service_class(args.service_type)
    request = srv.Request()
    try:
        set_message_fields(request, parse_values(args.values))
    except (MessageFieldError, TopicError) as err:
        msg = f'Failed to populate field: {err}'
        raise ServiceError(msg) from None
    rclpy.init()
    try:
        node = rclpy.create_node(f'_ros2cli_requester_{os.getpid()}', enable_rosout=False)
        client = node.create_client(srv, args.service_name)
        if not client.service_is_ready():
            print('waiting for service to become available...', flush=True)
            give_up = None if args.timeout is None else time.monotonic() + args.timeout
            while not client.wait_for_service(timeout_sec=WAIT_STEP_S):
                if give_up is not None and time.monotonic() >= give_up:
                    msg = f'service {args.service_name} not available after {args.timeout:g} s'
                    raise ServiceError(msg)
        print(f'requester: making request: {request!r}\n', flush=True)
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=args.timeout)
        if not future.done():
            msg = f'no response from {args.service_name} within {args.timeout:g} s'
            raise ServiceError(msg)
        if future.result() is None:
            msg = f'Exception while calling service: {future.exception()!r}'
            raise ServiceError(msg)
        print(f'response:\n{future.result()!r}\n', flush=True)
        return 0
    finally:
        rclpy.try_shutdown()


def service_parser() -> argparse.ArgumentParser:
    """Parser of `ros2 service call`."""
    parser = argparse.ArgumentParser(prog='ros2 service')
    verbs = parser.add_subparsers(dest='verb', required=True)
    call = verbs.add_parser('call', help='call a service once')
    call.add_argument('service_name', help="e.g. '/saip_controller/reset_tanks'")
    call.add_argument('service_type', help="e.g. 'std_srvs/srv/Trigger'")
    call.add_argument('values', nargs='?', default='{}',
                      help="the request's fields in YAML (default: all default values)")
    call.add_argument('--timeout', type=float, default=None, metavar='S',
                      help='give up after S seconds of waiting for the service or its '
                           'response (default: wait as long as it takes, as ros2cli)')
    return parser


def service(argv: Sequence[str]) -> int:
    """Dispatch `ros2 service ...`."""
    return service_call(service_parser().parse_args(argv))
