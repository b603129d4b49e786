"""Mass conservation, positivity and the flat-bottom limit."""
import numpy as np
import pytest

import sphsw_ti
from sphsw_ti.scheme.fluxes import FLUXES
from sphsw_ti.stepping.integrators import STAGE_WEIGHTS

# Relative mass changes, bounds ~10x the largest measured (f64, CPU, 2026-12-13): the dam
# breaks 7.1e-16 (pairwise rows), step rejection 1.8e-16, Thacker at order 2 5.0e-16, the
# Thacker bowl at order 1 1.7e-16 and the thin film 3.0e-16 (nothing clipped in either).
MASS = 5e-15


def ritter_on_topography(x):
    return 0.2 * np.exp(-((x - 35.0) / 3.0) ** 2) + 0.002 * x   # a bump and a gentle slope


def dam_break_conserves_mass(flux, integrator, order, topography):
    sim = sphsw_ti.Simulation((0.0, 50.0), 400, topography=topography,
                              h0=lambda x: np.where(x < 20.0, 1.0, 0.0), bc="wall",
                              flux=flux, integrator=integrator, cfl=0.9, order=order,
                              kappa=3.0 if order == 1 else 2.0)
    m0 = sim.mass()
    for t in (2.0, 6.0, 15.0):        # the front reaches the far wall and reflects
        sim.run(t)
        st = sim.state()
        assert abs(sim.mass() - m0) / m0 <= MASS
        assert st["h"].min() >= 0.0
        assert np.all(np.isfinite(st["h"])) and np.all(np.isfinite(st["hu"]))


# A pairwise covering array of integrator x flux x order x topography (flat bed, or a bump on
# a slope with dry banks): every pair of values occurs in a row; the full product is slow.
DAM_PAIRWISE = [
    ("euler", "hll", 1, 0.0),
    ("euler", "rusanov", 2, ritter_on_topography),
    ("ssprk2", "hll", 2, ritter_on_topography),
    ("ssprk2", "rusanov", 1, 0.0),
    ("ssprk3", "hll", 1, ritter_on_topography),
    ("ssprk3", "rusanov", 2, 0.0),
]


@pytest.mark.heavy
@pytest.mark.parametrize("integrator, flux, order, topography", DAM_PAIRWISE)
def test_mass_conserved_dam_break_onto_dry_bed(flux, integrator, order, topography):
    dam_break_conserves_mass(flux, integrator, order, topography)


@pytest.mark.slow
@pytest.mark.parametrize("topography", [0.0, ritter_on_topography])
@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("integrator", sorted(STAGE_WEIGHTS))
@pytest.mark.parametrize("flux", sorted(FLUXES))
def test_mass_conserved_dam_break_onto_dry_bed_every_combination(flux, integrator, order,
                                                                 topography):
    """The full product (at order 2 over the slope: the dry banks at the default order)."""
    dam_break_conserves_mass(flux, integrator, order, topography)


# t_clip: by then the run without rejection has clipped (measured: t = 5, 0.5); run on to
# t = 15 at kappa = 2 it took 555,000 steps (20 s): clipped states are fast, dt collapses.
# Without banks at kappa = 3 (clipped by t = 0.5 before) the tall-bottom pair-fraction bound
# alone now keeps every stage positive: no clip up to t = 15 even without rejection.
@pytest.mark.heavy
@pytest.mark.parametrize("kappa, banks, t_clip", [(3.0, True, 6.0), (2.0, True, 1.0)])
def test_step_rejection_keeps_every_stage_positive(kappa, banks, t_clip):
    """dt comes from the wave speed at the start of a step; a particle wetted in the first
    stage can be far faster, and the next stage's Euler step then breaks dt lambda sum_k c_k
    <= 1. Without step rejection (max_retries = 0) Rusanov clips h < 0 at the dry front and
    gains mass (measured 2e-7 to 9e-7 of m0 with SSP-RK3); with it nothing is clipped and mass is conserved to
    round-off. (The counter sums clips of every stage at weight 1, while a clip in an
    intermediate stage reaches the step's result scaled by the later stages' weights, so the
    counter matches the drift only where clipping happens in the last stage.)"""
    sim = sphsw_ti.Simulation((0.0, 50.0), 400, topography=ritter_on_topography,
                              h0=lambda x: np.where(x < 20.0, 1.0, 0.0), bc="wall",
                              flux="rusanov", integrator="ssprk3", cfl=0.9, order=1, kappa=kappa,
                              banks=banks)
    m0 = sim.mass()
    sim.max_retries = 0
    sim.run(t_clip)
    added = sim.clipped_mass
    assert added > 0.0 and sim.rejections == 0
    assert sim.mass() - m0 > 1e-8 * m0
    sim.max_retries = 16
    sim.reset()
    sim.run(15.0)
    assert sim.rejections > 0
    assert sim.clipped_mass == 0.0 and sim.state()["h"].min() >= 0.0
    assert abs(sim.mass() - m0) <= MASS * m0


def clipping_explains_drift(sim, m0):
    """Mass changes only by what the h >= 0 clip added (to round-off)."""
    added = sim.clipped_mass
    return abs(sim.mass() - m0 - added) <= MASS * m0


