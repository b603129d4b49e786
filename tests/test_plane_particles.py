"""The plane on particles anywhere (issue 24): the pairs' corrected vectors, the lake at rest
over random rough beds with islands, mass to round-off, a uniform flow kept, a y-invariant
dam break on jittered particles against the 1D solver, and the inputs refused by name.

Every scene here has walls or periods and the default solver choices (or order 1), so the
kernels compile twice for the whole file."""
import math

import numpy as np
import pytest

pytest.importorskip("scipy")

from conftest import check_thacker_on_vulkan
import sphsw_ti as sw
from sphsw_ti.plane.particles import PlanePairs, particle_set


def jittered(nx, ny, amp, seed, domain=((0.0, 1.0), (0.0, 1.0))):
    """A lattice of cell centres, each moved by up to ``amp`` spacings per axis."""
    rng = np.random.default_rng(seed)
    (x0, x1), (y0, y1) = domain
    dx, dy = (x1 - x0) / nx, (y1 - y0) / ny
    X, Y = np.meshgrid(x0 + (np.arange(nx) + 0.5) * dx, y0 + (np.arange(ny) + 0.5) * dy,
                       indexing="ij")
    points = np.column_stack([X.ravel(), Y.ravel()])
    return points + amp * rng.uniform(-1.0, 1.0, points.shape) * np.array([dx, dy])


def rough_bed(seed):
    """A random rough bed: bumps of random height and place, high enough to emerge."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0.1, 0.9, (6, 2))
    heights = rng.uniform(0.2, 0.9, 6)
    widths = rng.uniform(0.05, 0.15, 6)

    def bed(x, y):
        out = 0.05 * np.sin(13.0 * x + 3.0 * seed) * np.cos(11.0 * y)
        for (cx, cy), a, w in zip(centres, heights, widths):
            out = out + a * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / w ** 2)
        return out

    return bed


@pytest.mark.parametrize("seed, periodic", [(0, (False, False)), (1, (True, False)),
                                             (2, (True, True))])
def test_pair_vectors_consistent(seed, periodic):
    """Closure and the linear moment hold at every particle to 1e-11 of its weights, the
    volumes fill the box, and a lattice keeps its kernel's vectors along the pairs."""
    points = jittered(20, 16, 0.45, seed)
    pairs = PlanePairs.build(points, ((0.0, 1.0), (0.0, 1.0)), periodic, "bell", 3.0)
    assert np.abs(pairs.conditions()).max() <= 1e-11
    assert math.isclose(math.fsum(pairs.omega), 1.0, rel_tol=1e-13)
    assert pairs.omega.min() > 0.3 / points.shape[0]
    lattice = PlanePairs.build(jittered(12, 12, 0.0, seed), ((0.0, 1.0), (0.0, 1.0)), periodic,
                               "bell", 3.0)
    cross = lattice.n[:, 0] * lattice.delta[:, 1] - lattice.n[:, 1] * lattice.delta[:, 0]
    assert np.abs(cross).max() <= 1e-12 * np.abs(lattice.n).max()
    assert np.allclose(lattice.omega, 1.0 / 144, rtol=1e-12)


@pytest.mark.parametrize("seed", [3, pytest.param(4, marks=pytest.mark.heavy)])
def test_lake_at_rest_random_beds_with_islands(seed):
    """A lake over a random rough bed with emerged islands, on jittered particles, walls or
    periods: still to round-off after 1000 steps (10^4: the heavy test below) (``|H - H0|``, ``|hu|``, ``|hv|`` <= 1e-13 H),
    mass to round-off."""
    bed = rough_bed(seed)
    bc = "wall" if seed % 2 else {"left": "periodic", "right": "periodic"}
    points = jittered(22, 20, 0.4, seed)
    H0 = 0.5
    sim = sw.Simulation2D(positions=points, topography=bed,
                          h0=lambda x, y: np.maximum(H0 - bed(x, y), 0.0), bc=bc)
    st = sim.state()
    dry = st["h"] == 0.0
    assert 5 <= dry.sum() <= st["h"].size // 2          # islands emerge
    m0 = sim.mass()
    sim.run(1e9, max_steps=1000)
    st = sim.state()
    wet = st["h"] > 0.0
    assert np.abs(st["h"][wet] + st["Z"][wet] - H0).max() <= 1e-13 * H0
    assert np.abs(st["h"][~wet]).max(initial=0.0) == 0.0
    assert max(np.abs(st["hu"]).max(), np.abs(st["hv"]).max()) <= 1e-13 * H0
    assert abs(sim.mass() - m0) <= 1e-14 * m0


