"""Properties of rain and infiltration over random scenes (issue 25): every integrator, both
``specialize`` values.

One family of scenes: a random bed, a left wall and a transmissive right end, a random rain
table in time (``RAIN_ROWS`` rows, random switch times and rates, per-particle profiles) and a
random infiltration rate, some draining all the water. Every scene of a test shares the compiled
solvers (the table length, the ends and the sources are compile-time; the values are data).

- no NaN, ``h >= 0``, and the wet-only path (``specialize=True``) the general path's bits, with
  infiltration draining the water inside a step (MUSCL–Hancock's half-step prediction used to
  divide by the drained depth there);
- the rain booked equals the table's exact integral over ``[0, t_end]`` (a step straddling a
  switch rains the table's average over the step), and the mass balance closes to round-off.
"""
import gc

import numpy as np
import pytest

import sphsw_ti

INTEGRATORS = ("euler", "ssprk2", "ssprk3", "hancock")
RAIN_ROWS = 4
L, N = 10.0, 60
BC = ("wall", "transmissive")


def bed(rng, x):
    """A smooth random bed: three sines of random amplitude, wavelength and phase, >= 0."""
    Z = sum(rng.uniform(0.0, 0.08) * np.sin(2 * np.pi * x / rng.uniform(1.0, 8.0)
                                            + rng.uniform(0, 2 * np.pi)) for _ in range(3))
    return Z - Z.min()


def rain_table(rng, x, t_end):
    """``RAIN_ROWS`` rows with random switch times around ``[0, t_end]`` (the first may be
    before 0 or after it: zero rain before), each a random uniform or sloping profile."""
    times = np.sort(rng.uniform(-0.2 * t_end, t_end, RAIN_ROWS))
    scale = 10.0 ** rng.uniform(-3, -1)
    rates = [rng.uniform(0.0, scale) * (1.0 + rng.uniform(-1, 1) * x / L) for _ in times]
    return {"times": [float(t) for t in times], "rates": rates}


def table_integral(rain, x, t_end, dx):
    """``dx sum_i int_0^t_end R(x_i, t) dt`` of a piecewise-constant table: row ``k`` holds on
    ``[t_k, t_{k+1})``, the last one after ``t_last``, zero before ``t_0``."""
    times = list(rain["times"]) + [np.inf]
    total = 0.0
    for k, rate in enumerate(rain["rates"]):
        span = max(0.0, min(t_end, times[k + 1]) - max(0.0, times[k]))
        total += span * float(np.sum(rate))
    return total * dx


def scene(rng, wet, drain):
    """``(kwargs, t_end)`` of a random scene: wet everywhere (``wet``) or with dry ground above a
    lake; infiltration over ``t_end`` would remove ``10^U(-1, drain)`` times the mean depth."""
    x = (np.arange(N) + 0.5) * L / N
    Z = bed(rng, x)
    if wet:
        h0 = Z.max() + 10.0 ** rng.uniform(-3, -0.5) - Z
    else:
        Z = Z + 0.3 * np.exp(-((x - rng.uniform(3, 7)) / 0.8) ** 2)
        h0 = np.maximum(np.quantile(Z, rng.uniform(0.3, 0.7)) - Z, 0.0)
    t_end = float(rng.uniform(0.3, 1.5))
    infiltration = float(h0.mean() / t_end * 10.0 ** rng.uniform(-1, drain))
    return dict(topography=Z, h0=h0, rain=rain_table(rng, x, t_end), infiltration=infiltration,
                bc=BC), t_end


def run(kw, t_end, **options):
    """The run's state, its specializations at the end, rain booked and mass balance; the
    simulation is dropped, so the next one reuses its fields and compiled solvers."""
    sim = sphsw_ti.Simulation((0.0, L), N, **kw, **options)
    sim.run(t_end)
    out = dict(state=sim.state(), specialized=sim.specialized, x=sim.x, dx=sim.dx,
               rain=sim.source_volumes()["rain"], balance=sim.mass_balance())
    del sim
    gc.collect()
    return out


@pytest.mark.heavy
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_draining_infiltration_is_finite_positive_and_specialize_gives_the_same_bits(integrator):
    rng = np.random.default_rng(2500 + INTEGRATORS.index(integrator))
    drained = 0
    for _ in range(6):
        kw, t_end = scene(rng, wet=True, drain=2)
        states = {}
        for specialize in (True, False):
            out = run(kw, t_end, integrator=integrator, specialize=specialize)
            st = out["state"]
            assert np.all(np.isfinite(st["h"])) and np.all(np.isfinite(st["hu"])), \
                (integrator, specialize, kw["infiltration"], t_end)
            assert st["h"].min() >= 0.0
            states[specialize] = st
            if specialize:          # a particle drained to the shore depth: the general path
                drained += "wet" not in out["specialized"]
        for key in ("h", "hu"):
            assert np.array_equal(states[True][key], states[False][key]), (integrator, key)
        assert states[True]["steps"] == states[False]["steps"]
    assert drained >= 2         # the family holds scenes drained (nearly) dry, not only thinned


@pytest.mark.heavy        # 14-55 s each: a solver per seeded scene and integrator
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_rain_booked_is_the_table_integral_and_the_mass_balance_closes(integrator):
    rng = np.random.default_rng(2510 + INTEGRATORS.index(integrator))
    worst_rain = worst_mass = through = 0.0
    for k in range(6):
        kw, t_end = scene(rng, wet=k % 2 == 0, drain=0)    # water left to reach the open end
        out = run(kw, t_end, integrator=integrator)
        exact = table_integral(kw["rain"], out["x"], t_end, out["dx"])
        worst_rain = max(worst_rain, abs(out["rain"] - exact) / exact)
        balance = out["balance"]
        worst_mass = max(worst_mass, balance["relative"])
        through += balance["outflow"] + balance["inflow"]
    # measured: rain 2e-15 .. 3.4e-14, mass 1.5e-16 .. 1.2e-15 (before: rain 0.026 .. 0.26 off,
    # MUSCL–Hancock's mass 2.6e-5: its booking's predictor rained the previous step's row)
    assert worst_rain <= 1e-12, (integrator, worst_rain)
    assert worst_mass <= 1e-12, (integrator, worst_mass)
    assert through > 0.0             # the open end took part
