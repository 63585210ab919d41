"""The simulation: parameters, the GPU state and step, and the numpy reference."""

from .params import Params
from .emitters import Emitter
from .simulation import Simulation, UnknownParameterError

__all__ = ["Emitter", "Params", "Simulation", "UnknownParameterError"]
