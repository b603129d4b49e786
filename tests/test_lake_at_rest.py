"""Well-balancing: the lake at rest is kept to round-off over rough, discontinuous topography."""
import numpy as np
import pytest

import sphsw_ti
from sphsw_ti.scheme.limiters import LIMITERS
from sphsw_ti.discretization.kernels import KERNELS

H0 = 2.0
# Bounds about 10x the largest value measured over each test's runs (f64, CPU, 2026-12-13):
# |H - H0| and |hu| at the end of the rough wet lakes (6 pairwise rows x 2 seeds, and the
# integrators/reach runs): 8.9e-16 and 7.0e-15; with the three limiters: 2.7e-15 and 9.3e-15;
# the emerged bump and bowl (banks): 4.4e-16, 1.1e-15, relative mass change 4.0e-16.
SURFACE, MOMENTUM = 1e-14, 7e-14
LIMITER_SURFACE, LIMITER_MOMENTUM = 3e-14, 1e-13
EMERGED_SURFACE, EMERGED_MOMENTUM, EMERGED_MASS = 5e-15, 1e-14, 4e-15


def rough_topography(seed, n):
    """Piecewise-constant random steps plus white noise: discontinuous everywhere."""
    rng = np.random.default_rng(seed)
    steps = np.repeat(rng.uniform(0.0, 1.2, n // 10 + 1), 10)[:n]
    return steps + rng.uniform(-0.3, 0.3, n) - 0.5   # negative values too: tests the datum shift


# A pairwise covering array of flux x kernel x bc x order: every pair of option values occurs
# in at least one row (6 rows instead of the 24 of the full product; each row compiles once).
PAIRWISE = [
    ("hll", "bell", "wall", 1),
    ("hll", "cubic_spline", "periodic", 2),
    ("hll", "wendland_c2", "wall", 2),
    ("rusanov", "bell", "periodic", 2),
    ("rusanov", "cubic_spline", "wall", 1),
    ("rusanov", "wendland_c2", "periodic", 1),
]


def test_the_lake_at_rest_rows_cover_every_pair_of_option_values():
    values = [sorted(set(row[j] for row in PAIRWISE)) for j in range(4)]
    assert [len(v) for v in values] == [2, len(KERNELS), 2, 2]
    for a in range(4):
        for b in range(a + 1, 4):
            seen = {(row[a], row[b]) for row in PAIRWISE}
            assert len(seen) == len(values[a]) * len(values[b]), (a, b)


def level_topography(seed, n):
    """``rough_topography`` shifted to the minimum -0.5, so that every seed has the same
    deepest water (the scene's h_scale) and a second seed reuses the compiled solver."""
    Z = rough_topography(seed, n)
    return Z - Z.min() - 0.5


@pytest.mark.heavy
@pytest.mark.parametrize("flux, kernel, bc, order", PAIRWISE)
def test_lake_at_rest_rough_topography(flux, kernel, bc, order):
    n = 160
    Z = level_topography(1, n)
    sim = sphsw_ti.Simulation((0.0, 8.0), n, topography=Z, h0=H0 - Z, bc=bc, flux=flux,
                              kernel=kernel, kappa=3.0, cfl=0.9, integrator="ssprk2",
                              order=order)
    for seed in (1, 2):
        if seed != 1:
            Z = level_topography(seed, n)
            sim.set_topography(Z, h=H0 - Z, hu=0.0)
        steps, t = sim.steps, sim.t
        sim.run(t + 40.0)
        st = sim.state()
        assert st["steps"] - steps >= 2000
        assert np.max(np.abs(st["h"] + st["Z"] - H0)) <= SURFACE
        assert np.max(np.abs(st["hu"])) <= MOMENTUM


@pytest.mark.heavy
@pytest.mark.parametrize("integrator, order", [("euler", 1), ("ssprk3", 2)])
@pytest.mark.parametrize("kappa", [2.0, 4.5])
def test_lake_at_rest_other_integrators_and_reach(integrator, order, kappa):
    n = 120
    Z = rough_topography(7, n)
    sim = sphsw_ti.Simulation((0.0, 6.0), n, topography=Z, h0=H0 - Z, bc="wall",
                              kappa=kappa, integrator=integrator, order=order)
    sim.run(20.0)
    st = sim.state()
    assert np.max(np.abs(st["h"] + st["Z"] - H0)) <= SURFACE
    assert np.max(np.abs(st["hu"])) <= MOMENTUM


def test_lake_at_rest_f32_is_kept_to_single_precision():
    n = 120
    Z = rough_topography(4, n)
    sim = sphsw_ti.Simulation((0.0, 6.0), n, topography=Z, h0=H0 - Z, dtype="f32")
    sim.run(10.0)
    st = sim.state()
    assert np.max(np.abs(st["h"] + st["Z"] - H0)) <= 4e-6   # measured 4.2e-7
    assert np.max(np.abs(st["hu"])) <= 2e-5       # measured 2.1e-6


def emerged_bump(x):
    return 0.8 * np.exp(-((x - 5.0) / 1.2) ** 2) + 0.3 * (np.abs(x - 2.0) < 0.5)


@pytest.mark.heavy
@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("kappa", [2.0, 3.0])
def test_lake_at_rest_with_emerged_bump_and_bowl(order, kappa):
    """Shorelines: dry particles above the free surface; pairs with them are banks (no mass,
    the wet member's hydrostatic pressure). With mirror walls instead (the reflected state
    (H, -u)) the first-order scheme at kappa = 3 grew round-off at a thin shoreline particle
    (h = 1.3e-3) from 5e-16 at t = 5 to 3e-11 at t = 20 and 6e-4 at t = 40. The bowl is loaded
    into the bump's simulation (set_topography keeps the compiled solver)."""
    x = (np.arange(200) + 0.5) * 0.05
    sim = None
    for Z, H in ((emerged_bump(x), 0.5), (0.4 * (x - 5.0) ** 2 / 6.0 - 0.3, 0.2)):
        h = np.maximum(H - Z, 0.0)
        assert (h == 0).sum() > 10 and (h > 0).sum() > 10
        if sim is None:
            sim = sphsw_ti.Simulation((0.0, 10.0), 200, topography=Z, h0=h, bc="wall",
                                      order=order, kappa=kappa, banks=True)
        else:
            sim.set_topography(Z, h=h, hu=0.0)
        m0 = sim.mass()
        sim.run(sim.t + 20.0)
        st = sim.state()
        wet = st["h"] > 0
        assert np.array_equal(wet, h > 0)
        assert np.max(np.abs(st["h"] + st["Z"] - H)[wet]) <= EMERGED_SURFACE
        assert np.max(np.abs(st["hu"])) <= EMERGED_MOMENTUM
        assert abs(sim.mass() - m0) <= EMERGED_MASS * m0


@pytest.mark.heavy
@pytest.mark.parametrize("limiter", sorted(LIMITERS))
def test_every_limiter_keeps_the_lake_at_rest_and_the_mass(limiter):
    n = 120
    Z = rough_topography(5, n)
    sim = sphsw_ti.Simulation((0.0, 6.0), n, topography=Z, h0=H0 - Z, bc="wall", limiter=limiter)
    sim.run(20.0)
    st = sim.state()
    assert np.max(np.abs(st["h"] + st["Z"] - H0)) <= LIMITER_SURFACE
    assert np.max(np.abs(st["hu"])) <= LIMITER_MOMENTUM
    dam = sphsw_ti.Simulation((0.0, 6.0), n, topography=lambda x: 0.3 * np.sin(2.0 * x) + 0.1 * x,
                              h0=lambda x: np.where(x < 2.0, 1.5, 0.0), bc="wall", limiter=limiter)
    dam.run(3.0)
    assert dam.mass_drift() <= 6e-15 and dam.state()["h"].min() >= 0.0    # measured 5.9e-16


def test_order_2_with_forward_euler_warns_that_it_is_unstable():
    """MUSCL with forward Euler amplifies noise at rest even on a flat bottom (measured: 1e-10
    noise to |hu| 1.1 in 3000 steps at cfl 0.9, 5e-2 at cfl 0.5; SSP-RK2 keeps 1.3e-10)."""
    rng = np.random.default_rng(0)
    h0 = 1.0 + 1e-10 * rng.standard_normal(200)
    with pytest.warns(RuntimeWarning, match="linearly unstable"):
        sim = sphsw_ti.Simulation((0.0, 10.0), 200, h0=h0, bc="periodic", order=2, integrator="euler")
    sim.run(1e9, max_steps=3000)
    assert np.abs(sim.state()["hu"]).max() > 1e-3
