"""The plane (issue 24, first piece): the 1D rest balance along each axis of a Cartesian
lattice. Lake at rest with islands, mass, symmetry, and the 1D solver's bits on y-invariant
scenes."""
import numpy as np
import pytest

import sphsw_ti
from sphsw_ti.plane import Simulation2D

DOMAIN = ((0.0, 2.0), (0.0, 1.5))


def rough_bed_with_islands(rng, shape, H0=1.0):
    """A random rough bed (uniform noise plus smooth hills) that emerges above ``H0`` in
    places, and the lake at rest over it."""
    nx, ny = shape
    X, Y = np.meshgrid((np.arange(nx) + 0.5) / nx, (np.arange(ny) + 0.5) / ny, indexing="ij")
    Z = rng.uniform(0.0, 0.5, shape)
    for _ in range(3):
        cx, cy, r = rng.uniform(0.1, 0.9), rng.uniform(0.1, 0.9), rng.uniform(0.08, 0.2)
        Z += 1.0 * np.exp(-((X - cx) ** 2 + (Y - cy) ** 2) / r ** 2)
    return Z, np.maximum(H0 - Z, 0.0)


def assert_at_rest(sim, Z, H0, tol=1e-13):
    st = sim.state()
    wet = st["h"] > 0
    assert 0 < (~wet).sum() < wet.sum()            # islands, and water around them
    assert np.abs(st["h"][wet] + Z[wet] - H0).max() <= tol * H0
    assert np.abs(st["hu"]).max() <= tol * H0 and np.abs(st["hv"]).max() <= tol * H0
    assert abs(sim.mass_balance()["residual"]) <= 1e-14 * sim.initial_mass


@pytest.mark.parametrize("order, bc", [(1, "wall"), (2, {"left": "periodic", "right": "periodic"})])
def test_lake_at_rest_with_islands_over_a_random_rough_bed(order, bc):
    rng = np.random.default_rng(10 + order)
    Z, h = rough_bed_with_islands(rng, (30, 22))
    sim = Simulation2D(DOMAIN, (30, 22), topography=Z, h0=h, order=order, bc=bc)
    sim.run(1e9, max_steps=1000)
    assert sim.steps == 1000
    assert_at_rest(sim, Z, 1.0)


@pytest.mark.heavy
@pytest.mark.parametrize("order, integrator, flux", [(1, "euler", "hll"), (2, "ssprk2", "hll"),
                                                     (2, "ssprk3", "rusanov")])
def test_lake_at_rest_with_islands_for_ten_thousand_steps(order, integrator, flux):
    rng = np.random.default_rng(20 + order)
    Z, h = rough_bed_with_islands(rng, (24, 20))
    sim = Simulation2D(DOMAIN, (24, 20), topography=Z, h0=h, order=order,
                       integrator=integrator, flux=flux)
    sim.run(1e9, max_steps=10_000)
    assert_at_rest(sim, Z, 1.0)


def test_a_symmetric_dam_break_stays_symmetric_and_keeps_its_mass():
    """A circular dam break over a centred bump onto a dry ring: the lattice's mirror and 90°
    symmetries to round-off, the mass to round-off, h >= 0."""
    bump = lambda x, y: 0.3 * np.exp(-(x ** 2 + y ** 2) / 0.1)          # noqa: E731
    h0 = lambda x, y: np.where(x ** 2 + y ** 2 < 0.3, 1.0, 0.1) * (np.abs(x) + np.abs(y) < 1.6)  # noqa: E731
    sim = Simulation2D(((-1.0, 1.0), (-1.0, 1.0)), (40, 40), topography=bump, h0=h0)
    assert (sim.state()["h"] == 0).sum() > 0          # dry corners to start with
    sim.run(0.3)
    st = sim.state()
    h = st["h"]
    assert h.min() >= 0.0
    for image in (h[::-1, :], h[:, ::-1], h.T):
        assert np.abs(h - image).max() <= 1e-14
    assert np.abs(st["hu"] - st["hv"].T).max() <= 1e-14
    assert abs(sim.mass_balance()["residual"]) <= 1e-14 * sim.initial_mass


@pytest.mark.parametrize("order", [1, 2])
def test_a_y_invariant_scene_gives_the_1d_solvers_bits(order):
    """At a fixed dt, a dam break over a bump that does not depend on y: every row the bits
    of the 1D ``Simulation`` (the 1D pair scheme runs along x, the y pairs cancel exactly)."""
    kw = dict(order=order, integrator="ssprk2", balance="rest", dt=0.004)
    bed = lambda x: 0.3 * np.exp(-(x - 6.0) ** 2)                      # noqa: E731
    dam = lambda x: np.where(x < 4.0, 1.5, 0.4)                        # noqa: E731
    plane = Simulation2D(((0.0, 10.0), (0.0, 1.0)), (200, 6), topography=lambda x, y: bed(x),
                         h0=lambda x, y: dam(x), **kw).run(1.0).state()
    line = sphsw_ti.Simulation((0.0, 10.0), 200, topography=bed, h0=dam, **kw).run(1.0).state()
    for j in range(6):
        assert np.array_equal(plane["h"][:, j], line["h"])
        assert np.array_equal(plane["hu"][:, j], line["hu"])
    assert np.all(plane["hv"] == 0.0)


@pytest.mark.parametrize("kwargs, words", [
    (dict(n=(20,)), "n must be a pair"),
    (dict(n=(20, 3)), "along y: n must be in"),
    (dict(domain=((0, 1), (2, 1))), "along y: domain"),
    (dict(bc={"left": "periodic"}), "left and right must both be periodic"),
    (dict(bc={"top": "transmissive"}), "bc\\['top'\\] must be one of"),
    (dict(bc={"north": "wall"}), "unknown side 'north'"),
    (dict(h0=-1.0), "h0 must be >= 0"),
    (dict(topography=np.zeros((3, 3))), "topography must be a number"),
    (dict(hu0=lambda x, y: 1 / 0), "hu0\\(x, y\\) raised ZeroDivisionError"),
    (dict(balance="moving"), "balance='moving' is not built in the plane yet"),
    (dict(integrator="hancock"), "integrator='hancock' is not built in the plane yet"),
])
def test_bad_input_is_refused_by_name(kwargs, words):
    args = dict(domain=((0.0, 1.0), (0.0, 1.0)), n=(20, 20))
    args.update(kwargs)
    with pytest.raises(ValueError, match=words):
        Simulation2D(args.pop("domain"), args.pop("n"), **args)
