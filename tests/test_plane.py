"""The plane (issue 24, first piece): the 1D rest balance along each axis of a Cartesian
lattice. Lake at rest with islands, mass, symmetry, and the 1D solver's bits on y-invariant
scenes."""
import math
import warnings

import numpy as np
import pytest

from conftest import check_thacker_on_vulkan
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


def assert_at_rest(sim, Z, H0, tol=1e-13, mass_tol=1e-14):
    st = sim.state()
    wet = st["h"] > 0
    assert 0 < (~wet).sum() < wet.sum()            # islands, and water around them
    assert np.abs(st["h"][wet] + Z[wet] - H0).max() <= tol * H0
    assert np.abs(st["hu"]).max() <= tol * H0 and np.abs(st["hv"]).max() <= tol * H0
    assert abs(sim.mass_balance()["residual"]) <= mass_tol * sim.initial_mass


@pytest.mark.parametrize("order, bc, diagonal", [
    (1, "wall", 0.0), (2, {"left": "periodic", "right": "periodic"}, 0.0),
    pytest.param(2, "wall", 1 / 3, marks=pytest.mark.heavy)])
def test_lake_at_rest_with_islands_over_a_random_rough_bed(order, bc, diagonal):
    rng = np.random.default_rng(10 + order)
    Z, h = rough_bed_with_islands(rng, (30, 22))
    sim = Simulation2D(DOMAIN, (30, 22), topography=Z, h0=h, order=order, bc=bc,
                       diagonal=diagonal)
    sim.run(1e9, max_steps=1000)
    assert sim.steps == 1000
    assert_at_rest(sim, Z, 1.0)


@pytest.mark.heavy
@pytest.mark.parametrize("order, integrator, flux, bc, diagonal", [
    (1, "euler", "hll", "wall", 0.0), (2, "ssprk2", "hll", "wall", 0.0),
    (2, "ssprk3", "rusanov", "wall", 0.0), (2, "hancock", "hll", "wall", 0.0),
    (2, "hancock", "rusanov", {"left": "periodic", "right": "periodic", "top": "transmissive"},
     1 / 3)])
def test_lake_at_rest_with_islands_for_ten_thousand_steps(order, integrator, flux, bc,
                                                          diagonal):
    """(MUSCL–Hancock: its predictor keeps H_x = H_y = u = v = 0, the wall ghosts'
    predictions mirror the edge's, a transmissive side's ghosts hold the lake.)"""
    rng = np.random.default_rng(20 + order)
    Z, h = rough_bed_with_islands(rng, (24, 20))
    sim = Simulation2D(DOMAIN, (24, 20), topography=Z, h0=h, order=order,
                       integrator=integrator, flux=flux, bc=bc, diagonal=diagonal)
    sim.run(1e9, max_steps=10_000)
    # an open side books 10^4 steps of round-off crossings (2.1e-14 of the mass measured)
    assert_at_rest(sim, Z, 1.0, mass_tol=1e-14 if bc == "wall" else 3e-14)


@pytest.mark.parametrize("diagonal, integrator", [
    (0.0, "ssprk2"), pytest.param(1 / 3, "ssprk2", marks=pytest.mark.heavy),
    pytest.param(0.0, "hancock", marks=pytest.mark.heavy),
    pytest.param(1 / 3, "hancock", marks=pytest.mark.heavy)])
def test_a_symmetric_dam_break_stays_symmetric_and_keeps_its_mass(diagonal, integrator):
    """A circular dam break over a centred bump onto dry corners: the lattice's mirror and 90°
    symmetries to round-off, the mass to round-off, h >= 0 (also with diagonal pairs, whose
    ghosts are the corners, and MUSCL–Hancock, whose predictor has cross terms)."""
    bump = lambda x, y: 0.3 * np.exp(-(x ** 2 + y ** 2) / 0.1)          # noqa: E731
    h0 = lambda x, y: np.where(x ** 2 + y ** 2 < 0.3, 1.0, 0.1) * (np.abs(x) + np.abs(y) < 1.6)  # noqa: E731
    sim = Simulation2D(((-1.0, 1.0), (-1.0, 1.0)), (40, 40), topography=bump, h0=h0,
                       diagonal=diagonal, integrator=integrator)
    assert (sim.state()["h"] == 0).sum() > 0          # dry corners to start with
    sim.run(0.3)
    st = sim.state()
    h = st["h"]
    assert h.min() >= 0.0
    for image in (h[::-1, :], h[:, ::-1], h.T):
        assert np.abs(h - image).max() <= 1e-14
    assert np.abs(st["hu"] - st["hv"].T).max() <= 1e-14
    assert abs(sim.mass_balance()["residual"]) <= 1e-14 * sim.initial_mass


