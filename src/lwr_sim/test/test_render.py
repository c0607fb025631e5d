"""Offscreen PNG of the world; a missing GL backend is a RenderError, not a crash."""

import ctypes.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from lwr_sim.render import RenderError, WorldRenderer
from lwr_sim.scene import load_scene
from lwr_sim.sim_parameters import SimParameters
from lwr_sim.world import World

OSMESA_MISSING = ctypes.util.find_library("OSMesa") is None
SCENE_FILE = Path(__file__).resolve().parents[3] / "config" / "scene.yaml"
PACKAGE_ROOT = Path(__file__).resolve().parents[1]


def png_size(path: Path) -> tuple[int, int]:
    with Image.open(path) as image:
        assert image.format == "PNG"
        return image.size


@pytest.mark.skipif(OSMESA_MISSING, reason="libOSMesa not installed (apt-get install libosmesa6)")
def test_render_writes_png_of_expected_size(tmp_path: Path) -> None:
    world = World(SimParameters(), load_scene(SCENE_FILE))
    with WorldRenderer(world, width=320, height=240, backend="osmesa") as renderer:
        first = renderer.save_png(tmp_path / "start.png")
        for _ in range(50):
            world.step(np.zeros(7), braking=False)
        second = renderer.save_png(tmp_path / "later.png")
        picture = renderer.image()
    for path in (first, second):
        assert path.stat().st_size > 1000
        assert png_size(path) == (320, 240)
    assert picture.shape == (240, 320, 3)
    assert picture.std() > 5.0  # not a blank frame


def test_missing_backend_is_a_clear_error() -> None:
    """GLFW without a display cannot give a context: expect RenderError (exit code 3).

    In a child process, so that no display and no earlier GL state of this process interfere.
    """
    script = (
        "import sys\n"
        "from lwr_sim.render import RenderError, WorldRenderer\n"
        "from lwr_sim.sim_parameters import SimParameters\n"
        "from lwr_sim.world import World\n"
        "try:\n"
        "    WorldRenderer(World(SimParameters()), 64, 48)\n"
        "except RenderError as exc:\n"
        "    print(exc)\n"
        "    sys.exit(3)\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.update(MUJOCO_GL="glfw", PYTHONPATH=os.pathsep.join([str(PACKAGE_ROOT), *sys.path]))
    env.pop("PYOPENGL_PLATFORM", None)
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                          text=True, timeout=120, check=False)
    assert done.returncode == 3, done.stderr[-2000:]
    assert "backend 'glfw'" in done.stdout


def test_bad_size_and_camera_are_render_errors() -> None:
    world = World(SimParameters())
    with pytest.raises(RenderError, match="size"):
        WorldRenderer(world, width=0, height=10)
    with pytest.raises(RenderError, match="camera"):
        WorldRenderer(world, camera="nowhere")
    with pytest.raises(RenderError, match="unknown"):
        WorldRenderer(world, backend="vulkan")
