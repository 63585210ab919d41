"""Getting pictures and data out of a simulation."""

from .diagnostics import DiagnosticsLog, MassDriftWarning
from .export import NpzFrames, VtkFrames
from .video import FrameWriter, upscale

__all__ = ["DiagnosticsLog", "FrameWriter", "MassDriftWarning", "NpzFrames", "VtkFrames", "upscale"]
