"""The bore reflected off a slope (issue 11, docs/fully_well_balanced.md §8): a dam break onto a
dry bed runs up a 1:1 slope and comes back as a bore. Scene and measures are
tools/reflected_bore.py's: the total variation of H = h + Z between the bore and the shoreline
against the rest balance at N_REF block-averaged to n, and the largest |H - H_ref| there away
from the front.

The oscillation the issue measured comes from the MC limiter (the default) with HLL: with MC
the TV excess is 13-16% at n = 400-3200 for both balances and does not shrink (§8); with van
Albada (or minmod, or Rusanov) the rest balance is within 3% and shrinks, which is asserted
here (measured: -1.80% at n = 400, -0.43% at n = 800; osc 0.0215 -> 0.0068). The moving
balance is not held to it (its TV excess against the converged reference grew with n before
its energy fix, §8). Both balances' total energy must not grow on the scene (the energy tests
below; the moving balance gained up to 99% before the fix).
"""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("reflected_bore", ROOT / "tools" / "reflected_bore.py")
rb = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rb)

N_REF = 1600


@pytest.mark.parametrize("limiter", [
    "van_albada",
    pytest.param("mc", marks=pytest.mark.xfail(strict=True, reason="MC with HLL keeps a post-"
                 "shock oscillation (measured +13.3% at n = 400, +4.8% at n = 800; §8)"))])
def test_reflected_bore_total_variation_converges(limiter):
    """Rest balance: TV of H on the reflected part within 3% of the run at N_REF at n = 800,
    the excess smaller at n = 800 than at n = 400, and the oscillation (largest |H - H_ref|
    away from the front) smaller by 0.7 at least."""
    x, H, h = rb.scene(N_REF, balance="rest", limiter=limiter)
    part = rb.reflected_part(x, H, h)
    coarse = rb.measure(400, (x, H), part, balance="rest", limiter=limiter)
    finer = rb.measure(800, (x, H), part, balance="rest", limiter=limiter)
    print(f"\n{limiter}: TV excess n=400 {coarse['excess']:+.2%}, n=800 {finer['excess']:+.2%}; "
          f"osc {coarse['osc']:.4f} -> {finer['osc']:.4f}")
    assert coarse["tv_ref"] > 0.5                    # the bore's jump (0.61) is in the part
    assert abs(finer["excess"]) <= 0.03
    assert abs(finer["excess"]) < abs(coarse["excess"])
    assert finer["osc"] < 0.7 * coarse["osc"]


TIMES = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]


def test_energy_never_grows_rest_balance():
    """The total energy of the rest balance does not grow on the scene (walls; measured at
    n = 400, order 2: 0.9980 0.9976 0.9973 0.8713 0.7209 0.6584 of E(0))."""
    e = rb.energy_history(400, TIMES, balance="rest")
    assert np.all(np.diff([1.0] + e) <= 0.0), e


FINE = [round(0.1 * j, 1) for j in range(1, 31)]


@pytest.mark.parametrize("order, integrator", [(1, "auto"), (2, "auto"), (2, "hancock")])
def test_energy_never_grows_moving_balance(order, integrator):
    """The moving balance dissipates energy in the run-up (docs/fully_well_balanced.md §8):
    E(t) at t = 0.1, 0.2, ..., 3 never grows at order 1; at order 2 not after t = 0.5 (before
    it, on the flat bed, MUSCL's dry front gains up to 8.7e-5 E(0), the rest balance 2.1e-5:
    the flat scheme's, not the balance's). Before the fix the pairs whose lower member's head
    does not reach the higher bottom passed its discharge up at the critical depth, and the
    carried states were not energy-consistent: order 1 reached 1.99 E(0) at t = 3."""
    e = np.array(rb.energy_history(400, FINE, balance="moving", order=order,
                                   integrator=integrator))
    growth = np.diff(np.r_[1.0, e])
    late = np.array(FINE) > 0.5
    assert np.all(growth[late if order == 2 else slice(None)] <= 0.0), (growth.max(), e)
    assert 0.6 < e[-1] < 0.7, e[-1]         # the bore came back (the rest balance: 0.658)
