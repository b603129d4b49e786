"""``integrator="auto"`` (issue 22 item 3, docs/scheme_notes.md §2d): what it runs and that a
run does not depend on how ``run()`` is split into calls.

A per-step choice from the flow (SSP-RK2 on steps with a dry particle, or with a front whose
dry-bed Riemann speed ``u + 2 sqrt(g h)`` exceeds ``alpha sqrt(g h_scale)``; Hancock on the
others) was measured on Thacker, Ritter, dam breaks onto dry slopes, random bowls, run-up on
slopes and sloshing bowls that start wet (``experiments/integrator_choice.py``): it does not
pay (Hancock's shorelines lose 1.2-1.6x SSP-RK2's L1 on bowls at n = 1600 and 3200, and mixes
lose as much), so ``"auto"`` keeps deciding from the initial state. These tests pin that rule
and the split independence over seeded random families.
"""
import gc

import numpy as np
import pytest

import sphsw_ti
from sphsw_ti.equations import exact

pytestmark = pytest.mark.heavy      # tens of seconds of runs (docs/testing.md)

N = 200


def bowl(rng):
    """Thacker's planar surface in a bowl of random (a, h0, eta/a): moving shorelines, exact."""
    a, h0, eta = rng.uniform(0.5, 1.5), rng.uniform(0.2, 1.0), rng.uniform(0.3, 0.7)
    eta *= a
    L = 2.5 * (a + eta)
    ex = lambda x, t: exact.thacker_planar(x, t, a, h0, eta, L)
    return dict(domain=(0.0, L), topography=lambda x: exact.thacker_topography(x, a, h0, L),
                h0=lambda x: ex(x, 0.0)[0], hu0=lambda x: ex(x, 0.0)[1],
                t=exact.thacker_period(a, h0), exact=ex)


def slope_dam(rng, wet):
    """A dam of random depth on x < 3 onto a random slope, the bed beyond dry or under a film
    of random depth (``wet``: every particle wet at t = 0)."""
    s, d = rng.uniform(-0.2, 0.2), rng.uniform(0.3, 1.0)
    film = rng.uniform(0.02, 0.2) * d if wet else 0.0
    bed = lambda x: s * np.maximum(x - 3.0, 0.0)
    return dict(domain=(0.0, 10.0), topography=bed, t=1.0, exact=None,
                h0=lambda x: np.where(x < 3.0, d, film),
                hu0=lambda x: 0.0 * x)


def simulation(sc, n=N, **options):
    return sphsw_ti.Simulation(sc["domain"], n, topography=sc["topography"], h0=sc["h0"],
                               hu0=sc["hu0"], bc="wall", **options)


def test_auto_runs_the_integrator_its_initial_state_names():
    # order 2: Hancock where every particle starts wet, SSP-RK2 where one starts dry (their
    # bits, the wet path's included); order 1: SSP-RK2
    rng = np.random.default_rng(2201)
    scenes = [(bowl(rng), 2), (slope_dam(rng, wet=False), 2), (slope_dam(rng, wet=True), 2),
              (slope_dam(rng, wet=True), 1), (bowl(rng), 1)]
    for sc, order in scenes:
        auto = simulation(sc, order=order)
        starts_wet = bool((auto.state()["h"] > 0).all())
        named = "hancock" if order == 2 and starts_wet else "ssprk2"
        assert auto.integrator == named
        a = auto.run(0.25 * sc["t"], max_steps=150).state()
        del auto
        gc.collect()        # its fields (and their compiled solvers) back to the pool
        b = simulation(sc, order=order, integrator=named).run(0.25 * sc["t"], max_steps=150).state()
        assert a["steps"] == b["steps"] > 0
        assert np.array_equal(a["h"], b["h"]) and np.array_equal(a["hu"], b["hu"])


def split_run(sc, cuts, **options):
    sim = simulation(sc, **options)
    for t in cuts:
        sim.run(t)
    return sim.run(sc["t"])


def test_bowls_do_not_depend_on_how_run_is_split():
    # measured (n = 200, seed 2202: 8, 11, 12 calls): L1(split - whole) 0.044 .. 0.067 of the
    # L1 error against Thacker's solution, steps -3 .. +6 of ~1375 (a landing shortens one
    # step per call), mass equal to 5e-16
    rng = np.random.default_rng(2202)
    for _ in range(3):
        sc = bowl(rng)
        k = int(rng.integers(5, 41))
        whole = split_run(sc, [])
        split = split_run(sc, np.sort(rng.uniform(0.0, sc["t"], k - 1)))
        a, b = whole.state(), split.state()
        err = np.mean(np.abs(a["h"] - sc["exact"](a["x"], sc["t"])[0]))
        assert np.mean(np.abs(a["h"] - b["h"])) <= 0.15 * err
        assert abs(b["steps"] - a["steps"]) <= k + 0.02 * a["steps"]
        assert abs(split.mass() - whole.mass()) <= 1e-13 * whole.mass()


@pytest.mark.xfail(strict=True, reason="films beyond a dam break onto a dry slope run at up to "
                   "8x the free-fall bound and set the step: a first call run(0.0027) makes the "
                   "run to t = 1 take 1250 steps where one call takes 549 (n = 200, measured), "
                   "an issue of the film velocities, not of the integrator choice "
                   "(docs/scheme_notes.md §2d)")
def test_a_dam_break_onto_a_dry_slope_does_not_depend_on_how_run_is_split():
    sc = dict(domain=(0.0, 10.0), topography=lambda x: -0.168 * np.maximum(x - 3.0, 0.0),
              h0=lambda x: np.where(x < 3.0, 0.41, 0.0), hu0=lambda x: 0.0 * x, t=1.0)
    whole, split = split_run(sc, []), split_run(sc, [0.0027])
    assert abs(split.steps - whole.steps) <= 1 + 0.02 * whole.steps
