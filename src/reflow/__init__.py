"""reflow: a real-time, mass-conserving fluid simulator on the GPU.

An SPH-inspired fluid on a grid of cells, one particle a cell, advanced by GLSL compute
passes: the forces (SPH density, pressure, viscosity, gravity), then reintegration tracking;
fused into one pass (over tiles, or strips marching up the grid), or two steps a pass, where
Params.pipeline says so.
"""

from .gpu import GLUnavailableError
from .sim import Emitter, Params, Simulation

__version__ = "0.1.0"

__all__ = ["Emitter", "GLUnavailableError", "Params", "Simulation", "__version__"]
