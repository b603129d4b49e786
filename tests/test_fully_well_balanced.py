"""balance="moving" (docs/fully_well_balanced.md): moving steady states kept to round-off, the
lake at rest with wet and dry areas, mass, h >= 0, the numpy oracle; and the generator
sphsw_ti/steady.py. Few configurations (each compiles once): the scenes of one configuration
are loaded with set_topography, which keeps the compiled solver.

Boundaries: "transmissive" ghosts copy the edge particle's (h, hu) and Z, so every ghost is a
point of the steady state itself (nothing in boundary.py changed).
"""
import sys
from pathlib import Path

import numpy as np
import pytest

import sphsw_ti
from sphsw_ti import exact
from sphsw_ti.equations import steady
from sphsw_ti.run.options import Options

sys.path.insert(0, str(Path(__file__).resolve().parent))
import oracle  # noqa: E402

G = 9.81
N, L = 400, 25.0
X = (np.arange(N) + 0.5) * L / N
BUMP = exact.bump_topography(X)
SUB = dict(q=4.42, h_at=(-1, 2.0), branch="sub")          # h = 2 downstream
SUPER = dict(q=25.0567, h_at=(0, 2.0), branch="super")    # h = 2 upstream

# kernel x flux x integrator x order: each kernel and each flux appears at each order
CONFIGS = {
    "hll-bell2-ssprk2": dict(flux="hll", kernel="bell", kappa=2.0, integrator="ssprk2", order=1),
    "rusanov-wendland3-ssprk2": dict(flux="rusanov", kernel="wendland_c2", kappa=3.0,
                                     integrator="ssprk2", order=1),
    "hll-cubic3-euler": dict(flux="hll", kernel="cubic_spline", kappa=3.0, integrator="euler",
                             order=1),
    "o2-hll-bell2-ssprk2": dict(flux="hll", kernel="bell", kappa=2.0, integrator="ssprk2",
                                order=2),
    "o2-rusanov-cubic3-ssprk3": dict(flux="rusanov", kernel="cubic_spline", kappa=3.0,
                                     integrator="ssprk3", order=2, limiter="minmod"),
    "o2-hll-wendland3-ssprk2": dict(flux="hll", kernel="wendland_c2", kappa=3.0,
                                    integrator="ssprk2", order=2, limiter="van_albada"),
    "o2-rusanov-bell2-hancock": dict(flux="rusanov", kernel="bell", kappa=2.0,
                                     integrator="hancock", order=2, limiter="van_albada"),
}
# order 2 costs 3 Newton solves per wet member and pair: three of its configurations run with
# -m slow (SSP-RK2 at order 2 is the integrator of scenes that start with dry areas)
SLOW = {"o2-rusanov-cubic3-ssprk3", "o2-hll-wendland3-ssprk2", "o2-hll-bell2-ssprk2"}
STEPS = 3000
TOL = 1e-12


# compiled solvers shared by tests of one configuration (set_topography keeps the kernels)
SIMS = {}


def shared_simulation(key, Z, h, hu, **kw):
    """The Simulation ``key`` loaded with ``(Z, h, hu)``: built once, then reloaded."""
    sim = SIMS.get(key)
    if sim is None:
        sim = SIMS[key] = sphsw_ti.Simulation(topography=Z, h0=h, hu0=hu, **kw)
    else:
        sim.set_topography(Z, h=h, hu=hu)
    return sim


def smooth_topography(rng):
    """A random smooth bottom: three sine modes and a Gaussian, relief up to about 0.5."""
    Z = sum(rng.uniform(-0.06, 0.06) * np.sin(2 * np.pi * m * X / L + rng.uniform(0, 6))
            for m in rng.integers(1, 6, size=3))
    return Z + rng.uniform(0.05, 0.25) * np.exp(-((X - rng.uniform(5, 20)) / rng.uniform(1, 3)) ** 2)


