"""A closed domain by default: discovery stays on this host, and the SROS2 policy shipped for a
system ROS grants what the README says.

Why: anyone on the DDS domain can command the arm, and the embedded Fast DDS has no
DDS-Security. So env.sh, the runner (make demo, the experiments) and the tests keep discovery
on localhost unless told otherwise, which must show in what a node opens: no multicast
discovery port. On a system ROS, config/sros2/policy.xml must follow sros2's policy schema
(checked here without sros2: its element and attribute rules) and let only the controller
publish /torque_command and only the operator publish setpoints.
"""

from __future__ import annotations

import fnmatch
import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

import pytest

from saip_bringup.demo_set import PROFILES_VARIABLE, installed_share
from saip_experiments.processes import apply_workspace_dds_defaults
from support.rosproc import (
    PYTHON_M,
    REPO_ROOT,
    GraphProbe,
    ProcessGroup,
    domain_id,
    isolation_vars,
    wait_until,
)

POLICY = REPO_ROOT / 'config' / 'sros2' / 'policy.xml'
RULES = {'ALLOW', 'DENY'}
LIST_KINDS = {  # sros2 policy.xsd: element -> (item element, its rule attributes)
    'topics': ('topic', {'publish', 'subscribe'}),
    'services': ('service', {'reply', 'request'}),
    'actions': ('action', {'call', 'execute'}),
}
SETPOINTS = ('/saip_controller/target_pose', '/saip_controller/target_joints',
             '/saip_controller/target_path')


# --- discovery on this host --------------------------------------------------------------


def sourced(variable: str, preset: str | None) -> str:
    """variable after `source env.sh` in a shell that had it preset (None: unset)."""
    env = {k: v for k, v in os.environ.items() if k != variable}
    env['VENV'] = os.environ.get('VIRTUAL_ENV', str(REPO_ROOT / '.venv'))
    if preset is not None:
        env[variable] = preset
    result = subprocess.run(
        ['bash', '-c', f'source env.sh >/dev/null && printf %s "${variable}"'],
        cwd=REPO_ROOT, env=env, capture_output=True, text=True, check=True, timeout=60)
    return result.stdout


def test_env_sh_keeps_discovery_local_unless_opened_deliberately() -> None:
    assert sourced('ROS_AUTOMATIC_DISCOVERY_RANGE', None) == 'LOCALHOST'
    assert sourced('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET') == 'SUBNET'


def test_env_sh_names_the_workspaces_fastdds_profile_unless_one_is_set() -> None:
    """config/fastdds.xml (a shared-memory port sized for a stalled reader; test_recorder's
    stall test fails without it) for every process started from that shell."""
    assert sourced(PROFILES_VARIABLE, None) == str(REPO_ROOT / 'config' / 'fastdds.xml')
    assert sourced(PROFILES_VARIABLE, '/etc/mine.xml') == '/etc/mine.xml'


FASTDDS_NS = {'p': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}


def profile() -> ET.Element:
    """The root of the workspace's Fast DDS profile (config/fastdds.xml)."""
    return ET.parse(REPO_ROOT / 'config' / 'fastdds.xml').getroot()


def test_the_profile_adds_shared_memory_only_and_keeps_the_builtin_transports() -> None:
    """With LOCALHOST, rmw_fastrtps adds a UDPv4 transport of its own (32 peers on this
    host); one of the profile's beside it sent every announcement twice and made a fresh
    process miss its peers' answers more often (docs/performance.md, "Discovery: one UDP
    transport"). With SUBNET the built-in transports are the UDPv4 that reaches other hosts."""
    root = profile()
    kinds = {}  # transport_id -> type
    for descriptor in root.iterfind('.//p:transport_descriptor', FASTDDS_NS):
        kinds[descriptor.findtext('p:transport_id', namespaces=FASTDDS_NS)] = (
            descriptor.findtext('p:type', namespaces=FASTDDS_NS))
    rtps = root.find("p:participant[@is_default_profile='true']/p:rtps", FASTDDS_NS)
    assert rtps is not None
    used = [t.text for t in rtps.iterfind('p:userTransports/p:transport_id', FASTDDS_NS)]
    assert used and {kinds[t] for t in used} == {'SHM'}, (used, kinds)
    assert rtps.findtext('p:useBuiltinTransports', namespaces=FASTDDS_NS) == 'true'


