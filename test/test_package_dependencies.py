"""Every package declares in its package.xml the packages its code imports.

Why: on a system ROS, rosdep installs and colcon orders by package.xml alone; an import that is
not declared works here (everything is installed) and fails on a fresh machine. One such import
(saip_tools of saip_common) went unnoticed until a read of the whole tree.
"""

from __future__ import annotations

import ast
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from support.rosproc import REPO_ROOT

SRC = REPO_ROOT / "src"
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / "package.xml").is_file())
# ROS packages imported by Python name besides this workspace's and the interface packages; the
# rest of what is imported is the standard library or wheels (requirements.lock pins them).
ROS_NAMES = ("rclpy", "launch", "launch_ros", "ament_index_python")


def imported(files: list[Path]) -> set[str]:
    """Top-level names of the absolute imports in ``files``."""
    names: set[str] = set()
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names


def ros_packages(names: set[str], own: str) -> set[str]:
    """The names that are ROS packages: this workspace's and the interface packages."""
    return {n for n in names - {own} if n in PACKAGES or n in ROS_NAMES
            or n.endswith(("_msgs", "_srvs", "_interfaces"))}


def declared(package: str, kinds: tuple[str, ...]) -> set[str]:
    root = ET.parse(SRC / package / "package.xml").getroot()
    return {e.text.strip() for e in root if e.tag in kinds and e.text}


@pytest.mark.parametrize("package", PACKAGES)
def test_the_code_declares_what_it_imports_to_run(package: str) -> None:
    code = [f for f in (SRC / package).rglob("*.py") if "test" not in f.relative_to(SRC).parts]
    missing = ros_packages(imported(code), package) - declared(package, ("depend", "exec_depend"))
    assert not missing, f"{package}/package.xml: add <exec_depend> for {sorted(missing)}"


@pytest.mark.parametrize("package", PACKAGES)
def test_the_tests_declare_what_they_import(package: str) -> None:
    tests = sorted((SRC / package / "test").rglob("*.py"))
    missing = ros_packages(imported(tests), package) - declared(
        package, ("depend", "exec_depend", "test_depend"))
    assert not missing, f"{package}/package.xml: add <test_depend> for {sorted(missing)}"
