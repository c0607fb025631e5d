"""Scene of the simulated LWR 4+: table, static obstacles and a compliant human-like phantom.

The scene is data only (frozen records, no MuJoCo); ``lwr_sim.world`` turns it into bodies.
All poses are in the robot base frame ``lwr_base_link``, which is the MuJoCo world frame:
``xyz`` in m, ``rpy`` in rad (fixed-axis roll, pitch, yaw about x, y, z).

The phantom stands in for a human head or torso in the collision experiments of the thesis
(section 3.3, eqs. 3.11-3.12 quote head injury limits): a rigid sphere or box of mass ``mass``
hung on a 3-DOF translational spring-damper (``stiffness`` N/m, ``damping`` N*s/m per axis of
the phantom frame) to a world anchor at ``pose``. Its surface softness is given the way MuJoCo
defines a soft contact, a mass-normalised spring-damper of time constant ``contact_timeconst``
[s] and damping ratio ``contact_dampratio`` [1] (stiffer for a smaller time constant; roughly
k = mass / (timeconst * dampratio)**2 N/m when the arm is much heavier than the phantom).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import yaml

from saip_common.values import BadValueError, finite_number, number_items


class SceneError(ValueError):
    """A scene description is invalid; names the offending field path and value."""

    def __init__(self, field_path: str, value: object, reason: str) -> None:
        super().__init__(f"scene field {field_path!r} = {value!r}: {reason}")
        self.field_path = field_path
        self.value = value
        self.reason = reason


class Shape(Enum):
    """Primitive shapes available for obstacles and the phantom."""

    BOX = "box"
    SPHERE = "sphere"


@dataclass(frozen=True)
class Pose:
    """A pose in the base frame: position [m] and fixed-axis roll-pitch-yaw [rad]."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def quat_wxyz(self) -> tuple[float, float, float, float]:
        """Unit quaternion (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll): MuJoCo's, with the
        extrinsic sequence X, Y, Z (URDF's rpy convention)."""
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, np.array(self.rpy, dtype=float), "XYZ")
        w, x, y, z = quat.tolist()
        return (w, x, y, z)


@dataclass(frozen=True)
class Table:
    """A static box the robot stands on or next to; ``size`` = full extents (x, y, z) [m]."""

    enabled: bool = False
    pose: Pose = Pose()
    size: tuple[float, float, float] = (1.0, 1.0, 0.05)


@dataclass(frozen=True)
class Obstacle:
    """A static primitive. ``size``: box full extents (x, y, z) [m]; sphere (radius,) [m]."""

    name: str
    shape: Shape
    pose: Pose
    size: tuple[float, ...]


@dataclass(frozen=True)
class Phantom:
    """Compliant human-like body for collision experiments (see the module docstring).

    ``size``: sphere (radius,) [m] (head), box full extents (x, y, z) [m] (torso).
    ``mass`` [kg]; suspension ``stiffness`` [N/m] and ``damping`` [N*s/m] to the anchor at
    ``pose``; surface softness ``contact_timeconst`` [s], ``contact_dampratio`` [1] (MuJoCo
    ``solref``); ``friction`` Coulomb coefficient [1] of the surface.
    """

    shape: Shape
    size: tuple[float, ...]
    pose: Pose
    mass: float
    stiffness: float
    damping: float
    contact_timeconst: float
    contact_dampratio: float
    friction: float


@dataclass(frozen=True)
class Scene:
    """Everything around the arm. The empty scene is ``Scene()``."""

    table: Table = Table()
    obstacles: tuple[Obstacle, ...] = ()
    phantom: Phantom | None = None
    source: str = field(default="<dict>", compare=False)


def _mapping(path: str, raw: object, allowed: set[str], required: set[str]) -> Mapping[str, Any]:
    """Return ``raw`` as a mapping after checking it has no unknown and no missing keys."""
    if not isinstance(raw, Mapping):
        raise SceneError(path, raw, "must be a mapping")
    for key in raw:
        if key not in allowed:
            raise SceneError(f"{path}.{key}", raw[key], f"unknown key; allowed: {sorted(allowed)}")
    for key in sorted(required - set(raw)):
        raise SceneError(f"{path}.{key}", None, "missing required key")
    return raw


def _number(path: str, value: object, *, positive: bool = False, nonneg: bool = False) -> float:
    try:
        return finite_number(value, positive=positive, nonneg=nonneg)
    except BadValueError as problem:
        raise SceneError(path, value, str(problem)) from None


