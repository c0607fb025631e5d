"""Loaded by every pytest run of this workspace: `make test`, and `colcon test` of any package.

Why here: colcon runs each package's tests from that package's directory, and pytest finds the
workspace's pyproject.toml and this file above it, so a package's own tests get the same
isolation as the cross-package ones. Before anything creates an rclpy context, the test
process takes its own ROS_DOMAIN_ID and keeps discovery on this host (`rosproc`), whatever the
calling shell exported; the children it starts inherit both.
"""

from __future__ import annotations

import sys
from pathlib import Path

# The test support imports `harness` from the workspace root, also where the shell did not
# put it on PYTHONPATH (env.sh does). Appended, not prepended: a package's own test modules,
# its `conftest` included, stay first.
ROOT = str(Path(__file__).resolve().parent)
if ROOT not in sys.path:
    sys.path.append(ROOT)

from rosproc import isolate_this_process  # noqa: E402 (needs the path above)

from harness.processes import clean_stale_shared_memory  # noqa: E402


def pytest_configure() -> None:
    """Isolate this test process's ROS graph (test/rosproc.py); remove what killed Fast DDS
    processes of earlier runs left in shared memory (a leftover port keeps its capacity)."""
    isolate_this_process()
    clean_stale_shared_memory()
