"""The SAIP controller's mathematics, free of ROS (no rclpy, no message types).

Modules, inside out: `screw` (chapter 2 conventions), `robot_model` (Pinocchio),
`spatial_spring` (3.4)–(3.9), (3.20)–(3.21), `safety_layer` (3.19)–(3.29),
`energy_tanks` (chapter 4, multi-DOF reconstruction), `feedforward` (3.30)–(3.33),
`parameters` (the schema), `saip_step` (Fig. 4.5), `compiled_step` (its layers after
Pinocchio compiled by Numba, loaded with the first controller), `trajectory` (the setpoints
sampled per cycle), `state_cycle` (the per-state rules the node and the offline runner share)
and the experiment fixture
`fault_injection` (a faulty upper layer, Figs 6.11–6.14).

Products on the per-cycle path are written ``A.dot(x)`` rather than ``A @ x``: the same
result bit for bit, with less call overhead on these small arrays.
"""

from .energy_tanks import EnergyTanks, TankMode, tank_torque
from .errors import InputError, ModelError, ParameterError, SaipError
from .fault_injection import negative_damping_torque
from .feedforward import JointReference, feedforward_torque
from .parameters import (
    N_JOINTS,
    SCHEMA,
    GravityCompensation,
    SaipParameters,
    apply_changes,
)
from .robot_model import JointLimits, RobotModel, RobotState
from .safety_layer import (
    damping_scale,
    feedforward_scale,
    gravity_power,
    kinetic_energy,
    manipulator_power,
    positive_potential,
    power_scale,
    stiffness_scale,
    total_energy,
)
from .saip_step import SaipController, SaipOutput, SaipTarget
from .screw import wrench_to_base
from .spatial_spring import (
    CoStiffness,
    SpringEnergy,
    co_stiffness,
    elastic_wrench,
    joint_torque,
    potential_energy,
    relative_configuration,
)
from .trajectory import (
    JointTrajectoryPlan,
    PoseTrajectoryPlan,
    TargetFollower,
    TrajectoryError,
)

__all__ = [
    "N_JOINTS",
    "SCHEMA",
    "CoStiffness",
    "EnergyTanks",
    "GravityCompensation",
    "InputError",
    "JointLimits",
    "JointReference",
    "JointTrajectoryPlan",
    "ModelError",
    "ParameterError",
    "PoseTrajectoryPlan",
    "RobotModel",
    "RobotState",
    "SaipController",
    "SaipError",
    "SaipOutput",
    "SaipParameters",
    "SaipTarget",
    "SpringEnergy",
    "TankMode",
    "TargetFollower",
    "TrajectoryError",
    "apply_changes",
    "co_stiffness",
    "damping_scale",
    "elastic_wrench",
    "feedforward_scale",
    "feedforward_torque",
    "gravity_power",
    "joint_torque",
    "kinetic_energy",
    "manipulator_power",
    "negative_damping_torque",
    "positive_potential",
    "potential_energy",
    "power_scale",
    "relative_configuration",
    "stiffness_scale",
    "tank_torque",
    "total_energy",
    "wrench_to_base",
]
