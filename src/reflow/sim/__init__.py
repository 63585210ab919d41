"""The simulation: parameters, the GPU state and step, and the numpy reference."""

from .emitters import Emitter
from .params import Params
from .simulation import Simulation, UnknownParameterError

__all__ = ["Emitter", "Params", "Simulation", "UnknownParameterError"]