@pytest.mark.heavy
@pytest.mark.parametrize("flux, integrator", [("hll", "ssprk2"), ("rusanov", "ssprk3")])
def test_thacker_second_order_conserves_mass_exactly(flux, integrator):
    # rusanov + ssprk3 drifted 1.8e-2 (all clipping) before step rejection
    case = sphsw_ti.cases.load(sphsw_ti.cases.find("thacker")).with_options(
        order=2, kappa=2.0, limiter="mc", flux=flux, integrator=integrator)
    sim = case.simulation(200)
    m0 = sim.mass()
    sim.run(case.t_end)
    assert sim.state()["h"].min() >= 0.0
    assert abs(sim.mass() - m0) <= MASS * m0


def test_thacker_bowl_positive_finite_conservative():
    # Moving shorelines over emerged topography: the first-order scheme clipped h < 0 at the
    # shoreline (scheme.md §4 "dry areas", drift up to 1e-8) before step rejection; now nothing
    # is clipped and the drift is round-off (measured 1.7e-16; the bound was 1e-8).
    sim = sphsw_ti.cases.load(sphsw_ti.cases.find("thacker")).simulation(200)
    m0 = sim.mass()
    for k in range(1, 9):
        sim.run(k * 0.25)
        st = sim.state()
        assert st["h"].min() >= 0.0 and np.all(np.isfinite(st["hu"]))
        assert sim.mass_drift() <= MASS
        assert clipping_explains_drift(sim, m0)


def test_thin_film_and_dry_bed_stay_finite():
    sim = sphsw_ti.Simulation((0.0, 10.0), 200, topography=lambda x: 0.3 * np.sin(x),
                              h0=lambda x: np.where(x < 3.0, 0.5, 1e-10), hu0=1e-11, bc="wall")
    sim.run(5.0)
    st = sim.state()
    assert st["h"].min() >= 0.0
    assert np.all(np.isfinite(st["h"])) and np.all(np.isfinite(st["hu"]))
    assert sim.mass_drift() <= MASS           # measured 3.0e-16 (the bound was 1e-7)
    assert clipping_explains_drift(sim, sim.initial_mass)


@pytest.mark.heavy
def test_flat_bottom_source_is_zero_and_specialization_is_exact():
    """Z constant: X == 1, the source vanishes exactly; the compiled-away path gives the same bits."""
    h0 = lambda x: 1.0 + 0.5 * np.exp(-(x - 4.0) ** 2)
    runs = []
    for topography, specialize in ((0.0, True), (0.0, False), (-3.7, False), (12.5, True)):
        sim = sphsw_ti.Simulation((0.0, 10.0), 200, topography=topography, h0=h0, hu0=0.3,
                                  bc="periodic", specialize=specialize)
        sim.run(1.5)
        runs.append(sim.state())
    for st in runs[1:]:
        assert np.array_equal(st["h"], runs[0]["h"]) and np.array_equal(st["hu"], runs[0]["hu"])


def hll_numpy(HL, uL, HR, uR, g):
    cL, cR = np.sqrt(g * HL), np.sqrt(g * HR)
    sL, sR = np.minimum(uL - cL, uR - cR), np.maximum(uL + cL, uR + cR)
    fL = np.array([HL * uL, HL * uL**2 + 0.5 * g * HL**2])
    fR = np.array([HR * uR, HR * uR**2 + 0.5 * g * HR**2])
    UL, UR = np.array([HL, HL * uL]), np.array([HR, HR * uR])
    mid = (sR * fL - sL * fR + sL * sR * (UR - UL)) / (sR - sL)
    return np.where(sL >= 0, fL, np.where(sR <= 0, fR, mid))


def test_flat_bottom_matches_an_independent_numpy_sph_fv_scheme():
    """On a flat bed the hybrid scheme is sum_k c_k (F_{i,i+k} - F_{i-k,i}) of the flat system."""
    n, g, dt = 120, 9.81, 2e-3
    sim = sphsw_ti.Simulation((0.0, 6.0), n, h0=lambda x: 1.0 + 0.3 * np.sin(x), hu0=0.2,
                              bc="periodic", integrator="euler", dt=dt, kernel="wendland_c2",
                              kappa=4.0, order=1)
    c = np.array(sim.gradient.coefficients)
    st = sim.state()
    h, hu = st["h"], st["hu"]
    for _ in range(20):
        u = hu / h
        rate = np.zeros((2, n))
        for k, ck in enumerate(c, start=1):
            right = hll_numpy(h, u, np.roll(h, -k), np.roll(u, -k), g)
            left = hll_numpy(np.roll(h, k), np.roll(u, k), h, u, g)
            rate -= ck * (right - left)
        h, hu = h + dt * rate[0], hu + dt * rate[1]
    sim.run(20 * dt + 1e-15, max_steps=20)
    st = sim.state()
    assert st["steps"] == 20
    # measured 2.2e-16 and 3.3e-16
    assert np.max(np.abs(st["h"] - h)) < 3e-15 and np.max(np.abs(st["hu"] - hu)) < 3e-15
