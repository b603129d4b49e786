"""Seeded properties of the open ends (issue 25): random beds, states, boundary kinds and options.

1. The lake at rest stays at rest (1e-12) at every end kind, order, balance and specialization,
   with ``{"height": H0 - Z_end}`` over the bed the scheme continues to the end.
2. ``specialize=True`` gives the general path's bits, also where a continued ghost dries.
3. A fast thin film leaving under quadratic friction stays finite and ``h >= 0``.
5. A discharge onto a thin film in outflow keeps the step bounded by the inflow's wave speed.

(Item 4, the mass booked through a Rusanov / SSP-RK3 supercritical inflow, is not here: 46
random and targeted inflows onto dry, film and lake beds closed the balance to 1.6e-14 before
these changes.)

The boundary values go through two-row tables (a series read in the kernels), so scenes that
differ only in them share compiled kernels; their ghosts are the same ``open_ghost`` code.
"""
import warnings

import numpy as np
import pytest

import sphsw_ti
from sphsw_ti.boundaries.ghosts import bed_slopes
from sphsw_ti.boundaries.specs import parse_bc
from sphsw_ti.run.solver import continues_ghosts

G_ = 9.81
N, L = 48, 4.8
X = (np.arange(N) + 0.5) * L / N


def _table(value):
    return [[0.0, float(value)], [1e9, float(value)]]


def _bed(rng):
    """A slope and one or two bumps, the lowest bed 0."""
    Z = rng.uniform(-0.08, 0.08) * X
    for _ in range(rng.integers(1, 3)):
        Z += rng.uniform(-0.3, 0.3) * np.exp(-((X - rng.uniform(0, L)) / rng.uniform(0.2, 0.8)) ** 2)
    return Z - Z.min()


def _end_bed(Z, kinds, order, balance):
    """The bed at each end that ``{"height": h_b}`` is measured over: the edge particle's, plus
    half the continued slope where order 2's ghosts continue the bed."""
    s_l, s_r = bed_slopes(Z, *parse_bc(kinds), continues_ghosts(order, balance))
    return Z[0] + 0.5 * s_l, Z[-1] + 0.5 * s_r


END_KINDS = ("wall", "transmissive", "height", "discharge0", "discharge0+height")


def _spec(kind, depth):
    return {"wall": "wall", "transmissive": "transmissive", "height": {"height": _table(depth)},
            "discharge0": {"discharge": _table(0.0)},
            "discharge0+height": {"discharge": _table(0.0), "height": _table(depth)}}[kind]


@pytest.mark.heavy
def test_the_lake_at_rest_stays_at_rest_at_every_end():
    rng = np.random.default_rng(25)
    kinds = list(rng.permutation(END_KINDS))
    # three compiled configurations between them: every end kind, both orders and balances;
    # order 2 with the rest balance (continued ghosts) gets an end that imposes a height
    configs = [((str(rng.choice(["height", "discharge0+height"])), kinds[0]), 2, "rest"),
               ((kinds[1], kinds[2]), 1, str(rng.choice(["rest", "moving"]))),
               ((kinds[3], kinds[4]), 2, "moving")]
    worst = 0.0
    for ends, order, balance in configs:
        specialize = bool(rng.integers(0, 2))
        for _ in range(2):                       # two beds on the same compiled kernels
            Z = _bed(rng)
            H0 = max(Z[0], Z[-1]) + rng.uniform(0.05, 0.6)      # wet at the ends
            shape = tuple("wall" if k == "wall" else "transmissive" for k in ends)
            bc = tuple(_spec(k, H0 - z) for k, z in zip(ends, _end_bed(Z, shape, order, balance)))
            h0 = np.maximum(H0 - Z, 0.0)
            sim = sphsw_ti.Simulation((0.0, L), N, topography=Z, h0=h0, bc=bc, order=order,
                                      balance=balance, specialize=specialize)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)   # q = 0 of q + h not imposed
                sim.run(1e3, max_steps=150)
            st = sim.state()
            wet = h0 > 0
            dev = max(np.max(np.abs(st["h"] + st["Z"] - H0)[wet]), np.max(np.abs(st["hu"])))
            assert st["steps"] == 150 and dev <= 1e-12, (ends, order, balance, specialize, dev)
            worst = max(worst, dev)
    print(f"lake at rest: worst max(|H - H0|, |hu|) {worst:.2e}")


