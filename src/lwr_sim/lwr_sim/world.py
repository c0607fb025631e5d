"""The MuJoCo plant: the LWR 4+ from the one URDF, torque drives, brakes, scene and phantom.

Built with ``mujoco.MjSpec`` from ``lwr_description.urdf_path()``; everything MuJoCo's URDF
import does not carry is added here: one torque motor per joint (gear 1, ctrl and force range
= URDF effort limit), joint stops from the URDF position limits (``limited``), the drives'
reflected rotor inertia (``armature``, from ``description.JOINT_ARMATURE``: the controller's
Pinocchio model adds the same values), optional viscous damping and Coulomb friction, the
tool site, a camera, and the scene bodies.

Conventions: the MuJoCo world frame is the robot base frame ``lwr_base_link`` (checked at
build time), SI units, torques in N*m, wrenches ordered (force, torque).

Gravity "by the robot": with ``gravity_by_robot`` the world adds G(q) to the commanded torque,
as the KRC does under FRI torque control (tau_cmd = tau_FRI + f_dynamics, notes). It uses
MuJoCo's gravity-compensation mechanism (``gravcomp = 1`` on every arm body, ``actgravcomp``
on every joint) rather than ``qfrc_bias`` at zero velocity, because (1) MuJoCo evaluates it at
every physics substep at the current q, so G never lags behind by a control period, (2) it is
routed through ``qfrc_actuator``, so the joint ``actuatorfrcrange`` (= URDF effort limit)
saturates the *sum* tau_FRI + G(q) exactly as the real axis saturates, and (3) it costs no
extra ``mj_rne`` call.

Safe state (FRI monitor mode after a fault): ``step(..., braking=True)`` turns the drives off
(no command, no gravity compensation) and closes the brakes, modelled as a Coulomb friction of
``brake_torque_ratio`` x effort limit on every joint (MuJoCo ``frictionloss``): it stops the arm
within a few cycles and holds it against gravity like the LWR's holding brakes.

Measured joint torque (``tau_msr``, the LWR's ``msrJntTrq`` from the joint torque sensors):
the torque the drive delivers to the link side, i.e. motor torque after saturation (including
the gravity compensation) plus the drive-side viscous damping, Coulomb friction and brake
torques. Joint-stop forces act on the link side and are not in ``tau_msr``. The joints are
rigid, so the rotors' inertia is lumped into M(q) (``armature``) and ``tau_msr`` still holds
the share that accelerates the rotors (a sensor behind the gear reads τ − I_a·q̈: equal at rest).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

import lwr_description as description
from lwr_sim.fri import JointLimits
from lwr_sim.scene import Phantom, Pose, Scene, Shape
from lwr_sim.sim_parameters import SimParameters
from saip_common.values import all_finite

Array = NDArray[np.float64]

PHANTOM_BODY = "phantom"
CAMERA_NAME = "overview"
TOOL_SITE = description.TOOL_FRAME
_INTEGRATORS = {
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
}
#: The friction-loss constraint rows' type code: an int, since comparing an array to MuJoCo's
#: enum object goes element by element through Python (9.8 against 0.9 µs on 7 rows).
_FRICTION_DOF = int(mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF)
#: Largest offscreen picture (pixels) ``lwr_sim.render`` can produce from this model.
MAX_RENDER_SIZE = (1920, 1080)


class WorldError(ValueError):
    """Invalid world input (bad state, unknown link, no phantom); names the offending value."""


class ArmEnergy(NamedTuple):
    """The arm's mechanical energy [J] (`World.arm_energy`)."""

    kinetic: float  # 1/2 qd^T M(q) qd of the arm dofs
    potential: float  # gravitational, zero at z = 0 of the base frame

    @property
    def total(self) -> float:
        """Kinetic + potential [J]."""
        return self.kinetic + self.potential


class JointSample(NamedTuple):
    """What the joints' sensors measure at the end of a cycle; read-only arrays."""

    q: Array  # [rad]
    qd: Array  # [rad/s]
    tau_msr: Array  # drive torque [N*m], as StepResult.tau_msr


