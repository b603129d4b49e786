"""Bores and the post-shock oscillation (issue 11, docs/fully_well_balanced.md §8).

The reflected bore: a dam break onto a dry bed runs up a 1:1 slope and comes back as a bore.
Scene and measures are tests/bores.py's: the total variation of H = h + Z between the
bore and the shoreline against the rest balance at N_REF block-averaged to n, and the largest
|H - H_ref| there away from the front. The wall bore: uniform flow into a wall on a flat bed,
reflected as a bore of exact height (random depth and Froude number).

The MC limiter (the default) leaves a post-shock oscillation behind a moving bore whose
amplitude does not shrink with n (the TV excess stays 13-16% at n = 400-3200 for both balances
on the reflected bore, 19-47% behind wall bores); order 2 therefore takes ``bore_limiter``
(minmod) on the particles that straddle a moving bore (``PairScheme.moving_bore``) with SSP-RK
stages; MUSCL–Hancock's unclipped midpoint values need none (``bore_limiter="auto"``).
SSP-RK2 with ``bore_limiter=None`` (MC everywhere) is held as a strict xfail: the tests can fail.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bores as rb  # noqa: E402

N_REF = 1600
MC_EVERYWHERE = pytest.mark.xfail(strict=True, reason="MC with no bore limiter keeps a post-"
                                  "shock oscillation (measured +13.1% at n = 400, +6.9% at 800)")


@pytest.fixture(scope="module")
def reference():
    """The rest balance at N_REF (default options) and its reflected part."""
    x, H, h = rb.scene(N_REF, balance="rest")
    return (x, H), rb.reflected_part(x, H, h)


@pytest.mark.parametrize("balance, options", [
    ("rest", {}), ("moving", {}),
    pytest.param("rest", {"bore_limiter": None}, marks=MC_EVERYWHERE)])
@pytest.mark.heavy
def test_reflected_bore_total_variation_converges(reference, balance, options):
    """TV of H on the reflected part within 3% of the rest balance at N_REF at n = 800, the
    excess not larger by more than 1% than at n = 400, and the oscillation (largest |H - H_ref|
    away from the front) smaller by 0.7 at least. Measured: rest -2.09% -> -0.97%, osc 0.0217
    -> 0.0063; moving +0.55% -> -1.14%, osc 0.0238 -> 0.0137. Since the bore limiter also
    limits the rest balance's X (issue 22), the reference's TV is +1.5% above the rest balance's
    at n = 6400 (+0.5% before; against Clawpack at 6400: -0.4%, -1.8% before). Against Clawpack
    the moving balance is +0.1% / -1.1% at n = 400 / 800, as before (+0.1% / -1.2%)."""
    ref, part = reference
    coarse = rb.measure(400, ref, part, balance=balance, **options)
    finer = rb.measure(800, ref, part, balance=balance, **options)
    print(f"\n{balance} {options}: TV excess n=400 {coarse['excess']:+.2%}, n=800 "
          f"{finer['excess']:+.2%}; osc {coarse['osc']:.4f} -> {finer['osc']:.4f}")
    assert coarse["tv_ref"] > 0.5                    # the bore's jump (0.61) is in the part
    assert abs(finer["excess"]) <= 0.03
    assert abs(finer["excess"]) < abs(coarse["excess"]) + 0.01
    assert finer["osc"] < 0.7 * coarse["osc"]


@pytest.mark.parametrize("options", [
    {}, pytest.param({"integrator": "ssprk2", "bore_limiter": None}, marks=MC_EVERYWHERE)])
def test_a_wall_bore_has_no_post_shock_oscillation(options):
    """Random depth and Froude number (sub- and supercritical inflow): the TV of h behind the
    reflected bore within 3% of the exact jump at n = 800 (SSP-RK2 with MC everywhere: 20-37%).
    The default on this wet scene is MUSCL–Hancock with MC everywhere (``bore_limiter="auto"``:
    its unclipped midpoints leave no oscillation; measured +1.76, +1.23, +2.92%; with the clipped
    midpoints and minmod at the bore +0.94, +2.00, +2.18%). SSP-RK2 with minmod at the bore is
    not held to it: +4.36% on the first draw (a finding)."""
    rng = np.random.default_rng(11)
    for h0, froude in zip(rng.uniform(0.3, 2.0, 3), rng.uniform(0.3, 1.5, 3)):
        excess = rb.wall_bore_tv_excess(h0, froude, 800, **options)
        print(f"h0 {h0:.3f} Fr {froude:.3f}: TV excess {excess:+.2%}")
        assert -0.03 <= excess <= 0.03, (h0, froude, excess)


TIMES = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]


def test_energy_never_grows_rest_balance():
    """The total energy of the rest balance does not grow on the scene (walls; measured at
    n = 400, order 2: 0.9980 0.9976 0.9973 0.8713 0.7209 0.6584 of E(0))."""
    e = rb.energy_history(400, TIMES, balance="rest")
    assert np.all(np.diff([1.0] + e) <= 0.0), e


FINE = [round(0.1 * j, 1) for j in range(1, 31)]


@pytest.mark.heavy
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