def scenes():
    rng = np.random.default_rng(7)
    out = [("sub bump", BUMP, SUB), ("super bump", BUMP, SUPER)]
    for j in range(2):
        out.append((f"sub random {j}", smooth_topography(rng), SUB))
        out.append((f"super random {j}", smooth_topography(rng), SUPER))
    return out


def residuals(st, q, B0):
    B = steady.bernoulli(st["h"], st["hu"], st["Z"], G)
    return (float(np.max(np.abs(st["hu"] - q))), float(np.ptp(B)), float(np.max(np.abs(B - B0))))


@pytest.mark.heavy
@pytest.mark.parametrize("name", [pytest.param(c, marks=pytest.mark.slow) if c in SLOW else c
                                  for c in sorted(CONFIGS)])
def test_moving_steady_states_stay(name):
    for label, Z, spec in scenes():
        h, hu = steady.state(Z, spec["q"], h_at=spec["h_at"], branch=spec["branch"], g=G)
        B0 = steady.bernoulli(h, hu, Z, G)
        assert np.ptp(B0) <= 1e-13 * B0.max(), label          # the generator's own spread
        sim = shared_simulation(name, Z, h, hu, domain=(0.0, L), n=N, bc="transmissive",
                                balance="moving", **CONFIGS[name])
        mass0 = sim.mass()
        steps0 = sim.steps
        sim.run(1e9, max_steps=STEPS)
        st = sim.state()
        dq, spread, drift = residuals(st, spec["q"], B0.mean())
        print(f"\n{name} {label}: t {sim.t:.1f} max|hu-q| {dq:.1e} spread(B) {spread:.1e} "
              f"max|B-B0| {drift:.1e} max|h-h0| {np.max(np.abs(st['h'] - h)):.1e}")
        assert sim.steps - steps0 >= STEPS
        assert dq <= TOL and spread <= TOL, (label, dq, spread)
        # the mass changes only by what the (steady) boundary fluxes carry: q in, q out
        assert abs(sim.mass() - mass0) <= 1e-12 * mass0, label


@pytest.mark.heavy
def test_rest_balance_does_not_hold_a_moving_steady_state():
    """The contrast: balance="rest" starts from the same state and moves away from it."""
    h, hu = steady.state(BUMP, SUB["q"], h_at=SUB["h_at"], branch="sub", g=G)
    sim = sphsw_ti.Simulation((0.0, L), N, topography=BUMP, h0=h, hu0=hu, bc="transmissive",
                              balance="rest", **CONFIGS["hll-bell2-ssprk2"])
    sim.run(1e9, max_steps=200)
    assert np.max(np.abs(sim.state()["hu"] - SUB["q"])) > 1e-4


@pytest.mark.heavy
@pytest.mark.parametrize("order", [1, 2])
def test_lake_at_rest_wet_and_dry_mass_and_positivity(order):
    """An emerged bump (shorelines), then a dam break onto a dry bed over it: the lake at rest to
    round-off, mass to round-off, h >= 0 with nothing clipped."""
    x = (np.arange(200) + 0.5) * 10.0 / 200
    Z = 0.8 * np.exp(-((x - 5.0) / 1.0) ** 2) - 0.3
    h = np.maximum(0.2 - Z, 0.0)
    sim = shared_simulation(f"lake-o{order}", Z, h, np.zeros_like(h), domain=(0.0, 10.0), n=200,
                            bc="wall", order=order, balance="moving", kernel="bell", kappa=3.0)
    assert (h == 0).any() and "wet" not in sim.specialized
    sim.run(1e9, max_steps=2000)
    st = sim.state()
    wet = st["h"] > 0
    assert np.max(np.abs(st["h"][wet] + Z[wet] - 0.2)) <= 1e-14
    assert np.max(np.abs(st["hu"])) <= 1e-14
    assert np.array_equal(st["h"] == 0, h == 0)
    h = np.where(x < 3.0, np.maximum(1.0 - Z, 0.0), 0.0)
    sim.set_state(h, np.zeros_like(h))
    mass0 = sim.mass()
    sim.run(sim.t + 4.0)
    st = sim.state()
    assert np.all(np.isfinite(st["h"])) and np.all(np.isfinite(st["hu"]))
    assert st["h"].min() >= 0.0 and sim.clipped_mass == 0.0
    assert st["h"][x > 7.0].max() > 1e-3                  # the water crossed the bump
    assert abs(sim.mass() - mass0) <= 1e-14 * mass0