class StepResult(NamedTuple):
    """The plant at the end of one control cycle; arrays are read-only copies (a named tuple:
    built every cycle the node observes, and every cycle offline).

    Frames: world = base frame ``lwr_base_link``. Link wrenches are the summed contact
    wrenches acting on each link (force [N], torque [N*m] about the link frame origin);
    ``phantom_wrench`` acts on the phantom (torque about its centre). ``phantom_power`` [W] is
    the mean over the cycle of the power the robot delivers to the phantom (sum over contacts of
    F_on_phantom . v_robot at the contact point; the anchor is fixed in the world, so this is
    the power relative to the anchor), ``phantom_energy`` [J] its integral since ``reset``.
    """

    time: float
    cycle: int
    q: Array
    qd: Array
    tau_cmd: Array
    tau_gravity: Array
    tau_msr: Array
    tool_position: Array
    tool_quat_wxyz: Array
    tool_rotation: Array
    link_wrenches: Array
    phantom_wrench: Array
    phantom_power: float
    phantom_energy: float
    phantom_displacement: Array
    robot_contacts: int
    braking: bool
    push_active: bool  # a push acted during this cycle


def read_joint_limits(urdf: Path, joint_names: Sequence[str]) -> JointLimits:
    """Position, velocity and effort limits of ``joint_names`` from the URDF ``<limit>`` tags."""
    root = ET.parse(urdf).getroot()
    lower, upper, velocity, effort = [], [], [], []
    for name in joint_names:
        limit = root.find(f"./joint[@name='{name}']/limit")
        if limit is None:
            raise WorldError(f"joint {name!r} has no <limit> in {urdf}")
        try:
            values = [float(limit.attrib[k]) for k in ("lower", "upper", "velocity", "effort")]
        except (KeyError, ValueError) as exc:
            raise WorldError(f"joint {name!r} in {urdf}: bad <limit> {limit.attrib}") from exc
        for store, value in zip((lower, upper, velocity, effort), values, strict=True):
            store.append(value)
    return JointLimits(names=tuple(joint_names), lower=tuple(lower), upper=tuple(upper),
                       velocity=tuple(velocity), effort=tuple(effort))


def _frozen(array: ArrayLike) -> Array:
    out = np.array(array, dtype=float)
    out.setflags(write=False)
    return out


def _addresses(indices: Sequence[int]) -> slice | Array:
    """MuJoCo addresses (into qpos, qvel, ctrl) as a slice where they are consecutive, as the
    arm's are: numpy reads a slice in half the time of an index array (0.5 against 1.2 µs),
    and a cycle reads about ten. Read through a slice, an array is a view into MjData, which
    `_frozen` copies."""
    first = int(indices[0])
    if [int(i) for i in indices] == list(range(first, first + len(indices))):
        return slice(first, first + len(indices))
    return np.array(indices, dtype=int)


def _sealed(fresh: Array) -> Array:
    """A new array nobody else holds (fancy indexing, arithmetic), made read-only: the copy
    `_frozen` would make is not needed, and at 1 kHz a dozen of them cost ~8 µs a cycle."""
    fresh.setflags(write=False)
    return fresh


def _look_at_quat(eye: Sequence[float], target: Sequence[float]) -> list[float]:
    """Quaternion (w, x, y, z) of a MuJoCo camera at ``eye`` looking at ``target``, z up.

    A MuJoCo camera looks along its -z axis with +y up in the picture.
    """
    forward = np.subtract(target, eye, dtype=float)
    forward /= np.linalg.norm(forward)
    x_axis = np.cross(forward, [0.0, 0.0, 1.0])
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(x_axis, forward)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.column_stack((x_axis, y_axis, -forward)).reshape(9))
    return list(quat)


def _inertia(shape: Shape, size: Sequence[float], mass: float) -> list[float]:
    """Principal moments [kg*m^2] of a solid sphere (radius) or box (full extents)."""
    if shape is Shape.SPHERE:
        return [0.4 * mass * size[0] ** 2] * 3
    x, y, z = size
    return [mass / 12.0 * (y * y + z * z), mass / 12.0 * (x * x + z * z),
            mass / 12.0 * (x * x + y * y)]


