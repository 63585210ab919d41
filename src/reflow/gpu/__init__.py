"""The GPU: a headless OpenGL 4.3 context through EGL, and shader loading."""

from .buffers import read_buffer
from .context import GLUnavailableError, device_info, get_context
from .shaders import compute_program, draw_program

__all__ = ["GLUnavailableError", "compute_program", "device_info", "draw_program", "get_context", "read_buffer"]
