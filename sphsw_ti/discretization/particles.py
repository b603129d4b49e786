"""Particles anywhere on the line: the poster's operator on a sorted, irregular particle set
(issue 23; ``docs/irregular_particles.md``).

Particles ``a < x_0 < ... < x_{n-1} < b``; each side gets ``G`` ghosts mirrored across its end
(``x_{-1-m} = 2a - x_m``) or, periodic, the other end's particles shifted by ``b - a``. The
neighbourhood is the ``K`` nearest particles on each side in order (``K`` the kernel's reach at
``kappa``), the pair ``(i, i + k)``. Each pair sees the lattice of its own mean spacing
``d_ij = |x_j - x_i| / k``: smoothing length ``l_ij = kappa d_ij`` (symmetric), and with the
renormalization of the lattice (``lattice.lattice_gradient``) its coefficient is

    P_ij = 2 omega omega W'(x_j - x_i, l_ij) / M  =  c_k,

the lattice coefficient at unit spacing (``W'`` scales as ``1/l^2``, ``omega^2`` as ``d^2``):
dimensionless, symmetric, the same for both members, so every pair term stays antisymmetric.
The quadrature weight is the first moment of the pair coefficients,

    omega_i = sum_k c_k (x_{i+k} - x_{i-k}) / 2        (K = 1: half the distance between neighbours)

and the operator ``A[f]_i = (1/omega_i) sum_k c_k (f_{i,i+k} - f_{i-k,i})`` is then exactly
consistent: ``A[1] = 0`` (so the poster's third source term, which carries
``sum_j omega_j W'_ij = A[1] / 2``, vanishes identically) and ``A[x] = 1`` for centred pair
values. Conservation: ``sum_i omega_i A[f]_i`` telescopes to the end pairs. On the uniform
lattice ``omega_i = dx`` and ``A`` is the lattice's operator (which ``UniformLattice`` keeps as
the fast special case with its own bits).
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from ..validation import finite_number, integer, shown
from .lattice import (MAX_PARTICLES, MAX_PARTICLES_TEXT, LatticeGradient, PairedParticles,
                      UniformLattice, lattice_gradient, min_particles)

RESOLUTION_SAMPLES = 64      # quadrature points of resolution(x) per particle (placement)


def _domain(domain):
    try:
        a, b = domain
    except (TypeError, ValueError):
        raise ValueError(f"domain must be a pair (a, b), got {shown(domain)}") from None
    a = finite_number("domain[0]", a)
    b = finite_number("domain[1]", b)
    if not b > a or not math.isfinite(b - a):
        raise ValueError(f"domain must have a < b and a finite length, got ({a}, {b})")
    return a, b


def check_positions(positions, domain) -> np.ndarray:
    """``positions`` as a float64 array: finite, strictly increasing, strictly inside
    ``domain``; a ``ValueError`` names what fails."""
    a, b = domain
    try:
        x = np.array(positions, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"positions must be an increasing array of numbers, got {shown(positions)}") from None
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"positions must be a 1D array, got {shown(positions)}")
    if not np.all(np.isfinite(x)):
        raise ValueError("positions must be finite numbers")
    gaps = np.diff(x)
    if gaps.size and not np.all(gaps > 0.0):
        i = int(np.argmin(gaps))
        raise ValueError(f"positions must be strictly increasing, got x[{i}]={x[i]!r} and "
                         f"x[{i + 1}]={x[i + 1]!r}")
    if not (x[0] > a and x[-1] < b):
        raise ValueError(f"positions must lie strictly inside the domain ({a}, {b}), got "
                         f"{x[0]!r} .. {x[-1]!r}")
    return x


def place_by_resolution(resolution, domain, n) -> np.ndarray:
    """``n`` particles with spacing proportional to ``1 / resolution(x)``: ``x_i = S^-1((i + 1/2)
    / n)`` with ``S(x) = int_a^x r / int_a^b r`` (trapezoid rule on ``RESOLUTION_SAMPLES n``
    points, inverted by linear interpolation). ``resolution`` is a callable of ``x`` (array in,
    array out) or a piecewise-linear table ``[(x, r), ...]``, positive and finite."""
    a, b = domain
    m = RESOLUTION_SAMPLES * n + 1
    grid = np.linspace(a, b, m)
    if callable(resolution):
        try:
            r = np.asarray(resolution(grid), dtype=np.float64)
        except Exception as exc:
            raise ValueError(f"resolution(x) failed on an array of x: {exc}") from None
        if r.ndim == 0:
            r = np.full(m, float(r))
    else:
        try:
            table = np.array(resolution, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"resolution must be a callable of x or a table [(x, r), ...], "
                             f"got {shown(resolution)}") from None
        if table.ndim != 2 or table.shape[1] != 2 or table.shape[0] < 1:
            raise ValueError(f"resolution must be a callable of x or a table [(x, r), ...], "
                             f"got {shown(resolution)}")
        if not np.all(np.isfinite(table)) or np.any(np.diff(table[:, 0]) <= 0.0):
            raise ValueError("resolution table must have finite rows with increasing x")
        r = np.interp(grid, table[:, 0], table[:, 1])
    if r.shape != grid.shape:
        raise ValueError(f"resolution(x) must return one value per x, got shape {r.shape}")
    if not (np.all(np.isfinite(r)) and np.all(r > 0.0)):
        raise ValueError("resolution must be positive and finite over the domain")
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(grid))])
    targets = (np.arange(n) + 0.5) / n * cumulative[-1]
    return np.interp(targets, cumulative, grid)


@dataclass(frozen=True)
class IrregularParticles(PairedParticles):
    """``n`` sorted particles at ``x`` on ``domain`` with the pair coefficients ``c_k`` at unit
    spacing (``gradient``); build it with ``IrregularParticles.build`` (which validates)."""

    domain: tuple
    x: np.ndarray
    gradient: LatticeGradient

    irregular = True

    @classmethod
    def build(cls, domain, kernel, kappa, order, *, positions=None, resolution=None,
              n=None) -> "IrregularParticles":
        """The particles ``positions``, or ``n`` placed by ``resolution``; a ``ValueError``
        names the bad parameter and the allowed range."""
        a, b = _domain(domain)
        if (positions is None) == (resolution is None):
            raise ValueError("give one of positions= or resolution=")
        gradient = lattice_gradient(kernel, kappa, 1.0)
        n_min = min_particles(gradient, order)
        if positions is not None:
            x = check_positions(positions, (a, b))
        else:
            n = integer("n", n, low=n_min, high=MAX_PARTICLES)
            x = check_positions(place_by_resolution(resolution, (a, b), n), (a, b))
        if not n_min <= x.size <= MAX_PARTICLES:
            raise ValueError(f"positions must hold between {n_min} and {MAX_PARTICLES_TEXT} "
                             f"particles for kernel={kernel!r}, kappa={kappa}, got {x.size}")
        gaps = np.diff(np.concatenate([[a], x, [b]]))
        if float(gaps.min()) * kappa < math.sqrt(sys.float_info.min) * 1e3 or \
                float(gaps.min()) < 1e-12 * (b - a):
            raise ValueError(f"positions must be at least {1e-12 * (b - a):.3g} (1e-12 of the "
                             f"domain) apart and from the ends, got a gap of {gaps.min():.3g}")
        return cls((a, b), x, gradient)

    @property
    def n(self) -> int:
        return int(self.x.size)

    # ---------------------------------------------------------------- the irregular set
    def padded_x(self, G: int, periodic: bool) -> np.ndarray:
        """The positions over ``-G .. n + G - 1``: mirrored across each end, or periodic
        (``G`` at most ``n``)."""
        a, b = self.domain
        x, n = self.x, self.n
        if G > n:
            raise ValueError(f"{G} ghosts need at least as many particles, got n={n}")
        out = np.empty(n + 2 * G)
        out[G:G + n] = x
        for m in range(G):
            if periodic:
                out[G - 1 - m] = x[n - 1 - m] - (b - a)
                out[G + n + m] = x[m] + (b - a)
            else:
                out[G - 1 - m] = 2.0 * a - x[m]
                out[G + n + m] = 2.0 * b - x[n - 1 - m]
        return out

    def weights(self, G: int, periodic: bool) -> np.ndarray:
        """``omega_i = sum_k c_k (x_{i+k} - x_{i-k}) / 2`` over ``-G .. n + G - 1`` (the
        ghosts' from positions ``K`` further out)."""
        K = self.reach
        x = self.padded_x(G + K, periodic)
        size = x.size
        w = np.zeros(size - 2 * K)
        for k, c in enumerate(self.coefficients, start=1):
            w += c * 0.5 * (x[K + k:size - K + k] - x[K - k:size - K - k])
        return w

    def kernel_arrays(self, G: int, periodic: bool) -> tuple:
        """``(x, omega, scale)`` over ``-G .. n + G - 1``: what the kernels read (the fields
        ``x``, ``weight``, ``speed_scale``); ``scale_i = max 1/omega_j`` over ``|j - i| <= K``,
        the step bound's per-particle factor."""
        x_all = self.padded_x(G, periodic)
        w_all = self.weights(G, periodic)
        inv = 1.0 / w_all
        scale = inv.copy()
        for k in range(1, self.reach + 1):      # the largest 1 / omega_j within the reach
            scale[k:] = np.maximum(scale[k:], inv[:-k])
            scale[:-k] = np.maximum(scale[:-k], inv[k:])
        return x_all, w_all, scale

    def mass_weights(self, periodic: bool) -> np.ndarray:
        """``omega_i`` of the real particles."""
        return self.weights(0, periodic)


def particles_for(domain, n, positions, resolution, kernel, kappa, order):
    """The particles a ``Simulation`` or an ``Ensemble`` runs on: the uniform lattice of ``n``
    (default 400) when neither ``positions`` nor ``resolution`` is given, else the irregular
    set (``IrregularParticles.build``; ``n`` follows from ``positions``)."""
    if positions is None and resolution is None:
        return UniformLattice.build(domain, 400 if n is None else n, kernel, kappa, order)
    if positions is not None and n is not None:
        raise ValueError("give n= or positions=, not both (n follows from positions)")
    return IrregularParticles.build(domain, kernel, kappa, order, positions=positions,
                                    resolution=resolution, n=400 if n is None else n)
