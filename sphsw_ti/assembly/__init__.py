"""Assembly: how the pairs of a stage are visited and summed into each particle's rates.

``window`` (each pair once, register window, in place: the CPU default) and ``particle`` (every
particle its own pairs, GPU-shaped) give the same bits."""
from .particle import ParticleAssembly
from .window import WindowAssembly

ASSEMBLIES = {"window": WindowAssembly, "particle": ParticleAssembly}
