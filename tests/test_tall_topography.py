"""Lake at rest over tall topography: thin layers over tall particles (issue 15, item 1).

The cause and the fix are in docs/tall_topography.md: the pair fraction ``X_ij`` of a deep
upwind member weighted a thin member's ``H u = hu / X``, a diffusion eigenvalue
``-cfl / X_thin`` per step; the pair fraction is now bounded by ``X_RATIO`` times the upwind
member's fraction above the pair's higher bottom.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

import sphsw_ti
ROOT = Path(__file__).resolve().parent.parent


def _tool():
    sys.path.insert(0, str(ROOT / "tests"))
    import linearization
    return linearization


def spiky(seed, n=96):
    """A smooth random bottom under H = 1 with isolated spikes of 0.5 to 0.99 of the depth
    and two neighbouring tall particles."""
    rng = np.random.default_rng(seed)
    x = np.arange(n) / n
    Z = 0.3 * rng.uniform() * (1.0 + np.sin(2 * np.pi * rng.uniform(1, 3) * x))
    where = rng.choice(np.arange(3, n - 4), 10, replace=False)
    Z[where] = rng.uniform(0.5, 0.99, where.size)
    Z[where[0]] = 0.99
    Z[where[1]] = Z[where[1] + 1] = 0.98
    return Z


@pytest.mark.heavy
@pytest.mark.parametrize("options", [{}, dict(order=1, kappa=3.0, integrator="euler")],
                         ids=["default", "poster"])
def test_issue_spike_49_under_50(options):
    n = 40
    Z = np.full(n, 10.0)
    Z[20] = 49.0
    sim = sphsw_ti.Simulation((0, 5), n, topography=Z, h0=50.0 - Z, **options)
    sim.run(10.0)
    st = sim.state()
    assert st["steps"] >= 1000
    assert np.max(np.abs(st["h"] + st["Z"] - 50.0)) <= 1e-12
    assert np.max(np.abs(st["hu"])) <= 1e-12


@pytest.mark.parametrize("integrator", ["ssprk2", "hancock"])
def test_spike_99_under_100_noise_decays(integrator):
    # MUSCL-Hancock's step is twice SSP-RK2's: measured max|H - mean| 1.5e-10, max|hu| 2.3e-9
    # at t = 3 (838 steps), against 8.8e-11, 1.1e-9 (1672 steps)
    n = 40
    Z = np.zeros(n)
    Z[20] = 99.0
    rng = np.random.default_rng(0)
    h = 100.0 - Z + 1e-9 * rng.standard_normal(n)
    sim = sphsw_ti.Simulation((0, 5), n, topography=Z, h0=h, integrator=integrator)
    sim.run(3.0)
    st = sim.state()
    H = st["h"] + st["Z"]
    assert st["steps"] >= (1500 if integrator == "ssprk2" else 750)
    assert np.max(np.abs(H - H.mean())) <= 1e-9
    assert np.max(np.abs(st["hu"])) <= 1e-8
    assert sim.mass_drift() <= 1e-13


@pytest.mark.parametrize("kernel, kappa, order, flux, integrator", [
    ("bell", 2.0, 2, "hll", "ssprk2"),
    ("wendland_c2", 3.0, 1, "rusanov", "euler"),
    ("cubic_spline", 3.0, 2, "rusanov", "ssprk3"),
    ("bell", 3.0, 1, "hll", "ssprk2"),
])
@pytest.mark.heavy
def test_random_spikes_rest_and_noise(kernel, kappa, order, flux, integrator):
    Z = spiky(7 + order)
    h0 = 1.0 - Z
    sim = sphsw_ti.Simulation((0, 1), Z.size, topography=Z, h0=h0, kernel=kernel, kappa=kappa,
                              order=order, flux=flux, integrator=integrator)
    sim.run(1e9, max_steps=2000)
    st = sim.state()
    assert np.max(np.abs(st["h"] + st["Z"] - 1.0)) <= 1e-12
    assert np.max(np.abs(st["hu"])) <= 1e-12
    rng = np.random.default_rng(1)
    sim.set_state(h0 + 1e-9 * rng.standard_normal(Z.size), np.zeros(Z.size))
    mass = sim.mass()
    sim.run(1e9, max_steps=2000)
    st = sim.state()
    H = st["h"] + st["Z"]
    assert np.max(np.abs(H - H.mean())) <= 1e-9          # the noise does not grow
    assert np.max(np.abs(st["hu"])) <= 1e-8
    assert abs(sim.mass() - mass) <= 1e-13 * mass
    assert st["h"].min() > 0.0


@pytest.mark.parametrize("options", [{}, dict(order=1, kappa=3.0, integrator="euler")],
                         ids=["default", "poster"])
def test_emerged_random_topography_stays_at_rest(options):
    """H = 50 over random 0..100 m topography: puddles, banks and thin shore particles."""
    rng = np.random.default_rng(1)
    Z = rng.uniform(0.0, 100.0, 200)
    h = np.maximum(50.0 - Z, 0.0)
    sim = sphsw_ti.Simulation((0, 100), Z.size, topography=Z, h0=h, **options)
    sim.run(20.0)
    st = sim.state()
    wet = st["h"] > 0
    assert np.max(np.abs(st["h"] + st["Z"] - 50.0)[wet]) <= 1e-11
    assert np.max(np.abs(st["hu"][wet] / st["h"][wet])) <= 1e-10
    assert sim.mass_drift() <= 1e-13


def test_linearization_before_and_after():
    """The step's amplification at rest over a spike (numpy copy of the solver, order 1)."""
    tool = _tool()
    Z = np.zeros(32)
    Z[16] = 0.99
    h, hu = 1.0 - Z, np.zeros(32)
    for kernel, kappa in (("bell", 2.0), ("cubic_spline", 3.0)):
        before = tool.Scheme(Z, 1.0, kernel=kernel, kappa=kappa, xpair="upwind")
        after = tool.Scheme(Z, 1.0, kernel=kernel, kappa=kappa, xpair="hr",
                            ratio=sphsw_ti.Options().fraction_cap)
        # before: the diffusion eigenvalue -cfl / X_spike, |1 - 0.9 / 0.01| = 89
        assert tool.worst_pattern(before, h, hu, [0.9])[0][0] == pytest.approx(89.0, rel=1e-4)
        assert tool.worst_pattern(after, h, hu, [0.9])[0][0] <= 1.0 + 1e-9


@pytest.mark.heavy
def test_same_bits_where_the_bound_is_inactive():
    """On a smooth bump (the bottom rises less than a third of the depth per pair) the bound
    never acts: the same bits as the scheme without it."""
    def run(**options):
        sim = sphsw_ti.Simulation((0, 25), 200, topography=lambda x: np.maximum(0, 0.2 - 0.05 * (x - 10) ** 2),
                                  h0=lambda x: np.where(x < 5, 2.0, 1.5) - np.maximum(0, 0.2 - 0.05 * (x - 10) ** 2),
                                  order=1, kappa=3.0, **options)
        sim.run(2.0)
        return sim.state()
    fixed = run()
    old = run(fraction_cap=None)
    assert np.array_equal(fixed["h"], old["h"]) and np.array_equal(fixed["hu"], old["hu"])
