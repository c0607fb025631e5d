"""`sim_controller.launch.py` and ``ros2 bag record`` of the topics `make demo` records.

    ros2 launch saip_bringup sim_controller_recorder.launch.py [scenario:=FILE] [link:=LINK]
        [bag:=DIR]

The recorder is rosbag2's own (``ros2 bag record -s mcap``), a process of its own as in
`make demo`; in the embedded environment the same command line reaches the project's
stand-in recorder. ``bag``: the bag directory (must not exist; default: rosbag2's
timestamped name in the working directory); ``scenario`` and ``link`` as in
sim_controller.launch.py.
Every process it starts gets ``FASTRTPS_DEFAULT_PROFILES_FILE``: the caller's, else the
installed config/fastdds.xml (README "The Fast DDS profile"), as env.sh gives it.
"""

import os
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchContext, LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    ExecuteProcess,
    IncludeLaunchDescription,
    OpaqueFunction,
    SetEnvironmentVariable,
)
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration

from saip_bringup.demo_set import LINKS, PROFILES_VARIABLE, demo_set, fastdds_profile


def _recorder(context: LaunchContext) -> list[ExecuteProcess]:
    nodes = demo_set(Path(LaunchConfiguration("scenario").perform(context)))
    bag = LaunchConfiguration("bag").perform(context)
    output = ["-o", bag] if bag else []
    return [ExecuteProcess(cmd=["ros2", "bag", "record", "-s", "mcap", "--use-sim-time", *output,
                                *nodes.topics],
                           name="recorder", output="screen")]


def generate_launch_description() -> LaunchDescription:
    share = Path(get_package_share_directory("saip_bringup"))
    scenario, link = LaunchConfiguration("scenario"), LaunchConfiguration("link")
    return LaunchDescription([
        SetEnvironmentVariable(PROFILES_VARIABLE, fastdds_profile(os.environ, share)),
        DeclareLaunchArgument(
            "scenario", default_value=str(share / "config" / "demo.yaml"),
            description="scenario file whose sim: and controller: parameters the nodes get"),
        DeclareLaunchArgument(
            "link", default_value="dds", choices=list(LINKS),
            description="the loop's link, as sim_controller.launch.py takes it"),
        DeclareLaunchArgument(
            "bag", default_value="", description="bag directory; empty: rosbag2's default"),
        IncludeLaunchDescription(
            PythonLaunchDescriptionSource(str(share / "launch" / "sim_controller.launch.py")),
            launch_arguments={"scenario": scenario, "link": link}.items()),
        OpaqueFunction(function=_recorder),
    ])