def random_symmetric_scene(seed):
    """A seeded random scene with every symmetry of a square lattice: a rough bed and depths
    (films to deep water, dry patches) symmetric under both mirrors and the exchange of x and
    y, the same side all round (a discharge along +x / +y reversed on the far sides), and a
    random order, integrator, flux, kappa, share of diagonal pairs, friction and rain."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(8, 24))

    def symmetric(a):
        a = a + a[::-1]
        a = a + a[:, ::-1]
        return a + a.T
    Z = symmetric(rng.uniform(0, 1, (n, n)) * rng.choice([0.1, 1.0]))
    h = symmetric(np.maximum(rng.uniform(-0.5, 1.5, (n, n)), 0) * rng.choice([1e-3, 1.0, 3.0]))
    side = ["wall", "transmissive", {"height": 0.5}, {"discharge": 0.3}][rng.integers(4)]
    bc = dict.fromkeys(("left", "right", "bottom", "top"), side)
    if isinstance(side, dict) and "discharge" in side:
        bc["right"] = bc["top"] = {"discharge": -side["discharge"]}
    if rng.random() < 0.3:
        bc = "periodic"
    order = int(rng.integers(1, 3))
    integrator = str(rng.choice(["euler", "ssprk2", "ssprk3"]))
    if order == 2 and integrator == "euler":
        integrator = "hancock"
    kw = dict(topography=Z, h0=h, bc=bc, order=order, integrator=integrator,
              flux=str(rng.choice(["hll", "rusanov"])), kappa=float(rng.choice([2.0, 3.0])),
              diagonal=float(rng.choice([0.0, 0.3])))
    if rng.random() < 0.5:
        kw["friction"] = {"manning": 0.03}
    if rng.random() < 0.5:
        kw["rain"] = 0.02
    L = float(rng.uniform(0.5, 3))
    return ((-L, L), (-L, L)), (n, n), kw


@pytest.mark.parametrize("seed", [17] + [pytest.param(s, marks=pytest.mark.heavy)
                                         for s in (2, 5, 10, 1, 4, 7, 13)])
def test_random_symmetric_scenes_keep_every_symmetry_to_the_bit(seed):
    """The random symmetric family: after 200 steps both mirrors and the exchange of x and y
    hold to the bit, and the four sides book the same (the sum of each direction group is
    the same in either order; corners between two open sides take both orders of the sides'
    rules; the Hancock predictor adds its x and y terms first). Before, seed 5 (open corners,
    diagonal pairs) lost the exchange by 1.4e-4 in one step, seed 17 (MUSCL–Hancock,
    diagonal pairs) a mirror by 1.6e-3 after 40 steps, seed 10 the exchange by 2e-10."""
    domain, n, kw = random_symmetric_scene(seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)       # the sides' regimes
        sim = Simulation2D(domain, n, **kw).run(1e9, max_steps=200)
    st = sim.state()
    h, hu, hv = st["h"], st["hu"], st["hv"]
    assert np.array_equal(h, h[::-1]) and np.array_equal(hu, -hu[::-1])
    assert np.array_equal(hv, hv[::-1])
    assert np.array_equal(h, h[:, ::-1]) and np.array_equal(hv, -hv[:, ::-1])
    assert np.array_equal(h, h.T) and np.array_equal(hu, hv.T)
    booked = sim.mass_balance()
    sides = [booked[f"inflow_{s}"] for s in ("left", "right", "bottom", "top")]
    assert max(sides) - min(sides) <= 1e-13 * max(max(map(abs, sides)), 1e-300)
    assert_closed(booked)


@pytest.mark.parametrize("order, integrator", [pytest.param(1, "ssprk2", marks=pytest.mark.heavy),
                                               (2, "ssprk2"),
                                               pytest.param(2, "hancock", marks=pytest.mark.heavy)])
def test_a_y_invariant_scene_gives_the_1d_solvers_bits(order, integrator):
    """At a fixed dt, a dam break over a bump that does not depend on y: every row the bits
    of the 1D ``Simulation`` (the 1D pair scheme runs along x, the y pairs cancel exactly;
    MUSCL–Hancock's cross terms are exact zeros, so its predictor is the 1D one)."""
    kw = dict(order=order, integrator=integrator, balance="rest", dt=0.004)
    bed = lambda x: 0.3 * np.exp(-(x - 6.0) ** 2)                      # noqa: E731
    dam = lambda x: np.where(x < 4.0, 1.5, 0.4)                        # noqa: E731
    plane = Simulation2D(((0.0, 10.0), (0.0, 1.0)), (200, 6), topography=lambda x, y: bed(x),
                         h0=lambda x, y: dam(x), **kw).run(1.0).state()
    line = sphsw_ti.Simulation((0.0, 10.0), 200, topography=bed, h0=dam, **kw).run(1.0).state()
    for j in range(6):
        assert np.array_equal(plane["h"][:, j], line["h"])
        assert np.array_equal(plane["hu"][:, j], line["hu"])
    assert np.all(plane["hv"] == 0.0)


def cell_average(f, spacing, sub=8):
    """``f(x, y)`` averaged over the lattice cell around each point (``sub**2`` samples)."""
    offsets = (np.arange(sub) + 0.5) / sub - 0.5
    return lambda x, y: np.mean([f(x + a * spacing, y + b * spacing)
                                 for a in offsets for b in offsets], axis=0)


@pytest.mark.heavy
def test_a_dam_break_at_any_angle_to_the_lattice_has_the_same_error():
    """Stoker's dam break (h 2 -> 1) at 0, 30 and 45 degrees to the lattice (n = 100 on
    [-1, 1]^2, t = 0.1), its cells averaged at t = 0 and the rotated 1D solution averaged the
    same way: L1 over r < 0.5 within 10 % of the 0-degree one (measured 0.92x, 0.93x).
    Sampled at the cell centres instead, the 45-degree dam gives its diagonal cells one side
    (1.31x: the data's error, not the scheme's)."""
    from sphsw_ti.equations import exact
    errors = []
    for degrees in (0, 30, 45):
        c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
        h0 = cell_average(lambda x, y: np.where(x * c + y * s < 0.0, 2.0, 1.0), 0.02)
        st = Simulation2D(((-1.0, 1.0), (-1.0, 1.0)), (100, 100), h0=h0).run(0.1).state()
        h_exact = cell_average(lambda x, y: exact.dam_break(x * c + y * s, 0.1, 2.0, 1.0, 0.0)[0],
                               0.02)(st["x"], st["y"])
        disc = st["x"] ** 2 + st["y"] ** 2 < 0.25
        errors.append(np.abs(st["h"] - h_exact)[disc].mean())
    assert np.all(np.abs(np.array(errors) / errors[0] - 1.0) <= 0.1), errors


@pytest.mark.parametrize("kwargs, words", [
    (dict(n=(20,)), "n must be a pair"),
    (dict(n=(20, 3)), "along y: n must be in"),
    (dict(domain=((0, 1), (2, 1))), "along y: domain"),
    (dict(bc={"left": "periodic"}), "left and right must both be periodic"),
    (dict(bc={"top": "sideways"}), "bc \\(top\\) must be"),
    (dict(bc={"top": {"height": [(0, 1), (1, -2)]}}), "height must be > 0"),
    (dict(bc={"north": "wall"}), "unknown side 'north'"),
    (dict(h0=-1.0), "h0 must be >= 0"),
    (dict(topography=np.zeros((3, 3))), "topography must be a number"),
    (dict(hu0=lambda x, y: 1 / 0), "hu0\\(x, y\\) raised ZeroDivisionError"),
    (dict(balance="moving"), "balance='moving' is not built in the plane yet"),
    (dict(diagonal=1.0), "diagonal must be <= 0.9"),
    (dict(h0="1.0"), "h0 must be a number"),
    (dict(hv0=True), "hv0 must be a number"),
    (dict(topography=1e300), "topography must be within"),
    (dict(n=(10 ** 8, 10 ** 8)), "n=\\(100000000, 100000000\\) needs about"),
    (dict(mask=np.zeros((3, 3), bool)), "mask must be a callable"),
    (dict(mask=lambda x, y: x * 2.5), "got values other than booleans or 0/1"),
    (dict(mask=True), "mask makes every particle solid"),
    (dict(mask="no/such/image.png"), "mask: no image file"),
    (dict(mask=lambda x, y: x > 0.5, kappa=3.0), "mask needs pairs to the nearest neighbours"),
    (dict(bc={"left": {"discharge": 1e300}}), r"bc \(left\) discharge must be within"),
    (dict(bc={"top": {"height": [(0.0, 1.0), (1.0, 1e200)]}}), r"bc \(top\) height must be within"),
])
def test_bad_input_is_refused_by_name(kwargs, words):
    args = dict(domain=((0.0, 1.0), (0.0, 1.0)), n=(20, 20))
    args.update(kwargs)
    with pytest.raises(ValueError, match=words):
        Simulation2D(args.pop("domain"), args.pop("n"), **args)


FUZZ_VALUES = [None, "x", -1, 0, 1e308, float("nan"), float("inf"), [1, 2], {"a": 1}, (0.1,),
               np.zeros((3, 3)), True, 1j, [[0, 1], [1, 0]], "transmissive",
               {"discharge": "nope"}, {"discharge": 0.1, "segment": [float("nan"), 1]},
               {"height": 0.3, "segment": (0.2, 0.4, 0.5)}, {"height": -1}, {"discharge": 1e300}]
FUZZ_KEYS = ["domain", "n", "topography", "h0", "hu0", "hv0", "bc", "mask", "friction", "rain",
             "infiltration", "far_field", "diagonal", "order", "flux", "limiter", "integrator",
             "cfl", "dt", "kappa", "g", "dtype", "banks", "bc_base"]


@pytest.mark.heavy
def test_any_typed_value_of_any_keyword_is_refused_by_name_or_runs_finite():
    """Every keyword of ``Simulation2D`` given each of 20 odd values (types, NaN, Inf, huge,
    negative, malformed sides): a ``ValueError`` (the parameter's own message), or a scene
    whose 3 steps stay finite; never another exception. It found a discharge of 1e300 at a
    side accepted through the API (its fluxes overflowed to NaN; case files refused it)."""
    odd = []
    for key in FUZZ_KEYS:
        for value in FUZZ_VALUES:
            kw = {"domain": ((0, 1), (0, 1)), "n": (8, 8), key: value}
            try:
                sim = Simulation2D(kw.pop("domain"), kw.pop("n"), **kw).run(0.01, max_steps=3)
            except ValueError:
                continue
            except Exception as exc:          # what the test is for
                odd.append((key, repr(value)[:40], f"{type(exc).__name__}: {exc}"))
                continue
            if not all(np.all(np.isfinite(v)) for v in sim.state().values()
                       if isinstance(v, np.ndarray)):
                odd.append((key, repr(value)[:40], "a non-finite state"))
    assert odd == []


def test_an_oversized_obstacle_image_and_a_time_behind_are_refused(tmp_path):
    """An image of more than 4096 x 4096 pixels is refused from its header (not decoded); a
    run to a time before the current one raises, naming ``t_end``, as in 1D."""
    from PIL import Image
    Image.new("L", (4097, 4097), 255).save(tmp_path / "big.png")
    with pytest.raises(ValueError, match=r"4097 x 4097 pixels; an obstacle image may have at most"):
        Simulation2D(((0.0, 1.0), (0.0, 1.0)), (8, 8), mask=tmp_path / "big.png")
    sim = Simulation2D(((0.0, 1.0), (0.0, 1.0)), (8, 8)).run(0.01)
    with pytest.raises(ValueError, match=r"t_end must be >= the current time"):
        sim.run(0.005)
    assert sim.run(0.01).t == 0.01


@pytest.mark.parametrize("which", ["thacker_paraboloid", "thacker_planar_paraboloid"])
def test_thackers_solutions_solve_the_equations(which):
    """The exact solutions (``exact.thacker_paraboloid``, ``exact.thacker_planar_paraboloid``):
    their PDE residuals by central differences at wet points, their volume constant in time,
    and their shoreline (``*_shore``) where their depth ends."""
    from sphsw_ti.equations import exact
    g, e, t = 9.81, 1e-5, 0.37
    X, Y = np.meshgrid(np.linspace(1.8, 2.4, 9), np.linspace(1.8, 2.4, 9), indexing="ij")
    f, shore = getattr(exact, which), getattr(exact, which + "_shore")
    h, hu, hv = f(X, Y, t)
    assert h.min() > 0.0
    d_t = (f(X, Y, t + e)[0] - f(X, Y, t - e)[0]) / (2 * e)
    d_x = (f(X + e, Y, t)[1] - f(X - e, Y, t)[1]) / (2 * e)
    d_y = (f(X, Y + e, t)[2] - f(X, Y - e, t)[2]) / (2 * e)
    assert np.abs(d_t + d_x + d_y).max() < 1e-9

    def flux(x, y, a, b):         # the momentum a's flux along b: hu_a hu_b / h (+ g h^2 / 2)
        q = f(x, y, t)
        return q[a] * q[b] / q[0] + (0.5 * g * q[0] ** 2 if a == b else 0.0)
    Z = exact.thacker_paraboloid_topography
    for a, (sx, sy) in ((1, (e, 0.0)), (2, (0.0, e))):
        momentum = ((f(X, Y, t + e)[a] - f(X, Y, t - e)[a]) / (2 * e)
                    + (flux(X + e, Y, a, 1) - flux(X - e, Y, a, 1)) / (2 * e)
                    + (flux(X, Y + e, a, 2) - flux(X, Y - e, a, 2)) / (2 * e)
                    + g * h * (Z(X + sx, Y + sy) - Z(X - sx, Y - sy)) / (2 * e))
        assert np.abs(momentum).max() < 1e-9, a
    grid = np.meshgrid(np.linspace(0, 4, 801), np.linspace(0, 4, 801), indexing="ij")
    volumes = [f(*grid, s)[0].sum() for s in (0.0, 0.5, 1.0)]
    assert max(volumes) - min(volumes) < 1e-6 * volumes[0]
    for s in (0.3, 1.1):
        depth, distance = f(*grid, s)[0], shore(*grid, s)
        assert np.all((depth > 1e-12) <= (distance < 1e-12))
        assert np.all(depth[distance < -0.02] > 0.0)


@pytest.mark.heavy
@pytest.mark.parametrize("which, fraction, low", [
    ("thacker_paraboloid", 0.25, (1.5, 1.5)),             # measured 1.52, 1.86
    ("thacker_planar_paraboloid", 1.0, (1.5, 1.5)),       # measured 1.60, 1.67
    ("thacker_planar_paraboloid", 0.25, (1.3, 1.5)),      # measured 1.39, 1.59
])
def test_thackers_paraboloids_converge(which, fraction, low):
    """Both of Thacker's oscillations (the problems of ``io.plane_problems``) at n = 50, 100,
    200: the L1(h) orders, the mass to round-off, and the computed shoreline (``h > 1e-3 max
    h``) within two spacings of the exact one at n = 100 and 200 (``runner.shoreline_offset``:
    measured at most 1.58)."""
    from sphsw_ti.io import plane_problems
    from sphsw_ti.io.runner import shoreline_offset
    setup = plane_problems.PROBLEMS[which]()
    t_end = fraction * setup.t_end
    errors = []
    for n in (50, 100, 200):
        sim = Simulation2D(setup.domain, (n, n), **setup.scene()).run(t_end)
        st = sim.state()
        errors.append(np.abs(st["h"] - setup.exact(st["x"], st["y"], t_end)[0]).mean())
        assert abs(sim.mass_balance()["residual"]) <= 1e-14 * sim.initial_mass
        if n > 50:
            offset = shoreline_offset(st["h"], setup.shore(st["x"], st["y"], t_end), sim.dx)
            assert offset <= 2.0, (n, offset)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders >= np.array(low)), (errors, orders)