def test_mass_and_uniform_flow():
    """A random state with dry patches over a random bed on periodic jittered particles:
    mass to round-off through a dam break onto the dry patches; a uniform flow on a flat bed
    stays uniform (closure of the pair vectors)."""
    rng = np.random.default_rng(9)
    bed = rough_bed(9)
    points = jittered(18, 18, 0.45, 9)
    h = np.where(rng.uniform(size=points.shape[0]) < 0.2, 0.0,
                 rng.uniform(0.01, 1.0, points.shape[0]))
    sim = sw.Simulation2D(positions=points, topography=bed, h0=h,
                          hu0=rng.normal(0, 0.3, points.shape[0]),
                          hv0=rng.normal(0, 0.3, points.shape[0]), bc="periodic")
    m0 = sim.mass()
    sim.run(0.2)
    balance = sim.mass_balance()
    assert abs(balance["residual"]) <= 1e-13 * m0
    st = sim.state()
    assert np.all(np.isfinite(st["h"])) and st["h"].min() >= 0.0
    flow = sw.Simulation2D(positions=points, h0=0.8, hu0=0.4, hv0=-0.24, bc="periodic")
    gauges = sw.PlaneGauges(flow, [[0.3, 0.6], [0.9, 0.1]])
    flow.run(0.3, callbacks=[gauges])
    st = flow.state()
    near = np.argmin(np.hypot(points[:, 0] - 0.3, points[:, 1] - 0.6))
    assert gauges.x[0] == points[near, 0] and gauges.arrays()["h"][-1, 0] == st["h"][near]
    assert np.abs(st["h"] - 0.8).max() <= 1e-11
    assert np.abs(st["hu"] - 0.4).max() <= 1e-11 and np.abs(st["hv"] + 0.24).max() <= 1e-11


@pytest.mark.heavy
def test_dam_break_on_jittered_particles_converges():
    """A y-invariant dam break on particles jittered by 0.3 spacings (periodic in y) against
    a fine 1D solution: its L1 within 10 % of the unjittered set's and halving from n = 25 to
    50 at the default order 2."""
    ref = sw.Simulation(domain=(0.0, 1.0), n=2000, h0=lambda x: np.where(x < 0.5, 1.0, 0.2))
    ref.run(0.1)
    xr, hr = ref.state()["x"], ref.state()["h"]
    errors = {}
    for n in (25, 50):
        for amp in (0.0, 0.3):
            domain = ((0.0, 1.0), (0.0, 8.0 / n))
            sim = sw.Simulation2D(domain=domain, positions=jittered(n, 8, amp, n, domain),
                                  h0=lambda x, y: np.where(x < 0.5, 1.0, 0.2),
                                  bc={"bottom": "periodic", "top": "periodic"})
            sim.run(0.1)
            st = sim.state()
            errors[n, amp] = float(np.sum(np.abs(st["h"] - np.interp(st["x"], xr, hr))
                                          * sim.volumes) / np.sum(sim.volumes))
    for n in (25, 50):
        assert errors[n, 0.3] <= 1.1 * errors[n, 0.0]
    assert errors[50, 0.3] <= 0.6 * errors[25, 0.3]


