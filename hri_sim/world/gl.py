"""Choice of MuJoCo's offscreen OpenGL backend, made before :mod:`mujoco` is first imported.

MuJoCo reads ``MUJOCO_GL`` once, when it is imported, and PyOpenGL reads ``PYOPENGL_PLATFORM``
once, when it is imported; so every module of :mod:`hri_sim.world` that needs MuJoCo calls
:func:`import_mujoco` first. ``MUJOCO_GL`` is respected when set. Otherwise EGL is used, or
OSMesa when the EGL libraries are missing and OSMesa's are installed. When neither works (at
import or when a renderer is made), :class:`OffscreenGLError` says so in one message that names
the OS packages to install.
"""
from __future__ import annotations

import ctypes.util
import os
import sys

__all__ = ["GL_BACKENDS", "OS_PACKAGES", "OffscreenGLError", "configure_gl", "context_made_in", "gl_backend",
           "gl_error", "import_mujoco", "note_context"]

#: Backends hri_sim documents for headless rendering (MuJoCo also accepts glfw/glx with a display).
GL_BACKENDS = ("egl", "osmesa")

#: OS packages (Debian/Ubuntu names) each backend needs.
OS_PACKAGES = {
    "egl": "libegl1 libopengl0 libgl1-mesa-dri",
    "osmesa": "libosmesa6",
}


# Process id of the process in which hri_sim first made an OpenGL context (None: none yet). A
# process forked after that inherits the value with another pid of its own.
_CONTEXT_IN: int | None = None


class OffscreenGLError(RuntimeError):
    """No offscreen OpenGL context can be made; the message names the OS packages to install."""


def note_context() -> None:
    """Record that this process has made an OpenGL context (called wherever hri_sim makes one:
    the world's renderer, the bench's probe).

    A process forked after this hangs when it makes a context of its own (Mesa's EGL holds threads
    and locks that do not survive ``fork``); :func:`context_made_in` lets it find out first.
    """
    global _CONTEXT_IN
    if _CONTEXT_IN is None:
        _CONTEXT_IN = os.getpid()


def context_made_in() -> int | None:
    """The pid of the process that first made an OpenGL context here or in a process this one was
    forked from (None: none has); a pid other than :func:`os.getpid` means this process was forked
    after its parent had a context."""
    return _CONTEXT_IN


def _default_backend() -> str:
    if ctypes.util.find_library("EGL") and ctypes.util.find_library("OpenGL"):
        return "egl"
    if ctypes.util.find_library("OSMesa"):
        return "osmesa"
    return "egl"


def configure_gl() -> str:
    """Set ``MUJOCO_GL`` (if unset: EGL, or OSMesa where only it is installed) and a matching
    ``PYOPENGL_PLATFORM``; return the backend.

    Raises
    ------
    ValueError
        If ``PYOPENGL_PLATFORM`` is set to a platform other than the chosen backend, which would
        make MuJoCo's backend fail to import later with a less clear message.
    """
    if "MUJOCO_GL" not in os.environ and "mujoco" not in sys.modules:
        os.environ["MUJOCO_GL"] = _default_backend()
    backend = os.environ.setdefault("MUJOCO_GL", "egl").strip().lower()
    if backend in GL_BACKENDS:
        platform = os.environ.setdefault("PYOPENGL_PLATFORM", backend).strip().lower()
        if platform != backend and "mujoco" not in sys.modules:
            raise ValueError(
                f"MUJOCO_GL={backend} needs PYOPENGL_PLATFORM unset or {backend!r}, got {platform!r}")
    return backend


def gl_backend() -> str:
    """The backend MuJoCo actually loaded (``egl``, ``osmesa``, ``glfw``, …), or ``none``."""
    mujoco = sys.modules.get("mujoco")
    module = getattr(getattr(mujoco, "GLContext", None), "__module__", "") or ""
    for name in ("egl", "osmesa", "glfw", "cgl", "wgl"):
        if f"mujoco.{name}" in module:
            return name
    return "none"


def import_mujoco():
    """Import :mod:`mujoco` with the backend configured; GL failures become OffscreenGLError."""
    if "mujoco" in sys.modules:
        return sys.modules["mujoco"]
    configure_gl()
    try:
        import mujoco  # noqa: PLC0415
    except Exception as exc:  # PyOpenGL raises AttributeError/ImportError/OSError when libs are missing
        for name in [m for m in sys.modules if m == "mujoco" or m.startswith(("mujoco.", "OpenGL"))]:
            del sys.modules[name]  # leave no half-imported module behind
        raise gl_error(exc) from None
    return mujoco


def gl_error(exc: BaseException) -> OffscreenGLError:
    """One clear error for a failed offscreen context: what failed and which packages to install."""
    requested = os.environ.get("MUJOCO_GL", "")
    loaded = gl_backend()
    late = ""
    if requested in GL_BACKENDS and loaded not in (requested, "none"):
        late = (f" MuJoCo loaded the {loaded!r} backend although MUJOCO_GL={requested}: mujoco was "
                "imported before MUJOCO_GL was set; set it in the environment before starting Python.")
    first, other = ("osmesa", "egl") if requested == "osmesa" else ("egl", "osmesa")
    label = {"egl": "EGL (the default)", "osmesa": "OSMesa (MUJOCO_GL=osmesa)"}
    return OffscreenGLError(
        f"cannot create an offscreen OpenGL context with MUJOCO_GL={requested or '(unset)'} "
        f"({type(exc).__name__}: {exc}).{late} Install the OS packages for {label[first]}: "
        f"{OS_PACKAGES[first]} (e.g. sudo apt-get install {OS_PACKAGES[first]}); or use "
        f"{label[other]}: {OS_PACKAGES[other]}.")

configure_gl()
