"""The shallow-water equations in the plane (issue 24): the well-balanced SPH–FV hybrid scheme
on a Cartesian lattice of particles, each pair along its axis with the 1D balance's pair
values (``scheme``), the tangential momentum carried upwind by the pair's mass flux; and on
particles anywhere (``positions=``, ``resolution=``: ``particle_simulation``), each pair
along its corrected vector."""
from .simulation import Simulation2D
from . import particle_simulation  # noqa: F401  (registers Simulation2D.particle_class)

__all__ = ["Simulation2D"]
