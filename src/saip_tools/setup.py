"""ament_python package: the project's ROS tools (bag recorder, lossy link relay)."""

from setuptools import find_packages, setup

PACKAGE = "saip_tools"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="SAIP developers",
    maintainer_email="saip-dev@example.org",
    description="Tools for the SAIP workspace: a rosbag2 recorder, a lossy link relay and "
                "setpoint senders",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "record = saip_tools.record:main",
            "lossy_relay = saip_tools.lossy_relay:main",
            "send_pose = saip_tools.send_setpoint:send_pose_main",
            "send_joints = saip_tools.send_setpoint:send_joints_main",
        ],
    },
)
