"""Trajectories the controller samples itself, at each joint state's stamp.

Joint trajectories follow joint_trajectory_controller's rules: between two points the
interpolation is quintic where both give velocities and accelerations, cubic where both give
velocities, linear otherwise; after the last point its position is held (ṙ = r̈ = 0); a start
stamp of zero means the first joint state after arrival. A new trajectory replaces the
current one from its start time on (what was queued to start later is dropped); between its
activation and its first point the target is interpolated from the current desired state (or
the measured one). Pose trajectories are the Cartesian counterpart: poses at times, sampled
on the SE(3) geodesic between them, H(s) = H_i exp(s log(H_i⁻¹ H_{i+1})) (Pinocchio's
``exp6``/``log6``).

Everything heavy (validation, polynomial coefficients, the segments' twists) is done once
when a trajectory is built; a sample costs one small product of a power vector with the
segment's precomputed coefficients (joints) or one ``exp6`` (poses), then the reference's
forward kinematics. Times: [ns] for stamps (the joint states' clock), [s] from the start.
"""

from __future__ import annotations

import bisect
import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from saip_common.stamps import NS_PER_S

from .errors import SaipError
from .feedforward import JointReference
from .robot_model import JointLimits, RobotModel
from .saip_step import SaipTarget
from .screw import FloatArray

# Instants per segment (besides the points) at which positions and speeds are checked
# against the joint limits: a cubic or quintic can overshoot between its points.
CHECK_SAMPLES = 32
_LIMIT_ROUNDING = 1e-9  # relative, on a limit

LINEAR, CUBIC, QUINTIC = 1, 3, 5


class TrajectoryError(SaipError, ValueError):
    """A trajectory the controller refuses; ``kind`` is the diagnostics counter it goes to
    (``setpoint_malformed``, ``setpoint_not_finite``, ``setpoint_times``,
    ``setpoint_out_of_range``, ``setpoint_too_fast``)."""

    def __init__(self, kind: str, reason: str) -> None:
        super().__init__(reason)
        self.kind = kind


def _coefficients(T: float, p0: FloatArray, p1: FloatArray, v0: FloatArray | None,
                  v1: FloatArray | None, a0: FloatArray | None, a1: FloatArray | None
                  ) -> tuple[int, FloatArray]:
    """Degree and the (6, 3n) matrix K of one segment of duration T [s], such that
    [r, ṙ, r̈] = (1, s, …, s⁵) K at s = (t − t_i)/T: the Hermite polynomial of the ends'
    given derivatives, in the normalised time s ∈ [0, 1]."""
    n = p0.size
    c = np.zeros((6, n))
    d = p1 - p0
    c[0] = p0
    if v0 is not None and v1 is not None and a0 is not None and a1 is not None:
        degree = QUINTIC
        c[1], c[2] = v0 * T, 0.5 * a0 * T * T
        c[3] = 10.0 * d - (6.0 * v0 + 4.0 * v1) * T - (1.5 * a0 - 0.5 * a1) * T * T
        c[4] = -15.0 * d + (8.0 * v0 + 7.0 * v1) * T + (1.5 * a0 - a1) * T * T
        c[5] = 6.0 * d - 3.0 * (v0 + v1) * T - 0.5 * (a0 - a1) * T * T
    elif v0 is not None and v1 is not None:
        degree = CUBIC
        c[1] = v0 * T
        c[2] = 3.0 * d - (2.0 * v0 + v1) * T
        c[3] = -2.0 * d + (v0 + v1) * T
    else:
        degree = LINEAR
        c[1] = d
    K = np.zeros((6, 3 * n))
    K[:, :n] = c
    k = np.arange(1.0, 6.0)
    K[:5, n:2 * n] = (k[:, None] * c[1:]) / T  # d/dt = (1/T) d/ds
    K[:4, 2 * n:] = (k[:4, None] * k[1:, None] * c[2:]) / (T * T)
    return degree, K


def _powers(s: float) -> FloatArray:
    s2 = s * s
    return np.array((1.0, s, s2, s2 * s, s2 * s2, s2 * s2 * s))


