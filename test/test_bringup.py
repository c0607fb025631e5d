"""saip_bringup starts what `make demo` starts: the same parameters as saip_experiments.runner
passes in real time, the same recorded topics; its launch files load (where launch and
launch_ros are importable) and the README's commands without launch_ros are the generated
ones."""

from __future__ import annotations

import importlib.util
import itertools
import os
import shlex
from pathlib import Path

import pytest
import yaml
from ament_index_python.packages import get_package_share_directory

from lwr_fri.parameters import FriEndpointParameters
from lwr_sim.sim_parameters import SimParameters
from saip_bringup.demo_set import (
    LINKS,
    PROFILES_VARIABLE,
    DemoSetError,
    commands,
    demo_set,
    fastdds_profile,
)
from saip_experiments.runner import loop_args
from saip_experiments.scenario import DEFAULT_TOPICS, load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = [ROOT / "config" / "demo.yaml",
             *sorted((ROOT / "config" / "experiments").glob("*.yaml"))]
LAUNCH_FILES = ("sim_controller.launch.py", "sim_controller_recorder.launch.py")
HAVE_LAUNCH = all(importlib.util.find_spec(m) is not None for m in ("launch", "launch_ros"))


#: The runner's free UDP ports of one run; the node set meets at FRI's default ports instead.
RUN_PORTS = frozenset({"fri_remote_port", "fri_krc_port", "listen_port", "krc_port"})


def _parameters(ros_args: list[str]) -> dict[str, object]:
    """``--ros-args -p name:=value ...`` back to values, as rcl parses them (YAML), but the
    run's ports."""
    assert ros_args[0] == "--ros-args"
    pairs = [arg.split(":=", 1) for flag, arg in zip(ros_args[1::2], ros_args[2::2], strict=True)
             if flag == "-p"]
    return {name: yaml.safe_load(value) for name, value in pairs if name not in RUN_PORTS}


@pytest.mark.parametrize("link", LINKS)
@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda p: p.stem)
def test_the_node_set_is_the_one_make_demo_starts_in_real_time(scenario: Path, link: str
                                                               ) -> None:
    sim_args, controller_args, remote_args = loop_args(load_scenario(scenario), "realtime",
                                                       None, link)
    nodes = demo_set(scenario, link)
    assert nodes.sim == _parameters(sim_args)
    assert nodes.controller == _parameters(controller_args)
    assert nodes.remote == (None if remote_args is None else _parameters(remote_args))
    assert nodes.topics == load_scenario(scenario).record


def test_over_udp_the_nodes_meet_at_the_default_ports() -> None:
    """The set passes no port: the simulated KRC's remote port is the one both remote sides
    listen on by default, and they answer whatever port the KRC sends from."""

    for link in ("fri_udp", "fri_udp_direct"):
        nodes = demo_set(ROOT / "config" / "demo.yaml", link)
        given = {*nodes.sim, *nodes.controller, *(nodes.remote or {})}
        assert not given & RUN_PORTS, link
    assert SimParameters().fri_remote_port == FriEndpointParameters().listen_port
    assert FriEndpointParameters().krc_port == 0  # any port of krc_host


def test_an_unknown_link_is_refused_with_the_known_ones() -> None:
    with pytest.raises(DemoSetError, match="'ethercat': one of dds, fri_udp, fri_udp_direct"):
        demo_set(ROOT / "config" / "demo.yaml", "ethercat")


def test_default_topics_are_the_scenarios_and_a_bad_file_is_named(tmp_path: Path) -> None:
    assert demo_set(ROOT / "config" / "demo.yaml").topics == DEFAULT_TOPICS
    bad = tmp_path / "bad.yaml"
    bad.write_text("sim: [1, 2]\n")
    with pytest.raises(DemoSetError, match=r"bad\.yaml: 'sim'"):
        demo_set(bad)
    with pytest.raises(DemoSetError, match=r"missing\.yaml"):
        demo_set(tmp_path / "missing.yaml")


