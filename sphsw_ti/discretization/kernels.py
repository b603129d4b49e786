"""SPH smoothing kernels: ``W(r, l) = (C/l) theta(|r|/l)`` with support ``|r| < l`` (poster §1).

Each kernel is an even, compactly supported profile ``theta(q)``, ``q = |r|/l`` in [0, 1), with
its derivative; ``C`` makes ``W`` integrate to one. The pair weights a particle set takes from a
kernel are the discretization's (``lattice.py`` for the uniform lattice).
"""
from __future__ import annotations

import functools
import math
import sys
from functools import lru_cache
from dataclasses import dataclass
from typing import Callable

import numpy as np


def _bell(q):
    q = np.abs(np.asarray(q, dtype=np.float64))
    out = np.zeros_like(q)
    inside = q < 1.0
    out[inside] = np.exp(-1.0 / (1.0 - q[inside] ** 2))
    return out


def _bell_dq(q):
    q = np.abs(np.asarray(q, dtype=np.float64))
    out = np.zeros_like(q)
    inside = q < 1.0
    s = 1.0 - q[inside] ** 2
    out[inside] = np.exp(-1.0 / s) * (-2.0 * q[inside] / s**2)
    return out


def _wendland_c2(q):
    q = np.abs(np.asarray(q, dtype=np.float64))
    return np.where(q < 1.0, (1.0 - q) ** 3 * (1.0 + 3.0 * q), 0.0)


def _wendland_c2_dq(q):
    q = np.abs(np.asarray(q, dtype=np.float64))
    return np.where(q < 1.0, -12.0 * q * (1.0 - q) ** 2, 0.0)


def _cubic_spline(q):
    # Monaghan's M4 spline with its support scaled to |q| < 1 (s = 2q).
    s = 2.0 * np.abs(np.asarray(q, dtype=np.float64))
    return np.where(s < 1.0, 1.0 - 1.5 * s**2 + 0.75 * s**3,
                    np.where(s < 2.0, 0.25 * (2.0 - s) ** 3, 0.0))


def _cubic_spline_dq(q):
    s = 2.0 * np.abs(np.asarray(q, dtype=np.float64))
    ds = np.where(s < 1.0, -3.0 * s + 2.25 * s**2, np.where(s < 2.0, -0.75 * (2.0 - s) ** 2, 0.0))
    return 2.0 * ds


@dataclass(frozen=True)
class SmoothingKernel:
    """A compactly supported even kernel profile ``theta(q)``, ``q = |r|/l`` in [0, 1)."""

    name: str
    theta: Callable[[np.ndarray], np.ndarray]
    dtheta: Callable[[np.ndarray], np.ndarray]
    description: str

    @functools.cached_property
    def normalization(self) -> float:
        """``C = 1 / int_{-1}^{1} theta(q) dq`` (Gauss–Legendre, 400 nodes)."""
        nodes, weights = np.polynomial.legendre.leggauss(400)
        return 1.0 / float(np.sum(weights * self.theta(nodes)))

    def W(self, r, ell):
        """Kernel value ``W(r, l) = (C/l) theta(|r|/l)``."""
        return self.normalization / ell * self.theta(np.asarray(r) / ell)

    def dW(self, r, ell):
        """Kernel derivative ``W'(r, l) = (C/l^2) theta'(|r|/l) sign(r)``."""
        r = np.asarray(r, dtype=np.float64)
        return self.normalization / ell**2 * self.dtheta(r / ell) * np.sign(r)


KERNELS: dict[str, SmoothingKernel] = {
    "bell": SmoothingKernel("bell", _bell, _bell_dq,
                            "the poster's C-infinity bell exp(-1/(1-q^2))"),
    "wendland_c2": SmoothingKernel("wendland_c2", _wendland_c2, _wendland_c2_dq,
                                   "Wendland C2, (1-q)^3 (1+3q)"),
    "cubic_spline": SmoothingKernel("cubic_spline", _cubic_spline, _cubic_spline_dq,
                                    "Monaghan's M4 cubic spline, support scaled to l"),
}


def _kappa_error(kernel, kappa):
    name = kernel.name if isinstance(kernel, SmoothingKernel) else kernel
    return ValueError(f"kappa={kappa!r} gives kernel {name!r} no usable neighbour (its gradient "
                      f"at q = 1/kappa underflows float64); kernel {name!r} needs kappa in "
                      f"[{min_kappa(kernel)!r}, 16]")


@lru_cache(maxsize=None)
def min_kappa(kernel) -> float:
    """The smallest ``kappa`` (> 1) at which ``kernel``'s gradient at the first neighbour,
    ``theta'(1/kappa)``, is nonzero in float64 (the bell's ``exp(-1/(1-q^2))`` underflows near
    the edge of its support, so it needs more than ``kappa > 1``): found by bisection."""
    prof = kernel if isinstance(kernel, SmoothingKernel) else KERNELS[kernel]

    def ok(k):      # the first neighbour's renormalized coefficient is usable (dx-free form)
        # 1e-300 rather than the smallest normal float: well clear of subnormals, so the bound
        # does not depend on whether the process flushes subnormals to zero (Taichi may set it)
        slope = float(-prof.dtheta(np.array([1.0 / k]))[0])
        moment = 2.0 * prof.normalization / k ** 2 * slope
        return slope >= 1e-300 and moment >= 1e-300 and math.isfinite(1.0 / moment)

    lo, hi = 1.0, 2.0          # ok(hi) holds for every kernel here, ok(lo) does not
    while True:
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            return hi
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
