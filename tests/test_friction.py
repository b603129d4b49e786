"""Friction, rain and infiltration (sphsw_ti/sources.py, docs/friction.md): the lake at rest,
the mass balance, thin films, bad input, the compiled-away path, and the SWASHES cases."""
import math

import numpy as np
import pytest

import sphsw_ti
from sphsw_ti import cases, exact
from sphsw_ti.io import runner
LAWS = {"manning": 0.033, "darcy": 0.05, "chezy": 40.0, "linear": 0.01}


def rough(seed, n=120, L=10.0):
    rng = np.random.default_rng(seed)
    x = (np.arange(n) + 0.5) * L / n
    return x, 0.3 * rng.random(n) + 0.2 * np.sin(x)


def balance_residual(sim):
    """``|mass - (initial + rain - infiltration + clipped)| / mass`` (walls: no boundary flux)."""
    v = sim.source_volumes()
    expected = sim.initial_mass + v["rain"] - v["infiltration"] + sim.clipped_mass
    return abs(sim.mass() - expected) / max(sim.mass(), expected, sim.initial_mass)


# --------------------------------------------------------------- lake at rest, mass
@pytest.mark.heavy
@pytest.mark.parametrize("law", sorted(LAWS))
def test_lake_at_rest_wet_rough_bed_with_each_friction_law(law):
    for seed in range(3):                       # random beds, one compiled solver per law
        x, Z = rough(seed)
        sim = sphsw_ti.Simulation((0.0, 10.0), x.size, topography=Z, h0=1.0 - Z,
                                  friction={law: LAWS[law]})
        sim.run(2.0)
        st = sim.state()
        assert np.abs(st["h"] + st["Z"] - 1.0).max() <= 1e-12
        assert np.abs(st["hu"]).max() <= 1e-12
        assert f"friction={law}" in sim.specialized


@pytest.mark.parametrize("law", ["manning", pytest.param("linear", marks=pytest.mark.heavy)])
def test_lake_at_rest_with_shorelines_and_friction(law):
    x = (np.arange(200) + 0.5) * 0.05
    Z = exact.thacker_topography(x, 1.0, 0.5, 10.0) * 0.2 + 0.6 * np.exp(-((x - 7.0) / 0.6) ** 2)
    H0 = float(np.quantile(Z, 0.4))
    sim = sphsw_ti.Simulation((0.0, 10.0), 200, topography=Z, h0=np.maximum(H0 - Z, 0.0),
                              friction={law: LAWS[law]})
    assert "wet" not in sim.specialized            # dry particles: the shoreline path
    sim.run(3.0)
    st = sim.state()
    wet = st["h"] > 0
    assert np.abs(st["h"][wet] + st["Z"][wet] - H0).max() <= 1e-12
    assert np.all(st["h"][~wet] == 0.0) and np.abs(st["hu"]).max() <= 1e-12


@pytest.mark.heavy
@pytest.mark.parametrize("integrator", ["euler", "ssprk2"])
def test_mass_balance_with_rain_table_and_infiltration(integrator):
    """A dam break onto a dry bed with Manning friction, rain in time and space, infiltration:
    mass = initial + rain - infiltration to 1e-12, h >= 0, over random families of rates."""
    x = (np.arange(150) + 0.5) * (10.0 / 150)
    Z = 0.4 * np.exp(-((x - 6.0) / 1.5) ** 2)
    for seed in range(3):
        rng = np.random.default_rng(seed)
        rates = [float(r) for r in rng.uniform(0.0, 0.05, 3)]
        rain = {"times": [0.0, 0.3, 0.7],
                "rates": [rates[0], lambda xx: rates[1] * (1 + np.sin(xx)), rates[2]]}
        sim = sphsw_ti.Simulation((0.0, 10.0), 150, topography=Z,
                                  h0=np.where(x < 3.0, 1.0, 0.0), friction={"manning": 0.03},
                                  rain=rain, infiltration=float(rng.uniform(0.0, 0.03)),
                                  integrator=integrator)
        residuals = []
        sim.run(1.5, callback=lambda s: residuals.append(balance_residual(s)), every=0.25)
        v = sim.source_volumes()
        assert v["rain"] > 0 and v["infiltration"] > 0
        assert max(residuals) <= 1e-12, residuals
        assert sim.state()["h"].min() >= 0.0 and sim.clipped_mass == 0.0


