"""The MuJoCo plant: gravity by the robot, energy, limits, saturation, brakes, push, phantom.

Integrators: energy conservation is checked with RK4 (4th order: a few 1e-10 J over the free
fall below); implicitfast, the default, is checked to a looser 1 % bound because it is only
first order. Bounds are stated next to each test.
"""

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from lwr_description import JOINT_NAMES, TOOL_FRAME, urdf_path
from lwr_sim.scene import Pose, load_scene
from lwr_sim.sim_parameters import SimParameters
from lwr_sim.world import ArmEnergy, StepResult, World, WorldError, _addresses

SCENE_FILE = Path(__file__).resolve().parents[3] / "config" / "scene.yaml"
ZERO = np.zeros(len(JOINT_NAMES))
DRIFT_BOUND = 1e-9  # rad over 2 s: G(q) is cancelled exactly, only round-off remains
RK4_ENERGY_TOL = 1e-6  # J over 0.6 s of free fall reaching > 10 J of kinetic energy
#: Cycles of free fall: 0.6 s, before any joint reaches a stop (the drives' rotor inertia,
#: armature, slows the fall: 0.3 s give only about 2 J).
FREE_FALL_CYCLES = 600
IMPLICITFAST_ENERGY_REL = 0.01  # of the kinetic energy reached
FREE_FALL_Q0 = np.array([0.0, 0.3, 0.0, 0.3, 0.0, 0.2, 0.0])  # rad, tilted candle
#: A test controller's damping, made MuJoCo's implicit joint damping so the light wrist stays
#: stable at 1 kHz [N*m*s/rad].
TEST_DAMPING = (4.0, 4.0, 2.0, 2.0, 0.5, 0.2, 0.1)


def run(world: World, steps: int, tau: np.ndarray = ZERO, **kw: bool) -> list[StepResult]:
    return [world.step(tau, **kw) for _ in range(steps)]


@pytest.fixture
def world() -> World:
    return World(SimParameters())


def test_model_has_torque_drives_limits_and_tool_site(world: World) -> None:
    m = world.model
    effort = np.array(world.joint_limits.effort)
    assert m.nu == len(JOINT_NAMES)
    np.testing.assert_array_equal(m.actuator_gear[:, 0], 1.0)
    np.testing.assert_array_equal(m.actuator_ctrlrange[:, 1], effort)
    np.testing.assert_array_equal(m.actuator_forcelimited, 1)
    arm_joints = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
    np.testing.assert_array_equal(m.jnt_limited[arm_joints], 1)
    np.testing.assert_array_equal(m.jnt_range[arm_joints, 1], world.joint_limits.upper)
    np.testing.assert_array_equal(m.jnt_actfrcrange[arm_joints, 1], effort)
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, TOOL_FRAME) >= 0
    assert world.timestep == world.cycle_time == 1e-3


def test_substeps_split_the_cycle() -> None:
    world = World(SimParameters(physics_substeps=4))
    assert world.timestep == pytest.approx(0.25e-3)
    result = run(world, 10)[-1]
    assert result.time == pytest.approx(10e-3) and result.cycle == 10


def test_gravity_by_robot_and_zero_command_hold_the_arm_still(world: World) -> None:
    q0 = world.reset().q
    results = run(world, 2000)  # 2 s
    drift = max(float(np.abs(r.q - q0).max()) for r in results)
    assert drift < DRIFT_BOUND
    # what the robot adds is G(q) of the rigid-body model (Pinocchio on the same URDF)
    model = pin.buildModelFromUrdf(str(urdf_path()))
    gravity = pin.computeGeneralizedGravity(model, model.createData(), q0)
    np.testing.assert_allclose(results[-1].tau_gravity, gravity, atol=1e-9)
    np.testing.assert_allclose(results[-1].tau_msr, gravity, atol=1e-9)


def test_without_gravity_compensation_the_arm_falls() -> None:
    world = World(SimParameters(gravity_by_robot=False))
    q0 = world.reset().q
    assert np.abs(run(world, 100)[-1].q - q0).max() > 1e-3
    np.testing.assert_array_equal(world.reset().tau_gravity, 0.0)


def energies(world: World, steps: int) -> list[ArmEnergy]:
    """The arm's energy after each of ``steps`` unactuated cycles, none touching a constraint."""
    out = []
    for _ in range(steps):
        world.advance(ZERO)
        assert world.data.nefc == 0  # no limit, contact or friction constraint touched
        out.append(world.arm_energy())
    return out


