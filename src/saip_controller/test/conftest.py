"""Fixtures shared by the math-core tests: the one URDF, the robot model, seeded sampling."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from saip_controller.core import RobotModel

JOINT_NAMES = (
    "lwr_a1_joint",
    "lwr_a2_joint",
    "lwr_e1_joint",
    "lwr_a3_joint",
    "lwr_a4_joint",
    "lwr_a5_joint",
    "lwr_a6_joint",
)


def find_urdf() -> Path:
    """The LWR 4+ URDF: lwr_sim's installed share directory, else the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

        path = Path(get_package_share_directory("lwr_sim")) / "urdf" / "lwr4plus.urdf"
        if path.is_file():
            return path
    except (ImportError, LookupError, OSError):  # not installed, or no ament environment
        pass
    return Path(__file__).resolve().parents[2] / "lwr_sim" / "urdf" / "lwr4plus.urdf"


@pytest.fixture(scope="session")
def urdf_path() -> Path:
    """Path of the robot description."""
    return find_urdf()


@pytest.fixture(scope="session")
def robot_model(urdf_path: Path) -> RobotModel:
    """The Pinocchio model of the LWR 4+ (shared: its methods return fresh snapshots)."""
    return RobotModel(urdf_path, joint_names=JOINT_NAMES)


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator: every test is deterministic."""
    return np.random.default_rng(20170707)


def random_configuration(rng: np.random.Generator, model: RobotModel) -> np.ndarray:
    """Joint positions uniformly inside 90 % of the URDF position limits [rad]."""
    lo, hi = model.limits.position_lower, model.limits.position_upper
    return rng.uniform(0.9 * lo, 0.9 * hi)
