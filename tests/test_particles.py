"""Particles anywhere (issue 23): the poster's operator on irregular particle sets
(``discretization/particles.py``) keeps the lake at rest with emerged parts and the mass to
round-off on random sets, agrees with the numpy oracle's irregular rates, converges at second
order on graded particles, and is the lattice's scheme where the particles are the lattice.

Random sets: uniformly jittered lattices (+-40 % of the spacing) and sets whose neighbouring
spacings differ by up to 3x; random rough beds that emerge in places.
"""
import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

import sphsw_ti

sys.path.insert(0, str(Path(__file__).resolve().parent))
import oracle  # noqa: E402

DOMAIN = (0.0, 10.0)


def jittered(rng, n, amount=0.4):
    """The lattice of ``n`` on ``DOMAIN`` moved by up to ``amount`` of its spacing each."""
    a, b = DOMAIN
    dx = (b - a) / n
    return a + (np.arange(n) + 0.5 + rng.uniform(-amount, amount, n)) * dx


def ratio_set(rng, n, ratio=3.0):
    """``n`` particles whose neighbouring gaps differ by factors up to ``ratio``."""
    a, b = DOMAIN
    gaps = np.exp(np.cumsum(rng.uniform(-np.log(ratio), np.log(ratio), n + 1) * 0.5))
    gaps = np.clip(gaps, gaps.min(), gaps.min() * 20.0)
    ratios = gaps[1:] / gaps[:-1]
    gaps[1:] = gaps[0] * np.cumprod(np.clip(ratios, 1.0 / ratio, ratio))
    x = a + np.cumsum(gaps)[:-1] / gaps.sum() * (b - a)
    return x


def rough_lake(rng, x):
    """A random rough bed and a lake at rest over it with emerged parts; ``(Z, h, H0)``."""
    Z = (0.4 * np.sin(2 * np.pi * x / rng.uniform(2, 6) + rng.uniform(0, 6))
         + 0.3 * np.sin(2 * np.pi * x / rng.uniform(0.5, 1.5)) + rng.uniform(-0.1, 0.1, x.size))
    Z = Z + 2.0 * (np.abs(x - rng.uniform(2, 8)) < 0.6)          # an island
    H0 = float(np.quantile(Z, 0.7))
    return Z, np.maximum(H0 - Z, 0.0), H0


def assert_at_rest(sim, H0):
    st = sim.state()
    wet = st["h"] > 0
    scale = abs(H0) + 1.0
    assert np.max(np.abs(st["h"][wet] + st["Z"][wet] - H0)) <= 1e-13 * scale
    assert np.max(np.abs(st["hu"])) <= 1e-13 * scale
    assert abs(sim.mass() - sim.initial_mass) <= 1e-14 * sim.initial_mass


# ------------------------------------------------------------------ inputs
@pytest.mark.parametrize("kwargs, words", [
    (dict(positions=[1.0, 0.5, 2.0, 3.0, 4.0, 5.0]), "strictly increasing"),
    (dict(positions=np.linspace(-1, 9, 20)), "inside the domain"),
    (dict(positions=[1.0, 2.0, np.nan, 4.0]), "finite"),
    (dict(positions=np.linspace(1, 9, 20), n=20), "not both"),
    (dict(positions=[1.0, 2.0, 3.0]), "between"),
    (dict(resolution=lambda x: -x), "positive"),
    (dict(resolution=[[0.0, 1.0], [5.0, np.inf]]), "finite"),
    (dict(resolution="dense"), "callable"),
])
def test_bad_particles_are_refused_by_name(kwargs, words):
    with pytest.raises(ValueError, match=words):
        sphsw_ti.Simulation(DOMAIN, **kwargs)


def test_resolution_places_particles_by_density():
    """Spacing proportional to 1 / resolution: a density 4x higher on the right half gives
    4x smaller gaps there (to the placement's quadrature)."""
    from sphsw_ti.discretization.particles import place_by_resolution
    x = place_by_resolution([[0.0, 1.0], [4.999, 1.0], [5.001, 4.0], [10.0, 4.0]], DOMAIN, 500)
    gaps = np.diff(x)
    left, right = np.median(gaps[x[1:] < 4.5]), np.median(gaps[x[:-1] > 5.5])
    assert abs(left / right - 4.0) < 1e-6
    assert np.count_nonzero(x < 5.0) == 100        # a fifth of the water... of the particles


