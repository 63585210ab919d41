"""Getting pictures and data out of a simulation."""

from .diagnostics import DiagnosticsLog, MassDriftWarning
from .video import FrameWriter, upscale

__all__ = ["DiagnosticsLog", "FrameWriter", "MassDriftWarning", "upscale"]
