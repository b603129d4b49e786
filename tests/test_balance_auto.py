"""balance="auto" (scheme/auto.py) keeps both balances' invariants on a seeded random family of
beds -- smooth modes, a bump, one or two sharp steps: the lake at rest with dry areas (to 1e-14
of the depth), the moving steady states of ``equations.steady`` on either branch (to 1e-12),
mass to round-off, h >= 0 through a dam break over the steps.

One solver (order 2, MUSCL-Hancock, transmissive ends: the edge state copied over the edge's
bed lies on a steady state) is compiled once; every scene is loaded with set_topography.
"""
import numpy as np
import pytest

import sphsw_ti
from sphsw_ti.equations import steady

G = 9.81
N, L = 200, 10.0
X = (np.arange(N) + 0.5) * L / N
DRAWS = 3
SIMS = {}


def simulation(Z, h, hu):
    sim = SIMS.get("auto")
    if sim is None:
        sim = SIMS["auto"] = sphsw_ti.Simulation(domain=(0.0, L), n=N, topography=Z, h0=h, hu0=hu,
                                                 bc="transmissive", balance="auto", order=2,
                                                 integrator="hancock")
    else:
        sim.set_topography(Z, h=h, hu=hu)
    return sim


def random_bed(rng, steps=True):
    """Three sine modes, a Gaussian bump and (``steps``) one or two sharp steps up or down."""
    Z = sum(rng.uniform(-0.05, 0.05) * np.sin(2 * np.pi * m * X / L + rng.uniform(0, 6))
            for m in rng.integers(1, 5, 3))
    Z = Z + rng.uniform(0.1, 0.6) * np.exp(-((X - rng.uniform(2, 8)) / rng.uniform(0.2, 1.5)) ** 2)
    if steps:
        for _ in range(rng.integers(1, 3)):
            Z = Z + rng.uniform(-0.3, 0.3) * (X > rng.uniform(1, 9))
    return Z - Z.min()


def test_options_balance_auto():
    from sphsw_ti.run.options import BALANCES
    from sphsw_ti.scheme import BALANCES as SCHEMES
    assert "auto" in BALANCES and set(BALANCES) == set(SCHEMES)


@pytest.mark.heavy
@pytest.mark.parametrize("seed", [22])
def test_auto_keeps_the_lake_at_rest_steady_states_and_mass(seed):
    rng = np.random.default_rng(seed)
    for d in range(DRAWS):
        # the lake at rest with dry areas (banks above the level, dry steps)
        Z = random_bed(rng)
        H0 = rng.uniform(np.quantile(Z, 0.3), np.quantile(Z, 0.8))
        h = np.maximum(H0 - Z, 0.0)
        assert (h == 0).any() and (h > 0).any()
        sim = simulation(Z, h, np.zeros_like(h))
        mass0 = sim.mass()
        sim.run(1e9, max_steps=400)
        st = sim.state()
        wet = st["h"] > 0
        lake = float(np.max(np.abs(st["h"][wet] + st["Z"][wet] - H0))) / h.max()
        print(f"\ndraw {d}: lake at rest, dry {1 - wet.mean():.2f}: max|H - H0| / h_max {lake:.1e}")
        assert lake <= 1e-14, (d, lake)
        assert np.max(np.abs(st["hu"])) <= 1e-14 * h.max()
        assert np.array_equal(st["h"] == 0, h == 0)
        assert abs(sim.mass() - mass0) <= 1e-14 * mass0

        # a dam break over the same bed (its far field the new edge states): the mass balance
        # (the water through the open ends booked) to round-off, h >= 0, nothing clipped
        dam = np.where(X < 5.0, np.maximum(H0 + 0.3 - Z, 0.0), h)
        sim.set_state(dam, np.zeros_like(dam), far_field=True)
        sim.run(sim.t + 1.0)
        st = sim.state()
        residual = sim.mass_balance()["relative"]
        print(f"draw {d}: dam break: mass balance residual {residual:.1e}")
        assert np.all(np.isfinite(st["h"])) and st["h"].min() >= 0.0 and sim.clipped_mass == 0.0
        assert residual <= 1e-14, (d, residual)

        # a moving steady state of equations.steady over a random bed (steps in every other)
        Z = 0.5 * random_bed(rng, steps=d % 2 == 0)
        q = rng.uniform(0.5, 2.0)
        branch = "super" if d == 1 else "sub"
        h_at = (0, 0.3 * steady.critical_depth(q)) if branch == "super" else (-1, rng.uniform(1.5, 2.5))
        h, hu = steady.state(Z, q, h_at=h_at, branch=branch, g=G)
        sim = simulation(Z, h, hu)
        sim.run(1e9, max_steps=400)
        st = sim.state()
        dev = max(np.max(np.abs(st["h"] - h)) / h.max(), np.max(np.abs(st["hu"] - q)) / q)
        print(f"draw {d}: steady {branch} q {q:.2f}: max relative deviation {dev:.1e}")
        assert dev <= 1e-12, (d, branch, dev)
        assert sim.mass_balance()["relative"] <= 1e-14


@pytest.mark.parametrize("branch", [pytest.param("sub", marks=pytest.mark.heavy), "super"])
def test_the_default_keeps_a_moving_steady_state_through_open_ends(branch):
    """The default (``balance="auto"``) over a random bed with a step, transmissive ends, 3000
    steps: its continued ghosts lie on the end's steady state (``AutoBalance.steady_ghost``),
    carried from the boundary's characteristic state, so round-off does not walk at the ends
    (carried from the edge particle it reached 5e-7 after 2600 steps)."""
    rng = np.random.default_rng(31 if branch == "sub" else 32)
    Z = 0.5 * random_bed(rng)
    q = rng.uniform(0.5, 2.0)
    h_at = (0, 0.3 * steady.critical_depth(q)) if branch == "super" else (-1, rng.uniform(1.5, 2.5))
    h, hu = steady.state(Z, q, h_at=h_at, branch=branch, g=G)
    sim = sphsw_ti.Simulation(domain=(0.0, L), n=N, topography=Z, h0=h, hu0=hu, bc="transmissive")
    assert sim.choices.balance == "auto"
    sim.run(1e9, max_steps=3000)
    st = sim.state()
    dev = max(np.max(np.abs(st["h"] - h)) / h.max(), np.max(np.abs(st["hu"] - q)) / q)
    assert dev <= 1e-12, dev
