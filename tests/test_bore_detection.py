"""Where order 2 takes ``bore_limiter`` (``PairScheme.moving_bore``, issue 22,
docs/fully_well_balanced.md §8).

1. A bore over a raised bed keeps the Rankine–Hugoniot state. The rest balance reconstructs
   ``(H, u, X)``; a pair's bed is ``H (1 - X)`` at its upwind reconstructed state, so the bore
   limiter must limit ``X`` as it limits ``H`` and ``u``: with MC's ``X`` beside minmod's
   ``H``, ``H (1 - X)`` left the bed ``Z = z0`` across a bore and its source term was an
   O(1) momentum error that did not shrink with n (the middle state of a dam break on the top
   of a resolved step 1e-3 low at every n; issue 22's tanh step).
2. The test never fires on smooth flows over smooth steps and slopes: there the default gives
   the bits of ``bore_limiter="none"``. Before the surface test (``BORE_SURFACE``) it fired at
   the receding shorelines of a planar surface in a bowl, where the depth is a wedge and the
   thin edge runs faster than the water behind it (sampson +13% with the fix of 1.).
"""
import numpy as np
import pytest

import sphsw_ti
from sphsw_ti.equations import exact

pytestmark = pytest.mark.heavy      # tens of seconds of runs (docs/testing.md)

G = 9.81


def tanh_step(z0, x_step, width):
    return lambda x: 0.5 * z0 * (1.0 + np.tanh((x - x_step) / width))


def test_a_bore_over_a_raised_bed_keeps_the_rankine_hugoniot_state():
    """Random dam breaks (depths, bed height z0, dam position) on the raised part of a tanh
    step, walls, n = 400, t = 0.5 (neither wave reaches the step or a wall): the discharge of
    the middle plateau within 3e-4 of Stoker's (measured at most 2.2e-4; before the fix
    -3.3e-4 ... -1.6e-3, and the flat bed's run at most 1.2e-4)."""
    rng = np.random.default_rng(22)
    t_end = 0.5
    for _ in range(5):
        hl = rng.uniform(0.5, 2.0)
        hr = hl * rng.uniform(0.15, 0.5)
        z0, x0 = rng.uniform(0.1, 2.0), rng.uniform(4.5, 5.5)
        bed = tanh_step(z0, 1.0, 0.2)
        sim = sphsw_ti.Simulation((0.0, 10.0), 400, topography=bed, bc="wall",
                                  h0=lambda x: np.where(x < x0, hl, hr) + z0 - bed(x))
        sim.run(t_end)
        st = sim.state()
        ex = exact.step_dam_break_states(hl, hr, 0.0, G)          # no step: Stoker's
        # the middle plateau: from the rarefaction's tail to the bore, its inner half
        tail = x0 + (ex["u2"] - np.sqrt(G * ex["h2"])) * t_end
        front = x0 + ex["s"] * t_end
        width = front - tail
        inner = (st["x"] > tail + 0.25 * width) & (st["x"] < front - 0.25 * width)
        err = st["hu"][inner].mean() / (ex["h2"] * ex["u2"]) - 1.0
        print(f"hl {hl:.3f} hr/hl {hr / hl:.3f} z0 {z0:.3f}: middle q {err:+.2e}")
        assert abs(err) <= 3e-4, (hl, hr, z0, x0, err)


@pytest.mark.parametrize("balance", ["rest", "moving"])
def test_smooth_flows_over_smooth_steps_never_take_the_bore_limiter(balance):
    """Random smooth waves (amplitude up to 10% of the depth, 1-2 long) in a through-flow
    over a random tanh step or slope (up to 40% of the depth, up- or down-): the default's
    bits are those of ``bore_limiter="none"`` at n = 200 (the test never fired)."""
    rng = np.random.default_rng(7)
    for _ in range(2):
        depth, dz = rng.uniform(0.5, 1.5), rng.uniform(-0.4, 0.4)
        bed = tanh_step(dz * depth, rng.uniform(4.0, 6.0), rng.uniform(0.1, 1.5))
        amp, length, xc = rng.uniform(0.02, 0.1) * depth, rng.uniform(1.0, 2.0), rng.uniform(2, 3)
        q = rng.uniform(0.0, 0.3) * depth * np.sqrt(G * depth)      # subcritical through-flow
        surface = lambda x: depth + max(dz, 0.0) * depth + amp * np.exp(-((x - xc) / length) ** 2)
        runs = []
        for limiter in ("minmod", "none"):
            sim = sphsw_ti.Simulation((0.0, 10.0), 200, topography=bed, balance=balance,
                                      h0=lambda x: surface(x) - bed(x), hu0=q,
                                      bc="transmissive", bore_limiter=limiter)
            sim.run(0.6)
            runs.append(sim.state())
        assert np.array_equal(runs[0]["h"], runs[1]["h"]), (depth, dz, amp, length, q)
        assert np.array_equal(runs[0]["hu"], runs[1]["hu"])


def test_a_planar_surface_in_a_bowl_never_takes_the_bore_limiter():
    """Random frictionless bowls ``Z = h0 (x - L/2)^2 / a^2`` with Thacker's planar surface
    (``exact.sampson``, tau = 0; random a, h0, velocity amplitude B), walls, n = 200, one
    period: the default's bits are those of ``bore_limiter="none"`` (before the surface test
    the receding shorelines took the bore limiter)."""
    rng = np.random.default_rng(12)
    for _ in range(2):
        a, h0, amp = rng.uniform(2000.0, 4000.0), rng.uniform(5.0, 15.0), rng.uniform(3.0, 6.0)
        bed = lambda x: exact.sampson_topography(x, a, h0, 10000.0)
        start = lambda x: exact.sampson(x, 0.0, a, h0, 0.0, amp, 10000.0, G)
        runs = []
        for limiter in ("minmod", "none"):
            sim = sphsw_ti.Simulation((0.0, 10000.0), 200, topography=bed, bc="wall",
                                      h0=lambda x: start(x)[0], hu0=lambda x: start(x)[1],
                                      bore_limiter=limiter)
            sim.run(exact.sampson_period(a, h0, 0.0, G))
            runs.append(sim.state())
        assert np.array_equal(runs[0]["h"], runs[1]["h"]), (a, h0, amp)
        assert np.array_equal(runs[0]["hu"], runs[1]["hu"]), (a, h0, amp)
