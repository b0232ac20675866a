"""Pick MuJoCo's OpenGL back end before ``mujoco`` is imported (headless video by default).

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is first imported; left unset it uses GLFW,
which needs a display. ``microgait/__init__.py`` imports this module first, so on a Linux
machine without a display (no ``DISPLAY`` or ``WAYLAND_DISPLAY``) and with ``MUJOCO_GL``
unset, ``MUJOCO_GL`` becomes ``egl`` where libEGL loads, else ``osmesa`` where libOSMesa
loads, else stays unset (rendering then fails with :func:`missing_backend_message`). A value
the user set is never changed. The probe is a ``dlopen`` of each library (well under a
millisecond); nothing is rendered.
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Callable, MutableMapping

#: Shared libraries that make each headless back end usable, in order of preference.
HEADLESS_LIBRARIES: dict[str, tuple[str, ...]] = {
    "egl": ("libEGL.so.1", "libEGL.so"),
    "osmesa": ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"),
}
#: What to install for each back end (Debian/Ubuntu package names).
INSTALL_HINT = (
    "install EGL (apt-get install libegl1 libgl1, plus libegl-mesa0 without a GPU driver) or "
    "OSMesa (apt-get install libosmesa6), or run with MUJOCO_GL set to a back end that works"
)

#: The back end this module chose (None: the user's MUJOCO_GL, a display, or nothing found).
SELECTED: str | None = None
#: Whether ``mujoco`` was already imported when microgait was (then MUJOCO_GL came too late).
MUJOCO_IMPORTED_FIRST: bool = "mujoco" in sys.modules


def _loads(name: str) -> bool:
    try:
        ctypes.CDLL(name)
    except OSError:
        return False
    return True


def choose_backend(
    environ: MutableMapping[str, str] | None = None,
    platform: str | None = None,
    loads: Callable[[str], bool] = _loads,
) -> str | None:
    """The headless back end to set, or None to leave ``MUJOCO_GL`` as it is.

    Args:
        environ: the environment (default ``os.environ``); read only.
        platform: ``sys.platform`` (default: this one). Only Linux needs a choice.
        loads: whether a shared library loads (default: ``dlopen`` it).
    """
    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if not platform.startswith("linux") or environ.get("MUJOCO_GL"):
        return None
    if environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"):
        return None  # GLFW, MuJoCo's default, works with a display
    for backend, libraries in HEADLESS_LIBRARIES.items():
        if any(loads(library) for library in libraries):
            return backend
    return None


def select(environ: MutableMapping[str, str] | None = None) -> str | None:
    """Set ``MUJOCO_GL`` to :func:`choose_backend`'s pick (if any) and return it."""
    global SELECTED
    environ = os.environ if environ is None else environ
    backend = choose_backend(environ)
    if backend is not None:
        environ["MUJOCO_GL"] = backend
        SELECTED = backend
    return backend


def missing_backend_message(error: BaseException) -> str:
    """One line on why headless rendering failed and what to install or set."""
    backend = os.environ.get("MUJOCO_GL", "") or "glfw (MUJOCO_GL unset)"
    if MUJOCO_IMPORTED_FIRST and SELECTED is None and not os.environ.get("MUJOCO_GL"):
        return (
            f"cannot render headless ({error}): mujoco was imported before microgait, so "
            "no back end was chosen; set MUJOCO_GL=egl (or osmesa) before starting Python"
        )
    return f"cannot render headless with {backend} ({error}); {INSTALL_HINT}"


if not MUJOCO_IMPORTED_FIRST:
    select()