def _same_bits(a, b):
    sa, sb = a.state(), b.state()
    return sa["steps"] == sb["steps"] and np.array_equal(sa["h"], sb["h"]) \
        and np.array_equal(sa["hu"], sb["hu"])


@pytest.mark.heavy
def test_specialized_and_general_paths_give_the_same_bits_at_steep_open_ends():
    """A bed rising steeply into a height end below the lake (order 2 continues the bed: the
    ghosts dry) and a random end on the other side; ``wet`` is compiled (the scene starts wet)."""
    rng = np.random.default_rng(2025)
    other = str(rng.choice(["wall", "transmissive", "discharge0"]))
    for _ in range(3):
        rise = rng.uniform(0.2, 0.4)             # bed rise per spacing over the last particles
        m = int(rng.integers(4, 10))
        Z = np.zeros(N)
        Z[-m:] = rise * np.arange(1, m + 1)
        h_e = rng.uniform(0.3, 0.7)
        H0 = Z[-1] + h_e
        h_b = (h_e - 0.5 * rise) * rng.uniform(0.2, 0.8)       # an outflow: the ghosts dry
        bc = (_spec(other, 0.0), {"height": _table(h_b)})
        sims = [sphsw_ti.Simulation((0.0, L), N, topography=Z, h0=H0 - Z, bc=bc,
                                    specialize=sp) for sp in (True, False)]
        assert "wet" in sims[0].specialized and "wet" not in sims[1].specialized
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            for sim in sims:
                sim.run(0.4)
        diff = np.max(np.abs(sims[0].state()["h"] - sims[1].state()["h"]))
        assert _same_bits(*sims), (other, rise, m, H0, h_b, diff)


@pytest.mark.heavy
def test_a_fast_thin_film_leaves_under_friction_finite_and_nonnegative():
    """Depth 1e-8 .. 1e-3, Froude up to 20 towards a random open end, a random quadratic law
    and coefficient, order 1 and 2; the default specializations (a uniform film compiles
    ``wet``)."""
    rng = np.random.default_rng(7)
    coefficient = {"manning": (0.01, 0.08), "chezy": (10.0, 80.0), "darcy": (0.01, 0.2)}
    for i, end in enumerate(rng.permutation(["transmissive", "height", "discharge",
                                             "discharge+height"])):
        law, order = str(rng.choice(sorted(coefficient))), 1 + i % 2
        for h in 10 ** rng.uniform([-8, -6, -4], [-6, -4, -3]):     # one film a band
            u = rng.uniform(2.0, 20.0) * np.sqrt(G_ * h)
            spec = {"transmissive": "transmissive", "height": {"height": _table(h)},
                    "discharge": {"discharge": _table(h * u)},
                    "discharge+height": {"discharge": _table(h * u), "height": _table(h)}}[end]
            k = rng.uniform(*coefficient[law])
            sim = sphsw_ti.Simulation((0.0, L), N, h0=h, hu0=h * u, bc=("wall", spec),
                                      friction={law: k}, order=order)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                sim.run(1.0, max_steps=20)
            st = sim.state()
            assert np.all(np.isfinite(st["h"])) and np.all(np.isfinite(st["hu"])), (law, order, end, h, u, k)
            assert np.all(st["h"] >= 0.0)


@pytest.mark.heavy
def test_a_discharge_onto_a_thin_outflowing_film_keeps_the_inflow_step():
    """The step stays that of the inflow: ``steps <= C t lambda_in / dx`` with ``lambda_in`` the
    critical inflow state's ``|u| + sqrt(g h)`` (``2 (g q)^(1/3)``), whatever the film."""
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(3):
        h = 10 ** rng.uniform(-8, -3)
        u = rng.uniform(0.2, 3.0)
        q = rng.uniform(0.05, 1.0)
        t = 0.1
        sim = sphsw_ti.Simulation((0.0, L), N, h0=h, hu0=h * u,
                                  bc=({"discharge": _table(q)}, "transmissive"))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            sim.run(t, max_steps=5000)
        lam_in = 2.0 * (G_ * q) ** (1.0 / 3.0)
        ratio = sim.steps / (t * lam_in / sim.dx)
        # measured at most 1.44 (before: 5000 steps reached t = 1e-7 of the 0.1, ratio > 1e9)
        assert sim.t == t and ratio <= 2.0, (h, u, q, sim.steps, ratio)
        worst = max(worst, ratio)
    print(f"steps / (t lambda_in / dx): worst {worst:.3f}")
