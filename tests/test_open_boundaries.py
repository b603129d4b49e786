"""Open boundaries (docs/open_boundaries.md): characteristic ghosts over any topography near the
end, inflow/outflow by regime, time-dependent values, and the mass booked through each end.

- the lake at rest is kept to round-off over random rough beds with steps in the last 1-3
  particles (down and up, wet and with a shoreline at the end), for thousands of steps; a small
  wave then leaves and the domain returns to rest without growth (a covering set of flux,
  order, integrator and kernel: each value appears);
- a supercritical inflow is stated with ``{"discharge": q, "height": h}``: the Goutal–Maurel
  bump reaches its Bernoulli state (L1 and the order on refinement);
- a rising hydrograph switches the inflow from subcritical to supercritical;
- mass balance with time-dependent inflow and outflow closes to round-off;
- bad input is refused with a message naming it, before any field is built.
"""
import warnings

import numpy as np
import pytest
import taichi as ti

import sphsw_ti
from sphsw_ti import exact
from sphsw_ti.boundaries import series, specs
from sphsw_ti.runtime.pool import POOL

G_ = 9.81
H0 = 1.5


def rough_with_end_steps(seed, n, *, shore=False):
    """Random steps plus noise, a random step (up or down) into the last 1-3 particles at each
    end; ``shore``: the last two particles on the right stand above ``H0`` (dry)."""
    rng = np.random.default_rng(seed)
    Z = np.repeat(rng.uniform(0.0, 0.6, n // 8 + 1), 8)[:n] + rng.uniform(-0.15, 0.15, n)
    for end in (slice(0, 1 + seed % 3), slice(n - 1 - (seed + 1) % 3, n)):
        Z[end] += rng.choice([-1.0, 1.0]) * rng.uniform(0.05, 0.5)
    Z -= Z.min()        # the same lowest bed and deepest water for every seed: one compiled step
    if shore:
        Z[-2:] = H0 + 0.2
    return Z - 0.3


def _rest(Z):
    return np.maximum(H0 - Z, 0.0)


# a covering set: every flux, order, integrator and kernel appears at least once (three
# integrators and three kernels: three configurations, one compile each)
COVER = [dict(flux="hll", order=1, integrator="euler", kernel="bell", kappa=3.0),
         dict(flux="rusanov", order=2, integrator="ssprk3", kernel="cubic_spline", kappa=2.0),
         dict(flux="hll", order=2, integrator="ssprk2", kernel="wendland_c2", kappa=2.0)]


@pytest.mark.heavy
@pytest.mark.parametrize("cfg", COVER, ids=lambda c: f"{c['flux']}-o{c['order']}-{c['integrator']}-{c['kernel']}")
def test_lake_at_rest_then_a_wave_leaves_and_the_lake_returns_to_rest(cfg):
    n, L = 120, 6.0
    x = (np.arange(n) + 0.5) * L / n
    for seed, shore in ((1, False), (2, True), (5, True)):
        Z = rough_with_end_steps(seed + 7 * cfg["order"], n, shore=shore)
        sim = sphsw_ti.Simulation((0.0, L), n, topography=Z, h0=_rest(Z), bc="transmissive",
                                  specialize=False, **cfg)
        sim.run(1e3, max_steps=2500)             # thousands of steps at rest
        st = sim.state()
        assert st["steps"] == 2500
        wet = st["h"] > 0
        assert np.max(np.abs(st["h"] + st["Z"] - H0)[wet]) <= 1e-12
        assert np.max(np.abs(st["hu"])) <= 1e-12
        assert np.all(st["h"][~wet] == 0.0) and np.array_equal(wet, _rest(Z) > 0)
        # a small right-going hump: it leaves, the lake returns to rest at H0 (the far field)
        eta = 1e-3 * np.exp(-((x - 0.5 * L) / 0.3) ** 2) * (Z < H0 - 0.3)
        h = _rest(Z) + eta
        sim.set_state(h, np.sqrt(G_ * np.maximum(h, 0.0)) * eta)
        sim.run(sim.t + 10.0)
        dev1 = np.max(np.abs(sim.state()["h"] + Z - H0)[wet])
        sim.run(sim.t + 10.0)
        st = sim.state()
        dev2 = np.max(np.abs(st["h"] + Z - H0)[wet])
        assert dev1 <= 2e-5, dev1            # < 2% of the hump is left after 10 s
        assert dev2 <= dev1 and np.max(np.abs(st["hu"])) <= 2e-5
        assert abs(sim.mass() - np.sum(_rest(Z)) * sim.dx) <= 1e-6
        assert sim.mass_balance()["relative"] <= 1e-12
        del sim             # its fields (and compiled step) go to the next seed's simulation


@pytest.mark.heavy
def test_the_zero_gradient_drain_of_issue_10_is_gone():
    """Step down into the last particle (5% of the depth) next to a transmissive end, 1e-6
    noise: the zero-gradient ghost lost half the water by t = 50; now the noise leaves."""
    n = 100
    Z = np.zeros(n)
    Z[-1] = -0.05
    rng = np.random.default_rng(0)
    sim = sphsw_ti.Simulation((0.0, 10.0), n, topography=Z, h0=1.0 - Z + 1e-6 * rng.standard_normal(n),
                              bc=("wall", "transmissive"))
    m0 = sim.mass()
    sim.run(100.0)
    st = sim.state()
    assert abs(sim.mass() / m0 - 1.0) <= 1e-5
    assert np.max(np.abs(st["hu"])) <= 1e-10
    assert np.ptp(st["h"] + st["Z"]) <= 1e-10       # at rest (at the level of the far field)
    assert sim.mass_balance()["relative"] <= 1e-12


def _supercritical_bump(n):
    q, h_in = 25.0567, 2.0
    sim = sphsw_ti.Simulation((0.0, 25.0), n, topography=exact.bump_topography,
                              h0=lambda x: h_in - exact.bump_topography(x), hu0=0.0,
                              bc=({"discharge": q, "height": h_in}, "transmissive"),
                              limiter="van_albada")   # MC: a limit cycle at 1e-7 (L1 the same)
    residual = sim.run_to_steady(tol=1e-9, t_max=40.0, interval=1.0)
    st = sim.state()
    e_in = h_in + q * q / (2 * G_ * h_in ** 2)
    h_exact = exact._bernoulli_root(e_in - exact.bump_topography(st["x"]), q, G_, "super")
    return sim, residual, st, float(np.mean(np.abs(st["h"] - h_exact))), q


@pytest.mark.heavy
def test_supercritical_inflow_over_the_bump_converges_to_the_bernoulli_state():
    """q = 25.0567, h = 2 imposed upstream (Fr = 2.83), nothing downstream, started from rest:
    supercritical everywhere, h the supercritical root of h + q^2/(2 g h^2) + Z = E_in."""
    l1 = {}
    for n in (200, 400):
        sim, residual, st, l1[n], q = _supercritical_bump(n)
        assert residual < 1e-9
        assert np.max(np.abs(st["hu"] - q)) <= 1e-3 * q
        assert np.all(st["hu"] / st["h"] > np.sqrt(G_ * st["h"]))
        assert sim.mass_balance()["relative"] <= 1e-12
    assert l1[400] <= 1e-4                                     # measured 3.6e-6
    assert np.log2(l1[200] / l1[400]) >= 1.8                   # measured 1.95


@pytest.mark.heavy
def test_a_rising_hydrograph_switches_the_inflow_from_sub_to_supercritical():
    """q rises 2 -> 25 with h = 2 imposed, a flat channel: subcritical at first (only q holds,
    reported once; the inlet deepens as q rises), supercritical once the imposed state's jump
    moves into the domain (q ~ 15): both hold from then on. No error, h > 0 throughout; the
    inlet evolves continuously except the one instant of the switch, where its depth drops to
    the imposed h = 2 (the data's own jump: a bore that runs downstream and leaves)."""
    hydro = [[0.0, 2.0], [10.0, 2.0], [30.0, 25.0], [60.0, 25.0]]
    sim = sphsw_ti.Simulation((0.0, 25.0), 200, topography=0.0, h0=2.0, hu0=2.0,
                              bc=({"discharge": hydro, "height": 2.0}, "transmissive"))
    inlet, low = [], []

    def look(s):
        st = s.state()
        inlet.append((s.t, st["h"][0], st["hu"][0]))
        low.append(st["h"].min())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sim.run(60.0, callback=look, every=0.05)
    texts = [str(w.message) for w in caught]
    assert sum("only the discharge" in t for t in texts) == 1     # reported once
    t, h0, q0 = np.array(inlet).T
    assert np.all(np.isfinite(h0)) and min(low) > 1.9
    k = int(np.argmax(np.abs(np.diff(h0)) > 0.05))               # the switch
    assert 12.0 < q0[k] < 18.0 and h0[k] > 3.0
    assert np.max(np.abs(np.diff(h0[:k + 1]))) <= 0.02            # smooth before it (0.0106)
    bore = slice(k, k + 40)                                       # 2 s: the bore passes the inlet
    variation = np.sum(np.abs(np.diff(h0[bore])))
    assert variation <= 1.2 * (h0[k] - 2.0) and h0[bore].min() >= 1.98   # no oscillation
    assert np.all(np.abs(h0[k + 40:] - 2.0) <= 0.01)              # then the imposed depth
    assert np.max(np.abs(np.diff(q0))) <= 1.0                     # dq/dt = 1.15 /s
    st = sim.state()
    assert np.all(st["hu"] / st["h"] > np.sqrt(G_ * st["h"]))     # supercritical at the end
    assert np.max(np.abs(st["h"] - 2.0)) <= 1e-6 and np.max(np.abs(st["hu"] - 25.0)) <= 1e-5
    assert sim.mass_balance()["relative"] <= 1e-12


@pytest.mark.heavy
@pytest.mark.parametrize("cfg, seeds", [(dict(), (0, 3)), (dict(order=1, integrator="ssprk3", flux="rusanov"), (1,))],
                         ids=["defaults", "o1-ssprk3-rusanov"])
def test_mass_balance_with_time_dependent_inflow_and_outflow_closes_to_round_off(cfg, seeds):
    """Random hydrographs in (tables: odd seeds, callables: even), random tides out, random
    rough beds: the booked boundary mass plus the water set by hand accounts for the change to
    <= 1e-12. (Each bed compiles its own step: the floor of the wave speed and the depth scale
    are compile-time constants; so three seeds in all, a table and a callable at order 2.)"""
    n, L = 200, 100.0
    for seed in seeds:
        rng = np.random.default_rng(seed)
        Z = np.cumsum(rng.normal(0, 0.02, n))
        Z = Z - Z.min() + np.linspace(0.5, 0.0, n)
        H = Z.max() + 1.0
        times = np.sort(rng.uniform(0, 60, 5))
        if seed % 2:
            q = np.column_stack([np.r_[0, times], rng.uniform(0.2, 3.0, 6)])
        else:
            amp, per = rng.uniform(0.5, 2), rng.uniform(10, 40)
            q = lambda t, amp=amp, per=per: 1.0 + amp * np.sin(2 * np.pi * t / per) ** 2
        tide = np.column_stack([np.r_[0, times], H - Z[-1] + rng.uniform(-0.3, 0.3, 6)])
        sim = sphsw_ti.Simulation((0.0, L), n, topography=Z, h0=np.maximum(H - Z, 0), hu0=0.0,
                                  bc=({"discharge": q}, {"height": tide}), **cfg)
        sim.run(30.0)
        x = sim.state()
        sim.set_state(x["h"] * 1.01, x["hu"])              # water added by hand
        sim.run(60.0)
        bal = sim.mass_balance()
        assert bal["inflow"] > 0 and bal["added"] == pytest.approx(0.01 * np.sum(x["h"]) * sim.dx)
        assert bal["relative"] <= 1e-12, bal
        assert bal["inflow"] - bal["outflow"] == pytest.approx(bal["net_boundary_inflow"])


@pytest.mark.heavy
def test_a_callable_value_gives_the_same_bits_however_the_run_is_split():
    """The callable is sampled on a fixed grid (series.TimeSeries): run(t) in one call and in
    rounds of 7 steps give the same bits; its error against the exact function is second order."""
    def q(t):
        return 1.0 + 0.5 * np.sin(t / 3.0)

    def make(bc_q):
        return sphsw_ti.Simulation((0.0, 50.0), 100, h0=1.0, hu0=1.0,
                                   bc=({"discharge": bc_q}, {"height": 1.0}))
    # one simulation alive at a time: each reuses the last one's fields and compiled step
    sim = make(q).run(40.0)
    one, tau = sim.state(), sim._sample_dt
    del sim
    parts = make(q)
    while parts.t < 40.0:
        parts.run(40.0, max_steps=7)
    assert np.array_equal(one["h"], parts.state()["h"])
    assert np.array_equal(one["hu"], parts.state()["hu"])
    del parts
    # sampled 16 times finer: the same flow to O(tau^2) (tau ~ dt, so below the scheme's own
    # error). The default here is MUSCL-Hancock: it reads the boundary at mid-steps (grid: half
    # its first dt, tau = 0.054 s). Measured 6.3e-5; 4.4e-5 with bore_limiter=None (the wave
    # steepens to a moving-bore stencil at this n, and the switch between MC and minmod there
    # passes the boundary's differences on less smoothly: a finding); SSP-RK2, reading at sample
    # points: 5.2e-6; Hancock with its ghosts at t instead of t + dt/2: 2.3e-4. Against the
    # bound tau^2/8 max|q''| = 2.1e-5 on q and 9.2e-4 between cfl 0.9 and 0.45
    fine = make(series.TimeSeries("discharge", func=q, sample_dt=tau / 16)).run(40.0)
    diff = np.max(np.abs(one["h"] - fine.state()["h"]))
    assert diff <= 4 * tau ** 2 / 8 * 0.5 / 9.0, diff


@ti.kernel
def _fill(stepper: ti.template(), t: ti.f64):
    stepper.ghosts.fill(stepper.fields.h, stepper.fields.hu, t)


def _ghost(bc, h_e, hu_e, side, *, far=None, t=0.0):
    """Ghost (h, hu) and events of ``side`` for an edge state; a flat bed, n = 8."""
    n = 8
    key = str(bc)
    sim = _ghost.sims.get(key)
    if sim is None:
        sim = _ghost.sims[key] = sphsw_ti.Simulation((0.0, 8.0), n, bc=bc, h0=1.0, hu0=0.0,
                                                     order=1, kappa=2.0, specialize=False)
    far = far or (h_e, hu_e)
    sim.set_state(np.full(n, far[0]), np.full(n, far[1]), far_field=True)
    sim.set_state(np.full(n, h_e), np.full(n, hu_e))
    parts = sim.parts
    lat = parts.fields
    lat.bc_events_left[None] = lat.bc_events_right[None] = 0
    _fill(parts.stepper, t)
    hg, qg = lat.h.to_numpy(), lat.hu.to_numpy()
    i = 0 if side < 0 else lat.G + n        # the ghost next to the end (the tree is padded)
    ev = lat.bc_events_left[None] if side < 0 else lat.bc_events_right[None]
    return hg[i], qg[i], ev


_ghost.sims = {}


def test_regime_choice_of_the_open_ghosts():
    q, hb = 25.0567, 2.0
    QH = ({"discharge": q, "height": hb}, {"height": 1.0})
    # supercritical inflow that holds (edge shallower than the imposed depth): both imposed
    assert _ghost(QH, 1.0, 0.0, -1) == (hb, q, 0)
    # a deep edge: the jump would run out of the inlet -> subcritical, q only (event 4)
    h, qg, ev = _ghost(QH, 8.0, 0.0, -1)
    assert qg == q and ev == 4 and h > 0
    c_e = np.sqrt(G_ * 8.0)
    assert q / h - 2 * np.sqrt(G_ * h) == pytest.approx(-2 * c_e, rel=1e-12)   # w- from inside
    # height outlet, subcritical: h_b imposed, u from the outgoing invariant
    h, qg, ev = _ghost(QH, 1.2, 0.3, +1)
    u_e, c_e, c_b = 0.3 / 1.2, np.sqrt(G_ * 1.2), np.sqrt(G_ * 1.0)
    assert h == 1.0 and qg == pytest.approx(1.0 * (u_e + 2 * (c_e - c_b)), rel=1e-12) and ev == 0
    # height outlet, supercritical outflow: nothing imposed (copy), reported (event 1)
    assert _ghost(QH, 0.5, 0.5 * 3 * np.sqrt(G_ * 0.5), +1) == (0.5, 0.5 * 3 * np.sqrt(G_ * 0.5), 1)
    # a single discharge into a supercritical inflow edge: depth from the edge (event 16)
    D = ({"discharge": 4.0}, "transmissive")
    assert _ghost(D, 0.5, 4.0, -1)[::2] == (0.5, 16)
    # transmissive, subcritical: the incoming invariant of the far field (here at rest, 1.0)
    h, qg, ev = _ghost(D, 1.1, -0.2, +1, far=(1.0, 0.0))
    w_o = -0.2 / 1.1 + 2 * np.sqrt(G_ * 1.1)
    w_i = -2 * np.sqrt(G_ * 1.0)
    assert np.sqrt(G_ * h) == pytest.approx((w_o - w_i) / 4, rel=1e-12)
    assert qg == pytest.approx(h * (w_o + w_i) / 2, rel=1e-12) and ev == 0
    # the exact lake at rest: the ghost is the edge state to the bit
    assert _ghost(D, 1.3, 0.0, +1, far=(1.3, 0.0)) == (1.3, 0.0, 0)


def test_table_values_are_interpolated_at_the_stage_time_in_the_kernel():
    table = [[0.0, 3.0], [10.0, 5.0], [20.0, 4.0]]
    D = ({"discharge": table, "height": 2.0}, {"height": [[0.0, 1.0], [5.0, 1.5]]})
    for t, q in ((-1.0, 3.0), (0.0, 3.0), (2.5, 3.5), (10.0, 5.0), (15.0, 4.5), (99.0, 4.0)):
        assert _ghost(D, 8.0, 0.0, -1, t=t)[1] == pytest.approx(q, rel=1e-15)
    assert _ghost(D, 1.2, 0.0, +1, t=2.5)[0] == pytest.approx(1.25, rel=1e-15)


def test_the_combined_spec_is_parsed_and_a_mismatch_is_reported_once():
    left, right = specs.parse_bc(({"discharge": 2.0, "height": 0.5}, "transmissive"))
    assert left.kind == specs.DISCHARGE_HEIGHT and left.label == {"discharge": 2.0, "height": 0.5}
    sim = _ghost.sims[str(({"discharge": 25.0567, "height": 2.0}, {"height": 1.0}))]
    sim._fields.bc_events_left[None] = 4
    sim._fields.bc_events_right[None] = 0
    sim._reported.clear()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sim._report_events()
        sim._report_events()
    assert len(caught) == 1 and "subcritical" in str(caught[0].message)


@pytest.mark.parametrize("bc, match", [
    (({"discharge": [[0.0, 1.0], [0.0, 2.0]]}, "wall"), r"bc \(left\) discharge: table times must be strictly increasing, got t=0 then t=0"),
    (({"discharge": [[0.0, 1.0], [5.0, 2.0], [4.0, 1.0]]}, "wall"), "strictly increasing"),
    (("wall", {"height": [[0.0, 1.0], [1.0, float("nan")]]}), r"bc \(right\) height table: height is not finite \(NaN or Inf\) at t=1"),
    (("wall", {"height": [[0.0, 1.0], [1.0, -0.5]]}), r"height must be > 0 \(a depth\), got -0.5 at t=1"),
    (("wall", {"height": lambda t: -1.0}), r"bc \(right\) height: height must be > 0"),
    (({"discharge": [[float("nan"), 1.0]]}, "wall"), "table times must be finite"),
    (({"discharge": [1.0, 2.0, 3.0]}, "wall"), r"rows of two numbers \(t, value\)"),
    (({"discharge": 1.0, "speed": 2.0}, "wall"), "unknown key 'speed'"),
    (({"flow": 1.0}, "wall"), "unknown key 'flow'"),
    (({"discharge": "/nonexistent/hydro.csv"}, "wall"), r"discharge table /nonexistent/hydro.csv: cannot read"),
])
def test_bad_boundary_input_is_refused_naming_it_and_nothing_is_built(bc, match):
    built = POOL.built
    with pytest.raises(ValueError, match=match):
        sphsw_ti.Simulation((0.0, 1.0), 20, bc=bc)
    assert POOL.built == built


def test_a_csv_hydrograph_is_read_and_a_bad_row_is_named(tmp_path):
    good = tmp_path / "q.csv"
    good.write_text("t,q\n0,1.0\n10,2.0\n")
    assert series.parse_value("left", "discharge", str(good)).values.tolist() == [1.0, 2.0]
    bad = tmp_path / "bad.csv"
    bad.write_text("t,q\n0,1.0\n10,abc\n")
    with pytest.raises(ValueError, match=r"bad.csv: line 3 must be two numbers"):
        series.parse_value("left", "discharge", str(bad))
