"""The mass balance of a scene: every amount of water that entered (+) or left (-) the domain
since ``reset``, other than the moves between particles (which conserve mass to round-off).
``Simulation`` and each ``Ensemble`` member give the same dict from the same terms."""
from __future__ import annotations

import math

from ..discretization.lattice import SIDES


def terms_of(scalars, dx: float, *, added: float, clipped: float, volumes: dict) -> dict:
    """The booked terms from a scene's run scalars (``scalars(name) -> float``: the fields'
    ``bc_in_*``, ``bc_out_*``, sums of ``h``: times ``dx``), the water added by hand, the
    clipped water (``h < 0`` set to 0: each stage's weighted by its share of the step's end
    state, a rejected attempt's not at all, so booked exactly) and the source volumes."""
    terms = {}
    for side in SIDES:
        terms[f"inflow_{side}"] = float(scalars(f"bc_in_{side}")) * dx
        terms[f"outflow_{side}"] = -float(scalars(f"bc_out_{side}")) * dx
    terms["added"] = added
    terms["clipped"] = clipped
    terms["rain"] = volumes["rain"]
    terms["infiltration"] = -volumes["infiltration"]
    return terms


def balance(initial: float, now: float, terms: dict) -> dict:
    """``initial + inflow - outflow + added (+ other terms) - now = residual``: the water
    through the open ends is booked in the kernels with the stages' weights, so the residual is
    round-off. Amounts are ``sum omega h`` (m^2 in 1D); ``relative`` is the residual over the
    largest of the initial mass, the mass now and the water that went through."""
    inflow = {s: terms[f"inflow_{s}"] for s in SIDES}
    outflow = {s: -terms[f"outflow_{s}"] for s in SIDES}
    residual = initial + math.fsum(terms.values()) - now
    scale = max(initial, now, sum(inflow.values()), sum(outflow.values()), 1e-300)
    return {"initial": initial, "now": now,
            "inflow": sum(inflow.values()), "outflow": sum(outflow.values()),
            "inflow_by_side": inflow, "outflow_by_side": outflow,
            "net_boundary_inflow": sum(inflow.values()) - sum(outflow.values()),
            "added": terms["added"], "terms": terms, "residual": residual,
            "relative": abs(residual) / scale}


def drift(mass: float, initial: float) -> float:
    """``|mass - initial| / initial`` (absolute where the initial mass is 0)."""
    return abs(mass - initial) / (initial if initial > 0 else 1.0)
