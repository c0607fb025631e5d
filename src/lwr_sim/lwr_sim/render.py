"""Offscreen pictures of the simulated world (PNG), for reports of chosen instants of a run.

The OpenGL backend is chosen here, explicitly, rather than through ``mujoco.Renderer``, which
fixes it from ``MUJOCO_GL`` when ``mujoco`` is first imported (by then the world has long
imported it). Default: ``MUJOCO_GL`` if set, else ``osmesa`` (software, Debian package
``libosmesa6``; ``PYOPENGL_PLATFORM`` is defaulted to match before PyOpenGL loads). Without a
working backend the constructor raises ``RenderError`` naming the backend; it never crashes.

Creating a GL context costs seconds under OSMesa, so keep one ``WorldRenderer`` open for a
whole run and call ``save_png`` at the instants of interest.
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path
from types import TracebackType
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray
from PIL import Image

from lwr_sim.world import CAMERA_NAME, MAX_RENDER_SIZE, World

BACKENDS = ("osmesa", "egl", "glfw")
_MAX_GEOMS = 1000


class RenderError(RuntimeError):
    """No picture can be made: no GL backend, bad size or camera; the message says which."""


def default_backend() -> str:
    """``MUJOCO_GL`` if it names a supported backend, else ``osmesa``."""
    backend = os.environ.get("MUJOCO_GL", "").strip().lower()
    return backend if backend in BACKENDS else "osmesa"


def _gl_context(backend: str, width: int, height: int) -> Any:
    """An offscreen GL context of MuJoCo's Python bindings for ``backend``."""
    if backend not in BACKENDS:
        raise RenderError(f"GL backend {backend!r} unknown; choose one of {list(BACKENDS)}")
    if backend in ("osmesa", "egl"):
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)  # read when PyOpenGL first loads
    try:
        context = importlib.import_module(f"mujoco.{backend}").GLContext(width, height)
        context.make_current()
    except Exception as exc:  # ImportError, ctypes/GL/GLFW errors: all mean "no backend"
        raise RenderError(
            f"no OpenGL context from backend {backend!r} ({exc!r}); for software rendering "
            "install libosmesa6 and use backend 'osmesa' (MUJOCO_GL=osmesa)") from exc
    return context


class WorldRenderer:
    """An offscreen renderer bound to one ``World``, seen from one of its fixed cameras.

    Usable as a context manager; ``close`` releases the GL context.
    """

    def __init__(self, world: World, width: int = 640, height: int = 480,
                 camera: str = CAMERA_NAME, backend: str | None = None) -> None:
        max_w, max_h = MAX_RENDER_SIZE
        if not (0 < width <= max_w and 0 < height <= max_h):
            raise RenderError(f"picture size {width}x{height} px outside 1..{max_w} x 1..{max_h}")
        camera_id = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if camera_id < 0:
            raise RenderError(f"camera {camera!r} is not in the model")
        self.backend = backend if backend is not None else default_backend()
        self._world = world
        self._gl = _gl_context(self.backend, width, height)
        try:
            self._context = mujoco.MjrContext(world.model,
                                              mujoco.mjtFontScale.mjFONTSCALE_100.value)
        except Exception as exc:  # mujoco.FatalError when the context is not usable
            self._gl.free()
            raise RenderError(f"backend {self.backend!r} gave no usable context: {exc}") from exc
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)
        self._scene = mujoco.MjvScene(world.model, maxgeom=_MAX_GEOMS)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = camera_id
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.zeros((height, width, 3), dtype=np.uint8)
        self._open = True

    def image(self) -> NDArray[np.uint8]:
        """The world's current state as an RGB array of shape (height, width, 3)."""
        if not self._open:
            raise RenderError("renderer is closed")
        self._gl.make_current()
        mujoco.mjv_updateScene(self._world.model, self._world.data, self._option, None,
                               self._camera, mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._context)
        mujoco.mjr_readPixels(self._rgb, None, self._rect, self._context)
        return np.flipud(self._rgb).copy()  # OpenGL rows run bottom-up

    def save_png(self, path: str | Path) -> Path:
        """Write the current state as a PNG file at ``path``; returns the path."""
        path = Path(path)
        Image.fromarray(self.image()).save(path, format="PNG")
        return path

    def close(self) -> None:
        """Release the GL context (idempotent)."""
        if self._open:
            self._open = False
            self._gl.make_current()
            self._context.free()
            self._gl.free()

    def __enter__(self) -> WorldRenderer:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
