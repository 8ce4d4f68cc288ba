"""Rendering without a display: pick MuJoCo's offscreen OpenGL backend before mujoco is imported.

MuJoCo reads ``MUJOCO_GL`` once, when it is first imported, and defaults to GLFW, which needs a
window system. ``quadtrot_env/__init__.py`` calls :func:`select_gl_backend` before anything
imports mujoco: on Linux with no ``DISPLAY``/``WAYLAND_DISPLAY`` and no ``MUJOCO_GL`` of the
user's, it sets ``MUJOCO_GL=egl`` when the EGL library loads, else ``osmesa`` when OSMesa does.
(Importing mujoco before quadtrot_env skips this; then set ``MUJOCO_GL`` yourself.)
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import MutableMapping

EGL_LIBRARIES = ("libEGL.so.1", "libEGL.so")
OSMESA_LIBRARIES = ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")


def has_display(environ: MutableMapping[str, str] = os.environ) -> bool:
    """Whether a window can be opened: on Linux only with an X11 or Wayland display set."""
    return not sys.platform.startswith("linux") or bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def _loads(names: tuple[str, ...]) -> bool:
    for name in names:
        try:
            ctypes.CDLL(name)
        except OSError:
            continue
        return True
    return False


def headless_gl_backend(environ: MutableMapping[str, str] = os.environ) -> str | None:
    """The ``MUJOCO_GL`` to set: ``None`` when the user chose one or a display exists, else
    ``"egl"`` or ``"osmesa"`` (the first whose library loads), or ``None`` if neither does."""
    if "MUJOCO_GL" in environ or has_display(environ):
        return None
    if _loads(EGL_LIBRARIES):
        return "egl"
    if _loads(OSMESA_LIBRARIES):
        return "osmesa"
    return None


def select_gl_backend(environ: MutableMapping[str, str] = os.environ) -> str | None:
    """Set ``MUJOCO_GL`` to :func:`headless_gl_backend`'s choice, if any; returns it."""
    backend = headless_gl_backend(environ)
    if backend is not None:
        environ["MUJOCO_GL"] = backend
    return backend


def require_display(environ: MutableMapping[str, str] = os.environ) -> None:
    """Raise a clear error where a window cannot open (GLFW would abort the whole process)."""
    if not has_display(environ):
        raise RuntimeError(
            "render_mode='human' needs a display, and there is none (DISPLAY and WAYLAND_DISPLAY are unset); "
            "use render_mode='rgb_array' to render offscreen"
        )