def test_weights_sum_to_the_domain():
    from sphsw_ti.discretization.particles import IrregularParticles
    rng = np.random.default_rng(0)
    for kappa in (2.0, 3.0, 4.5):
        p = IrregularParticles.build(DOMAIN, "bell", kappa, 2, positions=ratio_set(rng, 50))
        for periodic in (False, True):
            w = p.mass_weights(periodic)
            assert np.all(w > 0.0)
            assert abs(w.sum() - 10.0) <= 1e-13 * 10.0


# ------------------------------------------------------------------ the invariants
@pytest.mark.parametrize("make", [pytest.param(jittered, marks=pytest.mark.heavy), ratio_set])
def test_lake_at_rest_and_mass_on_random_particles_with_the_defaults(make):
    rng = np.random.default_rng(23)
    x = make(rng, 80)
    Z, h, H0 = rough_lake(rng, x)
    sim = sphsw_ti.Simulation(DOMAIN, positions=x, topography=Z, h0=h)
    sim.run(1e9, max_steps=2000)
    assert sim.steps == 2000
    assert_at_rest(sim, H0)


@pytest.mark.heavy
def test_the_lattice_given_as_positions_is_the_lattice():
    """The irregular operator on the lattice's own positions: the lattice's scheme (omega_i = dx,
    c_k per unit spacing over dx), to round-off, on a moving wet/dry flow."""
    n = 120
    lat = sphsw_ti.Simulation(DOMAIN, n, topography=lambda x: 0.5 * np.exp(-(x - 6) ** 2),
                              h0=lambda x: np.where(x < 3, 1.0, 0.2))
    irr = sphsw_ti.Simulation(DOMAIN, positions=lat.x, topography=lambda x: 0.5 * np.exp(-(x - 6) ** 2),
                              h0=lambda x: np.where(x < 3, 1.0, 0.2))
    lat.run(1.0)
    irr.run(1.0)
    a, b = lat.state(), irr.state()
    assert a["steps"] == b["steps"]
    assert np.max(np.abs(a["h"] - b["h"])) <= 1e-12
    assert np.max(np.abs(a["hu"] - b["hu"])) <= 1e-12


@pytest.mark.parametrize("order, integrator, bc, kappa", [
    (2, "ssprk2", "wall", 2.0), (1, "euler", "periodic", 3.0)])
def test_irregular_rates_match_the_numpy_oracle(order, integrator, bc, kappa):
    """Six steps on a jittered set with a wet/dry moving state: the solver's irregular rates
    (rest balance) and the oracle's, written from the formulas, agree to round-off."""
    rng = np.random.default_rng(7 + order)
    x = jittered(rng, 64)
    Z = 0.4 * np.sin(x) + 0.1 * rng.uniform(-1, 1, x.size)
    h = np.maximum(0.3 + 0.1 * np.sin(2 * x) - Z, 0.0)
    hu = h * 0.3 * np.cos(x)
    sim = sphsw_ti.Simulation(DOMAIN, positions=x, topography=Z, h0=h, hu0=hu, bc=bc,
                              order=order, integrator=integrator, kappa=kappa, balance="rest",
                              cfl=0.9, specialize=())
    scheme = oracle.Scheme(coefficients=oracle.pair_coefficients("bell", kappa, 1.0),
                           order=order, flux="hll", limiter="mc", bc=bc, integrator=integrator,
                           cfl=0.9, h_scale=float(h.max()), x=x, domain=DOMAIN)
    ref = oracle.Stepper(scheme, h, np.where(h > 0, hu, 0.0), Z, 1.0)
    for _ in range(6):
        sim.run(1e9, max_steps=1)
        dt = ref.step()
        st = sim.state()
        assert abs(sim.dt - dt) <= 1e-13 * dt
        assert np.max(np.abs(st["h"] - ref.h)) <= 1e-13 * h.max()
        assert np.max(np.abs(st["hu"] - ref.hu)) <= 1e-13 * np.abs(hu).max()