def test_energy_conserved_in_free_fall_rk4() -> None:
    world = World(SimParameters(integrator="RK4", gravity_by_robot=False))
    world.reset(FREE_FALL_Q0)
    energy0 = world.arm_energy().total
    got = energies(world, FREE_FALL_CYCLES)
    assert got[-1].kinetic > 10.0
    assert max(abs(e.total - energy0) for e in got) < RK4_ENERGY_TOL


def test_energy_conserved_without_gravity_rk4() -> None:
    world = World(SimParameters(integrator="RK4", gravity_by_robot=False))
    world.model.opt.gravity[:] = 0.0  # gravity off: pure kinetic energy, 2 s of free motion
    qd0 = np.array([0.3, -0.2, 0.3, -0.3, 0.4, 0.3, 0.5])
    world.reset(np.array([0.3, 0.6, 0.2, 0.9, 0.1, 0.4, 0.0]), qd0)
    energy0 = world.arm_energy().total
    got = energies(world, 2000)
    assert max(abs(e.total - energy0) for e in got) < 1e-9 * energy0


def test_energy_error_of_implicitfast_is_small() -> None:
    world = World(SimParameters(integrator="implicitfast", gravity_by_robot=False))
    world.reset(FREE_FALL_Q0)
    energy0 = world.arm_energy().total
    got = energies(world, FREE_FALL_CYCLES)
    error = max(abs(e.total - energy0) for e in got)
    assert error < IMPLICITFAST_ENERGY_REL * got[-1].kinetic


def test_command_saturates_at_effort_limits(world: World) -> None:
    effort = np.array(world.joint_limits.effort)
    result = world.step(10.0 * effort * np.array([1, -1, 1, -1, 1, -1, 1]))
    np.testing.assert_array_equal(np.abs(result.tau_cmd), effort)


def test_command_plus_gravity_saturates_at_effort_limits(world: World) -> None:
    effort = np.array(world.joint_limits.effort)
    gravity = world.reset().tau_gravity
    loaded = np.abs(gravity) > 1.0
    assert loaded.any()
    result = world.step(np.sign(gravity) * effort)  # full torque in the direction of G(q)
    np.testing.assert_allclose(np.abs(result.tau_msr[loaded]), effort[loaded], rtol=1e-12)


def test_joint_stops_enforce_urdf_position_limits(world: World) -> None:
    upper = world.joint_limits.upper[3]
    tau = ZERO.copy()
    tau[3] = 0.5 * world.joint_limits.effort[3]
    results = run(world, 1000, tau)
    assert results[-1].q[3] == pytest.approx(upper, abs=0.02)
    assert max(r.q[3] for r in results) < upper + 0.02


def test_brakes_stop_and_hold_the_arm() -> None:
    world = World(SimParameters())
    world.reset(qd0=np.array([0.5, -0.5, 0.5, 0.5, 1.0, 1.0, 1.0]))
    # a command while braking: the drives are off, it must not act
    results = run(world, 1000, np.full(7, 5.0), braking=True)
    stopped = next(i for i, r in enumerate(results) if np.abs(r.qd).max() < 1e-3)
    assert stopped < 20  # cycles
    creep = np.abs(results[-1].q - results[stopped].q).max()
    assert creep < 1e-3  # rad over ~1 s, held against gravity without compensation
    assert all(r.braking for r in results)
    assert all(not r.tau_cmd.any() for r in results)  # no drive torque in any braked cycle
    np.testing.assert_array_equal(results[-1].tau_gravity, 0.0)
    # the torque sensors see the brakes carrying the arm's weight
    model = pin.buildModelFromUrdf(str(urdf_path()))
    gravity = pin.computeGeneralizedGravity(model, model.createData(), results[-1].q)
    np.testing.assert_allclose(results[-1].tau_msr, gravity, atol=0.05)
    released = world.step(ZERO)
    assert not released.braking
    np.testing.assert_allclose(released.tau_gravity, gravity, atol=0.05)


def test_push_moves_the_arm(world: World) -> None:
    before = world.reset().tool_position
    world.apply_push("lwr_link_7", [0.0, 40.0, 0.0, 0.0, 0.0, 0.0], duration=0.05)
    results = run(world, 200)
    assert all(r.push_active for r in results[:50])
    assert not any(r.push_active for r in results[50:])
    assert results[-1].tool_position[1] - before[1] > 0.01  # pushed along +y