@pytest.mark.heavy
def test_moving_matches_the_numpy_oracle():
    """A few steps of the Taichi solver against tests/oracle.py's moving_rates over random
    scenes with dry parts, thin films and sub- and supercritical parts."""
    rng = np.random.default_rng(3)
    n, dom = 96, (0.0, 10.0)
    x = (np.arange(n) + 0.5) * 10.0 / n
    worst = 0.0
    for name, opts, bc in (("hll-bell3-euler-wall",
                            dict(flux="hll", kernel="bell", kappa=3.0, integrator="euler"), "wall"),
                           ("rusanov-wendland4.5-ssprk2-periodic",
                            dict(flux="rusanov", kernel="wendland_c2", kappa=4.5,
                                 integrator="ssprk2"), "periodic")):
        sim = None
        for j in range(4):
            Z = 0.3 * np.sin(2 * np.pi * x / 10.0 * rng.integers(1, 4)) + rng.uniform(0, 0.05, n)
            h = np.maximum(0.25 + 0.1 * np.sin(x + rng.uniform(0, 6)) - Z, 0.0)
            if j % 2 == 0:
                h[rng.integers(0, n - 6):][:4] = 0.0
                h[rng.integers(0, n)] = 1e-7 * rng.uniform(1, 5)
            # a fast jet: part of the scene is supercritical
            hu = h * (rng.uniform(-0.5, 0.5) + 3.0 * np.exp(-((x - rng.uniform(2, 8)) / 1.0) ** 2))
            if sim is None:
                sim = sphsw_ti.Simulation(dom, n, topography=Z, h0=h, hu0=hu, bc=bc, order=1,
                                          balance="moving", cfl=0.9, **opts)
                scheme = oracle.Scheme(
                    coefficients=oracle.pair_coefficients(opts["kernel"], opts["kappa"], sim.dx),
                    order=1, flux=opts["flux"], bc=bc, integrator=opts["integrator"], cfl=0.9,
                    h_scale=float(h.max()), balance="moving")
            else:
                sim.set_topography(Z, h=h, hu=hu)
            st = sim.state()
            ref = oracle.Stepper(scheme, st["h"], st["hu"], Z, sim.dx)
            wet = st["h"] > 1e-3
            fr2 = st["hu"][wet] ** 2 / (G * st["h"][wet] ** 3)
            assert (fr2 > 1).any() and (fr2 < 1).any()
            for _ in range(6):
                sim.run(1e9, max_steps=1)
                ref.step()
                st = sim.state()
                for a, b in ((st["h"], ref.h), (st["hu"], ref.hu)):
                    worst = max(worst, float(np.max(np.abs(a - b)) / np.max(np.abs(b))))
        print(f"\n{name}: max rel diff {worst:.1e}")
    assert worst <= 1e-12, worst


def test_options_balance():
    assert Options().balance == "auto" and Options().to_dict()["balance"] == "auto"
    assert Options(order=1, balance="moving").to_dict()["balance"] == "moving"
    assert Options(balance="moving").order == 2
    with pytest.raises(ValueError, match="balance"):
        Options(balance="still")


