"""One headless OpenGL >= 4.3 core context through EGL a thread, shared by the thread's simulations.

Where several EGL devices exist a hardware GPU is preferred over a software
rasteriser (Mesa's llvmpipe); ``REFLOW_DEVICE=<index>`` picks one explicitly. A thread may hold
more headless contexts (a DistributedSimulation's rank beside its Simulations): each user of one
calls :func:`make_current` before its GL work, since GL calls go to whichever context is current.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import functools
import os
import sys
import threading
import weakref
from collections.abc import Iterator

import moderngl

REQUIRED_GL = 430
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast", "swiftshader", "lavapipe")
_MAX_DEVICES = 16
_made = threading.local()  # this thread's context, with the process that made it
_driver_pid: int | None = None  # the process whose contexts started the driver
_egl_handles: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()  # headless context -> its EGLContext


class GLUnavailableError(RuntimeError):
    """No OpenGL 4.3 context could be created."""


def setup_help() -> str:
    if sys.platform == "darwin":
        return (
            "macOS stops at OpenGL 4.1 and has no EGL, and reflow's physics needs compute shaders "
            "(OpenGL 4.3). Run reflow on Linux or Windows, or in a Linux virtual machine or container "
            "with Mesa (software rendering)."
        )
    return (
        "reflow needs OpenGL 4.3 (compute shaders) through EGL. On Debian/Ubuntu without a GPU, "
        "install Mesa's software renderer: apt-get install libegl1 libgl1 libgl1-mesa-dri. With an NVIDIA "
        "GPU, install its driver's EGL library (libnvidia-egl). REFLOW_DEVICE=<index> chooses an "
        "EGL device."
    )


def chosen_devices() -> list[int]:
    """The EGL device indices that ``REFLOW_DEVICE`` names (``0``, or ``0,1,2,3`` for the ranks of
    a host, reflow.parallel); empty when it is unset."""
    value = os.environ.get("REFLOW_DEVICE", "").strip()
    if not value:
        return []
    devices = [part.strip() for part in value.split(",")]
    if not all(device.isascii() and device.isdigit() for device in devices):
        # no context, as for a device that is not there: not an error of what the caller passed
        raise GLUnavailableError(
            f"REFLOW_DEVICE = {value!r} is not allowed: expected EGL device indices (0 or 0,1,2,3)"
        )
    return [int(device) for device in devices]


def is_software(renderer: str) -> bool:
    return any(name in renderer.lower() for name in SOFTWARE_RENDERERS)


def _create(device_index: int) -> moderngl.Context:
    ctx = moderngl.create_context(standalone=True, backend="egl", require=REQUIRED_GL, device_index=device_index)
    egl = _egl()
    if egl is not None:  # a new context is current in the thread that made it
        _egl_handles[ctx] = egl.eglGetCurrentContext()
    return ctx


def create_context(device: int | None = None) -> moderngl.Context:
    """A new context on EGL device ``device``, or on the best device when ``None``."""
    global _driver_pid
    if _driver_pid not in (None, os.getpid()):  # a driver's threads are not forked: its contexts would hang
        raise GLUnavailableError(
            "this process was forked from one that had started OpenGL, whose driver it cannot use: start it "
            "with multiprocessing's 'spawn' or 'forkserver' method, or fork before reflow makes a context"
        )
    _driver_pid = os.getpid()
    if device is None and chosen_devices():
        device = chosen_devices()[0]  # a process alone is its host's local rank 0 (reflow.parallel)
    try:
        if device is not None:
            return _create(device)
        fallback = None
        for index in range(_MAX_DEVICES):
            try:
                ctx = _create(index)
            except Exception:
                if index == 0:
                    raise
                break
            if not is_software(ctx.info["GL_RENDERER"]):
                if fallback is not None:
                    fallback.release()
                return ctx
            if fallback is None:
                fallback = ctx
            else:
                ctx.release()
        return fallback
    except Exception as error:  # moderngl raises plain Exceptions for every EGL/GL failure
        where = f"EGL device {device}" if device is not None else "any EGL device"
        raise GLUnavailableError(
            f"could not create an OpenGL 4.3 context on {where}: {error}. {setup_help()}"
        ) from error


def get_context() -> moderngl.Context:
    """This thread's context, created on its first use and made current: a GL context is current
    only in the thread that made it, and a process forked from another cannot use the other's."""
    made = getattr(_made, "context", None)
    if made is None or made[0] != os.getpid() or isinstance(made[1].mglo, moderngl.InvalidObject):  # or released
        _made.context = (os.getpid(), create_context())
    make_current(_made.context[1])
    return _made.context[1]


_EGL_DRAW, _EGL_READ = 0x3059, 0x305A