def test_bad_inputs_are_named(world: World) -> None:
    with pytest.raises(WorldError, match="tau_cmd"):
        world.step(np.zeros(6))
    with pytest.raises(WorldError, match="tau_cmd"):
        world.step(np.array([np.nan] * 7))
    with pytest.raises(WorldError, match="lwr_a2_joint"):
        world.reset(np.array([0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    with pytest.raises(WorldError, match="unknown link"):
        world.apply_push("elbow", np.zeros(6), 0.1)
    with pytest.raises(WorldError, match="duration"):
        world.apply_push("lwr_link_7", np.zeros(6), 0.0)
    with pytest.raises(WorldError, match="no phantom"):
        world.set_phantom_pose(Pose(xyz=(0.5, 0.0, 0.5)))


def test_tool_pose_is_the_urdf_tool_frame(world: World) -> None:
    q = np.array([0.4, -0.3, 0.5, 1.2, -0.6, 0.7, 0.2])
    result = world.reset(q)
    model = pin.buildModelFromUrdf(str(urdf_path()))
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    placement = data.oMf[model.getFrameId(TOOL_FRAME)]
    np.testing.assert_allclose(result.tool_position, placement.translation, atol=1e-12)
    np.testing.assert_allclose(result.tool_rotation, placement.rotation, atol=1e-12)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, placement.rotation.reshape(9))
    np.testing.assert_allclose(result.tool_quat_wxyz, quat, atol=1e-12)


def test_results_are_read_only(world: World) -> None:
    result = world.step(ZERO)
    with pytest.raises(ValueError, match="read-only"):
        result.q[0] = 1.0


def test_results_are_copies_the_next_cycle_leaves_alone(world: World) -> None:
    """The arm's addresses are read through slices (views into MjData): every field must
    still be a copy of its cycle."""
    first = world.step(ZERO)
    kept = {name: np.copy(getattr(first, name)) for name in StepResult._fields}
    world.step(np.full(len(JOINT_NAMES), 20.0))
    for name, value in kept.items():
        np.testing.assert_array_equal(getattr(first, name), value, err_msg=name)
    assert first.q is not world.observe().q


def test_addresses_are_slices_only_where_consecutive() -> None:
    assert _addresses([3, 4, 5]) == slice(3, 6)
    np.testing.assert_array_equal(_addresses([0, 2, 1]), [0, 2, 1])


def _world_with_phantom_ahead() -> World:
    world = World(SimParameters(joint_damping=TEST_DAMPING), load_scene(SCENE_FILE))
    tool = world.reset().tool_position
    phantom = world.scene.phantom
    assert phantom is not None
    world.set_phantom_pose(Pose(xyz=(tool[0] + 0.2, tool[1], tool[2])))
    return world


def test_a_phantom_position_that_is_not_finite_is_refused_and_moves_nothing() -> None:
    world = _world_with_phantom_ahead()
    bodies = world.model.body_pos.copy()
    for bad in ((float("nan"), 0.0, 0.5), (0.5, float("inf"), 0.5)):
        with pytest.raises(WorldError, match="finite"):
            world.set_phantom_pose(Pose(xyz=bad))
    np.testing.assert_array_equal(world.model.body_pos, bodies)
    assert np.all(np.isfinite(world.step(ZERO).q))


def _push_tool_forward(world: World, steps: int, force_n: float = 40.0) -> list[StepResult]:
    """Cartesian force at the tool toward +x (the phantom), tau = J^T F."""
    m, d = world.model, world.data
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, TOOL_FRAME)
    dofs = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in JOINT_NAMES]
    jacp = np.zeros((3, m.nv))
    results = []
    for _ in range(steps):
        mujoco.mj_jacSite(m, d, jacp, None, site)
        results.append(world.step(jacp[:, dofs].T @ np.array([force_n, 0.0, 0.0])))
    return results


def test_motion_into_phantom_is_measured() -> None:
    world = _world_with_phantom_ahead()
    results = _push_tool_forward(world, 400)
    touching = [r for r in results if r.robot_contacts > 0]
    assert touching, "the arm never reached the phantom"
    peak = max(touching, key=lambda r: np.linalg.norm(r.phantom_wrench[:3]))
    assert np.linalg.norm(peak.phantom_wrench[:3]) > 1.0  # N
    assert peak.phantom_wrench[0] > 0.0  # pushed away from the arm, along +x
    # action = reaction: the links feel the opposite of the phantom's contact force
    np.testing.assert_allclose(peak.link_wrenches[:, :3].sum(axis=0), -peak.phantom_wrench[:3],
                               atol=1e-9)
    assert max(r.phantom_power for r in results) > 0.0
    assert results[-1].phantom_energy > 0.0  # J delivered into the phantom
    assert max(float(np.linalg.norm(r.phantom_displacement)) for r in results) > 1e-3