def test_relative_files_are_relative_to_the_scenario_wherever_it_is_run_from(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The launch files (`demo_set`) and the runner (`load_scenario`) agree."""
    scenario = tmp_path / "scenarios" / "mine.yaml"
    scenario.parent.mkdir()
    scenario.write_text("duration: 1.0\nsim: {scene_file: ../scene.yaml}\n"
                        f"controller: {{robot_description_file: {tmp_path / 'arm.urdf'}}}\n")
    (tmp_path / "scene.yaml").write_text((ROOT / "config" / "scene.yaml").read_text())
    (tmp_path / "arm.urdf").touch()  # `load_scenario` checks that the files are there
    monkeypatch.chdir(tmp_path / "scenarios")
    for path in (scenario, Path("mine.yaml")):
        nodes = demo_set(path)
        assert Path(nodes.sim["scene_file"]).resolve() == tmp_path / "scene.yaml"
        urdf = nodes.controller["robot_description_file"]
        assert urdf == str(tmp_path / "arm.urdf")  # absolute: kept
        loaded = load_scenario(path)
        assert (loaded.sim["scene_file"], loaded.controller["robot_description_file"]) == (
            nodes.sim["scene_file"], urdf)


@pytest.mark.parametrize("link", LINKS)
def test_the_readme_gives_the_generated_commands_without_launch_ros(
        link: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """The README's commands are run from the repository root."""
    monkeypatch.chdir(ROOT)
    readme = Path("README.md").read_text()
    for line in commands(demo_set(Path("config") / "demo.yaml", link)):
        assert line in readme, line


def test_the_fastdds_profile_is_the_callers_or_the_workspaces() -> None:
    assert fastdds_profile({}, ROOT) == str(ROOT / "config" / "fastdds.xml")
    assert fastdds_profile({PROFILES_VARIABLE: "/etc/mine.xml"}, ROOT) == "/etc/mine.xml"
    assert (ROOT / "config" / "fastdds.xml").is_file()


def test_the_installed_config_is_the_repositorys() -> None:
    share = Path(get_package_share_directory("saip_bringup"))
    for source in [*(ROOT / "config").rglob("*.yaml"), ROOT / "config" / "fastdds.xml"]:
        installed = share / source.relative_to(ROOT)
        assert installed.read_bytes() == source.read_bytes(), f"{installed}: make setup"


@pytest.mark.skipif(not HAVE_LAUNCH, reason="launch and launch_ros are not importable here")
@pytest.mark.parametrize("link", LINKS)
@pytest.mark.parametrize("name", LAUNCH_FILES)
def test_each_launch_description_loads_and_starts_the_demo_set(name: str, link: str,
                                                               tmp_path: Path) -> None:
    from launch import LaunchContext, LaunchDescription  # noqa: PLC0415 - only where installed
    from launch.actions import (  # noqa: PLC0415
        DeclareLaunchArgument,
        ExecuteProcess,
        IncludeLaunchDescription,
        OpaqueFunction,
        SetEnvironmentVariable,
    )
    from launch.launch_description_sources import (  # noqa: PLC0415
        get_launch_description_from_python_launch_file,
    )
    from launch_ros.actions import Node  # noqa: PLC0415

    share = Path(get_package_share_directory("saip_bringup"))
    context = LaunchContext()
    context.launch_configurations.update({"scenario": str(share / "config" / "demo.yaml"),
                                          "link": link, "bag": str(tmp_path / "bag")})

    def started(description: LaunchDescription) -> list[object]:
        """What the description starts: its opaque functions run, its includes followed."""
        actions: list[object] = []
        for entity in description.entities:
            if isinstance(entity, OpaqueFunction):
                actions += entity.execute(context) or []
            elif isinstance(entity, IncludeLaunchDescription):
                actions += started(entity.launch_description_source.get_launch_description(
                    context))
        return actions

    description = get_launch_description_from_python_launch_file(str(share / "launch" / name))
    arguments = {a.name: a for a in description.entities if isinstance(a, DeclareLaunchArgument)}
    assert Path(arguments["scenario"].default_value[0].text) == share / "config" / "demo.yaml"
    assert [s.text for s in arguments["link"].default_value] == ["dds"]
    assert arguments["link"].choices == list(LINKS)
    (profile,) = [a for a in description.entities if isinstance(a, SetEnvironmentVariable)]
    assert [s.text for s in profile.name] == [PROFILES_VARIABLE]
    assert [s.text for s in profile.value] == [fastdds_profile(os.environ, share)]
    actions = started(description)
    nodes = [n for n in actions if isinstance(n, Node)]
    expected = demo_set(share / "config" / "demo.yaml", link)
    remote = [] if expected.remote is None else [("lwr_fri", "lwr_fri", expected.remote)]
    started_set = [*remote, ("lwr_sim", "lwr_sim", expected.sim),
                   ("saip_controller", "saip_controller", expected.controller)]
    assert [(n.node_package, n.node_executable) for n in nodes] == [
        (package, executable) for package, executable, _ in started_set]
    for node, (*_, params) in zip(nodes, started_set, strict=True):
        assert _launched_parameters(node, context) == params, node.node_executable
    recorders = [a for a in actions if isinstance(a, ExecuteProcess) and not isinstance(a, Node)]
    if name == "sim_controller.launch.py":
        assert recorders == []
    else:
        (recorder,) = recorders
        recorder.prepare(context)  # performs the command's substitutions
        assert recorder.process_description.final_cmd == shlex.split(
            commands(expected, str(tmp_path / "bag"))[-1])  # the README's command line


def _launched_parameters(node: object, context: object) -> dict[str, object]:
    """The parameters a launch_ros Node passes: its substitutions performed (launch_ros'
    own step before starting the process), each --params-file it writes read back."""
    from launch.substitutions import TextSubstitution  # noqa: PLC0415 - only where installed

    node._perform_substitutions(context)  # type: ignore[attr-defined]
    cmd = ["".join(s.text for s in part)  # the literal arguments; the executable is not one
           if all(isinstance(s, TextSubstitution) for s in part) else None
           for part in node.cmd]  # type: ignore[attr-defined]
    params: dict[str, object] = {}
    for flag, value in itertools.pairwise(cmd):
        if flag == "--params-file":
            for entry in yaml.safe_load(Path(value).read_text()).values():
                params.update(entry["ros__parameters"])
    return params
