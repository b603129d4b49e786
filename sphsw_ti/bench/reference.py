"""The bench's errors: against a problem's exact solution, and for LeVeque's perturbation
(no closed form) against the cell means of a fine reference, Clawpack order 2 where pyclaw is
installed."""
from __future__ import annotations

import numpy as np

from ..io.runner import error_norms
from .harness import TARGETS
from .peer import peer_available, pyclaw_run
from .scenes import _case

# LeVeque's small perturbation (case leveque_perturbation, t = 0.2) has no closed form. Its
# error is the relative L1 error of the perturbation, sum |H - H_ref| / sum |H_ref - H0|
# (H = h + Z; experiments/fully_well_balanced.py leveque()), against the means over each solution's
# cells of a fine reference: Clawpack order 2 (sw_aug_1D) at LEVEQUE_REFERENCE_N cells, computed
# once per process; without pyclaw, this package's order 2, balance="moving" at that n.
LEVEQUE_REFERENCE_N = 12800
LEVEQUE_TARGETS = (0.1, 0.03)
_leveque_reference = {}


def leveque_reference(n_ref=None):
    """``{"H": cell values of H at t_end, "solver": what computed it, "n": n_ref}``, cached."""
    n_ref = n_ref or LEVEQUE_REFERENCE_N
    if n_ref not in _leveque_reference:
        case = _case("leveque")
        if peer_available()[0]:
            _, h, _, Z = pyclaw_run("leveque", n_ref, 2)
            solver = "pyclaw order 2 sw_aug_1D"
        else:
            sim = case.with_options(order=2, balance="moving").simulation(n_ref)
            sim.run(case.t_end)
            st = sim.state()
            h, Z, solver = st["h"], st["Z"], "sphsw_ti order 2 balance=moving"
        _leveque_reference[n_ref] = {"H": h + Z, "solver": solver, "n": n_ref}
    return _leveque_reference[n_ref]


def cell_means(values, domain, n):
    """Means over the ``n`` equal cells of ``domain`` of the piecewise-constant function with
    ``values`` on ``len(values)`` equal cells (block means when ``n`` divides their number)."""
    a, b = domain
    values = np.asarray(values, dtype=np.float64)
    c = values.mean()            # integrated about its mean: the cumulative sum stays small
    fine = np.linspace(a, b, len(values) + 1)
    integral = np.concatenate([[0.0], np.cumsum((values - c) * np.diff(fine))])
    edges = np.linspace(a, b, n + 1)
    return c + np.diff(np.interp(edges, fine, integral)) / np.diff(edges)


def leveque_errors(x, H, n_ref=None):
    """``{"L1", "Linf"}`` of ``H`` against the reference's cell means on the ``len(x)`` equal
    cells whose centres ``x`` must be, and ``error = sum |H - H_ref| / sum |H_ref - H0|``."""
    case = _case("leveque")
    n = len(x)
    a, b = case.domain
    centres = a + (np.arange(n) + 0.5) * (b - a) / n
    if not np.allclose(x, centres, rtol=0.0, atol=1e-9 * (b - a)):
        raise ValueError(f"leveque_errors needs values at the centres of {n} equal cells of "
                         f"{case.domain}")
    ref = cell_means(leveque_reference(n_ref)["H"], case.domain, n)
    rel = np.sum(np.abs(H - ref)) / np.sum(np.abs(ref - case.parameters["H0"]))
    return {**error_norms(H, ref), "error": float(rel)}


def error_measure(problem):
    """``(label, targets)``: what a problem's ``error`` column is and the values of it the time
    to accuracy reports."""
    if problem == "leveque":
        return (f"relative L1 of H - H0 vs a reference's cell means (n = {LEVEQUE_REFERENCE_N})",
                LEVEQUE_TARGETS)
    return "L1(h)", TARGETS


def problem_errors(problem, x, h, Z, t):
    """``{"L1", "Linf", "error"}`` of a solution ``h`` (bed ``Z``) at the points ``x``, time
    ``t``: L1/Linf of ``h`` against the exact solution (LeVeque's: of ``H = h + Z`` against
    the reference, :func:`leveque_errors`) and ``error``, the quantity of :func:`error_measure`."""
    if problem == "leveque":
        return leveque_errors(np.asarray(x), np.asarray(h) + np.asarray(Z))
    norms = error_norms(h, _case(problem).setup().exact(x, t)[0])
    return {**norms, "error": norms["L1"]}
