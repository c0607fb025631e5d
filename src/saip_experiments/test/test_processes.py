"""The shared-memory clean-up before a system starts: what Fast DDS' own clean leaves."""

from __future__ import annotations

import mmap
import os
import time
from pathlib import Path

from saip_experiments.processes import PORT_SETTLE_S, remove_unmapped_ports


def _port(directory: Path, name: str, age_s: float) -> Path:
    path = directory / name
    path.write_bytes(b"\0" * 4096)
    then = time.time() - age_s
    os.utime(path, (then, then))
    return path


def test_only_settled_ports_no_process_maps_are_removed(tmp_path: Path) -> None:
    old = PORT_SETTLE_S + 60.0
    mapped = _port(tmp_path, "fastrtps_port7411", old)
    _port(tmp_path, "fastrtps_port7413", old)  # a killed run's: removed
    _port(tmp_path, "fastrtps_port7415", 0.0)  # just created: its process may map it next
    held_open = _port(tmp_path, "fastrtps_port7417", old)
    keep = {_port(tmp_path, name, old) for name in
            ("fastrtps_port7413_el", "fastrtps_port7413_sl", "sem.fastrtps_port7413_mutex",
             "fastrtps_7c1a0e")}  # reader locks, mutex, a data segment: fastdds shm clean's
    with mapped.open("r+b") as f, mmap.mmap(f.fileno(), 0), held_open.open("rb"):
        assert remove_unmapped_ports(tmp_path) == ["fastrtps_port7413"]
    assert {p.name for p in tmp_path.iterdir()} == {
        "fastrtps_port7411", "fastrtps_port7415", "fastrtps_port7417", *(p.name for p in keep)}
