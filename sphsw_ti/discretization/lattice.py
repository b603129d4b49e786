"""The uniform 1D lattice: the particle set of today's solver, and the only place that knows
its particles are evenly spaced on a line.

``n`` particles at ``x_i = a + (i + 1/2) dx``, ``dx = (b - a)/n``, quadrature weights
``omega_j = dx``. On it the particle sums only ever need ``W'_ij`` at the integer offsets
``k = j - i``, so the solver works with a table of *pair coefficients*

    c_k = 2 omega W'_{i,i+k} / M,   k = 1 .. K,            (W'_{i,i-k} = -W'_{i,i+k})

where ``M = sum_j omega (x_j - x_i) W'_ij`` is the lattice moment of the gradient, which should
be 1 and is not (scheme.md §4: 0.53 for the bell at kappa = 2). Dividing by the global constant
``M`` keeps conservation and the lake at rest and makes waves travel at the right speed.
With this table the hybrid operator of the poster reads

    sum_j 2 omega_j f_ij W'_ij  =  sum_k c_k (f_{i,i+k} - f_{i-k,i}).

The poster's third source term carries ``sum_j omega_j W'_ij``, exactly zero on the lattice
with its ghosts (``K`` per side continue the lattice at each end), so the scheme drops it here.
"""
from __future__ import annotations

import functools
import math
import sys
from dataclasses import dataclass

import numpy as np

from ..validation import finite_number, integer, shown
from .kernels import KERNELS, SmoothingKernel, _kappa_error, min_kappa

SIDES = ("left", "right")          # the two ends of the line, at x = a and x = b
OUTWARD = {"left": -1, "right": +1}   # each end's outward normal
MAX_PARTICLES = 200_000_000        # about 8 GB of state and buffers in f64
MAX_PARTICLES_TEXT = "2e8"


@dataclass(frozen=True)
class LatticeGradient:
    """The renormalized pair coefficients of a kernel on a uniform lattice.

    ``coefficients[k-1] = c_k`` (units 1/length), ``moment`` is the raw ``M`` before
    renormalization, and ``abs_sum = sum_j omega |W'_ij| / M = sum_k c_k`` enters the
    time-step bound ``dt * lambda_max * abs_sum <= cfl`` (scheme.md §4).
    """

    kernel: str
    kappa: float
    dx: float
    coefficients: tuple[float, ...]
    moment: float

    @property
    def reach(self) -> int:
        """Number of neighbour offsets K on each side (ghost layer width)."""
        return len(self.coefficients)

    @property
    def abs_sum(self) -> float:
        return float(sum(self.coefficients))


def lattice_gradient(kernel: str, kappa: float, dx: float) -> LatticeGradient:
    """Pair coefficients ``c_k`` for ``kernel`` with smoothing length ``kappa * dx``.

    Offsets ``k`` with ``k < kappa`` (inside the support) and ``theta'(k/kappa) != 0`` count.
    """
    if not isinstance(kernel, SmoothingKernel) and kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {sorted(KERNELS)} or a SmoothingKernel, got {shown(kernel)}")
    kappa = float(kappa)
    if not (math.isfinite(kappa) and 1.0 < kappa <= 16.0):
        raise ValueError(f"kappa must be in (1, 16], got {shown(kappa)}")
    dx = float(dx)
    try:
        ell2 = (kappa * dx) ** 2 if math.isfinite(dx) and dx > 0.0 else math.inf
    except OverflowError:
        ell2 = math.inf
    if not (math.isfinite(dx) and dx > 0.0 and sys.float_info.min <= ell2 < math.inf):
        raise ValueError(f"dx must be a finite spacing with (kappa*dx)^2 a normal float, i.e. "
                         f"{math.sqrt(sys.float_info.min) / kappa:.3g} <= dx <= "
                         f"{math.sqrt(sys.float_info.max) / kappa:.3g}, got dx={dx!r}")
    if kappa < min_kappa(kernel):
        raise _kappa_error(kernel, kappa)
    k_max = int(math.ceil(kappa)) - 1
    offsets = np.arange(1, k_max + 1, dtype=np.float64)
    prof = kernel if isinstance(kernel, SmoothingKernel) else KERNELS[kernel]
    # W'_{i,i+k} = W'(-k dx) = -(C/l^2) theta'(k/kappa) > 0.
    slope = -prof.dtheta(offsets / kappa)
    keep = slope > 0.0
    offsets, slope = offsets[keep], slope[keep]
    if offsets.size == 0 or not np.array_equal(offsets, np.arange(1, offsets.size + 1)):
        raise _kappa_error(kernel, kappa)
    raw = prof.normalization / ell2 * slope                       # W'_{i,i+k}
    moment = float(2.0 * np.sum(dx * (offsets * dx) * raw))       # M = sum_j w (x_j - x_i) W'_ij
    coeffs = 2.0 * dx * raw / moment
    if not (moment >= sys.float_info.min and math.isfinite(moment)
            and all(math.isfinite(c) and c > 0.0 for c in coeffs)):
        raise _kappa_error(kernel, kappa)
    return LatticeGradient(prof.name, kappa, float(dx), tuple(float(c) for c in coeffs), moment)