def _geom_size(shape: Shape, size: Sequence[float]) -> list[float]:
    """MuJoCo sizes: sphere radius, box half extents."""
    return [size[0], 0.0, 0.0] if shape is Shape.SPHERE else [0.5 * s for s in size]


#: Time constant of the joint stops in physics timesteps: stiffer than MuJoCo's default 20 ms so
#: that a joint driven into its stop overshoots the URDF range by less than about 1 degree.
_STOP_TIMECONST_STEPS = 4
#: Impedance of the joint friction/brake constraints: MuJoCo friction is a soft constraint that
#: lets a loaded joint creep at a speed proportional to (1 - d)/d; d close to 1 makes the
#: brakes hold (creep < 1e-4 rad/s under the arm's own weight).
_FRICTION_SOLIMP = [0.9999, 0.9999, 0.001, 0.5, 2.0]

_GEOM_TYPES = {Shape.SPHERE: mujoco.mjtGeom.mjGEOM_SPHERE, Shape.BOX: mujoco.mjtGeom.mjGEOM_BOX}


class World:
    """The simulated LWR 4+ and its scene; one ``step`` is one control cycle."""

    def __init__(self, params: SimParameters, scene: Scene | None = None,
                 urdf: Path | None = None) -> None:
        self.params = params
        self.scene = scene if scene is not None else Scene()
        self.urdf = urdf if urdf is not None else description.urdf_path()
        self.joint_names: tuple[str, ...] = description.JOINT_NAMES
        self.joint_limits = read_joint_limits(self.urdf, self.joint_names)
        self.model = self._build().compile()
        self.data = mujoco.MjData(self.model)
        self._index_model()
        self._pushes: list[tuple[int, Array, int]] = []
        self._braking = False
        self._cycle = 0
        self._phantom_energy = 0.0
        # The joint sample `advance` returned, which `observe` reuses; None once anything
        # else moved the data (reset, phantom moved, `show`).
        self._advanced: JointSample | None = None
        # MjData holds mj_forward's position and velocity stages of its own state (an
        # mj_forward since the state or the model last changed): the next physics step then
        # needs only mj_step2 (`_physics_step`), unless the integrator is RK4.
        self._forward_current = False
        self._split_step = self.model.opt.integrator != mujoco.mjtIntegrator.mjINT_RK4
        self.reset()

    # --- construction -------------------------------------------------------------------

    def _build(self) -> mujoco.MjSpec:
        p, lim = self.params, self.joint_limits
        armature = description.joint_armature(self.joint_names)
        spec = mujoco.MjSpec.from_file(str(self.urdf))
        spec.option.timestep = p.cycle_time / p.physics_substeps
        spec.option.integrator = _INTEGRATORS[p.integrator]
        spec.visual.global_.offwidth, spec.visual.global_.offheight = MAX_RENDER_SIZE
        for i, name in enumerate(self.joint_names):
            joint = spec.joint(name)
            if joint is None:
                raise WorldError(f"joint {name!r} not in {self.urdf}")
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.range = [lim.lower[i], lim.upper[i]]
            joint.solref_limit = [_STOP_TIMECONST_STEPS * spec.option.timestep, 1.0]
            joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.actfrcrange = [-lim.effort[i], lim.effort[i]]
            joint.actgravcomp = True
            joint.armature = armature[i]  # reflected rotor inertia, added to M(q)'s diagonal
            joint.damping = [p.joint_damping[i], 0.0, 0.0]  # linear; no polynomial terms
            joint.frictionloss = p.joint_friction[i]
            joint.solref_friction = [2.0 * spec.option.timestep, 1.0]
            joint.solimp_friction = _FRICTION_SOLIMP
            motor = spec.add_actuator(name=f"{name}_motor", target=name,
                                      trntype=mujoco.mjtTrn.mjTRN_JOINT)
            motor.set_to_motor()
            motor.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
            motor.ctrllimited = motor.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            motor.ctrlrange = motor.forcerange = [-lim.effort[i], lim.effort[i]]
        self._robot_body_names = tuple(b.name for b in spec.bodies if b.name != "world")
        for name in self._robot_body_names:
            spec.body(name).gravcomp = 1.0 if p.gravity_by_robot else 0.0
        tool = spec.body(description.TOOL_FRAME)
        if tool is None:
            raise WorldError(f"tool frame {description.TOOL_FRAME!r} not in {self.urdf}")
        tool.add_site(name=TOOL_SITE, size=[0.01, 0.0, 0.0], rgba=[0.1, 0.8, 0.1, 1.0])
        self._add_scene(spec)
        spec.worldbody.add_light(pos=[0.5, -1.0, 2.5], dir=[-0.2, 0.4, -1.0])
        eye, target = [1.9, -1.5, 1.2], [0.3, 0.0, 0.45]
        spec.worldbody.add_camera(name=CAMERA_NAME, pos=eye, quat=_look_at_quat(eye, target))
        return spec

    def _add_scene(self, spec: mujoco.MjSpec) -> None:
        table = self.scene.table
        if table.enabled:
            spec.worldbody.add_geom(
                name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.5 * s for s in table.size],
                pos=list(table.pose.xyz), quat=list(table.pose.quat_wxyz()),
                rgba=[0.55, 0.45, 0.35, 1.0])
        for obstacle in self.scene.obstacles:
            spec.worldbody.add_geom(
                name=f"obstacle_{obstacle.name}", type=_GEOM_TYPES[obstacle.shape],
                size=_geom_size(obstacle.shape, obstacle.size), pos=list(obstacle.pose.xyz),
                quat=list(obstacle.pose.quat_wxyz()), rgba=[0.5, 0.5, 0.6, 1.0])
        if self.scene.phantom is not None:
            self._add_phantom(spec, self.scene.phantom)

    @staticmethod
    def _add_phantom(spec: mujoco.MjSpec, ph: Phantom) -> None:
        """Rigid body on three slide springs to its anchor; its weight is carried (gravcomp),
        as a neck carries the head. Its geom has priority, so its solref and friction rule its
        contacts."""
        body = spec.worldbody.add_body(name=PHANTOM_BODY, pos=list(ph.pose.xyz),
                                       quat=list(ph.pose.quat_wxyz()), gravcomp=1.0)
        body.explicitinertial = True
        body.mass = ph.mass
        body.inertia = _inertia(ph.shape, ph.size, ph.mass)
        for axis_name, axis in (("x", [1, 0, 0]), ("y", [0, 1, 0]), ("z", [0, 0, 1])):
            body.add_joint(name=f"phantom_{axis_name}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                           axis=axis, stiffness=[ph.stiffness, 0.0, 0.0],
                           damping=[ph.damping, 0.0, 0.0])
        body.add_geom(name="phantom_geom", type=_GEOM_TYPES[ph.shape],
                      size=_geom_size(ph.shape, ph.size), rgba=[0.9, 0.75, 0.6, 1.0],
                      priority=1, friction=[ph.friction, 0.005, 0.0001],
                      solref=[ph.contact_timeconst, ph.contact_dampratio])

    def _index_model(self) -> None:
        m = self.model
        phantom = self.scene.phantom
        if phantom is not None and phantom.contact_timeconst < 2.0 * m.opt.timestep:
            raise WorldError(f"phantom.contact_timeconst = {phantom.contact_timeconst} s must be "
                             f">= 2 physics timesteps ({2.0 * m.opt.timestep} s)")
        obj = mujoco.mjtObj
        base = mujoco.mj_name2id(m, obj.mjOBJ_BODY, description.BASE_FRAME)
        if base < 0 or np.any(m.body_pos[base] != 0.0) or np.any(m.body_quat[base] != [1, 0, 0, 0]):
            raise WorldError(f"{description.BASE_FRAME!r} must sit at the world origin")
        jnt = [mujoco.mj_name2id(m, obj.mjOBJ_JOINT, n) for n in self.joint_names]
        self._qadr = _addresses([m.jnt_qposadr[j] for j in jnt])
        self._dadr = _addresses([m.jnt_dofadr[j] for j in jnt])
        self._act = _addresses([mujoco.mj_name2id(m, obj.mjOBJ_ACTUATOR, f"{n}_motor")
                                for n in self.joint_names])
        self.link_names = tuple(n for n in self._robot_body_names
                                if m.body_geomnum[mujoco.mj_name2id(m, obj.mjOBJ_BODY, n)] > 0)
        self._body_ids = {n: mujoco.mj_name2id(m, obj.mjOBJ_BODY, n)
                          for n in self._robot_body_names}
        self._link_ids = np.array([self._body_ids[n] for n in self.link_names])
        self._robot_bodies = np.array(sorted(self._body_ids.values()))
        # By body and geom id, as Python lists: the contact loops read them per contact (a
        # scene has a few contacts at most), where numpy calls cost more than the loop (µs each)
        robot_bodies = set(self._robot_bodies.tolist())
        self._is_robot_body = [b in robot_bodies for b in range(m.nbody)]
        link_rows = {int(b): row for row, b in enumerate(self._link_ids)}
        self._link_row = [link_rows.get(b, -1) for b in range(m.nbody)]
        self._geom_body = [int(b) for b in m.geom_bodyid]
        self._tool_site = mujoco.mj_name2id(m, obj.mjOBJ_SITE, TOOL_SITE)
        self._phantom = mujoco.mj_name2id(m, obj.mjOBJ_BODY, PHANTOM_BODY)
        if self._phantom >= 0:
            pj = [mujoco.mj_name2id(m, obj.mjOBJ_JOINT, f"phantom_{a}") for a in "xyz"]
            self._phantom_qadr = _addresses([m.jnt_qposadr[j] for j in pj])
            self._phantom_dadr = _addresses([m.jnt_dofadr[j] for j in pj])
        self._gravcomp_on = m.body_gravcomp[self._robot_bodies].copy()
        self._friction_off = m.dof_frictionloss[self._dadr].copy()
        self._frictionless = not self._friction_off.any()
        self._friction_brake = self._friction_off + self.params.brake_torque_ratio * np.asarray(
            self.joint_limits.effort)
        self._arm_mass = m.body_mass[self._robot_bodies]
        self._qvel_arm = np.zeros(m.nv)
        self._mqd = np.zeros(m.nv)
        self._jacp = np.zeros((3, m.nv))
        self._force = np.zeros(6)
        self._moment = np.zeros(3)  # r × f of one contact (`_contact_wrenches`)

    # --- public API ---------------------------------------------------------------------

    @property
    def cycle_time(self) -> float:
        """Control period [s]."""
        return self.params.cycle_time

    @property
    def timestep(self) -> float:
        """Physics timestep [s] = cycle_time / physics_substeps."""
        return float(self.model.opt.timestep)

    def reset(self, q0: ArrayLike | None = None, qd0: ArrayLike | None = None) -> StepResult:
        """Put the arm at ``q0`` [rad] (default: ``initial_joint_positions``) with ``qd0``
        [rad/s] (default 0), the phantom at rest at its anchor, no push, brakes released."""
        q = self._joint_vector("q0", self.params.initial_joint_positions if q0 is None else q0)
        qd = self._joint_vector("qd0", np.zeros(len(self.joint_names)) if qd0 is None else qd0)
        lower, upper = np.asarray(self.joint_limits.lower), np.asarray(self.joint_limits.upper)
        outside = np.flatnonzero((q < lower) | (q > upper))
        if outside.size:
            i = int(outside[0])
            raise WorldError(f"q0[{i}] ({self.joint_names[i]}) = {q[i]} rad outside the URDF "
                             f"range [{lower[i]}, {upper[i]}]")
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._qadr] = q
        self.data.qvel[self._dadr] = qd
        self._pushes.clear()
        self._set_braking(False)
        self._cycle = 0
        self._phantom_energy = 0.0
        self._forward()
        self._cycle_power, self._cycle_pushed = 0.0, False
        self._advanced = None
        return self.observe()

    def step(self, tau_cmd: ArrayLike, braking: bool = False) -> StepResult:
        """Advance one control cycle with the commanded joint torque ``tau_cmd`` [N*m], and
        observe the plant (`advance`, then `observe`).

        With ``braking`` the drives are off (``tau_cmd`` ignored) and the brakes closed.
        """
        self.advance(tau_cmd, braking)
        return self.observe()

    def advance(self, tau_cmd: ArrayLike, braking: bool = False) -> JointSample:
        """`step` without the full observation: the joint sample a 1 kHz node publishes.

        Why: building every `StepResult` field (contacts, energies, tool pose) cost the real-time
        node's cycle more than the physics; it calls `observe` only when a topic needs it.
        """
        tau = self._joint_vector("tau_cmd", tau_cmd)
        self._set_braking(braking)
        m, d = self.model, self.data
        d.ctrl[self._act] = 0.0 if braking else tau
        pushed = bool(self._pushes)
        energy = 0.0
        for _ in range(self.params.physics_substeps):
            self._apply_pushes()
            self._qvel_arm[:] = d.qvel
            self._physics_step()
            energy += self._phantom_power() * m.opt.timestep
            self._expire_pushes()
        self._phantom_energy += energy
        self._cycle += 1
        self._forward()  # everything reported is consistent with q, qd at the end
        self._cycle_power, self._cycle_pushed = energy / self.params.cycle_time, pushed
        self._advanced = self._sample()
        return self._advanced

    def observe(self) -> StepResult:
        """The plant at the end of the last cycle (or the reset), every field."""
        return self._result(self._cycle_power, self._cycle_pushed)

    @property
    def in_contact(self) -> bool:
        """Any contact in the scene now (the arm's, the phantom's or others')."""
        return self.data.ncon > 0

    def set_phantom_pose(self, pose: Pose) -> None:
        """Move the phantom's anchor to ``pose`` (base frame) and put it there at rest."""
        if self._phantom < 0:
            raise WorldError("the scene has no phantom")
        if not all(math.isfinite(v) for v in pose.xyz):
            raise WorldError(f"phantom position {tuple(pose.xyz)!r} m must be 3 finite numbers")
        self.model.body_pos[self._phantom] = pose.xyz
        self.model.body_quat[self._phantom] = pose.quat_wxyz()
        self.data.qpos[self._phantom_qadr] = 0.0
        self.data.qvel[self._phantom_dadr] = 0.0
        self._forward()
        self._advanced = None

    def apply_push(self, link: str, wrench: ArrayLike, duration: float) -> None:
        """Push ``link`` with ``wrench`` = (force [N], torque [N*m]) in the base frame, applied
        at the link's centre of mass, for ``duration`` [s] starting with the next step (a
        stand-in for a human pushing the arm). Pushes add up."""
        body = self._body_ids.get(link)
        if body is None:
            raise WorldError(f"unknown link {link!r}; links: {list(self._body_ids)}")
        w = np.asarray(wrench, dtype=float)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise WorldError(f"push wrench {wrench!r} must be 6 finite numbers (force, torque)")
        if not (math.isfinite(duration) and duration > 0.0):
            raise WorldError(f"push duration {duration!r} s must be > 0")
        substeps = max(1, round(duration / self.timestep))
        self._pushes.append((body, w.copy(), substeps))

    def show(self, q: ArrayLike, phantom_displacement: ArrayLike | None = None) -> None:
        """Pose the world at joint positions ``q`` [rad] and the phantom displaced from its
        anchor by ``phantom_displacement`` [m], at rest: a recorded instant, for a picture."""
        self.data.qpos[self._qadr] = self._joint_vector("q", q)
        self.data.qvel[:] = 0.0
        if phantom_displacement is not None and self._phantom >= 0:
            self.data.qpos[self._phantom_qadr] = np.asarray(phantom_displacement, dtype=float)
        self._forward()
        self._advanced = None

    def tool_pose(self) -> tuple[Array, Array]:
        """Ground-truth tool position [m] and rotation matrix of ``lwr_tool`` in the base frame."""
        d = self.data
        return d.site_xpos[self._tool_site].copy(), d.site_xmat[self._tool_site].reshape(3, 3)

    # --- internals ----------------------------------------------------------------------

    def _joint_vector(self, label: str, value: ArrayLike) -> Array:
        v = np.asarray(value, dtype=float)
        if v.shape != (len(self.joint_names),) or not all_finite(v):
            raise WorldError(f"{label} = {value!r} must be {len(self.joint_names)} finite numbers")
        return v

    def _set_braking(self, braking: bool) -> None:
        if braking == self._braking:
            return
        m = self.model
        m.body_gravcomp[self._robot_bodies] = 0.0 if braking else self._gravcomp_on
        m.dof_frictionloss[self._dadr] = self._friction_brake if braking else self._friction_off
        self._braking = braking
        self._forward_current = False  # gravity compensation and friction: the passive forces
        # (velocity stage) and the friction rows (position stage) change

    def _forward(self) -> None:
        mujoco.mj_forward(self.model, self.data)
        self._forward_current = True

    def _physics_step(self) -> None:
        """One mj_step; after an mj_forward of the same state and model, only its second half.

        Why: mj_step begins with the stages that mj_forward computed at the end of the last
        cycle (`advance` needs them for what it reports), identical as nothing they depend on
        changed since: the torque enters at the actuation stage, a push at the acceleration
        stage, both in mj_step2 (which then integrates, as mj_step; MuJoCo's split of mj_step
        into mj_step1 and mj_step2). That half was 7 of mj_step's 9 µs here, and `advance`
        is 4-5 µs shorter for it (docs/performance.md); every result stays bit for bit.
        Not with RK4, which mj_step2 does not integrate. mj_step1's checks of the positions and
        velocities (a reset, with a warning, of a state gone bad) are left out: a state gone
        bad shows in mj_step2's check of the accelerations, which resets it as mj_step does;
        to tell whether a check had reset the state, reading MuJoCo's warning counters, costs
        half the saving (3.4 µs)."""
        if self._forward_current and self._split_step:
            mujoco.mj_step2(self.model, self.data)
        else:
            mujoco.mj_step(self.model, self.data)
        self._forward_current = False

    def _apply_pushes(self) -> None:
        """The pushes' wrenches for the next substep; none: xfrc_applied stays zero (the last
        push's expiry, or the reset, cleared it)."""
        if not self._pushes:
            return
        xfrc = self.data.xfrc_applied
        xfrc[:] = 0.0
        for body, wrench, _ in self._pushes:
            xfrc[body] += wrench

    def _expire_pushes(self) -> None:
        if not self._pushes:
            return
        self._pushes = [(b, w, n - 1) for b, w, n in self._pushes if n > 1]
        if not self._pushes:
            self.data.xfrc_applied[:] = 0.0

    def _contact_force_world(self, i: int) -> Array:
        """Force and torque of contact ``i`` on its geom2, world frame."""
        mujoco.mj_contactForce(self.model, self.data, i, self._force)
        frame = self.data.contact[i].frame.reshape(3, 3)
        return np.concatenate((frame.T @ self._force[:3], frame.T @ self._force[3:]))

    def _phantom_power(self) -> float:
        """Power [W] the robot delivers to the phantom in the substep just taken.

        After ``mj_step`` (Euler/implicitfast) contacts, forces and kinematics belong to the
        start of the substep, as does the saved ``qvel``; with RK4 they come from its last
        stage, a close approximation.
        """
        d, m = self.data, self.model
        if self._phantom < 0 or d.ncon == 0:
            return 0.0
        power = 0.0
        phantom, body_of, on_robot = self._phantom, self._geom_body, self._is_robot_body
        for i in range(d.ncon):
            contact = d.contact[i]
            b1, b2 = body_of[contact.geom1], body_of[contact.geom2]
            if b2 == phantom and on_robot[b1]:
                robot, sign = b1, 1.0
            elif b1 == phantom and on_robot[b2]:
                robot, sign = b2, -1.0
            else:
                continue
            wrench = self._contact_force_world(i)
            mujoco.mj_jac(m, d, self._jacp, None, contact.pos, robot)
            power += sign * float(wrench[:3] @ (self._jacp @ self._qvel_arm))
        return power

    def _contact_wrenches(self) -> tuple[Array, Array, int]:
        """Summed contact wrenches per robot link and on the phantom; robot contact count."""
        d = self.data
        links = np.zeros((len(self.link_names), 6))
        phantom = np.zeros(6)
        if d.ncon == 0:
            return links, phantom, 0
        phantom_id, body_of, on_robot = self._phantom, self._geom_body, self._is_robot_body
        link_row = self._link_row
        robot_contacts = 0
        for i in range(d.ncon):
            contact = d.contact[i]
            b1, b2 = body_of[contact.geom1], body_of[contact.geom2]
            robot_contact = on_robot[b1] or on_robot[b2]
            if not (robot_contact or phantom_id in (b1, b2)):
                continue
            robot_contacts += int(robot_contact)
            wrench = self._contact_force_world(i)
            point = contact.pos
            for body, sign in ((b1, -1.0), (b2, 1.0)):
                if body != phantom_id and link_row[body] < 0:
                    continue
                f, t = sign * wrench[:3], sign * wrench[3:]
                mujoco.mju_cross(self._moment, point - d.xpos[body], f)  # 0.8 µs; np.cross 25 µs
                w = np.concatenate((f, t + self._moment))
                if body == phantom_id:
                    phantom += w
                else:
                    links[link_row[body]] += w
        return links, phantom, robot_contacts

    def arm_energy(self) -> ArmEnergy:
        """The arm's energy at the end of the last cycle (or the reset).

        Not part of `observe`: only the energy checks read it, and it was over a third of every
        observation (the offline runner observes every cycle, the node in contact too).
        """
        m, d = self.model, self.data
        self._qvel_arm[:] = 0.0
        self._qvel_arm[self._dadr] = d.qvel[self._dadr]
        mujoco.mj_mulM(m, d, self._mqd, self._qvel_arm)
        kinetic = 0.5 * float(self._qvel_arm @ self._mqd)
        potential = -float(self._arm_mass @ (d.xipos[self._robot_bodies] @ m.opt.gravity))
        return ArmEnergy(kinetic=kinetic, potential=potential)

    def _tau_msr(self) -> Array:
        """Drive torque on the link side: actuator (incl. gravity comp.) + damping + friction."""
        d = self.data
        tau = d.qfrc_actuator[self._dadr] + d.qfrc_damper[self._dadr]
        if not self._braking and self._frictionless:
            return tau  # no friction constraint rows to read
        friction = np.zeros(self.model.nv)
        rows = np.flatnonzero(d.efc_type[:d.nefc] == _FRICTION_DOF)
        np.add.at(friction, d.efc_id[rows], d.efc_force[rows])
        return tau + friction[self._dadr]

    def _sample(self) -> JointSample:
        d = self.data
        return JointSample(q=_frozen(d.qpos[self._qadr]), qd=_frozen(d.qvel[self._dadr]),
                           tau_msr=_sealed(self._tau_msr()))

    def _result(self, phantom_power: float, pushed: bool) -> StepResult:
        d = self.data
        links, phantom, robot_contacts = self._contact_wrenches()
        position, rotation = self.tool_pose()
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, rotation.reshape(9))
        gravity = (d.qfrc_gravcomp[self._dadr] if not self._braking
                   else np.zeros(len(self.joint_names)))
        displacement = (d.qpos[self._phantom_qadr] if self._phantom >= 0 else np.zeros(3))
        if self._phantom >= 0:
            displacement = d.xmat[self._phantom].reshape(3, 3) @ displacement
        sample = self._advanced if self._advanced is not None else self._sample()
        return StepResult(
            time=float(d.time), cycle=self._cycle, q=sample.q,
            qd=sample.qd, tau_cmd=_frozen(d.actuator_force[self._act]),
            tau_gravity=_frozen(gravity), tau_msr=sample.tau_msr,
            tool_position=_sealed(position), tool_quat_wxyz=_sealed(quat),
            tool_rotation=_frozen(rotation), link_wrenches=_sealed(links),
            phantom_wrench=_sealed(phantom), phantom_power=phantom_power,
            phantom_energy=self._phantom_energy, phantom_displacement=_sealed(displacement),
            robot_contacts=robot_contacts, braking=self._braking,
            push_active=pushed)
