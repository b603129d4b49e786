"""sphsw_ti: the well-balanced SPH–FV hybrid scheme for 1D shallow water, on Taichi."""
from . import cases, exact, problems
from .runtime import init
from .simulation import Simulation

__all__ = ["Simulation", "init", "cases", "exact", "problems"]
__version__ = "0.1.0"