def test_generator():
    h, hu = steady.state(BUMP, 4.42, h_at=(-1, 2.0), branch="sub")
    assert h[-1] == pytest.approx(2.0, rel=1e-15) and np.all(hu == 4.42)
    ref = exact.bump_steady(X, 4.42, 2.0)[0]            # the exact (pointwise) solution
    assert np.max(np.abs(h - ref)) <= 1e-13
    hs, _ = steady.state(BUMP, 25.0567, h_at=(0, 2.0), branch="super")
    assert np.all(hs < steady.critical_depth(25.0567)) and hs[0] == pytest.approx(2.0, rel=1e-15)
    B = steady.bernoulli(hs, 25.0567, BUMP)
    assert np.ptp(B) <= 1e-14 * B.max()
    assert hs[np.argmax(BUMP)] > 2.0                     # supercritical: deeper over the crest
    with pytest.raises(ValueError, match="critical"):
        steady.state(3.0 * BUMP, 4.42, h_at=(-1, 2.0), branch="sub")   # the flow chokes
    with pytest.raises(ValueError, match="branch"):
        steady.state(BUMP, 4.42, h_at=(-1, 2.0), branch="super")
    lake, _ = steady.state(BUMP, 0.0, B=G * 1.0)
    assert np.allclose(lake + BUMP, 1.0, rtol=0, atol=1e-15)


@pytest.mark.heavy
def test_transcritical_and_sonic_point_stay_finite():
    """Near-critical flow: the exact transcritical bump state (q = 1.53, sonic point at the
    crest, Fr = 1 there) run with balance="moving": no NaN, h > 0, the discharge stays near q.
    Pairs with a member at Fr >= 1 next to one at Fr <= 1 use the hydrostatic reconstruction,
    so the state moves near the crest (docs/fully_well_balanced.md §5). Then a flow at the
    critical depth everywhere (Fr = 1; on a flat bed, so the compiled flat path) stays."""
    q = 1.53
    h_ex = exact.bump_steady(X, q, 0.66)[0]
    supercritical = X > 10.0
    sim = sphsw_ti.Simulation((0.0, L), N, topography=BUMP, h0=h_ex, hu0=q, bc="transmissive",
                              balance="moving", **CONFIGS["hll-bell2-ssprk2"])
    sim.run(1e9, max_steps=2000)
    st = sim.state()
    assert np.all(np.isfinite(st["h"])) and np.all(np.isfinite(st["hu"])) and st["h"].min() > 0
    assert np.max(np.abs(st["hu"] - q)) < 0.05 and np.mean(np.abs(st["h"] - h_ex)) < 1e-3
    fr = st["hu"] / (st["h"] * np.sqrt(G * st["h"]))
    assert fr[supercritical & (X < 11.5)].min() > 1.0 and fr[X < 9.5].max() < 1.0
    hc = steady.critical_depth(q)
    sim.set_topography(np.zeros_like(X), h=np.full_like(X, hc), hu=np.full_like(X, q))
    sim.run(1e9, max_steps=200)
    st = sim.state()
    assert np.all(np.isfinite(st["h"])) and np.max(np.abs(st["h"] - hc)) <= 1e-12


def _perturbed_bump(n, kind):
    """The bump flow ``kind`` ('sub': q = 4.42 in, h = 2 out; 'super': q = 25.0567 and h = 2
    in) on n particles, its discrete steady state and that state plus a hump of 0.05."""
    x = (np.arange(n) + 0.5) * L / n
    Z = exact.bump_topography(x)
    if kind == "sub":
        h, hu = steady.state(Z, SUB["q"], h_at=SUB["h_at"], branch="sub")
        bc = [{"discharge": SUB["q"]}, {"height": 2.0}]
    else:
        h, hu = steady.state(Z, SUPER["q"], h_at=SUPER["h_at"], branch="super")
        bc = [{"discharge": SUPER["q"], "height": 2.0}, "transmissive"]
    return x, Z, h, hu, h + 0.05 * np.exp(-((x - 6.0) / 0.8) ** 2), bc