def test_same_commands_give_bit_identical_runs() -> None:
    runs = [_push_tool_forward(_world_with_phantom_ahead(), 300) for _ in range(2)]
    for a, b in zip(*runs, strict=True):
        for name in StepResult._fields:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert any(r.robot_contacts for r in runs[0])


def _mj_step_only(world: World) -> World:
    """The same world stepping with a whole mj_step each time (`World._physics_step` without
    its split)."""
    world._split_step = False
    return world


@pytest.mark.parametrize("substeps", [1, 2])
def test_the_split_physics_step_gives_mj_steps_run_bit_for_bit(substeps: int) -> None:
    """Through contact with the phantom, a push, the brakes closing and opening, and a phantom
    moved between cycles: every field of every cycle equal."""
    params = SimParameters(joint_damping=TEST_DAMPING, physics_substeps=substeps)
    runs = []
    for world in (World(params, load_scene(SCENE_FILE)),
                  _mj_step_only(World(params, load_scene(SCENE_FILE)))):
        tool = world.reset().tool_position
        world.set_phantom_pose(Pose(xyz=(tool[0] + 0.2, tool[1], tool[2])))
        results = _push_tool_forward(world, 250)
        world.apply_push("lwr_link_4", [0.0, 30.0, 0.0, 0.0, 0.0, 0.0], 0.02)
        results += _push_tool_forward(world, 50)
        results += run(world, 30, braking=True) + run(world, 20)
        world.set_phantom_pose(Pose(xyz=(tool[0] + 0.25, tool[1], tool[2])))
        results += _push_tool_forward(world, 50)
        runs.append(results)
    assert any(r.robot_contacts for r in runs[0]) and any(r.push_active for r in runs[0])
    for a, b in zip(*runs, strict=True):
        for name in StepResult._fields:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_rk4_steps_whole() -> None:
    """mj_step2 integrates by Euler where the model asks for RK4."""
    assert not World(SimParameters(integrator="RK4"))._split_step
    assert World(SimParameters())._split_step


def test_joint_damping_and_friction_parameters_reach_the_model() -> None:
    damping = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0)
    world = World(SimParameters(joint_damping=damping, joint_friction=(0.5,) * 7))
    dofs = [world.model.jnt_dofadr[mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_JOINT, n)]
            for n in JOINT_NAMES]
    np.testing.assert_array_equal(world.model.dof_damping[dofs], damping)
    np.testing.assert_array_equal(world.model.dof_frictionloss[dofs], 0.5)


def test_show_poses_the_arm_and_the_phantom_for_a_picture() -> None:
    world = World(SimParameters(), load_scene(SCENE_FILE))
    q = np.array([0.3, 0.2, -0.1, 1.5, 0.1, -0.9, 0.2])
    world.show(q, (0.01, -0.02, 0.005))
    state = world.step(np.zeros(7), braking=True)  # report what is shown, one cycle later
    np.testing.assert_allclose(state.q, q, atol=1e-3)
    np.testing.assert_allclose(state.phantom_displacement, (0.01, -0.02, 0.005), atol=2e-3)


def test_observe_reports_what_moved_the_data_after_the_last_advance() -> None:
    """`observe` reuses the joint sample of `advance`, until `show`, `set_phantom_pose` or
    `reset` move the data: then it reads the data again."""
    world = _world_with_phantom_ahead()
    sample = world.advance(np.zeros(7))
    np.testing.assert_array_equal(world.observe().q, sample.q)
    q = np.array([0.3, 0.2, -0.1, 1.5, 0.1, -0.9, 0.2])
    world.show(q)
    np.testing.assert_array_equal(world.observe().q, q)
    world.advance(np.zeros(7))
    world.set_phantom_pose(Pose(xyz=(0.9, 0.0, 0.5)))
    dofs = [world.model.jnt_dofadr[mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_JOINT, n)]
            for n in JOINT_NAMES]
    world.data.qvel[dofs] = 0.25  # a change of the data only a fresh read sees
    np.testing.assert_array_equal(world.observe().qd, np.full(7, 0.25))
    world.advance(np.zeros(7))
    q0 = world.reset(q).q
    np.testing.assert_array_equal(q0, q)
    np.testing.assert_array_equal(world.observe().qd, np.zeros(7))