def test_the_profile_shortens_the_shared_memory_health_check() -> None:
    """A failed check of a healthy idle port sleeps a third of the timeout in the sending
    thread (Fast DDS 2.14): the simulator's cycle stood still 333 ms at the default 1 s; at
    20 ms, nodes still starting failed the check (docs/performance.md, "The health check at
    90 ms")."""
    root = profile()
    (shm,) = [d for d in root.iterfind('.//p:transport_descriptor', FASTDDS_NS)
              if d.findtext('p:type', namespaces=FASTDDS_NS) == 'SHM']
    timeout_ms = int(shm.findtext('p:healthy_check_timeout_ms', namespaces=FASTDDS_NS) or 1000)
    assert timeout_ms > 20 and timeout_ms / 3 <= 30, timeout_ms


def test_the_profile_announces_every_second() -> None:
    """A fresh process that lost its peers' first answers (Fast DDS' race, docs/performance.md)
    waits for their next announcement: at most a second, not Fast DDS' 3 s."""
    root = profile()
    period = root.find("p:participant[@is_default_profile='true']/p:rtps/p:builtin/"
                       "p:discovery_config/p:leaseAnnouncement", FASTDDS_NS)
    assert period is not None
    seconds = int(period.findtext('p:sec', namespaces=FASTDDS_NS)) + int(
        period.findtext('p:nanosec', default='0', namespaces=FASTDDS_NS)) * 1e-9
    assert 0 < seconds <= 1.0, seconds