# ------------------------------------------------------------------ heavy: every option
# each row compiles a solver: every balance, order, integrator, boundary kind, kappa and both
# kinds of random set appear at least once
MATRIX = [
    dict(balance="rest", order=1, integrator="euler", bc="wall", kappa=3.0, make="jittered"),
    dict(balance="rest", order=2, integrator="ssprk2", bc="periodic", kappa=2.0, make="ratio"),
    dict(balance="rest", order=2, integrator="hancock", bc="transmissive", kappa=2.0, make="jittered"),
    dict(balance="auto", order=2, integrator="ssprk2", bc="wall", kappa=2.0, make="ratio"),
    dict(balance="auto", order=2, integrator="hancock", bc="periodic", kappa=2.0, make="jittered"),
    dict(balance="auto", order=1, integrator="ssprk2", bc="transmissive", kappa=4.5, make="ratio"),
    dict(balance="moving", order=1, integrator="euler", bc="periodic", kappa=2.0, make="ratio"),
    dict(balance="moving", order=2, integrator="ssprk2", bc="transmissive", kappa=3.0, make="jittered"),
    dict(balance="moving", order=2, integrator="hancock", bc="wall", kappa=2.0, make="ratio"),
    dict(balance="rest", order=2, integrator="ssprk3", bc="wall", kappa=3.0, make="ratio",
         banks=False, flux="rusanov", limiter="minmod"),
    dict(balance="auto", order=2, integrator="ssprk2", bc="wall", kappa=2.0, make="jittered",
         friction={"manning": 0.03}),
]


@pytest.mark.heavy
@pytest.mark.parametrize("row", MATRIX, ids=lambda r: "-".join(str(v) for v in r.values()))
def test_lake_at_rest_on_random_particles_every_option(row):
    """10^4 steps of a lake at rest with emerged parts (all wet with ``banks=False``) over a
    random rough bed on a random set: ``|H - H0|``, ``|hu| <= 1e-13 H`` and the mass to 1e-14."""
    opts = dict(row)
    make = {"jittered": jittered, "ratio": ratio_set}[opts.pop("make")]
    friction = opts.pop("friction", None)
    rng = np.random.default_rng(100 + MATRIX.index(row))
    x = make(rng, 64)
    Z, h, H0 = rough_lake(rng, x)
    if opts["bc"] == "transmissive":      # open ends over water: the lake must reach them
        Z[:3] = Z[-3:] = H0 - 0.5
        h = np.maximum(H0 - Z, 0.0)
    if opts.get("banks") is False:        # no dry banks: a lake at rest only where all is wet,
        Z = np.minimum(Z, H0 - 0.05)      # as on the lattice (which warns on emerged beds)
        h = H0 - Z
    sim = sphsw_ti.Simulation(DOMAIN, positions=x, topography=Z, h0=h, friction=friction,
                              specialize=(), **opts)
    sim.run(1e9, max_steps=10_000)
    assert sim.steps == 10_000
    assert_at_rest(sim, H0)


@pytest.mark.heavy
@pytest.mark.parametrize("bc", ["wall", ("transmissive", {"discharge": 0.3})])
def test_mass_to_round_off_on_random_particles(bc):
    """A wet/dry dam break over a rough bed on a ratio-3 set: the mass balance closes to
    1e-14 of the water (open ends booked in the kernels), the depth stays >= 0."""
    rng = np.random.default_rng(5)
    x = ratio_set(rng, 200)
    Z = 0.3 * np.sin(1.3 * x) + 0.05 * rng.uniform(-1, 1, x.size) + 0.6 * (x > 7)
    h = np.maximum(np.where(x < 4, 1.2, 0.3) - Z, 0.0)
    for integrator in ("ssprk2", "hancock"):
        sim = sphsw_ti.Simulation(DOMAIN, positions=x, topography=Z, h0=h, bc=bc,
                                  integrator=integrator)
        for _ in range(4):
            sim.run(sim.t + 1.0)
            assert sim.mass_balance()["relative"] <= 1e-14
            assert sim.state()["h"].min() >= 0.0
        assert sim.steps > 500