@pytest.mark.heavy
def test_rain_volume_is_the_rate_times_time_and_length():
    """Uniform constant rain on a wall-bounded lake: the solver's in-kernel volume is
    R t L (to round-off), and the lake stays at rest (the surface rises uniformly)."""
    x, Z = rough(7, n=100)
    sim = sphsw_ti.Simulation((0.0, 10.0), 100, topography=Z, h0=1.0 - Z, rain=0.01,
                              integrator="ssprk3")
    sim.run(2.0)
    st = sim.state()
    assert sim.source_volumes()["rain"] == pytest.approx(0.01 * 2.0 * 10.0, rel=1e-13)
    assert np.abs(st["h"] + st["Z"] - 1.02).max() <= 1e-12 and np.abs(st["hu"]).max() <= 1e-12
    assert balance_residual(sim) <= 1e-13


@pytest.mark.heavy
@pytest.mark.parametrize("integrator", ["euler", "ssprk2"])
def test_infiltration_never_takes_h_below_zero(integrator):
    """Infiltration removes at most the water there. Forward Euler drains the film to exactly
    0; SSP-RK2's last stage blends with the step's start (``h/2`` is left where a stage drained
    it), so with steps longer than ``h / I`` it drains geometrically — still >= 0, balanced."""
    sim = sphsw_ti.Simulation((0.0, 10.0), 100, h0=lambda x: np.where(x < 5, 1e-3, 0.0),
                              infiltration=1e-2, friction={"manning": 0.03},
                              integrator=integrator)
    sim.run(1.0)
    st = sim.state()
    assert st["h"].min() >= 0.0 and balance_residual(sim) <= 1e-13
    if integrator == "euler":
        assert st["h"].max() == 0.0 and np.all(st["hu"] == 0.0)
        assert sim.source_volumes()["infiltration"] == pytest.approx(5.0 * 1e-3, rel=1e-12)


# --------------------------------------------------------------- thin films
def thin_film(S0=0.01, n_m=0.033, h0=1e-8, t_end=200.0, every=2.0):
    """A film ``h0`` on the slope ``S0`` with Manning ``n_m``, transmissive ends, n = 100 on
    [0, 100], checked every ``every`` s: returns the lowest ``h`` and ``hu`` seen, whether all
    was finite, and the largest ``u / u_n`` with ``u_n = h^(2/3) sqrt(S0) / n_m`` the
    friction-limited (normal-flow) velocity: ``local`` where the film is locally uniform
    (``h`` of both neighbours within 1e-3), ``global`` against the deepest film's ``u_n``.
    Also ``experiments/friction_cases.py thin_film``."""
    sim = sphsw_ti.Simulation((0.0, 100.0), 100, topography=lambda x: S0 * (100.0 - x), h0=h0,
                              bc="transmissive", friction={"manning": n_m})
    seen = {"finite": True, "h_min": math.inf, "hu_min": math.inf, "local": 0.0, "global": 0.0}

    def check(s):
        st = s.state()
        h, hu = st["h"], st["hu"]
        seen["finite"] &= bool(np.all(np.isfinite(h)) and np.all(np.isfinite(hu)))
        seen["h_min"] = min(seen["h_min"], float(h.min()))
        seen["hu_min"] = min(seen["hu_min"], float(hu.min()))
        wet = h > 0
        u = np.zeros_like(h)
        u[wet] = hu[wet] / h[wet]
        seen["global"] = max(seen["global"], u.max() / (h.max() ** (2 / 3) * math.sqrt(S0) / n_m))
        uniform = np.zeros_like(wet)
        uniform[1:-1] = (np.abs(h[2:] / h[1:-1] - 1) < 1e-3) & (np.abs(h[:-2] / h[1:-1] - 1) < 1e-3)
        if uniform.any():
            un = h[uniform] ** (2 / 3) * math.sqrt(S0) / n_m
            seen["local"] = max(seen["local"], (u[uniform] / un).max())

    sim.run(t_end, callback=check, every=every)
    return seen


@pytest.mark.heavy
def test_thin_film_on_a_slope_with_manning_friction():
    """h = 1e-8 on a 1 % slope: no NaN, h >= 0, never flowing uphill, and the velocity bounded
    by the friction-limited (normal-flow) velocity h^(2/3) sqrt(S0) / n: within 1 % where the
    film is locally uniform, 10 % anywhere against the deepest film's."""
    seen = thin_film()
    assert seen["finite"] and seen["h_min"] >= 0.0
    assert seen["hu_min"] >= 0.0                             # no flow reversal
    assert seen["local"] <= 1.01 and seen["global"] <= 1.1, seen
    assert seen["local"] >= 0.9                              # it does reach the normal flow