@pytest.mark.heavy
@pytest.mark.vulkan
@pytest.mark.subprocess
def test_the_plane_runs_on_vulkan_as_on_the_cpu(tmp_path):
    """Thacker's paraboloid on lavapipe: the CPU's steps, its state to round-off (measured
    1.5e-16 relative in L1), the mass to round-off."""
    check_thacker_on_vulkan(tmp_path, 'where = {"n": (60, 60)}', {"n": (60, 60)})


def test_the_plane_picture_shows_water_where_it_is_wet(tmp_path):
    """The matplotlib picture of Thacker's bowl: a PNG with the water's colours inside the
    shoreline and the ground colour outside it, and the section below."""
    import matplotlib.image as mpimg
    from sphsw_ti.equations import exact
    from sphsw_ti.viz.plane_plots import save_plane_figure
    from sphsw_ti.viz.render import GROUND
    sim = Simulation2D(((0.0, 4.0), (0.0, 4.0)), (40, 40),
                       topography=exact.thacker_paraboloid_topography,
                       h0=lambda x, y: exact.thacker_paraboloid(x, y, 0.0)[0])
    path = save_plane_figure(sim.run(0.2).state(), tmp_path / "bowl.png", title="bowl")
    img = mpimg.imread(path)[..., :3]
    assert img.shape[0] > 500 and img.shape[1] > 500
    ground = np.all(np.abs(img - np.array(GROUND)) < 0.02, axis=-1)
    blue = (img[..., 2] > img[..., 0] + 0.15)
    assert ground.mean() > 0.05 and blue.mean() > 0.05
    assert list(tmp_path.iterdir()) == [path]


@pytest.mark.heavy
def test_open_sides_of_a_y_invariant_channel_give_the_1d_bits_and_book_the_water():
    """A discharge in on the left, a height out on the right, walls at the bottom and top, at
    order 1 and a fixed dt: every row the bits of the 1D ``Simulation`` with those ends (the
    1D characteristic rule on the edge particle), the inflow booked as the 1D run books it."""
    bed = lambda x: 0.3 * np.exp(-(x - 6.0) ** 2)                      # noqa: E731
    kw = dict(order=1, integrator="ssprk2", balance="rest", dt=0.004)
    ends = ({"discharge": 0.5}, {"height": 0.8})
    plane = Simulation2D(((0.0, 10.0), (0.0, 1.0)), (200, 6), topography=lambda x, y: bed(x),
                         h0=lambda x, y: np.maximum(0.8 - bed(x), 0.0),
                         bc={"left": ends[0], "right": ends[1]}, **kw).run(2.0)
    line = sphsw_ti.Simulation((0.0, 10.0), 200, topography=bed, bc=ends,
                               h0=lambda x: np.maximum(0.8 - bed(x), 0.0), **kw).run(2.0)
    for j in range(6):
        assert np.array_equal(plane.state()["h"][:, j], line.state()["h"])
    booked, booked_1d = plane.mass_balance(), line.mass_balance()
    assert abs(booked["inflow_left"] - booked_1d["inflow_by_side"]["left"]) <= 1e-14
    assert abs(booked["residual"]) <= 1e-14 * booked["now"]


@pytest.mark.heavy
def test_a_tide_through_an_open_side_follows_the_1d_run_and_books_its_water():
    """A height table in time on the left (a tide over a slope, a dry shore on the right),
    order 1 (the plane's open sides are flat at order 2, the 1D ends continued) at a fixed
    dt: every row the 1D run with that end to round-off (the 1D kernel
    interpolates the table itself, the plane takes the host's value per stage), the water in
    and out booked."""
    bed = lambda x: 0.1 * x                                             # noqa: E731
    tide = [(0.0, 0.5), (1.0, 0.65), (2.0, 0.4), (3.0, 0.55)]
    kw = dict(order=1, integrator="ssprk2", balance="rest", dt=0.005)
    h0 = lambda x: np.maximum(0.5 - bed(x), 0.0)                       # noqa: E731
    plane = Simulation2D(((0.0, 10.0), (0.0, 1.0)), (100, 6), topography=lambda x, y: bed(x),
                         h0=lambda x, y: h0(x), bc={"left": {"height": tide}}, **kw).run(3.0)
    line = sphsw_ti.Simulation((0.0, 10.0), 100, topography=bed, h0=h0,
                               bc=({"height": tide}, "wall"), **kw).run(3.0)
    for j in range(6):
        assert np.abs(plane.state()["h"][:, j] - line.state()["h"]).max() <= 1e-12
    booked, line_booked = plane.mass_balance(), line.mass_balance()["inflow_by_side"]
    net_1d = line_booked["left"] - line.mass_balance()["outflow_by_side"]["left"]
    assert booked["inflow_left"] == pytest.approx(net_1d, rel=1e-12)      # in and out
    assert abs(booked["residual"]) <= 1e-14 * booked["now"]


@pytest.mark.heavy
def test_a_value_in_time_that_is_constant_gives_the_constants_bits():
    """A height side given as a number, a callable of t and a table, all 0.6: the same bits
    (the value in time reaches the ghosts as the compiled constant does)."""
    bed = lambda x, y: 0.1 * x                                          # noqa: E731
    h0 = lambda x, y: np.maximum(0.5 - bed(x, y), 0.0)                  # noqa: E731
    constant = [Simulation2D(((0.0, 10.0), (0.0, 1.0)), (40, 6), topography=bed, h0=h0,
                             bc={"left": {"height": value}}, order=2).run(0.5).state()["h"]
                for value in (0.6, lambda t: 0.6, [(0.0, 0.6), (1.0, 0.6)])]
    assert np.array_equal(constant[0], constant[1]) and np.array_equal(constant[0], constant[2])


@pytest.mark.heavy
def test_open_sides_keep_a_lake_at_rest_and_close_the_mass_balance():
    """Transmissive sides all round a lake with an island (order 2, 1000 steps): at rest to
    round-off; a dam break out through every kind of open side: the water that left and
    entered booked to round-off."""
    rng = np.random.default_rng(5)
    Z = rng.uniform(0.0, 0.5, (30, 22))
    Z[10:15, 8:12] = 1.3
    lake = Simulation2D(DOMAIN, (30, 22), topography=Z, h0=np.maximum(1.0 - Z, 0.0),
                        bc="transmissive").run(1e9, max_steps=1000)
    assert_at_rest(lake, Z, 1.0)
    sim = Simulation2D(((-1.0, 1.0), (-1.0, 1.0)), (60, 60),
                       h0=lambda x, y: np.where(x ** 2 + y ** 2 < 0.2, 1.0, 0.2),
                       bc={"left": "transmissive", "right": {"height": 0.2},
                           "bottom": {"discharge": 0.1}, "top": "transmissive"}).run(0.6)
    booked = sim.mass_balance()
    assert booked["inflow_bottom"] > 0.05 and booked["inflow_left"] < -0.05
    assert booked["inflow_right"] < -0.05 and booked["inflow_top"] < -0.05
    assert abs(booked["residual"]) <= 1e-14 * booked["initial"]


