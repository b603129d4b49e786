"""Time integrators: strong-stability-preserving Runge–Kutta in Shu–Osher form, and the
one-stage MUSCL–Hancock update.

Every SSP stage is a forward-Euler step blended with the step's initial state,

    u^(s) = a_s u^(0) + (1 - a_s) (u^(s-1) + dt L(u^(s-1))),     s = 1 .. S,

so positivity, conservation and the lake at rest of the Euler step carry over (Gottlieb,
Shu & Tadmor 2001). ``STAGE_WEIGHTS[name]`` lists the ``a_s``.

``"hancock"`` (order 2 only) is one forward-Euler stage whose pair values are reconstructed
from each particle's state predicted to ``t + dt/2`` with its own limited slopes (van Leer
1984's MUSCL–Hancock; ``operator.PairOperator.predict``): second order in time with one flux
evaluation a step, at the first-order step bound. Its positivity is checked, not proved: an
attempt that would leave a depth below round-off is rejected and redone without the
predictor at half the step (the order-2 forward-Euler stage, positive under that bound;
docs/scheme_notes.md §2d).
"""
from __future__ import annotations

STAGE_WEIGHTS: dict[str, tuple[float, ...]] = {
    "euler": (0.0,),                      # the poster's forward Euler, order 1
    "ssprk2": (0.0, 0.5),                 # Heun / SSP-RK(2,2), order 2
    "ssprk3": (0.0, 0.75, 1.0 / 3.0),     # Shu–Osher SSP-RK(3,3), order 3
    "hancock": (0.0,),                    # MUSCL–Hancock: one predicted stage, order 2
}
PREDICTED = frozenset({"hancock"})        # integrators whose stage uses the predictor
def stage_times(weights) -> tuple:
    """``c_s`` of the stages ``u_s = a_s u_0 + (1 - a_s)(u_{s-1} + dt L(u_{s-1}))``: stage
    ``s`` reads a state at ``t + c_s dt`` with ``c_0 = 0``, ``c_{s+1} = (1 - a_s)(c_s + 1)``."""
    c = [0.0]
    for a in weights[:-1]:
        c.append((1.0 - a) * (c[-1] + 1.0))
    return tuple(c)


def clip_weights(weights) -> tuple:
    """The share of stage ``s``'s state in the step's end state, ``prod_{r > s} (1 - a_r)``:
    the weight of the water a clip at stage ``s`` adds (the blend is linear)."""
    out = [1.0] * len(weights)
    for s in range(len(weights) - 2, -1, -1):
        out[s] = out[s + 1] * (1.0 - weights[s + 1])
    return tuple(out)