@dataclass(frozen=True, slots=True)
class _Segments:
    """Polynomial pieces between knots at ``times`` [s]: K[i] covers [times[i], times[i+1]]."""

    times: tuple[float, ...]
    K: FloatArray  # (m − 1, 6, 3n)
    n: int

    def sample(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """r, ṙ, r̈ at t ∈ [times[0], times[−1]] [s] from the start."""
        i = min(max(bisect.bisect_right(self.times, t) - 1, 0), len(self.times) - 2)
        t0, t1 = self.times[i], self.times[i + 1]
        out = _powers((t - t0) / (t1 - t0)).dot(self.K[i])
        out.setflags(write=False)
        n = self.n
        return out[:n], out[n:2 * n], out[2 * n:]


def _segments(times: Sequence[float], positions: FloatArray,
              velocities: Sequence[FloatArray | None],
              accelerations: Sequence[FloatArray | None]) -> _Segments:
    K = np.stack([
        _coefficients(times[i + 1] - times[i], positions[i], positions[i + 1], velocities[i],
                      velocities[i + 1], accelerations[i], accelerations[i + 1])[1]
        for i in range(len(times) - 1)])
    return _Segments(tuple(times), K, positions.shape[1])


@dataclass(frozen=True, slots=True)
class JointTrajectoryPlan:
    """A validated joint trajectory, ready to sample (`JointTrajectoryPlan.build`).

    Attributes:
        start_ns: start time in the joint states' clock [ns]; 0: the first state after
            arrival.
        times: time_from_start of each point [s], strictly increasing, ≥ 0.
        positions: (m, n) [rad]; velocities, accelerations: per point (n,) or None (not
            given) [rad/s], [rad/s²].
        segments: the pieces between the points (None for a single point).
    """

    start_ns: int
    times: tuple[float, ...]
    positions: FloatArray
    velocities: tuple[FloatArray | None, ...]
    accelerations: tuple[FloatArray | None, ...]
    segments: _Segments | None

    @classmethod
    def build(cls, start_ns: int, times: Sequence[float], positions: Sequence[Sequence[float]],
              velocities: Sequence[Sequence[float]], accelerations: Sequence[Sequence[float]],
              limits: JointLimits) -> JointTrajectoryPlan:
        """Validate a trajectory in model joint order; an empty velocity or acceleration list
        means not given at that point.

        Raises:
            TrajectoryError: no point, mismatched lengths, a value not finite, times not
                strictly increasing (or negative), a position outside the URDF range or a
                speed above the URDF velocity limit, at a point or between points.
        """
        n = limits.velocity.size
        m = len(positions)
        if m == 0:
            raise TrajectoryError("setpoint_malformed", "trajectory has no points")
        if len(times) != m or len(velocities) != m or len(accelerations) != m:
            raise TrajectoryError("setpoint_malformed", "per-point lists of different lengths")
        p = np.empty((m, n))
        given: dict[str, list[FloatArray | None]] = {"velocities": [], "accelerations": []}
        for i in range(m):
            if len(positions[i]) != n:
                raise TrajectoryError("setpoint_malformed",
                                      f"point {i}: {len(positions[i])} positions for {n} joints")
            p[i] = positions[i]
            for label, values in (("velocities", velocities[i]),
                                  ("accelerations", accelerations[i])):
                if len(values) == 0:
                    given[label].append(None)
                elif len(values) != n:
                    raise TrajectoryError("setpoint_malformed",
                                          f"point {i}: {len(values)} {label} for {n} joints")
                else:
                    given[label].append(np.array(values, dtype=float))
        arrays = [p, *(a for a in given["velocities"] + given["accelerations"] if a is not None)]
        t = np.array(times, dtype=float)
        if not all(np.isfinite(a).all() for a in arrays) or not np.isfinite(t).all():
            raise TrajectoryError("setpoint_not_finite", "a value is not finite")
        if t[0] < 0.0 or np.any(np.diff(t) <= 0.0):
            raise TrajectoryError("setpoint_times", f"time_from_start {t.tolist()} [s] not "
                                  "strictly increasing from ≥ 0")
        segments = (None if m == 1 else
                    _segments(t.tolist(), p, given["velocities"], given["accelerations"]))
        plan = cls(start_ns=start_ns, times=tuple(t.tolist()), positions=p,
                   velocities=tuple(given["velocities"]),
                   accelerations=tuple(given["accelerations"]), segments=segments)
        plan._check_limits(limits)
        for a in arrays:
            a.setflags(write=False)
        return plan

    def _check_limits(self, limits: JointLimits) -> None:
        """Positions and speeds at the points and at CHECK_SAMPLES instants of each segment."""
        lo = limits.position_lower - _LIMIT_ROUNDING * np.abs(limits.position_lower)
        hi = limits.position_upper + _LIMIT_ROUNDING * np.abs(limits.position_upper)
        v_max = limits.velocity * (1.0 + _LIMIT_ROUNDING)
        r, rd = self.positions, [v for v in self.velocities if v is not None]
        if self.segments is not None:
            n = self.segments.n
            s = np.linspace(0.0, 1.0, CHECK_SAMPLES + 2)
            basis = s[:, None] ** np.arange(6)  # (samples, 6)
            values = np.einsum("sk,ikc->isc", basis, self.segments.K)  # (m − 1, samples, 3n)
            r = np.concatenate([r, values[:, :, :n].reshape(-1, n)])
            rd = [*rd, *values[:, :, n:2 * n].reshape(-1, n)]
        outside = np.flatnonzero(((r < lo) | (r > hi)).any(axis=0))
        if outside.size:
            raise TrajectoryError("setpoint_out_of_range",
                                  f"positions of joints {outside.tolist()} (model order) leave "
                                  "the URDF range")
        if rd:
            fast = np.flatnonzero((np.abs(np.array(rd)) > v_max).any(axis=0))
            if fast.size:
                raise TrajectoryError(
                    "setpoint_too_fast", f"joints {fast.tolist()} (model order) faster than "
                    f"their URDF velocity limits {limits.velocity[fast].tolist()} [rad/s]")

    @property
    def duration(self) -> float:
        """time_from_start of the last point [s]."""
        return self.times[-1]


@dataclass(frozen=True, slots=True)
class PoseTrajectoryPlan:
    """Tool poses H_d^0 at times from the start [s], sampled on the SE(3) geodesic.

    Attributes:
        start_ns: as `JointTrajectoryPlan.start_ns`.
        times: strictly increasing, ≥ 0 [s].
        poses: the knots.
        twists: log6(H_i⁻¹ H_{i+1}) of each segment, the body twist × duration.
    """

    start_ns: int
    times: tuple[float, ...]
    poses: tuple[pin.SE3, ...]
    twists: tuple[pin.Motion, ...]

    @classmethod
    def build(cls, start_ns: int, times: Sequence[float], poses: Sequence[FloatArray]
              ) -> PoseTrajectoryPlan:
        """Poses (4, 4) already checked one by one (finite, unit quaternion, reachable).

        Raises:
            TrajectoryError: no pose, lengths differ, times not strictly increasing from ≥ 0.
        """
        if not poses:
            raise TrajectoryError("setpoint_malformed", "trajectory has no poses")
        if len(times) != len(poses):
            raise TrajectoryError("setpoint_malformed", "as many times as poses needed")
        t = np.array(times, dtype=float)
        if not np.isfinite(t).all():
            raise TrajectoryError("setpoint_not_finite", "a time is not finite")
        if t[0] < 0.0 or np.any(np.diff(t) <= 0.0):
            raise TrajectoryError("setpoint_times", f"times {t.tolist()} [s] not strictly "
                                  "increasing from ≥ 0")
        knots = tuple(pin.SE3(np.array(H, dtype=float)) for H in poses)
        twists = tuple(pin.log6(a.actInv(b)) for a, b in itertools.pairwise(knots))
        return cls(start_ns=start_ns, times=tuple(t.tolist()), poses=knots, twists=twists)


Plan = JointTrajectoryPlan | PoseTrajectoryPlan | SaipTarget


class _Joint:
    """An active joint trajectory: its plan, absolute start, and the approach to point 0."""

    def __init__(self, plan: JointTrajectoryPlan, start_ns: int, t_ns: int,
                 anchor: tuple[FloatArray, FloatArray, FloatArray], model: RobotModel
                 ) -> None:
        self.plan, self.start_ns, self.model = plan, start_ns, model
        first = (t_ns - start_ns) / NS_PER_S  # activation, in the plan's time
        self.approach: _Segments | None = None
        if plan.times[0] > first:  # from the desired (or measured) state to point 0
            self.approach = _segments(
                [first, plan.times[0]], np.stack([anchor[0], plan.positions[0]]),
                [anchor[1], plan.velocities[0]], [anchor[2], plan.accelerations[0]])
        zero = np.zeros(plan.positions.shape[1])
        zero.setflags(write=False)
        self._held = JointReference.trusted(plan.positions[-1], zero, zero)
        H = np.array(model.tool_pose(plan.positions[-1]))
        self._hold = SaipTarget.from_kinematics(H, self._held)
        self._hold_pose = SaipTarget.from_kinematics(H)

    def sample(self, t_ns: int, hold_s: float) -> SaipTarget:
        """The target at t_ns; ``hold_s``: see `TargetFollower.target`."""
        t = (t_ns - self.start_ns) / NS_PER_S
        plan = self.plan
        if t >= plan.duration:
            stale = hold_s > 0.0 and t - plan.duration > hold_s
            target = self._hold_pose if stale else self._hold
        else:
            part = self.approach if t < plan.times[0] else plan.segments
            assert part is not None  # t < duration: a segment or the approach covers t
            reference = JointReference.trusted(*part.sample(t))
            target = SaipTarget.from_kinematics(self.model.tool_pose(reference.r), reference)
        return target

    def desired(self, t_ns: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """r, ṙ, r̈ at t_ns: where a replacing trajectory starts from."""
        reference = self.sample(t_ns, 0.0).joint_reference or self._held
        return reference.r, reference.rd, reference.rdd


class _Pose:
    """An active pose trajectory: its plan, absolute start, the approach to pose 0."""

    def __init__(self, plan: PoseTrajectoryPlan, start_ns: int, t_ns: int,
                 anchor: FloatArray) -> None:
        self.plan, self.start_ns = plan, start_ns
        self.first = (t_ns - start_ns) / NS_PER_S
        self.anchor = pin.SE3(np.array(anchor))
        self.approach = pin.log6(self.anchor.actInv(plan.poses[0]))
        self._hold = SaipTarget.from_kinematics(plan.poses[-1].homogeneous)

    def sample(self, t_ns: int, hold_s: float = 0.0) -> SaipTarget:
        """The target at t_ns (``hold_s`` unused: a pose has no feedforward to drop)."""
        t = (t_ns - self.start_ns) / NS_PER_S
        plan = self.plan
        if t >= plan.times[-1]:
            target = self._hold
        else:
            if t < plan.times[0]:
                base, twist, t0, t1 = self.anchor, self.approach, self.first, plan.times[0]
            else:
                i = bisect.bisect_right(plan.times, t) - 1
                base, twist, t0, t1 = (plan.poses[i], plan.twists[i], plan.times[i],
                                       plan.times[i + 1])
            H = (base * pin.exp6(twist * ((t - t0) / (t1 - t0)))).homogeneous
            target = SaipTarget.from_kinematics(H)
        return target


class TargetFollower:
    """The target of each cycle, from the setpoints given so far (one per loop: not shared
    between threads; it uses its model's Pinocchio data).

    ``submit`` queues a setpoint in arrival order at the cycle it is first seen; ``target``
    activates what has started and samples it. A pose setpoint (a `SaipTarget`) takes effect
    at once and drops everything queued, as does ``hold``.
    """

    def __init__(self, model: RobotModel) -> None:
        self._model = model
        self._queue: list[tuple[int, JointTrajectoryPlan | PoseTrajectoryPlan]] = []
        self._active: _Joint | _Pose | None = None
        self._fixed: SaipTarget | None = None

    def hold(self, target: SaipTarget) -> None:
        """Track ``target`` from now on; forget every trajectory (a new session)."""
        self._queue.clear()
        self._active, self._fixed = None, target

    def submit(self, plan: Plan, t_ns: int) -> None:
        """A setpoint arrived before the state of ``t_ns``: from its start on (zero: t_ns) it
        replaces what was current and drops what was queued to start at or after it."""
        if isinstance(plan, SaipTarget):
            self.hold(plan)
            return
        start = plan.start_ns if plan.start_ns > 0 else t_ns
        self._queue = [item for item in self._queue if item[0] < start]
        self._queue.append((start, plan))

    def target(self, t_ns: int, q: FloatArray, qd: FloatArray, hold_s: float) -> SaipTarget:
        """The target at the joint state of ``t_ns`` (q [rad], q̇ [rad/s] measured);
        ``hold_s`` [s]: how long after a joint trajectory's end its feedforward holds the
        last point (then its pose alone; 0: for ever)."""
        while self._queue and self._queue[0][0] <= t_ns:
            start, plan = self._queue.pop(0)
            self._activate(plan, start, t_ns, q, qd)
        if self._active is not None:
            return self._active.sample(t_ns, hold_s)
        assert self._fixed is not None, "hold() or a setpoint before the first target()"
        return self._fixed

    def _activate(self, plan: JointTrajectoryPlan | PoseTrajectoryPlan, start: int, t_ns: int,
                  q: FloatArray, qd: FloatArray) -> None:
        current = self._active
        if isinstance(plan, JointTrajectoryPlan):
            if isinstance(current, _Joint):
                anchor = current.desired(t_ns)
            else:
                anchor = (np.array(q, dtype=float), np.array(qd, dtype=float), np.zeros(q.size))
            self._active = _Joint(plan, start, t_ns, anchor, self._model)
        else:
            pose = current.sample(t_ns, 0.0) if current is not None else self._fixed
            assert pose is not None
            self._active = _Pose(plan, start, t_ns, pose.H_d0)
        self._fixed = None