@pytest.mark.parametrize("kwargs, words", [
    (dict(t_end=float("inf")), "t_end must be a finite number"),
    (dict(t_end=-1.0), "t_end must be >= the current time 0"),
    (dict(t_end=1.0, max_steps="3"), "max_steps must be"),
    (dict(t_end=1.0, max_steps=-2), "max_steps must be"),
])
def test_bad_run_arguments_are_refused_by_name(kwargs, words):
    sim = Simulation2D(((0.0, 1.0), (0.0, 1.0)), (8, 8))
    with pytest.raises(ValueError, match=words):
        sim.run(kwargs.pop("t_end"), **kwargs)
    assert sim.run(0.0).steps == 0



def random_plane_scene(seed, pairs=False, sources=False, obstacles=False, in_time=False):
    """A seeded random scene: a rough bed, depths from films to deep water with dry patches,
    random velocities, random sides of every kind, a random order, integrator and flux (and
    with ``pairs`` a random kappa and share of diagonal pairs, with ``sources`` a random
    friction law, rain (steady, a profile or a table) and infiltration, with ``obstacles``
    random solid blobs, with ``in_time`` a side's height table or discharge callable, a
    random far field and random open segments of the valued sides)."""
    rng = np.random.default_rng(seed)
    nx, ny = (int(v) for v in rng.integers(8, 30, 2))
    Z = rng.uniform(0, 1, (nx, ny)) * rng.choice([0.1, 1.0, 3.0])
    h = np.maximum(rng.uniform(-0.5, 1.5, (nx, ny)), 0) * rng.choice([1e-6, 1e-2, 1.0, 5.0])
    hu, hv = rng.normal(0, 2, (2, nx, ny)) * h
    sides = ["wall", "transmissive", {"height": 0.5}, {"discharge": 0.3},
             {"discharge": -0.2, "height": 0.4}]
    bc = {s: sides[rng.integers(len(sides))] for s in ("left", "right", "bottom", "top")}
    if rng.random() < 0.3:
        bc["left"] = bc["right"] = "periodic"
    order = int(rng.integers(1, 3))
    integrator = str(rng.choice(["euler", "ssprk2", "ssprk3"]))
    if order == 2 and integrator == "euler":
        integrator = "hancock"
    domain = ((0, rng.uniform(0.5, 5)), (0, rng.uniform(0.5, 5)))
    scene = dict(domain=domain, n=(nx, ny), topography=Z, h0=h, hu0=hu, hv0=hv, bc=bc,
                 order=order, integrator=integrator, flux=str(rng.choice(["hll", "rusanov"])))
    if pairs:
        scene.update(kappa=float(rng.choice([2.0, 3.0])), diagonal=float(rng.choice([0.0, 0.3])))
    if obstacles:                                        # random blobs, pairs of reach 1
        extra = np.random.default_rng(seed + 2000)
        X, Y = np.meshgrid(np.linspace(0, 1, nx), np.linspace(0, 1, ny), indexing="ij")
        solid = np.zeros((nx, ny), bool)
        for _ in range(int(extra.integers(1, 5))):
            cx, cy, r = extra.uniform(0, 1), extra.uniform(0, 1), extra.uniform(0.05, 0.25)
            solid |= (X - cx) ** 2 + (Y - cy) ** 2 < r * r
        solid[0, 0] = False                              # never all solid
        scene.update(mask=solid, kappa=2.0)
    if in_time:                                          # a side's values in time, the far field
        extra = np.random.default_rng(seed + 3000)
        side = ("left", "right", "bottom", "top")[extra.integers(4)]
        if bc[side] != "periodic":
            times = np.sort(extra.uniform(0, 0.5, 4))
            bc[side] = ({"height": [(t, float(extra.uniform(0.05, 2))) for t in times]}
                        if extra.random() < 0.5 else
                        {"discharge": lambda t, a=float(extra.uniform(-1, 1)): a * np.sin(9 * t)})
        scene["far_field"] = [None, "edge", float(extra.uniform(0.1, 2))][extra.integers(3)]
        along = np.random.default_rng(seed + 5000)        # a value varying along a side
        side = ("left", "right", "bottom", "top")[along.integers(4)]
        if bc[side] != "periodic" and along.random() < 0.5:
            a, w = float(along.uniform(-1, 1)), float(along.uniform(1, 8))
            bc[side] = ({"height": lambda s, t: 0.3 + 0.2 * np.sin(w * s - 9 * t) ** 2}
                        if along.random() < 0.5 else
                        {"discharge": lambda s, t: a * np.cos(w * s) * np.sin(9 * t),
                         **({"height": 0.4} if along.random() < 0.5 else {})})
        pick = np.random.default_rng(seed + 4000)        # open segments of valued sides
        for side, spec in bc.items():
            if (isinstance(spec, dict) or spec == "transmissive") and pick.random() < 0.5:
                length = domain[1][1] if side in ("left", "right") else domain[0][1]
                a = pick.uniform(0, 0.7) * length
                spec = {"transmissive": True} if spec == "transmissive" else spec
                bc[side] = {**spec, "segment": (a, a + pick.uniform(0.15, 0.3) * length)}
    if sources:
        extra = np.random.default_rng(seed + 1000)       # the scene above stays the seed's
        law = str(extra.choice(["manning", "darcy", "chezy", "linear", "none"]))
        value = {"manning": 0.05, "darcy": 0.1, "chezy": 30.0, "linear": 0.5}.get(law)
        scene["friction"] = None if law == "none" else {law: value * extra.uniform(0.2, 2)}
        rate = float(extra.uniform(0, 0.05))
        scene["rain"] = [None, rate, lambda x, y: rate * x * y,
                         {"times": [0.0, 0.01], "rates": [rate, 0.0]}][extra.integers(4)]
        scene["infiltration"] = [None, float(extra.uniform(0, 0.02))][extra.integers(2)]
    return scene


def assert_closed(booked, rtol=1e-13):
    """The mass balance closes to ``rtol`` of the largest volume it books (the water held, or
    what rain, infiltration and the sides moved: a nearly dry scene under rain books volumes
    far above the water it holds)."""
    scale = max(abs(v) for k, v in booked.items() if k != "residual")
    assert abs(booked["residual"]) <= rtol * scale, booked


def assert_sane_after(scene, steps=300):
    sim = Simulation2D(scene.pop("domain"), scene.pop("n"), **scene)
    sim.run(1e9, max_steps=steps)
    st, booked = sim.state(), sim.mass_balance()
    assert np.all(np.isfinite(st["h"])) and np.all(np.isfinite(st["hu"])) and np.all(np.isfinite(st["hv"]))
    assert st["h"].min() >= 0.0
    assert_closed(booked)
    return booked


def test_water_clipped_in_an_early_stage_is_booked_with_its_share():
    """Seed 10 of the random family (SSP-RK3, order 2, thin water over a rough bed): negative
    depths clipped at the first stages are booked times their share of the step's end state
    (``integrators.clip_weights``); booked in full, the residual was 4.5e-7."""
    booked = assert_sane_after(random_plane_scene(10))
    assert booked["clipped"] > 1e-7


@pytest.mark.heavy
@pytest.mark.parametrize("seed", range(12))
def test_random_scenes_stay_finite_positive_and_closed(seed):
    """The random family with random pair sets: finite, ``h >= 0``, the mass balance (open
    sides booked, diagonal pairs that cross them too) to round-off."""
    assert_sane_after(random_plane_scene(seed, pairs=True))


@pytest.mark.heavy
@pytest.mark.parametrize("seed", range(12))
def test_random_scenes_under_muscl_hancock_stay_finite_positive_and_closed(seed):
    """The random family (random pair sets, obstacles, values in time and along sides, open
    segments) at order 2 with MUSCL–Hancock: finite, ``h >= 0``, the mass balance closed
    (the ghosts' predictions are the interior's images: walls keep no mass flux and
    periods conserve to the bit, corners included)."""
    scene = random_plane_scene(seed, pairs=seed % 2 == 0, obstacles=seed % 3 == 0,
                               in_time=seed % 4 != 1)
    scene.update(order=2, integrator="hancock")
    assert_sane_after(scene)


