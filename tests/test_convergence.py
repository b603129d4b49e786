"""Convergence of the poster's first-order scheme (forward Euler) to the exact solutions."""
import numpy as np
import pytest

from sphsw_ti import cases, runner

# case, lowest observed order allowed, L1(h) floor at n = 400 (scheme.md §5 where it has one)
CONVERGENCE = [
    ("stoker", 0.7, 7.9e-3),
    ("ritter", 0.65, 5.2e-3),
    ("bump_subcritical", 0.95, 1.9e-3),
    ("bump_transcritical", 0.95, 4.2e-3),
    ("thacker", 0.85, 6.0e-3),
]


def l1_errors(name, ns, **solver):
    case = cases.load(cases.find(name))
    case.solver.update(solver)
    return np.array([runner.run_case(case, n=n)["errors"][-1]["L1"] for n in ns])


@pytest.mark.parametrize("name, min_order, floor", CONVERGENCE)
def test_first_order_convergence(name, min_order, floor):
    ns = (200, 400, 800)
    errors = l1_errors(name, ns, integrator="euler")
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders >= min_order), (errors, orders)
    assert errors[1] <= floor, errors


def test_ritter_n800_beats_prototype_floor():
    case = cases.load(cases.find("ritter"))
    case.solver["integrator"] = "euler"
    result = runner.run_case(case, n=800)
    assert result["errors"][-1]["L1"] <= 3.3e-3
    assert min(s["h"].min() for s in result["snapshots"]) >= 0.0