# --------------------------------------------------------------- compiled away, bad input
@pytest.mark.heavy
def test_zero_friction_gives_the_bits_of_no_friction():
    """``2 q / (1 + sqrt(1 + 0)) == q`` exactly: the friction path with a zero coefficient is
    the frictionless run bit for bit, and without friction nothing is compiled in."""
    kw = dict(domain=(0.0, 10.0), n=100, topography=lambda x: 0.2 * np.exp(-(x - 5) ** 2),
              h0=lambda x: np.where(x < 4, 1.0, 0.3))
    plain = sphsw_ti.Simulation(**kw)
    zero = sphsw_ti.Simulation(**kw, friction={"manning": 0.0})
    assert not any(s.startswith("friction") for s in plain.specialized)
    assert plain.solver.stepper.has_sources is False
    plain.run(1.0)
    zero.run(1.0)
    assert np.array_equal(plain.state()["h"], zero.state()["h"])
    assert np.array_equal(plain.state()["hu"], zero.state()["hu"])


BAD = [
    (dict(friction={"manning": -0.01}), "manning"),
    (dict(friction={"manning": float("nan")}), "manning"),
    (dict(friction={"darcy": lambda x: np.where(x > 5, -1.0, 0.1)}), "darcy"),
    (dict(friction={"chezy": 0.0}), "chezy"),
    (dict(friction={"strickler": 30.0}), "strickler"),
    (dict(friction={"manning": 0.03, "linear": 0.1}), "friction"),
    (dict(friction=0.03), "friction"),
    (dict(rain=-1e-3), "rain"),
    (dict(rain=float("nan")), "rain"),
    (dict(rain={"times": [0.0, 1.0], "rates": [1e-3]}), "rain"),
    (dict(rain={"times": [1.0, 0.0], "rates": [1e-3, 0.0]}), "rain"),
    (dict(rain={"times": [0.0], "rates": [-1.0]}), "rain"),
    (dict(infiltration=-1e-4), "infiltration"),
    (dict(infiltration=float("nan")), "infiltration"),
]


@pytest.mark.parametrize("override, name", BAD)
def test_bad_source_input_names_it(override, name, refuse_build):
    with pytest.raises(ValueError, match=name):
        sphsw_ti.Simulation((0.0, 10.0), 50, **override)


def test_case_file_friction_table_is_checked(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('description = "x"\nproblem = "dam_break"\nn = 50\nt_end = 1.0\n'
                 '[friction]\nmanningg = 0.03\n')
    with pytest.raises(cases.CaseError, match="manningg"):
        cases.load(p)


# --------------------------------------------------------------- the SWASHES cases
def steady_L1(name, n, t_end):
    case = cases.load(cases.find(name))
    sim = case.simulation(n)
    sim.run(t_end)
    st = sim.state()
    return runner.error_norms(st["h"], case.setup().exact(st["x"], st["t"])[0])["L1"], st


@pytest.mark.heavy
@pytest.mark.parametrize("name", ["macdonald_subcritical", "macdonald_supercritical"])
def test_macdonald_converges_at_second_order(name):
    """At steady state, n = 100 -> 200 (experiments/friction_cases.py, t = 6000): subcritical
    1.16e-4 -> 3.80e-5 -> 1.13e-5 (n = 100..400, orders 1.61, 1.75), supercritical
    1.60e-4 -> 5.06e-5 -> 1.46e-5 (1.66, 1.80). The open ends continue the steady profile
    (boundary.continue_ghost); with flat ghosts the order was 1.0 (subcritical 1.9e-3 at n = 200:
    the discharge entering was q (1 - O(dx)))."""
    e1, _ = steady_L1(name, 100, 3000.0)
    e2, st = steady_L1(name, 200, 3000.0)
    order = math.log2(e1 / e2)
    assert e2 < 1e-4 and order >= 1.5, (e1, e2, order)
    assert np.ptp(st["hu"]) < 5e-3 * 2.0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["macdonald_subcritical", "macdonald_supercritical"])
def test_macdonald_meets_the_issue_target(name):
    """The issue's target: L1(h) at n = 400 below 1e-3 and order >= 1.5 (measured 1.1e-5 and
    1.75 subcritical, 1.5e-5 and 1.80 supercritical)."""
    e1, _ = steady_L1(name, 200, 6000.0)
    e2, _ = steady_L1(name, 400, 6000.0)
    assert e2 < 1e-3 and math.log2(e1 / e2) >= 1.5, (e1, e2)


