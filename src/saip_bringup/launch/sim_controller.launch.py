"""lwr_sim and saip_controller with the parameters of `make demo`, in real time.

    ros2 launch saip_bringup sim_controller.launch.py [scenario:=FILE] [link:=LINK]

``scenario``: the scenario whose ``sim:`` and ``controller:`` parameters the nodes get
(default: the installed config/demo.yaml); its events are not played (saip_bringup.demo_set).
``link``: ``dds`` (default), ``fri_udp`` (the simulator as the KRC of FRI 1.0 over UDP, and
lwr_fri as the remote side) or ``fri_udp_direct`` (the controller as the remote side).
Every process it starts gets ``FASTRTPS_DEFAULT_PROFILES_FILE``: the caller's, else the
installed config/fastdds.xml (README "The Fast DDS profile"), as env.sh gives it.
"""

import os
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchContext, LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from saip_bringup.demo_set import LINKS, PROFILES_VARIABLE, demo_set, fastdds_profile


def _nodes(context: LaunchContext) -> list[Node]:
    nodes = demo_set(Path(LaunchConfiguration("scenario").perform(context)),
                     LaunchConfiguration("link").perform(context))
    remote = [] if nodes.remote is None else [
        Node(package="lwr_fri", executable="lwr_fri", name="lwr_fri",
             parameters=[nodes.remote], output="screen")]
    return [*remote,
        Node(package="lwr_sim", executable="lwr_sim", name="lwr_sim",
             parameters=[nodes.sim], output="screen"),
        Node(package="saip_controller", executable="saip_controller", name="saip_controller",
             parameters=[nodes.controller], output="screen"),
    ]


def generate_launch_description() -> LaunchDescription:
    share = Path(get_package_share_directory("saip_bringup"))
    return LaunchDescription([
        SetEnvironmentVariable(PROFILES_VARIABLE, fastdds_profile(os.environ, share)),
        DeclareLaunchArgument(
            "scenario", default_value=str(share / "config" / "demo.yaml"),
            description="scenario file whose sim: and controller: parameters the nodes get"),
        DeclareLaunchArgument(
            "link", default_value="dds", choices=list(LINKS),
            description="the loop's link: ROS topics, FRI 1.0 over UDP through lwr_fri, or "
                        "FRI 1.0 answered by the controller itself"),
        OpaqueFunction(function=_nodes),
    ])