@pytest.mark.heavy
def test_a_rejected_muscl_hancock_attempt_is_redone_at_half_the_step():
    """Every attempt rejected (the threshold forced): each step is redone without the
    predictor at half the step, the mass balance closes, and a lake at rest stays at rest."""
    rng = np.random.default_rng(5)
    Z, h = rough_bed_with_islands(rng, (16, 12))
    sim = Simulation2D(DOMAIN, (16, 12), topography=Z, h0=h + 0.05 * (h > 0),
                       integrator="hancock", bc={"left": {"height": 0.6}})
    free = Simulation2D(DOMAIN, (16, 12), topography=Z, h0=h + 0.05 * (h > 0),
                        integrator="hancock", bc={"left": {"height": 0.6}})
    sim._negative = -math.inf                # every first attempt is rejected
    sim.run(0.2)
    free.run(0.2)
    assert sim.rejections == sim.steps and free.rejections == 0
    assert sim.steps >= 2 * free.steps - 2
    booked = sim.mass_balance()
    assert abs(booked["residual"]) <= 1e-14 * booked["now"]
    assert np.all(np.isfinite(sim.state()["h"])) and sim.state()["h"].min() >= 0.0
    lake = Simulation2D(DOMAIN, (16, 12), topography=Z, h0=h, integrator="hancock")
    lake._negative = -math.inf
    lake.run(1e9, max_steps=200)
    assert_at_rest(lake, Z, 1.0)


def test_muscl_hancock_in_the_plane_says_what_it_does_not_take():
    """MUSCL–Hancock at order 1 is refused, naming the option."""
    with pytest.raises(ValueError, match="hancock"):
        Simulation2D(DOMAIN, (6, 6), integrator="hancock", order=1)


def test_corner_ghosts_between_a_period_and_an_open_side_keep_the_mass():
    """Diagonal pairs at order 2 across periodic x sides beside open y sides (a random state,
    a far field varying along the bottom): the corner ghosts are their periodic images'
    ghosts, so the pairs across the period cancel and the mass balance closes (it was off by
    6.6e-3 when a corner took the open rule of the clamped edge particle)."""
    rng = np.random.default_rng(4)
    n = (14, 10)
    h = rng.uniform(0.2, 1.0, n)
    sim = Simulation2D(DOMAIN, n, topography=rng.uniform(0, 0.3, n), h0=h,
                       hu0=rng.normal(0, 0.5, n) * h, hv0=rng.normal(0, 0.5, n) * h,
                       bc={"left": "periodic", "right": "periodic", "bottom": "transmissive",
                           "top": {"discharge": 0.3}}, diagonal=0.3, order=2,
                       far_field=lambda x, y: 0.5 + 0.3 * np.sin(3 * x))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)     # the top's regime may not allow q
        sim.run(1e9, max_steps=150)
    booked = sim.mass_balance()
    assert_closed(booked)


def test_set_state_books_the_water_added_by_hand():
    sim = Simulation2D(((0.0, 1.0), (0.0, 1.0)), (12, 10), topography=lambda x, y: 0.2 * x,
                       h0=lambda x, y: np.maximum(0.5 - 0.2 * x, 0.0))
    sim.run(0.05)
    before = sim.mass()
    s = sim.state()
    h = s["h"].copy()
    h[3:6, 2:5] += 0.1
    sim.set_state(h, s["hu"], s["hv"])
    assert sim.state()["h"] == pytest.approx(h, abs=0)
    assert sim.mass_balance()["added"] == pytest.approx(0.1 * 9 * sim.dx * sim.dy, rel=1e-12)
    assert sim.mass() - before == pytest.approx(sim.mass_balance()["added"], rel=1e-12)
    sim.run(0.1)
    assert abs(sim.mass_balance()["residual"]) <= 1e-14 * sim.mass()
    with pytest.raises(ValueError, match="h must be >= 0"):
        sim.set_state(-h)


@pytest.mark.heavy
@pytest.mark.parametrize("seed", range(8))
def test_random_scenes_with_sources_stay_finite_positive_and_closed(seed):
    """The random family with friction, rain and infiltration: the mass balance closes with
    the rained and infiltrated volumes booked; under MUSCL–Hancock too (its predictor's half
    step of the sources books nothing: the update books the step's)."""
    assert_sane_after(random_plane_scene(seed, sources=True))
    scene = random_plane_scene(seed, sources=True)
    scene.update(order=2, integrator="hancock")
    assert_sane_after(scene)


@pytest.mark.heavy
@pytest.mark.parametrize("order, integrator, friction, rain, infiltration, low", [
    (2, "ssprk2", {"darcy": 0.05}, {"times": [0.0, 0.5], "rates": [0.01, "ramp"]}, 0.002, 0.3),
    (2, "hancock", {"manning": 0.03}, {"times": [0.0, 0.5], "rates": [0.01, "ramp"]}, 0.002,
     0.3),
    pytest.param(1, "ssprk2", {"manning": 0.03}, 0.01, None, 0.3, marks=pytest.mark.heavy),
    pytest.param(2, "ssprk2", {"linear": 0.1}, None, None, 0.5, marks=pytest.mark.heavy),
    pytest.param(2, "hancock", {"darcy": 0.05}, 0.01, None, 0.5, marks=pytest.mark.heavy)])
def test_sources_of_a_y_invariant_scene_give_the_1d_bits(order, integrator, friction, rain,
                                                         infiltration, low):
    """Friction, rain (a table in time with a profile) and infiltration along a y-invariant
    channel (a dam break over a bump that emerges downstream, or not: ``low``), under SSP-RK2
    and MUSCL–Hancock (its predictor's half step of the sources): every row the bits of the
    1D ``Simulation`` (the vector friction's ``|q|`` is ``|hu|`` exactly when ``hv = 0``), and
    the same volumes rained and infiltrated."""
    kw = dict(order=order, integrator=integrator, balance="rest", dt=0.0015, friction=friction,
              infiltration=infiltration)
    bed = lambda x: 0.3 * np.exp(-(x - 6.0) ** 2) + 0.02 * x           # noqa: E731
    dam = lambda x: np.maximum(np.where(x < 4.0, 1.2, low) - bed(x), 0.0)  # noqa: E731
    line_rain, plane_rain = rain, rain
    if isinstance(rain, dict):
        line_rain = {"times": rain["times"], "rates": [0.01, lambda x: 0.002 * x]}
        plane_rain = {"times": rain["times"], "rates": [0.01, lambda x, y: 0.002 * x]}
    plane = Simulation2D(((0.0, 10.0), (0.0, 1.0)), (160, 6), topography=lambda x, y: bed(x),
                         h0=lambda x, y: dam(x), rain=plane_rain, **kw).run(1.0)
    line = sphsw_ti.Simulation((0.0, 10.0), 160, topography=bed, h0=dam, rain=line_rain,
                               **kw).run(1.0)
    for j in range(6):
        assert np.array_equal(plane.state()["h"][:, j], line.state()["h"])
        assert np.array_equal(plane.state()["hu"][:, j], line.state()["hu"])
    assert np.all(plane.state()["hv"] == 0.0)
    booked = plane.mass_balance()
    assert booked["rain"] == pytest.approx(line.source_volumes()["rain"], rel=1e-12)
    assert booked["infiltration"] == pytest.approx(line.source_volumes()["infiltration"], rel=1e-12)
    assert abs(booked["residual"]) <= 1e-13 * booked["now"]       # 667 steps of booking


@pytest.mark.heavy
def test_friction_slows_a_flow_at_any_angle_without_turning_it():
    """A uniform flow at a random angle over a flat periodic bed under Manning friction: the
    discharge vector keeps its direction to round-off, its magnitude follows the exact decay
    of ``dq/dt = -g n^2 q^2 / h^(7/3)`` within the time step's error, and a lake at rest
    with islands under friction stays at rest."""
    rng = np.random.default_rng(7)
    angle = rng.uniform(0, 2 * np.pi)
    q0, h, n_m, g = 0.8, 0.5, 0.05, 9.81
    sim = Simulation2D(DOMAIN, (6, 6), h0=h, hu0=q0 * np.cos(angle), hv0=q0 * np.sin(angle),
                       bc={side: "periodic" for side in ("left", "right", "bottom", "top")},
                       friction={"manning": n_m}, dt=1e-3, integrator="euler", order=1)
    sim.run(0.5)
    st = sim.state()
    assert np.abs(np.arctan2(st["hv"], st["hu"]) - np.arctan2(np.sin(angle), np.cos(angle))
                  ).max() <= 1e-14
    k = g * n_m ** 2 / h ** (7 / 3)
    exact = q0 / (1 + k * q0 * 0.5)                     # q' = -k q^2
    assert np.hypot(st["hu"], st["hv"]) == pytest.approx(exact, rel=2e-5)     # 4.5e-6
    Z, h0 = rough_bed_with_islands(rng, (20, 16))
    lake = Simulation2D(DOMAIN, (20, 16), topography=Z, h0=h0, friction={"manning": 0.03})
    lake.run(1e9, max_steps=300)
    assert_at_rest(lake, Z, 1.0)


def test_rain_on_a_dry_bed_with_walls_is_all_kept():
    """Rain on a dry random bed closed by walls: the volume rained is the rate times the area
    and the time, all of it is in the domain, and the step stays bounded while all is dry."""
    rng = np.random.default_rng(3)
    Z, _ = rough_bed_with_islands(rng, (16, 12))
    sim = Simulation2D(DOMAIN, (16, 12), topography=Z, h0=0.0, rain=0.05)
    sim.run(0.5)
    booked = sim.mass_balance()
    assert booked["rain"] == pytest.approx(0.05 * 0.5 * 3.0, rel=1e-12)      # area 3
    assert abs(booked["residual"]) <= 1e-14 * booked["now"]
    assert sim.steps > 10 and sim.state()["h"].min() >= 0.0


