"""ament_python package: launch files for a system ROS, the parameter files they use and the
Fast DDS profile (config/fastdds.xml).

``config`` is a link to the repository's ``config/`` (one copy of every parameter file, the
tools in the source tree read it there); the files are installed to share/saip_bringup/config.
"""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "saip_bringup"
HERE = Path(__file__).resolve().parent


def _files(pattern: str) -> list[str]:
    return sorted(str(p.relative_to(HERE)) for p in HERE.glob(pattern) if p.is_file())


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", _files("launch/*.launch.py")),
        (f"share/{PACKAGE}/config", _files("config/*.yaml") + _files("config/*.xml")),
        (f"share/{PACKAGE}/config/experiments", _files("config/experiments/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="SAIP developers",
    maintainer_email="saip-dev@example.org",
    description="Launch files (system ROS) and parameter files of the SAIP demo",
    license="Apache-2.0",
)
