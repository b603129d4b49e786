"""The run layer: a validated scene, Simulation and Ensemble over it, and their callbacks."""
