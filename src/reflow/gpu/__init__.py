"""The GPU: a headless OpenGL 4.3 context through EGL, and shader loading."""

from .context import GLUnavailableError, device_info, get_context
from .shaders import compute_program

__all__ = ["GLUnavailableError", "compute_program", "device_info", "get_context"]
