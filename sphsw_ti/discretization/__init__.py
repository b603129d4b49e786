"""Particles and kernels: where the particles sit, their neighbours, and each pair's kernel-gradient weight."""