def smooth_wave_errors(ns, make_kwargs, integrator="ssprk2"):
    """L1(h) at t = 0.15 of a smooth periodic wave over a cosine bed on [0, 1] against the
    lattice at n = 12800 (self-convergence)."""
    Z = lambda x: 0.1 * np.cos(2 * np.pi * x)                      # noqa: E731
    h0 = lambda x: 1.0 + 0.1 * np.sin(2 * np.pi * x) - Z(x)        # noqa: E731
    common = dict(topography=Z, h0=h0, hu0=0.2, bc="periodic", order=2, integrator=integrator)
    ref = sphsw_ti.Simulation((0.0, 1.0), 12800, **common).run(0.15).state()
    errors = []
    for n in ns:
        sim = sphsw_ti.Simulation((0.0, 1.0), **make_kwargs(n), **common).run(0.15)
        st = sim.state()
        href = np.interp(st["x"], ref["x"], ref["h"], period=1.0)
        errors.append(float(np.sum(sim.weights * np.abs(st["h"] - href))))
    return np.array(errors)


@pytest.mark.heavy
def test_second_order_on_graded_particles():
    """Spacing ratio 4 across the domain (resolution 1 .. 4, smooth and periodic): order >= 1.8
    from n = 100 to 800 (measured 1.99, 1.99, 2.01; SSP-RK2) and on a +-40 % jittered lattice
    (measured 2.05, 1.95, 2.04: a finding, the random set keeps second order here)."""
    graded = smooth_wave_errors((100, 200, 400, 800), lambda n: dict(
        n=n, resolution=lambda x: 2.5 + 1.5 * np.cos(2 * np.pi * x)))
    assert np.all(np.log2(graded[:-1] / graded[1:]) >= 1.8), graded
    rng = np.random.default_rng(3)
    jitter = smooth_wave_errors((100, 200, 400, 800), lambda n: dict(
        positions=(np.arange(n) + 0.5 + rng.uniform(-0.4, 0.4, n)) / n))
    orders = np.log2(jitter[:-1] / jitter[1:])
    assert np.all(orders >= 1.8), (jitter, orders)


@pytest.mark.heavy
def test_stoker_on_graded_particles_within_1_2_of_the_lattice():
    """Stoker's dam break on particles graded 1 .. 4 (finest at the dam) at the same count:
    L1(h) at t = 3 within 1.2x the lattice's (measured 0.87x at n = 400, 0.89x at 800)."""
    from sphsw_ti import cases
    from sphsw_ti.io import runner
    case = cases.load(cases.find("stoker"))
    for n in (400, 800):
        lattice = runner.run_case(case, n=n)["errors"][-1]["L1"]
        graded = runner.run_case(dataclasses.replace(
            case, particles={"resolution": [[0.0, 1.0], [25.0, 4.0], [50.0, 1.0]]}),
            n=n)["errors"][-1]["L1"]
        assert graded <= 1.2 * lattice, (n, graded, lattice)


STOKER_TEXT = """description = "Stoker on particles"
problem = "dam_break"
t_end = 0.5
[parameters]
h_left = 2.0
h_right = 1.0
x_dam = 25.0
"""