@pytest.mark.heavy
def test_order2_perturbed_supercritical_flow_returns_to_the_exact_steady_state():
    """A hump on the supercritical bump flow (order 2) is swept out: the state left behind is the
    exact continuous steady state at the particles (the discrete one is its pointwise
    sampling, steady.py), to round-off. Transmissive ends (nothing reaches the supercritical
    inflow; the solver of the o2 steady-state test is reused)."""
    x, Z, h, hu, h_pert, _ = _perturbed_bump(N, "super")
    sim = shared_simulation("o2-rusanov-bell2-hancock", Z, h_pert, hu, domain=(0.0, L), n=N,
                            bc="transmissive", balance="moving",
                            **CONFIGS["o2-rusanov-bell2-hancock"])
    sim.run(sim.t + 5.0)
    st = sim.state()
    h_ex = steady.depth(steady.bernoulli(2.0, SUPER["q"], 0.0) / G - Z, SUPER["q"], G, "super")
    dh, dq = np.max(np.abs(st["h"] - h_ex)), np.max(np.abs(st["hu"] - SUPER["q"]))
    print(f"\nperturbed supercritical, order 2, n = {N}, 5 time units: max|h - h_exact| {dh:.1e} "
          f"max|hu - q| {dq:.1e}")
    assert dh <= 1e-12 and dq <= 1e-12


@pytest.mark.slow
def test_order2_perturbed_subcritical_flow_returns_to_the_exact_steady_state():
    """The same on the subcritical flow (q in, h out; the open ends reflect part of the hump,
    so it takes longer): exact at n = 100 and 200 for balance="moving", while balance="rest"
    keeps an O(dx^2) error of its own discrete steady state."""
    for n in (100, 200):
        x, Z, h, hu, h_pert, bc = _perturbed_bump(n, "sub")
        h_ex = exact.bump_steady(x, SUB["q"], 2.0)[0]
        for balance, bound in (("moving", 1e-10), ("rest", None)):
            sim = sphsw_ti.Simulation((0.0, L), n, topography=Z, h0=h_pert, hu0=hu, bc=bc,
                                      balance=balance, order=2)
            sim.run(300.0)
            err = np.max(np.abs(sim.state()["h"] - h_ex))
            print(f"\nsub n={n} balance={balance}: max|h - h_exact| {err:.2e}")
            if bound is None:
                assert err > 1e-4
            else:
                assert err <= bound


STEP = dict(h_left=1.0, h_right=0.3, z_step=0.2)


def _step_run(n, order=2):
    """The dam break over a step (docs/fully_well_balanced.md §6): L1(h) at t = 1 against
    exact.step_dam_break and the mean depths over 0.1 < |x| < 0.5 on both sides of the step."""
    sim = sphsw_ti.Simulation((-5.0, 5.0), n, topography=lambda x: exact.step_topography(x, 0.2),
                              h0=lambda x: np.where(x < 0.0, 1.0, 0.3), bc="wall", order=order,
                              balance="moving")
    sim.run(1.0)
    st = sim.state()
    h_ex = exact.step_dam_break(st["x"], 1.0, **STEP)[0]
    near = [st["h"][(st["x"] > a) & (st["x"] < b)].mean() for a, b in ((-0.5, -0.1), (0.1, 0.5))]
    return float(np.mean(np.abs(st["h"] - h_ex))), near


def test_step_dam_break_takes_the_energy_conserving_states():
    """balance="moving" (order 2, n = 400) puts the states next to the step on the
    energy-conserving standing wave (0.7622 | 0.5270); balance="rest" converges to 0.7669 |
    0.5244 (experiments/fully_well_balanced.py step)."""
    st = exact.step_dam_break_states(**STEP)
    l1, (h1, h2) = _step_run(400)
    print(f"\nstep, moving, order 2, n = 400: L1 {l1:.2e}, h next to the step {h1:.5f} | {h2:.5f}")
    assert abs(h1 - st["h1"]) <= 1e-4 and abs(h2 - st["h2"]) <= 1e-4, (h1, h2)
    assert l1 <= 1e-3


