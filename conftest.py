"""Loaded by every pytest run of this workspace: `make test`, and `colcon test` of any package.

Why here: colcon runs each package's tests from that package's directory, and pytest finds the
workspace's pyproject.toml and this file above it, so a package's own tests get the same
isolation as the cross-package ones. Before anything creates an rclpy context, the test
process takes its own ROS_DOMAIN_ID and keeps discovery on this host (`support.rosproc`),
whatever the calling shell exported; the children it starts inherit both.
"""

from __future__ import annotations

from saip_experiments.processes import clean_stale_shared_memory
from support.rosproc import isolate_this_process


def pytest_configure() -> None:
    """Isolate this test process's ROS graph (test/support/rosproc.py); remove what killed Fast
    DDS processes of earlier runs left in shared memory (a leftover port keeps its capacity)."""
    isolate_this_process()
    clean_stale_shared_memory()
