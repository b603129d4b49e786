"""Taichi start-up, every use of Taichi's private API, and the pool of compiled fields."""