def away_from_jump(st, width=40.0):
    """L1(h) of the transcritical case where ``|x - x_jump| > width``."""
    away = np.abs(st["x"] - exact.MACDONALD_JUMP * 1000.0) > width
    h_ex = exact.macdonald_steady(st["x"], "transcritical")[0]
    return float(np.abs(st["h"] - h_ex)[away].mean())


@pytest.mark.slow
def test_macdonald_transcritical_meets_the_issue_target():
    """n = 200 -> 400: L1(h) over the whole channel below 1e-3 (measured 4.0e-4; the jump's
    O(dx) dominates it), and order >= 1.5 away from the jump, |x - 600| > 40 m (measured 1.72)."""
    e1, st1 = steady_L1("macdonald_transcritical", 200, 6000.0)
    e2, st2 = steady_L1("macdonald_transcritical", 400, 6000.0)
    assert e2 < 1e-3
    assert math.log2(away_from_jump(st1) / away_from_jump(st2)) >= 1.5


@pytest.mark.heavy
def test_macdonald_transcritical_jump_within_two_spacings():
    n = 200
    _, st = steady_L1("macdonald_transcritical", n, 4000.0)
    dx = 1000.0 / n
    h, hc = st["h"], (4.0 / 9.81) ** (1.0 / 3.0)
    # the jump: the particle where h crosses h_c going up, downstream of the critical point
    up = np.nonzero((h[:-1] < hc) & (h[1:] >= hc) & (st["x"][:-1] > 400.0))[0]
    assert up.size == 1
    x_jump = 0.5 * (st["x"][up[0]] + st["x"][up[0] + 1])
    assert abs(x_jump - exact.MACDONALD_JUMP * 1000.0) <= 2 * dx, x_jump
    assert away_from_jump(st) < 6e-5   # measured 3.0e-5 (1.2e-3 with the flat open-end ghosts before)


@pytest.mark.heavy
def test_sampson_converges():
    case = cases.load(cases.find("sampson"))
    errs = []
    for n in (100, 200):
        sim = case.simulation(n)
        sim.run(1500.0)
        st = sim.state()
        errs.append(runner.error_norms(st["h"], case.setup().exact(st["x"], st["t"])[0])["L1"])
        assert st["h"].min() >= 0.0 and sim.mass_drift() <= 1e-12
    assert errs[1] < 0.05 and math.log2(errs[0] / errs[1]) >= 0.8, errs


@pytest.mark.heavy
def test_dressler_friction_is_closer_than_ritter():
    """Behind the tip (where the asymptotic solution applies), friction on is much closer to
    Dressler than the frictionless run; the remaining gap is the expansion's O(r^2) and the
    scheme's error."""
    case = cases.load(cases.find("dressler"))
    s = case.setup()
    n = 400
    out = {}
    for label, fr in (("chezy", {"chezy": 40.0}), ("none", None)):
        sim = sphsw_ti.Simulation(case.domain, n, topography=s.topography, h0=s.h0, hu0=s.hu0,
                                  bc=case.bc, options=case.options, friction=fr)
        sim.run(40.0)
        st = sim.state()
        out[label] = runner.error_norms(st["h"], s.exact(st["x"], 40.0)[0])["L1"]
    assert out["chezy"] < 0.04 and out["chezy"] < 0.5 * out["none"], out


@pytest.mark.heavy
def test_rain_on_slope_outflow_is_rate_times_length():
    """At steady state the water leaving through the outlet (booked in the kernels) is the
    rain on the slope, rate x length, and ``hu = rate x`` along it. (The last particles' hu is
    not that flux: with flat open-end ghosts the last one turned subcritical into the dry far
    field, hu 0.0627 at n = 100; the continued ghosts keep it within 1 %.)"""
    case = cases.load(cases.find("rain_on_slope"))
    sim = case.simulation(100)
    sim.run(600.0)
    out0 = sim.mass_balance()["outflow"]
    sim.run(700.0)
    st = sim.state()
    rate, L = 5e-4, 100.0
    outflow_rate = (sim.mass_balance()["outflow"] - out0) / 100.0
    assert outflow_rate == pytest.approx(rate * L, rel=1e-9)
    q = exact.rain_on_slope_discharge(st["x"], rate)
    # q = rate x along the slope; the last particles feel the transmissive outlet (measured at
    # n = 100, of rate x L: 0.96 %, 0.71 %, 0.55 % at the last three, 0.11 % upstream of x = 90;
    # with flat open-end ghosts 25 %, 3.2 %, 1.4 %, 0.15 %)
    assert np.abs(st["hu"] - q).max() <= 2e-2 * rate * L
    assert np.abs(st["hu"] - q)[st["x"] < 90.0].max() <= 2e-3 * rate * L
