"""Getting pictures and data out of a simulation."""

from .video import FrameWriter, upscale

__all__ = ["FrameWriter", "upscale"]