def _vector(path: str, value: object, length: int, *, positive: bool = False) -> tuple[float, ...]:
    try:
        items = number_items(value, length)
    except BadValueError as problem:
        raise SceneError(path, value, str(problem)) from None
    return tuple(_number(f"{path}[{i}]", v, positive=positive) for i, v in enumerate(items))


def _pose(path: str, raw: object) -> Pose:
    cfg = _mapping(path, raw, {"xyz", "rpy"}, {"xyz"})
    xyz = _vector(f"{path}.xyz", cfg["xyz"], 3)
    rpy = _vector(f"{path}.rpy", cfg.get("rpy", [0.0, 0.0, 0.0]), 3)
    return Pose(xyz=(xyz[0], xyz[1], xyz[2]), rpy=(rpy[0], rpy[1], rpy[2]))


def _shape(path: str, value: object) -> Shape:
    try:
        return Shape(value)
    except ValueError:
        raise SceneError(path, value, f"must be one of {[s.value for s in Shape]}") from None


def _size(path: str, shape: Shape, value: object) -> tuple[float, ...]:
    return _vector(path, value, 3 if shape is Shape.BOX else 1, positive=True)


def _table(raw: object) -> Table:
    cfg = _mapping("table", raw, {"enabled", "pose", "size"}, {"enabled"})
    enabled = cfg["enabled"]
    if not isinstance(enabled, bool):
        raise SceneError("table.enabled", enabled, "must be true or false")
    if not enabled:
        return Table()
    _mapping("table", cfg, {"enabled", "pose", "size"}, {"pose", "size"})
    size = _vector("table.size", cfg["size"], 3, positive=True)
    return Table(enabled=True, pose=_pose("table.pose", cfg["pose"]),
                 size=(size[0], size[1], size[2]))


def _obstacle(path: str, raw: object) -> Obstacle:
    cfg = _mapping(path, raw, {"name", "shape", "pose", "size"}, {"name", "shape", "pose", "size"})
    name = cfg["name"]
    if not isinstance(name, str) or not name.isidentifier():
        raise SceneError(f"{path}.name", name, "must be an identifier-like string")
    shape = _shape(f"{path}.shape", cfg["shape"])
    return Obstacle(name=name, shape=shape, pose=_pose(f"{path}.pose", cfg["pose"]),
                    size=_size(f"{path}.size", shape, cfg["size"]))


_PHANTOM_NUMBERS = {
    "mass": "positive", "stiffness": "positive", "damping": "nonneg",
    "contact_timeconst": "positive", "contact_dampratio": "positive", "friction": "nonneg",
}


def _phantom(raw: object) -> Phantom | None:
    keys = {"enabled", "shape", "size", "pose", *_PHANTOM_NUMBERS}
    cfg = _mapping("phantom", raw, keys, {"enabled"})
    enabled = cfg["enabled"]
    if not isinstance(enabled, bool):
        raise SceneError("phantom.enabled", enabled, "must be true or false")
    if not enabled:
        return None
    _mapping("phantom", cfg, keys, keys)
    shape = _shape("phantom.shape", cfg["shape"])
    numbers = {
        key: _number(f"phantom.{key}", cfg[key], positive=kind == "positive",
                     nonneg=kind == "nonneg")
        for key, kind in _PHANTOM_NUMBERS.items()
    }
    return Phantom(shape=shape, size=_size("phantom.size", shape, cfg["size"]),
                   pose=_pose("phantom.pose", cfg["pose"]), **numbers)


def scene_from_dict(raw: Mapping[str, Any], source: str = "<dict>") -> Scene:
    """Validate a scene mapping (the YAML layout of ``config/scene.yaml``) into a ``Scene``."""
    _mapping("scene", raw, {"table", "obstacles", "phantom"}, set())
    obstacles_raw = raw.get("obstacles") or []
    if not isinstance(obstacles_raw, list):
        raise SceneError("obstacles", obstacles_raw, "must be a list")
    obstacles = tuple(_obstacle(f"obstacles[{i}]", o) for i, o in enumerate(obstacles_raw))
    names = [o.name for o in obstacles]
    for name in names:
        if names.count(name) > 1:
            raise SceneError("obstacles.name", name, "names must be unique")
    table = _table(raw["table"]) if "table" in raw else Table()
    phantom = _phantom(raw["phantom"]) if "phantom" in raw else None
    return Scene(table=table, obstacles=obstacles, phantom=phantom, source=source)


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene YAML file."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise SceneError("<file>", str(path), f"cannot be read as YAML: {exc}") from exc
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise SceneError("<file>", str(path), "top level must be a mapping")
    return scene_from_dict(raw, source=str(path))