def test_sources_on_particles_booked():
    """Rain, infiltration and Manning friction over a random bed on jittered particles at
    order 2: the rain booked is rate x area x t, nothing clipped (a film beside a lake lost
    12 % of the water before order 2 skipped such neighbourhoods), residual to round-off."""
    bed = rough_bed(2)
    sim = sw.Simulation2D(positions=jittered(16, 16, 0.4, 2), topography=bed,
                          h0=lambda x, y: np.maximum(0.4 - bed(x, y), 0.0), hu0=0.1, rain=0.05,
                          infiltration=0.01, friction={"manning": 0.03})
    sim.run(0.5)
    balance = sim.mass_balance()
    assert balance["rain"] == pytest.approx(0.05 * 0.5, rel=1e-12)
    assert balance["clipped"] <= 1e-12 * balance["now"]
    assert abs(balance["residual"]) <= 1e-13 * balance["now"]
    assert sim.state()["h"].min() >= 0.0


def random_scene(seed):
    """Random particles (uniform or jittered), bed, state, sides, order, integrator, flux and
    sources."""
    rng = np.random.default_rng(seed)
    if rng.uniform() < 0.5:
        points = rng.uniform(0.002, 0.998, (int(rng.integers(300, 700)), 2))
    else:
        points = jittered(int(rng.integers(14, 26)), int(rng.integers(14, 26)),
                          rng.uniform(0.0, 0.5), seed)
    bed = rough_bed(seed)
    level = rng.uniform(0.2, 0.9)
    count = points.shape[0]
    h = np.maximum(level - bed(points[:, 0], points[:, 1]), 0.0)
    h = np.where(rng.uniform(size=count) < 0.15, 0.0, h * rng.uniform(0.3, 1.5, count))
    kinds = [rng.choice(["wall", "periodic"]) for _ in range(2)]
    bc = {"left": kinds[0], "right": kinds[0], "bottom": kinds[1], "top": kinds[1]}
    options = dict(order=int(rng.integers(1, 3)), flux=str(rng.choice(["hll", "rusanov"])),
                   integrator=str(rng.choice(["euler", "ssprk2", "ssprk3"])))
    if options["integrator"] == "euler":
        options["cfl"] = 0.45
    sources = {}
    if rng.uniform() < 0.5:
        sources = dict(rain=float(rng.uniform(0.0, 0.1)), friction={"manning": 0.03})
    if rng.uniform() < 0.5:
        sources["mask"] = random_obstacles(rng)
    return dict(positions=points, topography=bed, h0=h, hu0=rng.normal(0, 0.2, count),
                hv0=rng.normal(0, 0.2, count), bc=bc, **options, **sources)


def random_obstacles(rng):
    """A random mask: a few discs and a thin wall of random angle with a breach."""
    centres, radii = rng.uniform(0.1, 0.9, (3, 2)), rng.uniform(0.03, 0.1, 3)
    angle, offset = rng.uniform(0.0, np.pi), rng.uniform(-0.2, 0.2)
    width, gap = rng.uniform(0.01, 0.05), rng.uniform(-0.3, 0.3)

    def mask(x, y):
        out = np.zeros(np.shape(x), dtype=bool)
        for (cx, cy), r in zip(centres, radii):
            out |= (x - cx) ** 2 + (y - cy) ** 2 < r * r
        across = np.cos(angle) * (x - 0.5) + np.sin(angle) * (y - 0.5) - offset
        along = -np.sin(angle) * (x - 0.5) + np.cos(angle) * (y - 0.5)
        return out | ((np.abs(across) < width) & (np.abs(along - gap) > 0.08))

    return mask


@pytest.mark.parametrize("seed", [0] + [pytest.param(s, marks=pytest.mark.heavy)
                                         for s in range(1, 8)])