@pytest.mark.heavy
@pytest.mark.parametrize("seed", range(12))
def test_random_scenes_around_obstacles_stay_finite_positive_and_closed(seed):
    """The random family with random solid blobs (and sources, values in time at a side, far
    fields): finite, ``h >= 0``, the mass balance closed, and no water on a solid particle."""
    scene = random_plane_scene(seed, pairs=True, sources=seed % 2 == 1, obstacles=True,
                               in_time=seed % 3 != 0)
    solid = scene["mask"]
    sim = Simulation2D(scene.pop("domain"), scene.pop("n"), **scene)
    sim.run(1e9, max_steps=300)
    st, booked = sim.state(), sim.mass_balance()
    assert np.all(np.isfinite(st["h"])) and st["h"].min() >= 0.0
    assert np.all(st["h"][solid] == 0.0) and np.all(st["hu"][solid] == 0.0)
    assert_closed(booked)


def _symmetric_bump_scene(rng, shape=(30, 16)):
    """A lake at 0.5 over random bumps mirror-symmetric in y on [0, 2] x [0, 1]."""
    centres = rng.uniform((0.5, 0.1), (1.5, 0.5), (3, 2))
    def bed(x, y):
        z = sum(0.15 * np.exp(-((x - a) ** 2 + (y - b) ** 2) / 0.03) for a, b in centres)
        return 0.5 * (z + z[:, ::-1])
    return dict(domain=((0.0, 2.0), (0.0, 1.0)), n=shape, topography=bed,
                h0=lambda x, y: np.maximum(0.5 - bed(x, y), 0.0))


@pytest.mark.heavy
def test_a_discharge_varying_along_a_side_enters_as_given():
    """Discharge profiles ``q(s, t)`` along the left side, random (1-3 modes) and
    mirror-symmetric in ``s``, into lakes over random bumps symmetric in y: the booked inflow
    is the profile's sum over the side's particles times ``dy`` and ``t`` (the ghost imposes
    each particle's q: 2.1e-4 to 2.6e-4 over at order 1 measured, -0.6e-3 to -1.6e-3 at order
    2), the flow stays symmetric, the mass balance closes, and the edge discharge follows the
    profile; a profile constant in ``s`` gives the bits of the callable of ``t``."""
    for seed in range(3):
        rng = np.random.default_rng(seed)
        scene = _symmetric_bump_scene(rng)
        k, amp = rng.integers(1, 4), rng.uniform(0.1, 0.3, 3)
        def profile(s, t):
            w = sum(a * np.sin(np.pi * (j + 1) * s) ** 2 for j, a in enumerate(amp[:k]))
            return w * min(1.0, 10.0 * t)                   # ramped up over 0.1
        domain, n = scene.pop("domain"), scene.pop("n")
        sim = Simulation2D(domain, n, bc={"left": {"discharge": profile},
                                          "right": {"height": 0.5}}, order=1, **scene).run(0.6)
        st, booked = sim.state(), sim.mass_balance()
        y = sim.y[0]
        wanted = profile(y, 1.0).sum() * sim.dy * (0.6 - 0.05)   # the ramp's mean: 0.05 lost
        assert booked["inflow_left"] == pytest.approx(wanted, rel=1e-3), seed
        assert abs(booked["residual"]) <= 1e-14 * booked["now"]
        for key, sign in (("h", 1), ("hu", 1), ("hv", -1)):
            assert np.abs(st[key] - sign * st[key][:, ::-1]).max() <= 1e-14, (seed, key)
        assert np.corrcoef(st["hu"][0], profile(y, 1.0))[0, 1] > 0.999, seed
    flat = {"discharge": lambda s, t: 0.2 * np.sin(3 * t)}
    in_time = {"discharge": lambda t: 0.2 * np.sin(3 * t)}
    a, b = (Simulation2D(domain, n, bc={"left": side}, order=1, **scene).run(0.2).state()
            for side in (flat, in_time))
    for key in ("h", "hu", "hv"):
        assert np.array_equal(a[key], b[key]), key


def test_a_side_that_cannot_impose_its_value_warns_once():
    """A discharge side that a supercritical outflow leaves: the rule imposes nothing there
    (as in 1D), ``bc_events`` says so, ``run`` warns once for it (not again on the next
    call), ``reset`` clears it, and the results record carries it."""
    sim = Simulation2D(((0.0, 2.0), (0.0, 0.5)), (20, 4), h0=0.3, hu0=-2.0,
                       bc={"left": {"discharge": 0.1}, "right": "transmissive"}, order=1)
    with pytest.warns(RuntimeWarning, match=r"bc \(left\): the discharge was not imposed"):
        sim.run(0.05)
    assert sim.bc_events == [("left", "the discharge was not imposed: the outflow is "
                                      "supercritical (nothing can be imposed)")]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sim.run(0.1)
    sim.reset()
    assert sim.bc_events == []


@pytest.mark.heavy
def test_the_sides_events_are_the_1d_ends_on_y_invariant_scenes():
    """Random y-invariant flows (speeds -4..4 m/s, depths 0.3-0.7) with random open specs
    on the left and right: every row the 1D run's bits and the same boundary events as the
    1D ends, each warned once."""
    rng = np.random.default_rng(24)
    specs = [{"discharge": 0.1}, {"height": 0.3}, {"discharge": 0.5, "height": 0.2},
             "transmissive", {"discharge": -2.0}, {"height": 0.05}]
    kw = dict(order=1, integrator="ssprk2", balance="rest", dt=0.002)
    seen = set()
    for _ in range(6):
        u0, a, k = rng.uniform(-4, 4), rng.uniform(0.05, 0.2), rng.uniform(1, 3)
        left, right = (specs[i] for i in rng.integers(len(specs), size=2))
        bed = lambda x: a * np.sin(k * x)                    # noqa: E731
        h0 = lambda x: 0.5 + 0.2 * np.cos(2 * x)             # noqa: E731
        line = sphsw_ti.Simulation((0.0, 6.0), 60, topography=bed, h0=h0,
                                   hu0=lambda x: u0 * h0(x), bc=(left, right), **kw)
        plane = Simulation2D(((0.0, 6.0), (0.0, 0.4)), (60, 4), topography=lambda x, y: bed(x),
                             h0=lambda x, y: h0(x), hu0=lambda x, y: u0 * h0(x),
                             bc={"left": left, "right": right}, **kw)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            line.run(0.2).run(0.4)             # the same landings: the same bits
            ours = len(caught)
            plane.run(0.2).run(0.4)             # warned once, not again on the next call
        for j in range(4):
            assert np.array_equal(plane.state()["h"][:, j], line.state()["h"]), (left, right)
        assert sorted(plane.bc_events) == sorted(line.bc_events), (u0, left, right)
        assert len(caught) - ours == len(plane.bc_events)
        seen.update(text for _, text in plane.bc_events)
    assert len(seen) >= 3                  # the draws meet several kinds of event


def test_values_along_a_side_are_checked_at_each_stage():
    """A callable of ``(s, t)`` returning the wrong count, NaN, a height <= 0 or a value past
    the fluxes' range is refused naming the side and key; one value for all particles is
    broadcast; ``t`` alone or with a default second argument stays a callable of ``t``."""
    from sphsw_ti.plane.simulation import parse_sides_series
    base = dict(h0=0.5, order=1)
    for value, key, match in ((lambda s, t: np.ones(3), "discharge", "one per particle"),
                              (lambda s, t: np.nan * s, "discharge", "not finite"),
                              (lambda s, t: 0.3 - s, "height", "must be > 0"),
                              (lambda s, t: 1e300 + 0 * s, "discharge", "within"),
                              (lambda s, t: 1 / 0, "height", "calling it")):
        sim = Simulation2D(((0, 1), (0, 1)), (8, 6), bc={"bottom": {key: value}}, **base)
        with pytest.raises(ValueError, match=rf"bc \(bottom\) {key}.*{match}|"
                                             rf"bc \(bottom\).*{key}.*{match}"):
            sim.run(0.01)
    _, series = parse_sides_series({"left": {"height": lambda t, scale=2.0: scale},
                                    "right": {"discharge": lambda s, t: 0.0 * s}})
    assert type(series[("left", "height")]).__name__ == "TimeSeries"
    assert series[("right", "discharge")].label == "callable <lambda>(s, t)"


