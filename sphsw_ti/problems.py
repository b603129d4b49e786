"""Named problems: topography, initial state and (where one exists) the exact solution.

A case file names a problem and gives its parameters; ``PROBLEMS[name](**parameters)``
returns a :class:`Setup`. Each problem is one small function.
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from . import exact

Profile = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Setup:
    topography: Profile
    h0: Profile
    hu0: Profile
    exact: Optional[Callable[[np.ndarray, float], tuple]] = None  # (x, t) -> (h, hu)
    steady: bool = False          # the exact solution is a steady state reached as t grows


def _zero(x):
    return np.zeros_like(x)


def lake_at_rest_bump(H0=0.5, g=9.81):
    """Water at rest, free surface ``H0`` over the Goutal–Maurel bump (immersed for H0 > 0.2)."""
    return Setup(exact.bump_topography, lambda x: np.maximum(H0 - exact.bump_topography(x), 0.0),
                 _zero, lambda x, t: exact.lake_at_rest(x, H0, exact.bump_topography(x)))


def leveque_perturbation(H0=1.0, amplitude=0.01, x_left=1.1, x_right=1.2, g=9.81):
    """LeVeque (1998): a small hump of height ``amplitude`` on a lake at rest over
    ``Z = 0.8 exp(-5 (x - 0.9)^2)`` on [0, 2]; it splits into two waves crossing the bump."""
    def Z(x):
        return 0.8 * np.exp(-5.0 * (x - 0.9) ** 2)

    def h(x):
        return H0 + np.where((x > x_left) & (x < x_right), amplitude, 0.0) - Z(x)
    return Setup(Z, h, _zero)


def dam_break(h_left=2.0, h_right=1.0, x_dam=25.0, g=9.81):
    """Riemann problem at rest: Stoker (h_right > 0) or Ritter (h_right = 0), flat bottom."""
    return Setup(_zero, lambda x: np.where(x < x_dam, h_left, h_right).astype(float), _zero,
                 lambda x, t: exact.dam_break(x, t, h_left, h_right, x_dam, g))


def bump_flow(q=4.42, h_out=2.0, g=9.81):
    """Goutal–Maurel steady flow over the bump on [0, 25], discharge ``q`` in at the left,
    height ``h_out`` at the right while subcritical; starts from ``H = h_out`` and ``hu = q``."""
    return Setup(exact.bump_topography,
                 lambda x: np.maximum(h_out - exact.bump_topography(x), 0.0),
                 lambda x: np.full_like(x, q),
                 lambda x, t: exact.bump_steady(x, q, h_out, g), steady=True)


def thacker(a=1.0, h0=0.5, eta=0.5, L=4.0, g=9.81):
    """Thacker's planar surface oscillating in the bowl ``Z = h0 ((x - L/2)^2/a^2 - 1)``."""
    return Setup(lambda x: exact.thacker_topography(x, a, h0, L),
                 lambda x: exact.thacker_planar(x, 0.0, a, h0, eta, L, g)[0],
                 lambda x: exact.thacker_planar(x, 0.0, a, h0, eta, L, g)[1],
                 lambda x, t: exact.thacker_planar(x, t, a, h0, eta, L, g))


PROBLEMS: dict[str, Callable[..., Setup]] = {
    f.__name__: f for f in (lake_at_rest_bump, leveque_perturbation, dam_break, bump_flow, thacker)
}


def make(name: str, parameters: dict, g: float) -> Setup:
    """Build problem ``name``; unknown problems or parameters raise ``ValueError``."""
    if name not in PROBLEMS:
        raise ValueError(f"problem must be one of {sorted(PROBLEMS)}, got {name!r}")
    factory = PROBLEMS[name]
    allowed = [p for p in inspect.signature(factory).parameters if p != "g"]
    for key, value in parameters.items():
        if key not in allowed:
            raise ValueError(f"unknown parameter {key!r} for problem {name!r}; allowed: {allowed}")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"parameter {key!r} of problem {name!r} must be a number, got {value!r}")
    return factory(**parameters, g=g)
