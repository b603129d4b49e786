"""Convergence to the exact solutions: the poster's first-order scheme (bell, kappa = 3,
forward Euler) and the second-order option (MUSCL along pairs, MC limiter, kappa = 2, SSP-RK2)."""
import numpy as np
import pytest

from sphsw_ti import cases
from sphsw_ti.io import runner
# the poster's scheme (its balance is the rest balance; balance="auto" at order 1 carries the
# pairs near Thacker's shorelines, where the bed changes by more than 3 % of the depth over a
# spacing: 4.7x rest's L1 at n = 800, 1.24e-2 against 2.66e-3)
FIRST_ORDER = dict(order=1, kappa=3.0, integrator="euler", balance="rest")
SECOND_ORDER = dict(order=2, kappa=2.0, limiter="mc", integrator="ssprk2")

# scheme, case, lowest observed order, L1(h) bound at n = 400: scheme.md §5's prototype floors
# at first order (measured within 2% of them); at second order issue 4's targets were 1e-3,
# 2e-3, 3e-3 for the bumps and Thacker, 30-50x above the measured 3.16e-5, 3.99e-5, 1.13e-4
# (orders 1.04, 2.00, 1.56 from n = 400 to 800), so the bounds are now 3x the measured values
# and tests/test_regression.py pins them within 3%. Measured 2026-12-13 (f64, CPU).
CONVERGENCE = [
    (FIRST_ORDER, "stoker", 0.7, 7.9e-3),
    (FIRST_ORDER, "ritter", 0.65, 5.2e-3),
    (FIRST_ORDER, "bump_subcritical", 0.95, 1.9e-3),
    (FIRST_ORDER, "bump_transcritical", 0.95, 4.2e-3),
    (FIRST_ORDER, "thacker", 0.85, 6.0e-3),
    # measured 3.16e-5, orders 1.46, 1.04 with balance="rest"; with the default "auto"
    # 9.62e-5, 3.08e-5, 1.577e-5 (rest 1.042e-4, 3.234e-5, 1.573e-5): orders 1.64, 0.96, lower
    # at n = 800 only where the open ends' first-order error is all that is left
    (SECOND_ORDER, "bump_subcritical", 0.9, 1e-4),
    (SECOND_ORDER, "bump_transcritical", 1.8, 1.2e-4),   # 3.99e-5, orders 2.27, 2.00
    (SECOND_ORDER, "thacker", 1.4, 3.4e-4),              # 1.13e-4, orders 1.57, 1.56 (was >= 0.95)
    (SECOND_ORDER, "stoker", 0.85, 2.4e-3),              # 1.62e-3, orders 0.92, 1.15
]


def l1_errors(name, ns, **solver):
    case = cases.load(cases.find(name)).with_options(**solver)
    return np.array([runner.run_case(case, n=n)["errors"][-1]["L1"] for n in ns])


@pytest.mark.heavy
@pytest.mark.parametrize("scheme, name, min_order, bound", CONVERGENCE)
def test_convergence(scheme, name, min_order, bound):
    errors = l1_errors(name, (200, 400, 800), **scheme)
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders >= min_order), (errors, orders)
    assert errors[1] <= bound, errors


def test_ritter_n800_beats_prototype_floor():
    case = cases.load(cases.find("ritter")).with_options(**FIRST_ORDER)
    result = runner.run_case(case, n=800)
    assert result["errors"][-1]["L1"] <= 3.3e-3
    assert min(s["h"].min() for s in result["snapshots"]) >= 0.0


@pytest.mark.heavy
def test_second_order_smooth_problem_order_at_least_1_8_with_minmod():
    """Transcritical bump flow (smooth, steady): observed order >= 1.8 with minmod too (MC's
    is asserted in CONVERGENCE)."""
    errors = l1_errors("bump_transcritical", (200, 400, 800), **{**SECOND_ORDER, "limiter": "minmod"})
    assert np.all(np.log2(errors[:-1] / errors[1:]) >= 1.8), errors