@pytest.mark.heavy
@pytest.mark.parametrize("order, extra", [(1, {"segment": (0.2, 0.8)}), (2, {})])
def test_a_table_along_a_side_is_its_callable_of_s_and_t(order, extra):
    """``{"discharge": q(t), "discharge_along": [(s, f), ...]}`` (the case files' form) gives
    the bits of the callable ``q(t) f(s)`` (``f`` linear between the table's points, held at
    its ends), on a segment or the whole side; a height table scales the height (the case
    files' default test: ``test_plane_cases.py -k table_along``)."""
    rng = np.random.default_rng(7)
    s_tab = np.sort(rng.uniform(-0.2, 1.2, 4))
    f_tab = rng.uniform(0.2, 2.0, 4)
    table = [(float(a), float(b)) for a, b in zip(s_tab, f_tab)]
    q_t = [(0.0, 0.05), (0.02, 0.2)]

    def q_t_func(t):
        return np.interp(t, [0.0, 0.02], [0.05, 0.2])
    kw = dict(h0=0.5, order=order)
    bc_tab = {"left": {"discharge": q_t, "discharge_along": table, **extra},
              "top": {"height": 0.5, "height_along": [(0.0, 1.0), (1.0, 1.04)]}}
    bc_fun = {"left": {"discharge": lambda s, t: q_t_func(t) * np.interp(s, s_tab, f_tab),
                       **extra},
              "top": {"height": lambda s, t: 0.5 * np.interp(s, [0.0, 1.0], [1.0, 1.04])}}
    a = Simulation2D(((0, 1), (0, 1)), (10, 8), bc=bc_tab, **kw).run(0.03)
    b = Simulation2D(((0, 1), (0, 1)), (10, 8), bc=bc_fun, **kw).run(0.03)
    for key in ("h", "hu", "hv"):
        assert np.array_equal(a.state()[key], b.state()[key]), key
    assert a.mass_balance()["inflow_left"] > 0


def test_bad_tables_along_a_side_are_refused_by_name():
    table = [(0.0, 1.0), (1.0, 2.0)]
    for spec, match in (({"discharge_along": table}, "needs discharge beside it"),
                        ({"discharge": 0.1, "discharge_along": [(0.5, 1.0), (0.1, 2.0)]},
                         "s increasing"),
                        ({"discharge": 0.1, "discharge_along": [1.0, 2.0]}, r"table \[\(s, factor"),
                        ({"discharge": 0.1, "discharge_along": [("0", True), ("1", 2.0)]},
                         r"table \[\(s, factor.*got an element"),
                        ({"discharge": 0.1, "discharge_along": [(0.0, 1.0)] * 1_000_001},
                         "at most 1000000 rows"),
                        ({"height": 0.4, "height_along": [(0.0, 1.0), (1.0, 0.0)]}, "> 0"),
                        ({"discharge": lambda s, t: s, "discharge_along": table}, "already a")):
        with pytest.raises(ValueError, match=rf"bc \(left\) .*{match}"):
            Simulation2D(((0, 1), (0, 1)), (8, 6), bc={"left": spec})


@pytest.mark.heavy
@pytest.mark.parametrize("order, within", [(1, 1e-3), (2, 2e-2)])    # 5.3e-4, 1.2e-2 measured
def test_an_inflow_through_a_segment_enters_there_only_and_is_booked(order, within):
    """A discharge on the segment 0.4 <= y <= 0.6 of the left side (a wall elsewhere) into a
    lake over a bump, symmetric in y: the booked inflow is q times the segment's particles'
    width times t (to ``within``: the 1D ghost rule imposes q on the ghost, not on the face;
    at order 2 the jet's gradient at the inlet adds 1 %), the flow stays mirror-symmetric to
    round-off, the mass balance closes, and a segment spanning the whole side is the plain
    side to the bit."""
    def bed(x, y):               # mirror-symmetric in y to the bit
        z = 0.1 * np.exp(-((x - 1.0) ** 2 + (y - 0.5) ** 2) / 0.05)
        return 0.5 * (z + z[:, ::-1])
    kw = dict(h0=lambda x, y: 0.5 - bed(x, y), topography=bed, order=order)
    sim = Simulation2D(((0, 2), (0, 1)), (40, 20), bc={"left": {"discharge": 0.2, "segment": (0.4, 0.6)},
                                                       "right": {"height": 0.5}}, **kw).run(1.0)
    st, booked = sim.state(), sim.mass_balance()
    assert booked["inflow_left"] == pytest.approx(0.2 * 4 * sim.dy * 1.0, rel=within)   # y = 0.425 .. 0.575
    assert abs(booked["residual"]) <= 1e-14 * booked["now"]
    assert np.all(st["hu"][0, 8:12] > 0.18) and np.abs(st["hu"][0, :6]).max() < 0.02
    for key, sign in (("h", 1), ("hu", 1), ("hv", -1)):
        assert np.abs(st[key] - sign * st[key][:, ::-1]).max() <= 1e-14, key
    plain = Simulation2D(((0, 2), (0, 1)), (40, 20), bc={"left": {"discharge": 0.2}}, **kw).run(0.2)
    whole = Simulation2D(((0, 2), (0, 1)), (40, 20),
                         bc={"left": {"discharge": 0.2, "segment": (-1.0, 2.0)}}, **kw).run(0.2)
    for key in ("h", "hu", "hv"):
        assert np.array_equal(plain.state()[key], whole.state()[key])


@pytest.mark.parametrize("order", [pytest.param(1, marks=pytest.mark.heavy), 2])
def test_a_callable_inflow_bounds_thin_layers_as_its_constant_does(order):
    """A discharge into a dry sloping channel given as a callable constant in time: the bits of
    the constant (the film bound counts a callable's value as each stage meets it; counting only
    what is known ahead, the front's thin layers were slowed to 0 m/s: other bits, other steps)."""
    kw = dict(topography=lambda x, y: 0.05 * x, h0=0.0, order=order)
    const = Simulation2D(((0, 2), (0, 1)), (40, 10), bc={"left": {"discharge": 0.3}}, **kw).run(0.5)
    called = Simulation2D(((0, 2), (0, 1)), (40, 10),
                          bc={"left": {"discharge": lambda t: 0.3 + 0.0 * t}}, **kw).run(0.5)
    assert called.steps == const.steps and called.mass() > 0.1
    for key in ("h", "hu", "hv"):
        assert np.array_equal(called.state()[key], const.state()[key])


@pytest.mark.heavy
def test_light_rain_on_a_dry_slope_runs_off():
    """0.5 mm of rain in 50 s on a dry 1:10 slope: the layers stay thinner than the film
    bound's 1 mm, yet the water runs down (the bound counts the rain's fall from the top of the
    relief; counting a dry scene's still water only, it was 0 and the layers stood where they
    fell: 0.54 mm at the foot, 0.49 mm at the top), the mass closing."""
    sim = Simulation2D(((0, 10), (0, 2)), (40, 8), topography=lambda x, y: 0.1 * x, h0=0.0,
                       rain=1e-5).run(50.0)
    h = sim.state()["h"]
    assert h[:2].mean() > 5e-3 and h[-2:].mean() < 1e-4         # 9.5e-3 and 7.9e-6 measured
    assert abs(sim.mass_balance()["residual"]) <= 1e-14 * sim.mass()


@pytest.mark.heavy
def test_a_transmissive_gap_drains_there_only():
    """A dam break in a box whose right side is open on 0 <= y <= 0.5 only
    (``{"transmissive": True, "segment": (0, 0.5)}``): water leaves through the gap (booked,
    the mass closing), the label says the segment, and a gap over the whole side is the plain
    side to the bit."""
    kw = dict(h0=lambda x, y: np.where(x < 1.0, 1.0, 0.2))
    gap = Simulation2D(((0, 2), (0, 1)), (40, 20),
                       bc={"right": {"transmissive": True, "segment": (0.0, 0.5)}}, **kw).run(0.5)
    booked = gap.mass_balance()
    assert booked["inflow_right"] < -0.05 and abs(booked["residual"]) <= 1e-14 * booked["initial"]
    assert gap.bc["right"].label == {"transmissive": True, "segment": [0.0, 0.5]}
    whole = Simulation2D(((0, 2), (0, 1)), (40, 20),
                         bc={"right": {"transmissive": True, "segment": (0.0, 1.0)}}, **kw).run(0.2)
    plain = Simulation2D(((0, 2), (0, 1)), (40, 20), bc={"right": "transmissive"}, **kw).run(0.2)
    for key in ("h", "hu", "hv"):
        assert np.array_equal(whole.state()[key], plain.state()[key])


@pytest.mark.parametrize("bc, words", [
    ({"left": {"segment": (0.2, 0.4)}}, r"segment needs a discharge, a height or both"),
    ({"left": {"transmissive": False, "segment": (0.2, 0.4)}}, r"or transmissive = true"),
    ({"top": {"discharge": 0.1, "segment": (0.4, 0.2)}}, r"finite a < b"),
    ({"top": {"discharge": 0.1, "segment": "ab"}}, r"segment must be a pair"),
    ({"bottom": {"height": 0.3, "segment": (0.51, 0.52)}}, r"holds no particle of the side"),
])
def test_bad_segments_are_refused_by_name(bc, words):
    with pytest.raises(ValueError, match=words):
        Simulation2D(((0.0, 1.0), (0.0, 1.0)), (10, 10), bc=bc)