def test_random_scenes_on_particles(seed):
    """Seeded random scenes (``random_scene``), 150 steps: finite, ``h >= 0``, nothing
    clipped beyond round-off, the mass balance closed to 1e-13 of the mass."""
    sim = sw.Simulation2D(**random_scene(seed))
    sim.run(1e9, max_steps=150)
    st = sim.state()
    balance = sim.mass_balance()
    assert all(np.all(np.isfinite(st[k])) for k in ("h", "hu", "hv"))
    assert st["h"].min() >= 0.0
    assert balance["clipped"] <= 1e-12 * max(balance["now"], balance["initial"])
    assert abs(balance["residual"]) <= 1e-13 * max(balance["now"], balance["initial"])


def test_resolution_places_particles_by_density():
    """``resolution=`` puts 3/4 of the particles where the density is 3 times larger (to a
    particle a row)."""
    points = particle_set(((0.0, 1.0), (0.0, 1.0)), (30, 30), None,
                          lambda x, y: np.where(x < 0.5, 3.0, 1.0) + 0.0 * y)
    left = np.count_nonzero(points[:, 0] < 0.5)
    assert abs(left / points.shape[0] - 0.75) <= 1.0 / 30


@pytest.mark.parametrize("kwargs, message", [
    (dict(positions=[[0.5, 0.5], [1.5, 0.5]]), "strictly inside"),
    (dict(positions=[[0.5, 0.5], [0.5, 0.5]]), "distinct"),
    (dict(positions=[[0.5, np.nan]]), "finite"),
    (dict(positions=[0.5, 0.5]), r"\(N, 2\)"),
    (dict(positions="abc"), r"\(N, 2\)"),
    (dict(resolution=2.0), "callable"),
    (dict(resolution=lambda x, y: -1.0 + 0 * x), "positive"),
    (dict(resolution=lambda x, y: 1.0 + 0 * x, n=(300, 300)), "at most 50000"),
    (dict(positions=[[0.5, 0.5]], positions_bc="transmissive"), "walls and periodic"),
    (dict(positions=[[0.5, 0.5]], integrator="hancock"), "hancock"),
    (dict(positions=[[0.5, 0.5], [0.2, 0.2]], mask=lambda x, y: x > 0.0), "every particle"),
    (dict(positions=[[0.5, 0.5], [0.2, 0.2]], mask=[1, 2]), "booleans"),
])
def test_bad_inputs_named(kwargs, message):
    kwargs = dict(kwargs)
    if "positions_bc" in kwargs:
        kwargs["bc"] = kwargs.pop("positions_bc")
    with pytest.raises(ValueError, match=message):
        sw.Simulation2D(**kwargs)


@pytest.mark.parametrize("order, seed", [(1, 5), (2, 6)])
def test_lake_at_rest_around_obstacles(order, seed):
    """A lake over a random rough bed with islands, around random obstacles (discs and a
    thin oblique wall with a breach, ``random_obstacles``) on jittered particles: still to
    round-off after 1000 steps, no water in the obstacles, mass to round-off."""
    bed, H0 = rough_bed(seed), 0.5
    sim = sw.Simulation2D(positions=jittered(22, 22, 0.4, seed), topography=bed,
                          h0=lambda x, y: np.maximum(H0 - bed(x, y), 0.0), order=order,
                          mask=random_obstacles(np.random.default_rng(seed)))
    assert sim.solid.sum() >= 10 and np.count_nonzero(sim.pairs.wall) >= 100
    m0 = sim.mass()
    sim.run(1e9, max_steps=1000)
    st = sim.state()
    wet = st["h"] > 0.0
    assert not np.any(wet & sim.solid)
    assert np.abs(st["h"][wet] + st["Z"][wet] - H0).max() <= 1e-13 * H0
    assert max(np.abs(st["hu"]).max(), np.abs(st["hv"]).max()) <= 1e-13 * H0
    assert abs(sim.mass() - m0) <= 1e-14 * m0