@functools.cache
def _egl():
    """libEGL's context calls through ctypes, or None where there is no libEGL."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        egl = ctypes.CDLL(ctypes.util.find_library("EGL") or "libEGL.so.1")
    except OSError:
        return None
    egl.eglGetCurrentContext.restype = ctypes.c_void_p
    egl.eglGetCurrentDisplay.restype = ctypes.c_void_p
    egl.eglGetCurrentSurface.restype = ctypes.c_void_p
    egl.eglGetCurrentSurface.argtypes = [ctypes.c_int]
    egl.eglMakeCurrent.restype = ctypes.c_uint
    egl.eglMakeCurrent.argtypes = [ctypes.c_void_p] * 4
    return egl


def make_current(ctx: moderngl.Context) -> None:
    """Make the headless context ``ctx`` this thread's current one if another is (a check of a
    fraction of a microsecond otherwise); RuntimeError if it was released or is current in another
    thread, where EGL refuses it. A window's context is left to its toolkit."""
    handle = _egl_handles.get(ctx)
    if handle is None:
        return
    if isinstance(ctx.mglo, moderngl.InvalidObject):  # a state, not a type, that is wrong
        raise RuntimeError("its OpenGL context was released")  # noqa: TRY004
    egl = _egl()
    if egl.eglGetCurrentContext() == handle:
        return
    ctx.__enter__()  # glcontext's make-current; there is no matching exit: the context stays current
    if egl.eglGetCurrentContext() != handle:
        raise RuntimeError("its OpenGL context is current in another thread, and a context is current in one at a time")


@contextlib.contextmanager
def current(ctx: moderngl.Context) -> Iterator[None]:
    """``ctx`` current in the block, and the context that was current before it current again
    after: for work that may come in the middle of another's, such as a collected simulation's."""
    egl = _egl()
    before = None
    if egl is not None and egl.eglGetCurrentContext():
        before = (egl.eglGetCurrentDisplay(), egl.eglGetCurrentSurface(_EGL_DRAW), egl.eglGetCurrentSurface(_EGL_READ))
        before += (egl.eglGetCurrentContext(),)
    make_current(ctx)
    try:
        yield
    finally:
        if before is not None and egl.eglGetCurrentContext() != before[3]:
            egl.eglMakeCurrent(*before)


def suspend_egl():
    """Detach the EGL context that is current on this thread, if any (reflow's headless one), and
    return a function that makes it current again.

    libglvnd lets a thread have a context of one API current at a time, so a window's GLX
    context (the viewer's) cannot become current while the EGL one is: X refuses it with
    BadAccess. The viewer holds the EGL context aside while its window is open."""
    egl = _egl()
    context = egl.eglGetCurrentContext() if egl is not None else None
    if not context:
        return lambda: None
    display = egl.eglGetCurrentDisplay()
    draw, read = egl.eglGetCurrentSurface(_EGL_DRAW), egl.eglGetCurrentSurface(_EGL_READ)
    egl.eglMakeCurrent(display, None, None, None)
    return lambda: egl.eglMakeCurrent(display, draw, read, context)


# GL_NVX_gpu_memory_info and GL_ATI_meminfo report kilobytes.
_GPU_MEMORY_AVAILABLE_NVX = 0x9049
_VBO_FREE_MEMORY_ATI = 0x87FB


def _get_integers(pname: int, count: int) -> list[int] | None:
    for name in ("OpenGL", "GL"):
        path = ctypes.util.find_library(name)
        if path is None:
            continue
        try:
            get = ctypes.CDLL(path).glGetIntegerv
        except (OSError, AttributeError):
            continue
        values = (ctypes.c_int * count)()
        get(ctypes.c_uint(pname), values)
        return list(values)
    return None


def _memory(ctx: moderngl.Context) -> tuple[int, str]:
    """(bytes of memory available to the GPU, where the figure comes from)."""
    extensions = ctx.extensions
    if "GL_NVX_gpu_memory_info" in extensions:
        values = _get_integers(_GPU_MEMORY_AVAILABLE_NVX, 1)
        if values and values[0] > 0:
            return values[0] * 1024, "GL_NVX_gpu_memory_info (available)"
    if "GL_ATI_meminfo" in extensions:
        values = _get_integers(_VBO_FREE_MEMORY_ATI, 4)
        if values and values[0] > 0:
            return values[0] * 1024, "GL_ATI_meminfo (free)"
    if is_software(ctx.info["GL_RENDERER"]):
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"), "system memory (software renderer)"
    return 0, "not reported by the driver"


def gpu_info(ctx: moderngl.Context | None = None) -> dict:
    """Renderer, vendor, version, software or not, the memory (and where that figure comes from)
    and the largest storage buffer."""
    ctx = ctx or get_context()
    make_current(ctx)
    memory, source = _memory(ctx)
    return {
        "renderer": ctx.info["GL_RENDERER"],
        "vendor": ctx.info["GL_VENDOR"],
        "version": ctx.info["GL_VERSION"],
        "software": is_software(ctx.info["GL_RENDERER"]),
        "memory_bytes": memory,
        "memory_source": source,
        "max_storage_block_bytes": int(ctx.info["GL_MAX_SHADER_STORAGE_BLOCK_SIZE"]),
    }
