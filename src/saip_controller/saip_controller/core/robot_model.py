"""Kinematics and dynamics of the arm from its URDF, through Pinocchio (chapter 2, (2.28)).

Nothing is hand-derived: forward kinematics, the Jacobian, M(q), C(q,q̇)q̇, G(q) and the
derivatives needed by the feedforward (3.32) all come from Pinocchio. Conventions are mapped
explicitly to the thesis':

- Pinocchio's frame Jacobian in ``pin.WORLD`` gives the spatial velocity of the tool at the
  base (world) origin, ordered [v; ω]. That is the spatial twist T_t^{0,0} = J(q)q̇ of
  (2.17), whose tilde form is Ḣ_t^0 (H_t^0)⁻¹; the thesis orders it [ω; v], so the rows are
  swapped.
- M(q) includes the drives' reflected rotor inertia (Pinocchio ``model.armature``, the
  same values the simulator gives MuJoCo); ``crba``, ``computeMinverse``, ``aba`` and
  ``rnea`` all account for it, the gravity and Coriolis terms do not depend on it.
- ``pin.crba`` (Python binding) returns the full symmetric M(q); ``nonLinearEffects`` is
  C(q,q̇)q̇ + G(q); ``computeMinverse`` returns the full symmetric M(q)⁻¹ (articulated-body
  algorithm, O(n²), cheaper than inverting M), which the energy tanks need to predict the
  work of a torque held over one period.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from lwr_description import TOOL_FRAME, joint_armature

from .errors import InputError, ModelError
from .screw import FloatArray

#: Rows of Pinocchio's [v; ω] Jacobian in the thesis' order [ω; v] (2.6).
_OMEGA_FIRST = np.array((3, 4, 5, 0, 1, 2))


def _read_only(a: FloatArray) -> FloatArray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, slots=True)
class JointLimits:
    """Joint limits read from the model, each (n,): position [rad], velocity [rad/s],
    effort [N·m]."""

    position_lower: FloatArray
    position_upper: FloatArray
    velocity: FloatArray
    effort: FloatArray


class RobotState(NamedTuple):
    """One snapshot of the arm's kinematics and dynamics at (q, q̇); arrays read-only.

    A NamedTuple rather than a dataclass: it is built every cycle.

    Attributes:
        q: joint positions (n,) [rad].
        qd: joint velocities (n,) [rad/s].
        H_t0: tool pose in the base frame H_t^0 (4, 4) [m].
        J: spatial Jacobian (2.17), twists [ω; v] at the base origin, (6, n).
        M: inertia matrix M(q) (3.3), (n, n) [kg·m²].
        Minv: its inverse M(q)⁻¹, (n, n) [1/(kg·m²)].
        Cqd: Coriolis/centrifugal torque C(q,q̇)q̇ (3.3), (n,) [N·m].
        G: gravity torque G(q) (3.3), (n,) [N·m].
        dG_dq: ∂G/∂q, the feedforward's C (3.32), (n, n) [N·m/rad], or None if not computed.
        dCqd_dqd: ∂(C(q,q̇)q̇)/∂q̇, the feedforward's B (3.32), (n, n) [N·m·s/rad], or None.
    """

    q: FloatArray
    qd: FloatArray
    H_t0: FloatArray
    J: FloatArray
    M: FloatArray
    Minv: FloatArray
    Cqd: FloatArray
    G: FloatArray
    dG_dq: FloatArray | None  # noqa: N815 - the thesis' symbols
    dCqd_dqd: FloatArray | None  # noqa: N815


class RobotModel:
    """Pinocchio model and data of the arm, loaded once from the URDF by path.

    Each `compute` returns a fresh immutable `RobotState`; the Pinocchio data (all the
    per-cycle work buffers) is allocated once here. Not thread-safe: one instance per thread.
    """

    def __init__(
        self,
        urdf_path: str | Path,
        tool_frame: str = TOOL_FRAME,
        joint_names: tuple[str, ...] | None = None,
        armature: Sequence[float] | None = None,
    ) -> None:
        """Load the URDF.

        Args:
            urdf_path: path of the robot's URDF file.
            tool_frame: name of the tool frame Ψ_t (a link or fixed-joint frame).
            joint_names: if given, the model's joints must be exactly these, in this order.
            armature: reflected rotor inertia of each joint's drive (n,) [kg·m²], added to
                the diagonal of M(q); URDF cannot carry it. None: ``lwr_description``'s, which
                the simulator uses too (zeros for joints not the LWR 4+'s).
        Raises:
            ModelError: the file, the frame or the expected joints are missing, or the
                armature is not n finite values ≥ 0.
        """
        path = Path(urdf_path)
        if not path.is_file():
            raise ModelError(f"URDF {str(path)!r} does not exist")
        self._model = pin.buildModelFromUrdf(str(path))
        self._data = self._model.createData()
        names = tuple(self._model.names[1:])
        if self._model.nq != self._model.nv:
            raise ModelError(f"URDF {str(path)!r}: only revolute/prismatic joints supported")
        if joint_names is not None and names != tuple(joint_names):
            raise ModelError(f"URDF {str(path)!r} has joints {names}, expected {joint_names}")
        if not self._model.existFrame(tool_frame):
            raise ModelError(f"URDF {str(path)!r} has no frame {tool_frame!r}")
        self._tool_id = self._model.getFrameId(tool_frame)
        self._joint_names = names
        rotor = np.array(joint_armature(names) if armature is None else armature, dtype=float)
        if rotor.shape != (self._model.nv,) or not np.all(np.isfinite(rotor)) or np.any(
            rotor < 0.0
        ):
            raise ModelError(
                f"armature {armature!r} must be {self._model.nv} finite values >= 0 [kg·m²]"
            )
        self._model.armature = rotor  # crba, computeMinverse, aba and rnea all include it
        self._armature = _read_only(rotor.copy())
        self._a_zero = np.zeros(self._model.nv)
        self._shape = (int(self._model.nv),)
        self._limits = JointLimits(
            _read_only(np.array(self._model.lowerPositionLimit)),
            _read_only(np.array(self._model.upperPositionLimit)),
            _read_only(np.array(self._model.velocityLimit)),
            _read_only(np.array(self._model.effortLimit)),
        )

    @property
    def nv(self) -> int:
        """Number of joints n."""
        return int(self._model.nv)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in model (and q) order."""
        return self._joint_names

    @property
    def armature(self) -> FloatArray:
        """Reflected rotor inertia of each joint (n,) [kg·m²], included in M(q)."""
        return self._armature

    @property
    def limits(self) -> JointLimits:
        """Position, velocity and effort limits from the URDF."""
        return self._limits

    def reach_sphere(self) -> tuple[FloatArray, float]:
        """Centre [m] (base frame) and radius [m] of the ball the tool origin can reach.

        For an arm whose first two axes intersect (the LWR 4+ shoulder) that point is fixed,
        and the tool is farthest from it with the arm stretched (q = 0, links in line): the
        radius is that distance. Used to refuse setpoints no configuration can reach.
        """
        q0 = pin.neutral(self._model)
        data = self._model.createData()
        pin.framesForwardKinematics(self._model, data, q0)
        shoulder = np.array(data.oMi[2].translation)
        tool = np.array(data.oMf[self._tool_id].translation)
        return _read_only(shoulder), float(np.linalg.norm(tool - shoulder))

    def tool_pose(self, q: FloatArray) -> FloatArray:
        """H_t^0 (4, 4) [m] at q alone (forward kinematics, nothing else): the rest pose of
        a joint reference, once per cycle of a trajectory."""
        pin.forwardKinematics(self._model, self._data, q)
        return pin.updateFramePlacement(self._model, self._data, self._tool_id).homogeneous

    def compute(self, q: FloatArray, qd: FloatArray, derivatives: bool = False) -> RobotState:
        """Kinematics and dynamics at (q, q̇).

        Args:
            q: joint positions (n,) [rad].
            qd: joint velocities (n,) [rad/s].
            derivatives: also compute ∂G/∂q and ∂(Cq̇)/∂q̇ (the feedforward's C and B, 3.32),
                from ``computeGeneralizedGravityDerivatives`` and ``computeRNEADerivatives``
                at q̈ = 0 (where ∂τ/∂q̇ of the inverse dynamics is exactly ∂(Cq̇)/∂q̇).
        Raises:
            InputError: q or q̇ is not of shape (n,).
        """
        H_t0, J, M, Minv, G, Cqd = self.cycle_terms(q, qd)
        dG_dq = dCqd_dqd = None
        if derivatives:
            model, data = self._model, self._data
            dG_dq = _read_only(pin.computeGeneralizedGravityDerivatives(model, data, q))
            dCqd_dqd = _read_only(
                np.array(pin.computeRNEADerivatives(model, data, q, qd, self._a_zero)[1])
            )
        q, qd = q.copy(), qd.copy()
        for a in (q, qd, H_t0, J, M, Minv, Cqd, G):
            a.setflags(write=False)
        return RobotState(q=q, qd=qd, H_t0=H_t0, J=J, M=M, Minv=Minv, Cqd=Cqd, G=G, dG_dq=dG_dq,
                          dCqd_dqd=dCqd_dqd)

    def cycle_terms(
        self, q: FloatArray, qd: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """What one SAIP cycle needs at (q, q̇), without the snapshot (`compute` wraps it).

        Each Pinocchio algorithm runs once; every array is a fresh, writable copy that
        nothing else references (Pinocchio's bindings copy out of ``data``), and q, q̇ are not
        copied: the 1 kHz step's hot path, which freezes only what it hands out.

        Returns:
            (H_t0, J, M, Minv, G, Cqd), as in `RobotState`.
        Raises:
            InputError: q or q̇ is not of shape (n,).
        """
        model, data, tool = self._model, self._data, self._tool_id
        if q.shape != self._shape:
            raise InputError("q", q, f"expected shape ({model.nv},), got {q.shape}")
        if qd.shape != self._shape:
            raise InputError("qd", qd, f"expected shape ({model.nv},), got {qd.shape}")
        pin.computeJointJacobians(model, data, q)  # forward kinematics and joint Jacobians
        H_t0 = pin.updateFramePlacement(model, data, tool).homogeneous
        J = pin.getFrameJacobian(model, data, tool, pin.WORLD).take(_OMEGA_FIRST, 0)
        M = pin.crba(model, data, q)
        Minv = pin.computeMinverse(model, data, q)
        G = pin.computeGeneralizedGravity(model, data, q)
        Cqd = pin.nonLinearEffects(model, data, q, qd) - G
        return H_t0, J, M, Minv, G, Cqd