@pytest.mark.slow
def test_step_dam_break_converges_to_the_energy_conserving_solution():
    errs = [_step_run(n)[0] for n in (800, 1600, 3200)]
    order = np.log(errs[0] / errs[-1]) / np.log(4.0)
    print(f"\nstep dam break, moving, order 2: L1 {errs}, observed order {order:.2f}")
    assert order >= 0.8


@pytest.mark.heavy
def test_order2_near_critical_and_thin_films_stay_finite():
    """Order 2 over random bottoms with dry parts, thin films (1e-9 .. 1e-7) and a band where
    the Froude number is 1 to 1e-9: no NaN, h >= 0, nothing clipped, mass to round-off."""
    rng = np.random.default_rng(11)
    n = 200                          # the lattice and scheme of the lake-at-rest test (reused)
    x = (np.arange(n) + 0.5) * 10.0 / n
    Z = 0.3 * np.sin(2 * np.pi * x / 10.0 * 2) + 0.1 * np.exp(-((x - 6.0) / 0.7) ** 2)
    h = np.maximum(0.35 - Z, 0.0)
    h[rng.integers(5, n - 5, size=6)] = rng.uniform(1e-9, 1e-7, size=6)
    fr = np.where((x > 1.0) & (x < 4.0), 1.0 + rng.uniform(-1e-9, 1e-9, n), 0.5)
    hu = fr * h * np.sqrt(G * h)
    sim = shared_simulation("lake-o2", Z, h, hu, domain=(0.0, 10.0), n=n, bc="wall", order=2,
                            balance="moving", kernel="bell", kappa=3.0)
    mass0 = sim.mass()
    sim.run(1e9, max_steps=600)
    st = sim.state()
    assert np.all(np.isfinite(st["h"])) and np.all(np.isfinite(st["hu"]))
    assert st["h"].min() >= 0.0 and sim.clipped_mass == 0.0
    assert abs(sim.mass() - mass0) <= 1e-13 * mass0


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["sub", "super"])
def test_order2_transient_over_the_bump_converges_at_order_2(kind):
    """A hump of 0.05 added to the discrete steady state (subcritical Goutal bump, q in / h out,
    t = 1.5; supercritical flow over a Gaussian, q and h in, t = 0.5), moving balance, the
    default integrator (MUSCL-Hancock: these scenes start wet): the self-convergence error
    |h_n - block mean of h_2n|_1 falls at order >= 1.8 from n = 100 to 800. Measured
    (``experiments/fully_well_balanced.py transient``): sub 1.94 2.10 2.12, super 2.26 2.24 2.08
    (SSP-RK2 gave 1.72 on the supercritical one)."""
    L, ns = 25.0, (100, 200, 400, 800, 1600)
    hs = {}
    for n in ns:
        x = (np.arange(n) + 0.5) * L / n
        if kind == "sub":
            Z, q = exact.bump_topography(x), SUB["q"]
            h, hu = steady.state(Z, q, h_at=(-1, 2.0), branch="sub", g=G)
            bc, t_end = [{"discharge": q}, {"height": 2.0}], 1.5
        else:
            Z, q = 0.2 * np.exp(-((x - 10.0) / 2.0) ** 2), SUPER["q"]
            h, hu = steady.state(Z, q, h_at=(0, 2.0), branch="super", g=G)
            bc, t_end = [{"discharge": q, "height": 2.0}, "transmissive"], 0.5
        sim = sphsw_ti.Simulation((0.0, L), n, topography=Z, hu0=hu, bc=bc, balance="moving",
                                  h0=h + 0.05 * np.exp(-((x - 6.0) / 0.8) ** 2), order=2)
        assert sim.integrator == "hancock"
        sim.run(t_end)
        hs[n] = sim.state()["h"]
    errors = np.array([np.mean(np.abs(hs[n] - hs[2 * n].reshape(-1, 2).mean(axis=1)))
                       for n in ns[:-1]])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders >= 1.8), (kind, errors, orders)