class PairedParticles:
    """What every particle set has from its ``domain``, ``n`` and pair coefficients
    (``gradient``: ``LatticeGradient``): the mean spacing, ``c_k``, the reach, ``sum_k k c_k``
    and the ghosts a side."""

    @property
    def dx(self) -> float:
        """``(b - a) / n``: the lattice's spacing (the mean spacing of irregular particles)."""
        a, b = self.domain
        return (b - a) / self.n

    @property
    def coefficients(self) -> tuple:
        return self.gradient.coefficients

    @property
    def reach(self) -> int:
        return self.gradient.reach

    @property
    def inv_spacing(self) -> float:
        """``sum_k k c_k``: ``1 / dx`` as the renormalized gradient sees it on the lattice
        (MUSCL–Hancock's predictor: slopes per spacing, ``dt / (2 dx)``); 1 on irregular
        particles, whose ``c_k`` are at unit spacing and slopes per unit length."""
        return sum(k * c for k, c in enumerate(self.coefficients, start=1))

    def ghost_width(self, order: int) -> int:
        """Ghosts per side: the kernel's reach, plus one for order 2's slope stencils."""
        return self.reach + (1 if order == 2 else 0)


def min_particles(gradient: LatticeGradient, order: int) -> int:
    """The fewest particles the scheme's two stencils at each end need."""
    return 2 * (gradient.reach + (order == 2)) + 2


@dataclass(frozen=True)
class UniformLattice(PairedParticles):
    """``n`` evenly spaced particles on ``domain`` with the renormalized pair coefficients of
    ``gradient``; build it with ``UniformLattice.build`` (which validates)."""

    domain: tuple
    n: int
    gradient: LatticeGradient

    irregular = False       # the fast special case (discretization/particles.py: any particles)

    @classmethod
    def build(cls, domain, n, kernel, kappa, order) -> "UniformLattice":
        """The lattice of ``n`` particles on ``domain = (a, b)`` for ``kernel`` at ``kappa``;
        a ``ValueError`` names ``domain`` or ``n`` and the allowed range (``n`` from the two
        stencils the scheme needs at each end up to ``MAX_PARTICLES``)."""
        try:
            a, b = domain
        except (TypeError, ValueError):
            raise ValueError(f"domain must be a pair (a, b), got {shown(domain)}") from None
        a = finite_number("domain[0]", a)
        b = finite_number("domain[1]", b)
        if not b > a or not math.isfinite(b - a):
            raise ValueError(f"domain must have a < b and a finite length, got ({a}, {b})")
        n = integer("n", n, low=1)
        dx = (b - a) / n
        try:
            gradient = lattice_gradient(kernel, kappa, dx)
        except ValueError as exc:
            where = f"domain ({a}, {b}) with n={n}: " if "dx" in str(exc) else ""
            raise ValueError(f"{where}{exc}") from None
        n_min = min_particles(gradient, order)
        if not n_min <= n <= MAX_PARTICLES:
            raise ValueError(f"n must be in [{n_min}, {MAX_PARTICLES_TEXT}] for kernel={kernel!r}, "
                             f"kappa={kappa} (the kernel reaches {gradient.reach} "
                             f"neighbours), got {n}")
        return cls((a, b), n, gradient)

    @functools.cached_property
    def x(self) -> np.ndarray:
        """The particle positions."""
        return self.domain[0] + (np.arange(self.n) + 0.5) * self.dx

    def mass(self, h) -> float:
        """``sum_i omega_i h_i`` (``math.fsum``: exactly rounded)."""
        return float(math.fsum(h)) * self.dx
