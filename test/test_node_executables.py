"""Both node executables start as `ros2 run` starts them, take `--ros-args -p`, and serve the
standard parameter services (what `ros2 param get/set` call), validated by their schema."""

from __future__ import annotations

from pathlib import Path

import pytest

from saip_experiments.processes import installed_executable
from support.rosproc import PYTHON_M, REPO_ROOT, GraphProbe, ProcessGroup, run_command


def ros2(*args: str) -> tuple[int, str]:
    result = run_command([*PYTHON_M, "tools.ros2", *args])
    return result.returncode, result.stdout + result.stderr


@pytest.mark.parametrize(
    ("package", "node", "name", "start", "new", "bad", "reason"),
    [
        ("saip_controller", "saip_controller", "e_max", "2.5", "1.5", "-1.0", "must be > 0"),
        ("lwr_sim", "lwr_sim", "lockstep_timeout", "0.5", "0.25", "100.0", "range"),
    ],
)
def test_parameter_from_command_line_then_get_and_set(
    tmp_path: Path, package: str, node: str, name: str, start: str, new: str, bad: str,
    reason: str,
) -> None:
    with ProcessGroup(tmp_path) as procs, GraphProbe() as graph:
        proc = procs.start(node, [installed_executable(package), "--ros-args", "-p",
                                  f"{name}:={start}"])
        graph.wait_for_service(f"/{node}/set_parameters", timeout_s=60.0)
        assert ros2("param", "get", f"/{node}", name) == (0, f"Double value is: {start}\n")
        assert ros2("param", "set", f"/{node}", name, new) == (0, "Set parameter successful\n")
        code, out = ros2("param", "set", f"/{node}", name, bad)
        assert code != 0 and out.startswith("Setting parameter failed"), out
        assert reason in out
        # the good value took, and the refused one changed nothing
        assert ros2("param", "get", f"/{node}", name) == (0, f"Double value is: {new}\n")
        assert proc.running(), proc.output()
        assert proc.stop() == 0, proc.output()


@pytest.mark.parametrize(("value", "reason"), [
    ("tank_mode:=soft", "one of"),  # the schema's refusal
    ("feedforward_energy_horizon:=-1.0", "out of range"),  # rclpy's range check
    ("diagnostics_period:=0.01", "out of range"),  # the report's own schema
])
def test_invalid_start_up_parameter_is_refused_with_its_reason(tmp_path: Path, value: str,
                                                               reason: str) -> None:
    """Refused by the schema or by rclpy's own range check: exit 2, the reason, no
    traceback."""
    name = value.split(":=", maxsplit=1)[0]
    with ProcessGroup(tmp_path) as procs:
        proc = procs.start("controller", [installed_executable("saip_controller"),
                                          "--ros-args", "-p", value])
        assert proc.wait(timeout_s=60.0) == 2
        out = proc.output()
        assert name in out and reason in out and "Traceback" not in out, out


def test_shipped_parameter_files_load(tmp_path: Path) -> None:
    with ProcessGroup(tmp_path) as procs, GraphProbe() as graph:
        for package in ("lwr_sim", "saip_controller"):
            procs.start(package, [installed_executable(package), "--ros-args", "--params-file",
                                  str(REPO_ROOT / "config" / f"{package}.yaml")])
        for package in ("lwr_sim", "saip_controller"):
            graph.wait_for_service(f"/{package}/set_parameters", timeout_s=60.0)
        assert ros2("param", "get", "/saip_controller", "e_max") == (0, "Double value is: 3.0\n")
        assert ros2("param", "get", "/lwr_sim", "scene_file") == (
            0, "String value is: config/scene.yaml\n")