@pytest.mark.parametrize("seed", [1, 2])
def test_a_thin_wall_holds_two_levels(seed):
    """A wall one spacing thick between a deep and a shallow basin on particles jittered by
    0.45 spacings (the wall's particles leave gaps; the pairs through it sample the mask): no
    water crosses, the deep basin stays still, the dam break beyond it conserves mass."""
    points = jittered(24, 24, 0.45, seed)
    sim = sw.Simulation2D(positions=points, h0=lambda x, y: np.where(x < 0.5, 1.0, 0.3),
                          hu0=lambda x, y: np.where(x > 0.6, 0.2, 0.0),
                          mask=lambda x, y: np.abs(x - 0.5) < 0.5 / 24)
    left = (points[:, 0] < 0.5) & ~sim.solid
    start = sim.state()
    sim.run(0.5)
    st = sim.state()
    assert np.abs(st["h"][left] - start["h"][left]).max() <= 1e-14
    assert max(np.abs(st["hu"][left]).max(), np.abs(st["hv"][left]).max()) <= 1e-14
    assert abs(sim.mass_balance()["residual"]) <= 1e-13 * sim.mass()


@pytest.mark.parametrize("amp", [0.0, 0.4])
def test_flow_along_obstacle_walls_stays_uniform(amp):
    """A uniform flow along a channel whose banks are obstacles (particles on a lattice or
    jittered by 0.4 spacings, periodic along it): uniform to round-off. The wall's normal
    (from the mask) takes the pressure alone from a flow along it, and each particle's wall
    vectors sum along that normal (before that correction: 4.6 % off in ``hu`` at jitter 0.3,
    t = 1)."""
    points = jittered(30, 20, amp, 2)
    banks = lambda x, y: (y < 0.2) | (y > 0.8)      # noqa: E731
    sim = sw.Simulation2D(positions=points, h0=1.0, hu0=0.5, mask=banks,
                          bc={"left": "periodic", "right": "periodic"})
    sim.run(0.5)
    st, fluid = sim.state(), ~sim.solid
    tol = 1e-13 if amp == 0.0 else 1e-10   # the conditions hold to 1e-11 of sum |n|
    assert np.abs(st["h"][fluid] - 1.0).max() <= tol
    assert np.abs(st["hu"][fluid] - 0.5).max() <= tol and np.abs(st["hv"]).max() <= tol


def test_mask_forms_agree(tmp_path):
    """A function, an image and an array at the particles: the same solid particles and the
    wall pairs within 5 % (the image: its pixels) and 15 % (the array, known at the particles
    only, is the nearest particle's between them: 8 % more here), and a dam break around them
    conserves mass with dry obstacles."""
    from matplotlib import image
    points = jittered(20, 20, 0.3, 4)
    disc = lambda x, y: (x - 0.55) ** 2 + (y - 0.45) ** 2 < 0.2 ** 2       # noqa: E731
    Y, X = np.meshgrid((np.arange(400)[::-1] + 0.5) / 400, (np.arange(400) + 0.5) / 400,
                       indexing="ij")
    path = tmp_path / "disc.png"
    image.imsave(path, np.where(disc(X, Y), 0.0, 1.0), cmap="gray", vmin=0.0, vmax=1.0)
    runs = {}
    for name, mask in (("function", disc), ("image", str(path)),
                       ("array", disc(points[:, 0], points[:, 1]))):
        sim = sw.Simulation2D(positions=points, h0=lambda x, y: np.where(x < 0.25, 1.0, 0.1),
                              mask=mask)
        runs[name] = sim
    for name, within in (("image", 0.05), ("array", 0.15)):   # the array's: Voronoi cells
        assert np.array_equal(runs[name].solid, runs["function"].solid)
        same = np.mean(runs[name].pairs.wall != 0) / np.mean(runs["function"].pairs.wall != 0)
        assert abs(same - 1.0) <= within
    sim = runs["function"]
    sim.run(0.3)
    assert np.all(sim.state()["h"][sim.solid] == 0.0)
    assert abs(sim.mass_balance()["residual"]) <= 1e-13 * sim.mass()