@pytest.mark.parametrize("table, count", [
    ("positions = [1.0, 7.0, 12.0, 20.0, 24.0, 26.0, 31.0, 40.0, 44.0, 49.0]", 10),
    ("file = \"x.csv\"", 40),
    ("resolution = [[0.0, 1.0], [25.0, 4.0], [50.0, 1.0]]\n", 60),
])
def test_a_case_file_places_its_particles(tmp_path, table, count):
    """``[particles]`` in a case file: positions inline or from a CSV next to it (n follows),
    or a resolution table with n; the run's positions are those, its L1 weighted."""
    from sphsw_ti.io import cases, runner
    np.savetxt(tmp_path / "x.csv", np.sort(np.random.default_rng(1).uniform(0.5, 49.5, 40)))
    text = (STOKER_TEXT.replace("[parameters]", "n = 60\n[parameters]") if "resolution" in table
            else STOKER_TEXT) + "[particles]\n" + table
    (tmp_path / "c.toml").write_text(text)
    case = cases.load(tmp_path / "c.toml")
    assert case.n == count
    sim = case.simulation()
    x = sim.state()["x"]
    assert x.size == count and np.all(np.diff(x) > 0)
    if "resolution" in table:     # four times as dense at the dam as at the ends
        gaps = np.diff(x)
        assert gaps[len(gaps) // 2] < 0.4 * gaps[0]
    result = runner.run_case(case)
    assert np.isfinite(result["errors"][-1]["L1"])


@pytest.mark.parametrize("table, words", [
    ("positions = [1.0, 3.0, 2.0]", "increasing"),
    ("positions = [\"a\"]", "list of numbers"),
    ("file = \"missing.csv\"", "cannot read"),
    ("resolution = [[0.0]]", "resolution must be a table"),
    ("spacing = 2", "must hold one of"),
])
def test_a_bad_particles_table_is_named(tmp_path, table, words):
    from sphsw_ti.io import cases
    text = STOKER_TEXT if "positions" in table or "file" in table else STOKER_TEXT.replace(
        "[parameters]", "n = 60\n[parameters]")
    (tmp_path / "c.toml").write_text(text + "[particles]\n" + table)
    with pytest.raises(cases.CaseError, match=words):
        cases.load(tmp_path / "c.toml")


@pytest.mark.heavy
def test_an_ensemble_on_particles_gives_each_member_its_simulation_bits():
    """An ``Ensemble`` on one shared irregular set, one member on its own positions: each
    member's state, steps and mass balance are those of its ``Simulation`` run alone."""
    rng = np.random.default_rng(7)
    x, own = jittered(rng, 96), ratio_set(rng, 96)
    bump = lambda s: 0.4 * np.exp(-(s - 6.0) ** 2)
    members = [dict(topography=bump, h0=lambda s, hl=hl: np.where(s < 4.0, hl, 0.5))
               for hl in (1.0, 1.5)]
    members.append(dict(topography=bump, h0=lambda s: np.where(s < 4.0, 1.2, 0.0), positions=own))
    ens = sphsw_ti.Ensemble(members, domain=DOMAIN, positions=x)
    ens.run(0.5)
    st = ens.state()
    assert st["x"].shape == (3, 96) and np.array_equal(st["x"][2], own)
    for k, member in enumerate(members):
        kw = dict(member)
        sim = sphsw_ti.Simulation(DOMAIN, positions=kw.pop("positions", x), **kw)
        sim.run(0.5)
        alone = sim.state()
        assert np.array_equal(alone["h"], st["h"][k]) and np.array_equal(alone["hu"], st["hu"][k])
        assert alone["steps"] == st["steps"][k]
        assert ens.mass()[k] == sim.mass()
        assert abs(ens.mass_balance()[k]["residual"]) <= 1e-14 * sim.mass()


def test_an_ensemble_member_of_other_positions_is_refused_by_name():
    x = jittered(np.random.default_rng(7), 96)
    with pytest.raises(ValueError, match="member 1: positions must hold n=96"):
        sphsw_ti.Ensemble([{}, dict(positions=x[:50])], domain=DOMAIN, positions=x)
    with pytest.raises(ValueError, match="member 0: .*increasing"):
        sphsw_ti.Ensemble([dict(positions=x[::-1])], domain=DOMAIN, n=96)


@pytest.mark.heavy
def test_a_sweep_of_a_case_on_particles_matches_its_single_run(tmp_path):
    """``sphsw sweep`` of a case with ``[particles]``: the members run on its particles, and
    the member at the case's parameters has the single run's L1 and steps."""
    from sphsw_ti.io import cases, runner
    from sphsw_ti.study import sweep as study
    text = STOKER_TEXT.replace("[parameters]", "n = 120\n[parameters]")
    (tmp_path / "c.toml").write_text(text + "[particles]\nresolution = [[0.0, 1.0], [25.0, 4.0], [50.0, 1.0]]\n")
    case = cases.load(tmp_path / "c.toml")
    points = study.design([study.parse_param("h_left=1.5:2.5:3")])
    out = study.run_sweep(case, points)
    single = runner.run_case(case)
    row = out["rows"][1]
    assert row["L1"] == single["errors"][-1]["L1"] and row["steps"] == single["steps"]
