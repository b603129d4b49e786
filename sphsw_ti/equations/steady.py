"""Discrete moving steady states: the particle states that ``balance="moving"`` keeps exactly.

A smooth steady state of the shallow-water equations has a constant discharge ``hu = q`` and a
constant Bernoulli head ``B = u^2/2 + g (h + Z)``. The moving balance reconstructs every pair
along the steady state of each member (``operator.PairOperator._pair_moving``), so its discrete
steady states are the *pointwise* solutions of the Bernoulli relation at the particles,

    h_i + q^2 / (2 g h_i^2) = B / g - Z_i,      hu_i = q,

on one branch (``"sub"``: ``h_i > h_c``, ``"super"``: ``h_i < h_c``, ``h_c = (q^2/g)^(1/3)``),
with no dependence on the kernel, the flux or the lattice spacing
(docs/fully_well_balanced.md §2). ``state`` computes them: bisection on the branch, then
Newton to the last bit, so ``B`` is constant to round-off.
"""
from __future__ import annotations

import numpy as np

BRANCHES = ("sub", "super")


def critical_depth(q: float, g: float = 9.81) -> float:
    return (q * q / g) ** (1.0 / 3.0)


def bernoulli(h, hu, Z, g: float = 9.81):
    """``u^2/2 + g (h + Z)`` (``u = hu/h``) of wet particles."""
    h, hu, Z = (np.asarray(a, dtype=np.float64) for a in (h, hu, Z))
    return 0.5 * (hu / h) ** 2 + g * (h + Z)


def depth(e, q: float, g: float = 9.81, branch: str = "sub"):
    """Root ``h`` of ``h + q^2/(2 g h^2) = e`` on ``branch`` (vectorized over ``e``).
    ``ValueError`` where ``e < 1.5 h_c`` (no steady state reaches that bottom)."""
    if branch not in BRANCHES:
        raise ValueError(f"branch must be one of {list(BRANCHES)}, got {branch!r}")
    e = np.asarray(e, dtype=np.float64)
    q = float(q)
    k = q * q / (2.0 * g)
    if k == 0.0:
        if branch == "super":
            raise ValueError("a fluid at rest (q = 0) has no supercritical branch")
        if np.any(e < 0.0):
            raise ValueError("q = 0: the lake level is below the bottom somewhere")
        return e.copy()
    hc = critical_depth(q, g)
    if np.any(e < 1.5 * hc * (1.0 - 1e-14)):
        raise ValueError(f"no steady state: the energy e = B/g - Z falls to {e.min():.6g} below "
                         f"the critical 1.5 h_c = {1.5 * hc:.6g} (the flow chokes there)")
    e = np.maximum(e, 1.5 * hc)
    if branch == "sub":
        lo, hi = np.full_like(e, hc), e.copy()
    else:
        lo, hi = np.sqrt(k / e), np.full_like(e, hc)     # phi(sqrt(k/e)) >= e
    sign = 1.0 if branch == "sub" else -1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        above = sign * (mid + k / (mid * mid) - e) > 0.0
        hi, lo = np.where(above, mid, hi), np.where(above, lo, mid)
        if np.all(hi - lo <= 4.0 * np.finfo(np.float64).eps * hi):
            break
    h = 0.5 * (lo + hi)
    for _ in range(3):        # Newton polish (the branch is never left this close to the root)
        d = 1.0 - 2.0 * k / h ** 3
        safe = np.abs(d) > 1e-8
        h = np.where(safe, h - (h + k / (h * h) - e) / np.where(safe, d, 1.0), h)
    return h


def state(Z, q: float, *, B: float | None = None, h_at: tuple | None = None,
          branch: str = "sub", g: float = 9.81):
    """``(h, hu)`` of the discrete steady state with discharge ``q`` over the particle bottoms
    ``Z``, fixed by its Bernoulli head ``B`` or by a depth ``h_at = (index, h)`` at one particle
    (e.g. ``(-1, 2.0)``: the downstream depth of a subcritical flow, ``(0, 2.0)``: the
    upstream depth of a supercritical one; the depth must lie on ``branch``)."""
    Z = np.asarray(Z, dtype=np.float64)
    if (B is None) == (h_at is None):
        raise ValueError("give exactly one of B and h_at")
    if h_at is not None:
        i, h_i = h_at
        h_i = float(h_i)
        hc = critical_depth(q, g)
        if q != 0.0 and (h_i > hc) != (branch == "sub"):
            raise ValueError(f"h = {h_i} is not on the {branch}critical branch (h_c = {hc:.6g})")
        B = 0.5 * (q / h_i) ** 2 + g * (h_i + Z[i])
    h = depth(B / g - Z, q, g, branch)
    return h, np.full_like(h, float(q))
