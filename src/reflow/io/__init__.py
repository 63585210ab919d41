"""Getting pictures and data out of a simulation."""

from .export import NpzFrames, VtkFrames
from .video import FrameWriter, upscale

__all__ = ["FrameWriter", "NpzFrames", "VtkFrames", "upscale"]
