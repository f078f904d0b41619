"""Choose MuJoCo's offscreen OpenGL backend before mujoco is first imported.

EGL (Mesa llvmpipe on a machine without a GPU) is the default; OSMesa is the fallback. If neither library is
present, rendering raises RendererUnavailable naming the Debian packages to install.
"""

from __future__ import annotations

import ctypes.util
import os

from kiterunner.errors import RendererUnavailable

_PACKAGES = {"egl": "libegl1 libegl-mesa0 libgl1-mesa-dri", "osmesa": "libosmesa6"}
_LIBS = {"egl": "EGL", "osmesa": "OSMesa"}


def _available(backend: str) -> bool:
    return ctypes.util.find_library(_LIBS[backend]) is not None


# Offscreen backends MuJoCo accepts on Linux; it refuses any other MUJOCO_GL value with a traceback at import.
_VALID = ("egl", "osmesa", "glx", "glfw")


def select_backend() -> str | None:
    """Set MUJOCO_GL (unless the user did) to the first backend whose library is installed; a value set by the user
    that MuJoCo would refuse raises RendererUnavailable naming it."""
    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        if chosen.lower().strip() not in _VALID:
            raise RendererUnavailable(f"MUJOCO_GL={chosen!r} is not an OpenGL backend MuJoCo knows; use one of "
                                      f"{', '.join(_VALID)} (or leave it unset to choose automatically)")
        return chosen.lower().strip()
    for backend in ("egl", "osmesa"):
        if _available(backend):
            os.environ["MUJOCO_GL"] = backend
            if backend == "osmesa":
                os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
            return backend
    return None


def require_backend() -> str:
    """The backend in use, or a RendererUnavailable error that says what to install."""
    backend = select_backend()
    if backend in _LIBS and not _available(backend):
        raise RendererUnavailable(
            f"MuJoCo rendering needs the {_LIBS[backend]} library (MUJOCO_GL={backend}): "
            f"apt-get install {_PACKAGES[backend]}")
    if backend is None:
        raise RendererUnavailable(
            "no OpenGL library for offscreen rendering: apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri "
            "(EGL) or libosmesa6 (OSMesa)")
    return backend


select_backend()