@pytest.mark.heavy
def test_dam_break_along_an_oblique_masked_channel():
    """A dam break along a channel whose banks are a mask at 30 degrees to the axes, on
    particles jittered 0.3 spacings: L1(h) against a fine 1D run within 10 % of the same
    channel along x between box walls (mirror images). Measured at n = 50: 3.4e-2 against
    2.4e-2 (1.45x) while the wall pairs' neighbour in the vectors' linear moment was the
    solid particle, not the fluid particle's mirror; 1.04x since."""
    ref = sw.Simulation(domain=(-1.0, 1.0), n=2000, h0=lambda x: np.where(x < 0.0, 1.0, 0.2))
    ref.run(0.1)
    xr, hr = ref.state()["x"], ref.state()["h"]
    n, half = 40, 0.15
    c, s = math.cos(math.radians(30.0)), math.sin(math.radians(30.0))

    def along(x, y):
        return c * (x - 0.5) + s * (y - 0.5)

    sim = sw.Simulation2D(positions=jittered(n, n, 0.3, 7),
                          mask=lambda x, y: np.abs(-s * (x - 0.5) + c * (y - 0.5)) >= half,
                          h0=lambda x, y: np.where(along(x, y) < 0.0, 1.0, 0.2)).run(0.1)
    st = sim.state()
    near = ~sim.solid & (np.abs(along(st["x"], st["y"])) < 0.35)
    err = np.abs(st["h"] - np.interp(along(st["x"], st["y"]), xr, hr))[near]
    masked = np.sum(err * sim.volumes[near]) / np.sum(sim.volumes[near])
    domain = ((0.0, 1.0), (0.5 - half, 0.5 + half))
    box = sw.Simulation2D(domain=domain, positions=jittered(n, 12, 0.3, 7, domain),
                          h0=lambda x, y: np.where(x < 0.5, 1.0, 0.2)).run(0.1)
    st = box.state()
    near = np.abs(st["x"] - 0.5) < 0.35
    err = np.abs(st["h"] - np.interp(st["x"] - 0.5, xr, hr))[near]
    walled = np.sum(err * box.volumes[near]) / np.sum(box.volumes[near])
    assert masked <= 1.1 * walled
    assert abs(sim.mass_balance()["residual"]) <= 1e-13 * sim.mass()


@pytest.mark.heavy
def test_lake_at_rest_ten_thousand_steps():
    """Done-when 1 on particles: 1e4 steps over a random rough bed with islands, walls."""
    bed = rough_bed(11)
    H0 = 0.6
    sim = sw.Simulation2D(positions=jittered(24, 24, 0.45, 11), topography=bed,
                          h0=lambda x, y: np.maximum(H0 - bed(x, y), 0.0))
    m0 = sim.mass()
    sim.run(1e9, max_steps=10_000)
    st = sim.state()
    wet = st["h"] > 0.0
    assert np.abs(st["h"][wet] + st["Z"][wet] - H0).max() <= 1e-13 * H0
    assert max(np.abs(st["hu"]).max(), np.abs(st["hv"]).max()) <= 1e-13 * H0
    assert abs(sim.mass() - m0) <= 1e-14 * m0


@pytest.mark.heavy
@pytest.mark.vulkan
@pytest.mark.subprocess
def test_particles_run_on_vulkan_as_on_the_cpu(tmp_path):
    """Thacker's paraboloid on jittered particles on lavapipe: the CPU's steps and state
    (measured: the same bits), the mass to round-off. (Pairs of i32 and f64 members in one
    block were misaligned on Vulkan: each type has its own.)"""
    points = "jittered(30, 30, 0.3, 1, ((0, 4), (0, 4)))"
    check_thacker_on_vulkan(tmp_path, "from test_plane_particles import jittered\n"
                            f"where = {{'positions': {points}}}",
                            {"positions": jittered(30, 30, 0.3, 1, ((0, 4), (0, 4)))})
