"""The bore reflected off a slope (issue 11, docs/fully_well_balanced.md §8): a dam break onto a
dry bed runs up a 1:1 slope and comes back as a bore. Scene and measures are
tools/reflected_bore.py's: the total variation of H = h + Z between the bore and the shoreline
against the rest balance at N_REF block-averaged to n, and the largest |H - H_ref| there away
from the front.

The oscillation the issue measured comes from the MC limiter (the default) with HLL: with MC
the TV excess is 13-16% at n = 400-3200 for both balances and does not shrink (§8); with van
Albada (or minmod, or Rusanov) the rest balance is within 3% and shrinks, which is asserted
here (measured: -1.80% at n = 400, -0.43% at n = 800; osc 0.0215 -> 0.0068). The moving
balance is not held to it: it gains energy while the water runs up the dry slope (order 1 by
96% at t = 3, order 2 by 0.6% between t = 1 and 1.5) and its TV excess against the converged
reference grows with n (+3.0% -> +6.0%, n = 400 -> 3200, van Albada); the energy test below is
a strict xfail that turns into a failure when that is fixed.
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


@pytest.mark.xfail(strict=True, reason="balance='moving' gains energy in the run-up onto the "
                   "dry slope (docs/fully_well_balanced.md §8)")
def test_energy_never_grows_moving_balance():
    """The same for the moving balance, order 1 (measured: 0.9862 0.9858 1.0428 1.3302 1.7609
    1.9861 of E(0): water climbs onto the plateau)."""
    e = rb.energy_history(400, TIMES, balance="moving", order=1)
    assert np.all(np.diff([1.0] + e) <= 0.0), e
