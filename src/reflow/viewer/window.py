"""The viewer's window: GLFW (the ``glfw`` package, whose wheels bundle libglfw) with an
OpenGL 4.3 core context, wrapped by moderngl so that a :class:`~reflow.Simulation` runs on it.

GLFW is imported here, when a window is opened, never when :mod:`reflow` is: the headless
commands work without the viewer's dependencies.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field

import moderngl

from ..gpu.context import REQUIRED_GL, GLUnavailableError, setup_help, suspend_egl

HEADLESS = (
    "Without a display, `reflow run SCENE` runs a scene headless with its outputs (video, frames, "
    "checkpoints) and `reflow demo` renders the default scene to a video; under a virtual display, "
    "`xvfb-run reflow view ...` works too"
)
INSTALL = "the viewer needs its optional dependencies: pip install 'reflow[viewer]'"


class ViewerUnavailableError(GLUnavailableError):
    """The viewer cannot open its window (no display, no GLFW, or no OpenGL 4.3 window)."""


class NoDisplayError(ViewerUnavailableError):
    """There is no display to open a window on."""


def import_glfw():
    """The ``glfw`` module, or a :class:`ViewerUnavailableError` that says how to install it."""
    try:
        import glfw
    except ImportError as error:
        raise ViewerUnavailableError(f"{INSTALL} ({error})") from None
    return glfw


@dataclass
class Window:
    """An open GLFW window and the moderngl context of its OpenGL context."""

    glfw: object  # the module
    handle: object
    ctx: moderngl.Context
    egl: bool  # the context came through EGL (Wayland) rather than GLX, WGL or NSGL
    errors: list[str] = field(default_factory=list)
    restore: object = None  # makes the EGL context that was current before the window current again

    @property
    def size(self) -> tuple[int, int]:
        """In screen units (cursor positions use them)."""
        return tuple(self.glfw.get_window_size(self.handle))

    @property
    def framebuffer_size(self) -> tuple[int, int]:
        """In pixels: larger than :attr:`size` on a HiDPI screen."""
        return tuple(self.glfw.get_framebuffer_size(self.handle))

    @property
    def content_scale(self) -> float:
        """The screen's scale for text and widgets (1 on an ordinary screen, 2 on a HiDPI one)."""
        return float(max(self.glfw.get_window_content_scale(self.handle)))

    @property
    def ui_scale(self) -> float:
        """How much larger the panel's text and widgets are drawn, in screen units: the content
        scale where screen units are pixels (X11, Windows), 1 where the system already scales
        screen units (macOS, Wayland), whose framebuffer then has more pixels than the window."""
        window_width, framebuffer_width = self.size[0], self.framebuffer_size[0]
        return max(self.content_scale * window_width / max(framebuffer_width, 1), 1.0)

    def should_close(self) -> bool:
        return bool(self.glfw.window_should_close(self.handle))

    def close(self) -> None:
        if self.handle is None:
            return
        self.ctx.release()
        self.glfw.destroy_window(self.handle)
        self.glfw.terminate()
        self.handle = None
        if self.restore is not None:
            self.restore()


def _display_problem() -> str | None:
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "no display: neither DISPLAY nor WAYLAND_DISPLAY is set"
    return None


def open_window(size: tuple[int, int], title: str, *, vsync: bool = False, visible: bool = True) -> Window:
    """Open a window of ``size`` screen units with an OpenGL >= 4.3 core context, current on this
    thread, and wrap the context with moderngl. Raises :class:`NoDisplayError` without a display."""
    glfw = import_glfw()
    problem = _display_problem()
    if problem:
        raise NoDisplayError(f"reflow view needs a display to open its window, and there is {problem}. {HEADLESS}.")
    errors: list[str] = []
    glfw.set_error_callback(lambda code, text: errors.append(text.decode(errors="replace")))
    if not glfw.init():
        reason = errors[-1] if errors else "GLFW could not initialise"
        raise NoDisplayError(f"reflow view could not open the display ({reason}). {HEADLESS}.")
    glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, REQUIRED_GL // 100)
    glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, REQUIRED_GL // 10 % 10)
    glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
    glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
    glfw.window_hint(glfw.SCALE_TO_MONITOR, True)  # HiDPI on X11 and Windows; macOS scales the framebuffer
    glfw.window_hint(glfw.VISIBLE, visible)
    restore = suspend_egl()  # GLFW makes the new context current while it creates the window
    handle = glfw.create_window(int(size[0]), int(size[1]), title, None, None)
    if not handle:
        reason = errors[-1] if errors else "unknown reason"
        glfw.terminate()
        restore()
        raise ViewerUnavailableError(f"could not open an OpenGL 4.3 core window ({reason}). {setup_help()}")
    glfw.make_context_current(handle)
    glfw.swap_interval(1 if vsync else 0)
    egl = glfw.get_window_attrib(handle, glfw.CONTEXT_CREATION_API) == glfw.EGL_CONTEXT_API or (
        hasattr(glfw, "get_platform") and glfw.get_platform() == glfw.PLATFORM_WAYLAND
    )
    try:
        ctx = moderngl.create_context(require=REQUIRED_GL, **({"backend": "egl"} if egl else {}))
    except Exception as error:
        glfw.destroy_window(handle)
        glfw.terminate()
        restore()
        raise ViewerUnavailableError(f"could not use the window's OpenGL context: {error}. {setup_help()}") from error
    return Window(glfw, handle, ctx, egl, errors, restore)