def test_the_runner_keeps_discovery_local_unless_opened(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv('ROS_AUTOMATIC_DISCOVERY_RANGE', raising=False)
    apply_workspace_dds_defaults()
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')
    apply_workspace_dds_defaults()
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'


def test_the_runner_and_the_tests_use_the_workspaces_fastdds_profile_unless_one_is_set(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Also where the shell did not source env.sh: the tests (`support.rosproc`) take the
    checkout's profile; the demo and the experiments (`saip_experiments.runner`) the installed
    copy, as the launch files do."""
    checkout = str(REPO_ROOT / 'config' / 'fastdds.xml')
    installed = str(installed_share() / 'config' / 'fastdds.xml')
    assert Path(installed).read_bytes() == Path(checkout).read_bytes()
    for caller in (None, '/etc/mine.xml'):
        if caller is None:
            monkeypatch.delenv(PROFILES_VARIABLE, raising=False)
        else:
            monkeypatch.setenv(PROFILES_VARIABLE, caller)
        assert isolation_vars()[PROFILES_VARIABLE] == (caller or checkout)
        apply_workspace_dds_defaults()
        assert os.environ[PROFILES_VARIABLE] == (caller or installed)


def test_each_test_worker_has_a_domain_of_its_own(monkeypatch: pytest.MonkeyPatch) -> None:
    """make test runs the modules on pytest-xdist workers: none shares a domain with a sibling
    or with the process that started them, and each stays in the valid range."""
    monkeypatch.delenv('PYTEST_XDIST_WORKER', raising=False)
    ids = {'parent': 1 + os.getppid() % 100}  # the domain_id() of the process that started us
    for worker in ('gw0', 'gw1', 'gw2'):
        monkeypatch.setenv('PYTEST_XDIST_WORKER', worker)
        ids[worker] = domain_id()
    assert len(set(ids.values())) == len(ids), ids
    assert all(1 <= i <= 100 for i in ids.values()), ids


def udp_ports(pid: int) -> set[int]:
    """Local ports of the UDP sockets process pid holds (/proc: its fds, the kernel's tables)."""
    inodes = set()
    for fd in Path(f'/proc/{pid}/fd').iterdir():
        try:
            target = os.readlink(fd)
        except OSError:  # closed meanwhile
            continue
        if target.startswith('socket:['):
            inodes.add(target[len('socket:['):-1])
    ports = set()
    for table in ('/proc/net/udp', '/proc/net/udp6'):
        for line in Path(table).read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] in inodes:
                ports.add(int(fields[1].rsplit(':', 1)[1], 16))
    return ports


def multicast_discovery_port() -> int:
    """RTPS' well-known multicast discovery port of this test's domain (PB 7400, DG 250)."""
    return 7400 + 250 * domain_id()


def test_a_node_of_the_isolated_environment_opens_no_multicast_discovery(tmp_path: Path) -> None:
    """rosproc's environment (the tests', and the runner's: apply_workspace_dds_defaults) has
    LOCALHOST: Fast DDS then opens no multicast discovery port, only unicast ones. (With
    SUBNET the same node holds that port, seen with `ss -uanp`; not run here, since it would
    announce the test's participant to the network.)"""
    argv = [*PYTHON_M, 'tools.ros2', 'topic', 'pub', '/probe/closed', 'std_msgs/msg/Empty']
    with ProcessGroup(tmp_path) as procs, GraphProbe() as graph:
        pub = procs.start('pub', argv)
        graph.wait_for_publisher('/probe/closed')
        ports = wait_until(lambda: udp_ports(pub.pid), 'the publisher\'s UDP sockets')
        assert multicast_discovery_port() not in ports, sorted(ports)
        assert any(port > multicast_discovery_port() for port in ports)  # its unicast ones


# --- the SROS2 policy ------------------------------------------------------------------------


class Grant(NamedTuple):
    enclave: str
    kind: str  # topics, services or actions
    rule: str  # publish, subscribe, reply, request, call, execute
    name: str  # absolute, possibly with fnmatch wildcards


def check_attributes(element: ET.Element, required: set[str], optional: set[str]) -> None:
    names = set(element.attrib)
    assert required <= names, f'<{element.tag}> lacks {required - names}'
    unknown = names - required - optional
    assert not unknown, f'<{element.tag}> has unknown {unknown}'


def check_rule_list(element: ET.Element) -> None:
    """topics/services/actions: one or more items, rule attributes ALLOW or DENY, at least one
    rule (a list without one grants nothing)."""
    item, rules = LIST_KINDS[element.tag]
    check_attributes(element, set(), rules)
    assert element.attrib, f'<{element.tag}> names no rule'
    assert set(element.attrib.values()) <= RULES, element.attrib
    assert len(element) >= 1, f'empty <{element.tag}>'
    for child in element:
        assert child.tag == item, f'<{child.tag}> in <{element.tag}>'
        assert not child.attrib and len(child) == 0
        assert child.text and child.text.strip() == child.text and ' ' not in child.text


def check_schema(root: ET.Element) -> None:
    """sros2's policy.xsd (version 0.2.0): policy > enclaves > enclave+ > profiles+ >
    profile+ [metadata] > (topics | services | actions)*."""
    assert root.tag == 'policy'
    check_attributes(root, {'version'}, set())
    assert root.attrib['version'] == '0.2.0'
    assert [child.tag for child in root] == ['enclaves']
    enclaves = root[0]
    assert len(enclaves) >= 1 and all(e.tag == 'enclave' for e in enclaves)
    paths = [e.get('path') for e in enclaves]
    assert len(set(paths)) == len(paths), 'an enclave path appears twice'
    for enclave in enclaves:
        check_attributes(enclave, {'path'}, set())
        assert enclave.attrib['path'].startswith('/')
        assert len(enclave) >= 1 and all(p.tag == 'profiles' for p in enclave)
        for profiles in enclave:
            check_attributes(profiles, set(), {'type'})
            tags = [p.tag for p in profiles]
            assert tags and tags[0] == 'profile'
            assert tags in (['profile'] * len(tags), [*['profile'] * (len(tags) - 1), 'metadata'])
            for profile in (p for p in profiles if p.tag == 'profile'):
                check_attributes(profile, {'ns', 'node'}, set())
                for rule_list in profile:
                    assert rule_list.tag in LIST_KINDS, f'<{rule_list.tag}> in <profile>'
                    check_rule_list(rule_list)


def absolute(name: str, ns: str, node: str) -> str:
    """A policy expression as a fully qualified name: ~x under the node, x under ns."""
    if name.startswith('/'):
        return name
    base = ns.rstrip('/')
    return f'{base}/{node}/{name[1:]}' if name.startswith('~') else f'{base}/{name}'


def grants(root: ET.Element) -> list[Grant]:
    """Every ALLOW of the policy, with absolute names."""
    found = []
    for enclave in root.iter('enclave'):
        for profile in enclave.iter('profile'):
            for rule_list in profile:
                for rule, value in rule_list.attrib.items():
                    if value == 'ALLOW':
                        found += [Grant(enclave.attrib['path'], rule_list.tag, rule,
                                        absolute(item.text or '', profile.attrib['ns'],
                                                 profile.attrib['node']))
                                  for item in rule_list]
    return found


def allowed(policy: list[Grant], kind: str, rule: str, name: str) -> set[str]:
    """The enclaves whose grants match name (fnmatch, as DDS permissions match)."""
    return {g.enclave for g in policy
            if g.kind == kind and g.rule == rule and fnmatch.fnmatchcase(name, g.name)}


@pytest.fixture(scope='module')
def policy() -> list[Grant]:
    root = ET.parse(POLICY).getroot()
    check_schema(root)
    return grants(root)


def test_the_policy_follows_the_sros2_schema(policy: list[Grant]) -> None:
    assert {g.enclave for g in policy} == {'/saip/lwr_sim', '/saip/lwr_fri',
                                           '/saip/saip_controller', '/saip/operator',
                                           '/saip/monitor'}


def test_only_the_controller_may_command_torques(policy: list[Grant]) -> None:
    assert allowed(policy, 'topics', 'publish', '/torque_command') == {'/saip/saip_controller'}
    assert allowed(policy, 'topics', 'subscribe', '/torque_command') == {
        '/saip/lwr_sim', '/saip/lwr_fri', '/saip/monitor'}


def test_only_the_operator_may_send_setpoints(policy: list[Grant]) -> None:
    for topic in SETPOINTS:
        assert allowed(policy, 'topics', 'publish', topic) == {'/saip/operator'}, topic
        assert allowed(policy, 'topics', 'subscribe', topic) == {'/saip/saip_controller'}
    # and only the operator may change the controller's parameters (E_max, P_max, ...) or
    # refill its tanks
    for service in ('/saip_controller/set_parameters', '/saip_controller/reset_tanks'):
        assert allowed(policy, 'services', 'request', service) == {'/saip/operator'}, service
    assert allowed(policy, 'services', 'reply', '/saip_controller/reset_tanks') == {
        '/saip/saip_controller'}


SIM, FRI, CTRL = '/saip/lwr_sim', '/saip/lwr_fri', '/saip/saip_controller'


@pytest.mark.parametrize(('topic', 'publishers', 'subscriber'), [
    # the arm's state: from the simulator, the FRI bridge, or the controller as FRI's remote
    # side (link:=fri_udp, for observers)
    ('/joint_states', {SIM, FRI, CTRL}, CTRL),
    ('/torque_command', {CTRL}, SIM),
    ('/torque_command', {CTRL}, FRI),
    ('/clock', {SIM}, CTRL),
    ('/diagnostics', {CTRL, FRI}, '/saip/monitor'),
    ('/saip_controller/state', {CTRL}, '/saip/monitor'),
    ('/lwr_sim/link_status', {SIM, FRI, CTRL}, '/saip/operator'),
    ('/lwr_sim/krc/joint_states', {SIM}, '/saip/monitor'),
])
def test_the_loop_and_its_monitoring_are_granted(
    policy: list[Grant], topic: str, publishers: set[str], subscriber: str
) -> None:
    assert allowed(policy, 'topics', 'publish', topic) == publishers
    assert subscriber in allowed(policy, 'topics', 'subscribe', topic)


def test_every_node_may_serve_its_standard_services(policy: list[Grant]) -> None:
    """A Jazzy node creates its parameter and type-description services; under enforcement
    a missing grant fails its creation."""
    for enclave, node in ((SIM, 'lwr_sim'), (FRI, 'lwr_fri'), (CTRL, 'saip_controller'),
                          ('/saip/operator', '_ros2cli_123'), ('/saip/monitor', 'recorder')):
        for service in ('get_parameters', 'set_parameters', 'get_type_description'):
            assert enclave in allowed(policy, 'services', 'reply', f'/{node}/{service}')
