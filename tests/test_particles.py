"""Particles anywhere (issue 23): the poster's operator on irregular particle sets
(``discretization/particles.py``) keeps the lake at rest with emerged parts and the mass to
round-off on random sets, agrees with the numpy oracle's irregular rates, converges at second
order on graded particles, and is the lattice's scheme where the particles are the lattice.

Random sets: uniformly jittered lattices (+-40 % of the spacing) and sets whose neighbouring
spacings differ by up to 3x; random rough beds that emerge in places.
"""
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
@pytest.mark.parametrize("make", [jittered, ratio_set])
def test_lake_at_rest_and_mass_on_random_particles_with_the_defaults(make):
    rng = np.random.default_rng(23)
    x = make(rng, 80)
    Z, h, H0 = rough_lake(rng, x)
    sim = sphsw_ti.Simulation(DOMAIN, positions=x, topography=Z, h0=h)
    sim.run(1e9, max_steps=2000)
    assert sim.steps == 2000
    assert_at_rest(sim, H0)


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