@pytest.mark.heavy
@pytest.mark.parametrize("order", [2, 1])
def test_a_mask_along_a_lattice_line_gives_the_box_walls_bits(order):
    """The right half of the box solid: the left half runs the bits of the half box with a
    wall on its right (a fluid particle's pair with a solid neighbour is its pair with the
    wall's mirror ghost; at order 2 the mirrored slopes are the ghost's)."""
    bed = lambda x, y: 0.2 * np.maximum(0.0, 1 - ((x - 0.3) ** 2 + (y - 0.25) ** 2) / 0.01)  # noqa: E731
    h0 = lambda x, y: np.where((x - 0.15) ** 2 + (y - 0.2) ** 2 < 0.01, 1.0, 0.3)           # noqa: E731
    kw = dict(order=order, dt=2e-4, integrator="ssprk2" if order == 2 else "euler",
              topography=bed, h0=h0)
    masked = Simulation2D(((0, 1), (0, 0.5)), (40, 20), mask=lambda x, y: x > 0.5, **kw).run(0.1)
    walled = Simulation2D(((0, 0.5), (0, 0.5)), (20, 20), **kw).run(0.1)
    a, b = masked.state(), walled.state()
    for key in ("h", "hu", "hv"):
        assert np.array_equal(a[key][:20], b[key])
        assert np.all(a[key][20:] == 0.0)
    assert masked.mass_balance()["residual"] == walled.mass_balance()["residual"]


@pytest.mark.heavy
@pytest.mark.parametrize("order", [1, 2])
def test_lake_at_rest_around_random_obstacles(order):
    """A lake at rest over a rough bed with islands and random solid blobs (walls of any
    shape on the lattice): at rest to round-off, mass exact, the obstacles dry."""
    rng = np.random.default_rng(40 + order)
    Z, h = rough_bed_with_islands(rng, (30, 22))
    X, Y = np.meshgrid(np.linspace(0, 1, 30), np.linspace(0, 1, 22), indexing="ij")
    solid = np.zeros((30, 22), bool)
    for _ in range(4):
        cx, cy, r = rng.uniform(0, 1, 2).tolist() + [rng.uniform(0.05, 0.2)]
        solid |= (X - cx) ** 2 + (Y - cy) ** 2 < r * r
    sim = Simulation2D(DOMAIN, (30, 22), topography=Z, h0=h, mask=solid, order=order)
    sim.run(1e9, max_steps=1000)
    st = sim.state()
    assert np.all(st["h"][solid] == 0.0)
    fluid = ~solid
    wet = (st["h"] > 0) & fluid
    assert np.abs(st["h"][wet] + Z[wet] - 1.0).max() <= 1e-13
    assert np.abs(st["hu"]).max() <= 1e-13 and np.abs(st["hv"]).max() <= 1e-13
    assert abs(sim.mass_balance()["residual"]) <= 1e-14 * sim.initial_mass


def test_an_image_mask_marks_its_dark_pixels_solid(tmp_path):
    """A PNG of a black disc on white over the domain: the particles inside the disc (up to
    a pixel) are solid, those outside are not; its top row is the domain's top."""
    from matplotlib import image
    from sphsw_ti.plane.obstacles import solid_mask
    px = np.linspace(0, 1, 200)
    PX, PY = np.meshgrid(px, px[::-1])                    # rows from the top
    disc = (PX - 0.3) ** 2 + (PY - 0.7) ** 2 < 0.15 ** 2
    path = tmp_path / "mask.png"
    image.imsave(path, np.where(disc, 0.0, 1.0), cmap="gray", vmin=0, vmax=1)
    X, Y = np.meshgrid(np.linspace(0.01, 0.99, 50), np.linspace(0.01, 0.99, 50), indexing="ij")
    solid = solid_mask(str(path), X, Y, ((0.0, 1.0), (0.0, 1.0)))
    r = np.hypot(X - 0.3, Y - 0.7)
    assert np.all(solid[r < 0.15 - 0.01]) and not np.any(solid[r > 0.15 + 0.01])


@pytest.mark.heavy
def test_a_far_field_of_the_edge_lets_a_plane_pulse_run_across_the_sides():
    """A plane pulse across the box meets the bottom and top sides: opening onto the initial
    state there (the default) the sides keep feeding the pulse's water (its level stays
    raised behind it); continuing the edge (``far_field="edge"``, Clawpack's extrapolation)
    the pulse runs on across them as in an endless strip and leaves nothing behind; every
    row then stays the same (the scene is y-invariant)."""
    pulse = lambda x, y: np.where((x > 0.05) & (x < 0.15), 1.01, 1.0)      # noqa: E731
    kw = dict(bc="transmissive", h0=pulse)
    levels = []
    for far in (None, "edge"):
        sim = Simulation2D(((0.0, 2.0), (0.0, 1.0)), (60, 30), far_field=far, **kw).run(0.3)
        st = sim.state()
        levels.append(abs(np.mean(st["h"][st["x"] < 0.5] - 1.0)))     # the level behind it
        assert abs(sim.mass_balance()["residual"]) <= 1e-14 * sim.mass()
    assert np.array_equal(st["h"], np.repeat(st["h"][:, :1], 30, axis=1))
    assert levels[0] > 2e-4 and levels[1] < 0.05 * levels[0], levels
    with pytest.raises(ValueError, match="far_field must be 'edge', h or"):
        Simulation2D(((0.0, 2.0), (0.0, 1.0)), (8, 8), far_field="sea")


@pytest.mark.heavy
def test_a_dropped_scene_hands_its_tree_and_solvers_to_the_next_of_its_shape():
    """Scenes of one shape reuse a dropped scene's fields and the solvers compiled on them
    (``plane.solver.PLANE_POOL``): no new tree, no new compile, and the same bits as the
    first run of each scene (nothing of the previous scene carried over)."""
    import gc
    from sphsw_ti.plane.solver import PLANE_POOL

    def scene(k):
        bump = lambda x, y: 0.2 * np.exp(-((x - 0.5 - 0.1 * k) ** 2 + (y - 0.5) ** 2) / 0.02)  # noqa: E731
        return dict(topography=bump, h0=lambda x, y: np.where(x < 0.3, 1.0, 0.4),
                    bc="transmissive" if k % 2 else "wall", rain=0.01 * k or None)
    states, trees = [], []
    for k in (0, 1, 0, 1):
        sim = Simulation2D(((0, 1), (0, 1)), (23, 17), **scene(k)).run(0.05)
        states.append(sim.state()["h"])
        trees.append((id(sim.fields.h), PLANE_POOL.built))
        del sim
        gc.collect()
    assert np.array_equal(states[0], states[2]) and np.array_equal(states[1], states[3])
    assert len({tree for tree, _ in trees}) == 1 and trees[0][1] == trees[-1][1]


def test_films_on_dry_mounds_do_not_outrun_the_water_that_feeds_them():
    """A frictionless dam break onto a dry bed with three mounds (75 x 30, t = 8): without a
    bound the films thinner than the shore depth ran at 5e9 m/s and the step fell (20000
    steps reached t = 4.5); a film's speed is now at most ``max |u| + 2 sqrt(g H_top)`` of
    the scene (Ritter's front speed), so the run takes a few hundred steps, every wet
    particle within that speed, the mass exact."""
    from sphsw_ti.io import plane_problems
    s = plane_problems.make("three_mounds", {"manning": 0.0}, 9.81)
    sim = Simulation2D(s.domain, (75, 30), topography=s.topography, h0=s.h0)
    sim.run(8.0, max_steps=2000)
    st = sim.state()
    wet = st["h"] > 0
    speed = np.hypot(st["hu"], st["hv"])[wet] / st["h"][wet]
    film = st["h"][wet] <= 1e-6 * 1.875                       # the shore depth
    bound = 2.0 * np.sqrt(9.81 * 1.875)
    assert sim.t == 8.0 and sim.steps < 1000
    assert film.any() and speed[film].max() <= bound * (1 + 1e-12)
    assert speed.max() <= 2 * bound                           # just above films: 1.5x seen
    assert abs(sim.mass_balance()["residual"]) <= 1e-14 * sim.mass()


@pytest.mark.heavy
def test_callbacks_and_gauges_land_on_their_times_and_keep_the_bits():
    """``run(callback=, every=)`` lands on each time: a gauge there records the state the same
    run split into ``run(t)`` calls has, the end state is that run's bits, and ``set_state``
    from inside a callback is refused."""
    kw = dict(topography=lambda x, y: 0.2 * x, h0=lambda x, y: np.where(x < 0.5, 1.0, 0.3))
    gauges = sphsw_ti.PlaneGauges(one := Simulation2D(DOMAIN, (20, 15), **kw), [[0.5, 0.7], [1.5, 0.2]])
    one.run(0.2, callback=gauges, every=0.05)
    split = Simulation2D(DOMAIN, (20, 15), **kw)
    times = gauges.arrays()["t"]
    assert np.allclose(times, [0.05, 0.1, 0.15, 0.2], rtol=0, atol=1e-15)
    for k, t in enumerate(times):
        split.run(t)
        assert np.array_equal(gauges.arrays()["h"][k], split.state()["h"][gauges.index])
    assert np.array_equal(one.state()["h"], split.state()["h"]) and one.steps == split.steps
    with pytest.raises(RuntimeError, match="set_state\\(\\) cannot be called from inside"):
        one.run(0.3, callback=lambda sim: sim.set_state(1.0))
