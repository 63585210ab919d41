"""The GPU: a headless OpenGL 4.3 context through EGL, and shader loading."""

from .buffers import read_buffer
from .context import GLUnavailableError, get_context, gpu_info
from .shaders import compute_program, draw_program

__all__ = ["GLUnavailableError", "compute_program", "draw_program", "get_context", "gpu_info", "read_buffer"]
