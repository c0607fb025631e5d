"""Where the one robot model lives, and the names that code addresses it by.

Pinocchio, MuJoCo and robot_state_publisher all load ``urdf/lwr4plus.urdf``; this module finds
that file both in an installed ROS 2 workspace and in a plain source checkout (ROS-free tests).
Joint limits are deliberately not repeated here: read them from the URDF, e.g.
``pin.buildModelFromUrdf(str(urdf_path())).effortLimit``.
"""

from pathlib import Path

try:  # ROS 2 present: the installed share directory is authoritative
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
except ImportError:  # plain Python checkout without ROS
    get_package_share_directory = None

PACKAGE_NAME = "lwr_sim"
URDF_RELATIVE_PATH = Path("urdf") / "lwr4plus.urdf"

#: Revolute joints in chain order; KUKA axis names, E1 is the redundant third joint.
JOINT_NAMES: tuple[str, ...] = (
    "lwr_a1_joint",
    "lwr_a2_joint",
    "lwr_e1_joint",
    "lwr_a3_joint",
    "lwr_a4_joint",
    "lwr_a5_joint",
    "lwr_a6_joint",
)
BASE_FRAME = "lwr_base_link"
#: Controller tool frame: flange centre, z out of the flange.
TOOL_FRAME = "lwr_tool"


def _installed_urdf() -> Path | None:
    """URDF in the ament share directory, or None when ``lwr_sim`` is not installed."""
    if get_package_share_directory is None:
        return None
    try:
        share = get_package_share_directory(PACKAGE_NAME)
    except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH unset
        return None
    return Path(share) / URDF_RELATIVE_PATH


def _source_urdf() -> Path:
    """URDF next to the Python package in the source tree (``src/lwr_sim/urdf``)."""
    return Path(__file__).resolve().parent.parent / URDF_RELATIVE_PATH


def urdf_path() -> Path:
    """Path of ``lwr4plus.urdf``: the installed copy if there is one, else the source-tree file.

    Raises:
        FileNotFoundError: neither file exists; the message names both places looked at.
    """
    installed = _installed_urdf()
    candidates = ([installed] if installed is not None else []) + [_source_urdf()]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    installed_text = str(installed) if installed is not None else f"<{PACKAGE_NAME} not installed>"
    raise FileNotFoundError(
        f"robot model {URDF_RELATIVE_PATH} not found: installed share path {installed_text}, "
        f"source-tree path {_source_urdf()}"
    )
