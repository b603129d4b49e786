"""The plane's 3D view: the camera's rays, clicks that add and remove water, the keys and
drags as plain functions, the pixels of GGUI frames (offscreen on lavapipe), whole frames,
and the matplotlib frames where Vulkan is absent."""
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import taichi as ti

import sphsw_ti
from sphsw_ti import Simulation2D
from sphsw_ti.viz import plane_view
from sphsw_ti.viz.plane_view import PlaneRenderer, PlaneViewer
sphsw_ti.init("cpu")
ROOT = Path(__file__).resolve().parent.parent
DOMAIN = ((-1.0, 1.0), (-0.5, 1.5))


def islands(seed, n=(36, 30)):
    """A lake at rest (H = 0.3) over a random bed of bumps, some emerging as islands."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform((-1.0, -0.5), (1.0, 1.5), size=(6, 2))
    heights = rng.uniform(0.3, 0.8, size=6)

    def bed(x, y):
        return sum(a * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / 0.08)
                   for (cx, cy), a in zip(centres, heights))
    return Simulation2D(DOMAIN, n, topography=bed, h0=lambda x, y: np.maximum(0.3 - bed(x, y), 0.0))


@pytest.fixture(scope="module")
def sim():
    return islands(7)


@pytest.fixture()
def v(sim):
    sim.reset()
    return PlaneViewer(sim, renderer=PlaneRenderer(sim, backend="matplotlib"), steps_per_frame=2)


def top_down(renderer):
    renderer.home()
    renderer.camera.pitch, renderer.camera.yaw = 90.0, -90.0


def expected_top_down(renderer, cursor, z):
    """Where the ray through ``cursor`` of a camera straight down meets the plane at world
    height ``z``: the pinhole's similar triangles, not the camera's own basis."""
    cam = renderer.camera
    height = cam.target[2] + cam.distance - z
    tan = math.tan(0.5 * math.radians(cam.fov))
    aspect = renderer.res[0] / renderer.res[1]
    return (renderer.centre[0] + (2 * cursor[0] - 1) * tan * aspect * height,
            renderer.centre[1] + (2 * cursor[1] - 1) * tan * height)


def relative_residual(sim):
    mb = sim.mass_balance()
    return abs(mb["residual"]) / mb["now"]


def test_a_click_adds_water_under_the_cursor_and_the_mass_balance_closes(v, sim):
    """Straight down over random cursors: the bump's centroid sits where the similar triangles
    put the cursor on the surface it hit; the change is booked as added to round-off."""
    r = v.renderer
    top_down(r)
    rng = np.random.default_rng(3)
    for cursor in rng.uniform((0.4, 0.3), (0.6, 0.7), size=(4, 2)):
        before = sim.state()["h"]
        hit = r.pick(cursor)
        added = plane_view.click(v, cursor)
        gained = sim.state()["h"] - before
        assert added > 0 and math.isclose(gained.sum() * sim.dx * sim.dy, added, rel_tol=1e-12)
        centroid = ((gained * sim.x).sum() / gained.sum(), (gained * sim.y).sum() / gained.sum())
        assert math.dist(centroid, hit) < 0.5 * sim.dx          # a bump inside the box
        i = int(np.argmin(np.abs(sim.x[:, 0] - hit[0])))
        j = int(np.argmin(np.abs(sim.y[0] - hit[1])))
        st_before_top = r.exaggeration * (sim.state()["Z"][i, j] - sim.z_datum + before[i, j])
        assert math.dist(hit, expected_top_down(r, cursor, st_before_top)) < 2 * sim.dx
        assert relative_residual(sim) <= 1e-13
    assert math.isclose(v.added_mass, sim.mass_balance()["added"], rel_tol=1e-13)


def test_oblique_rays_hit_the_surface_they_pass_and_removal_keeps_depths_nonnegative(v, sim):
    r = v.renderer
    rng = np.random.default_rng(5)
    for yaw, pitch in rng.uniform((0.0, 20.0), (360.0, 80.0), size=(4, 2)):
        r.camera.yaw, r.camera.pitch = yaw, pitch
        cursor = rng.uniform(0.45, 0.55, size=2)
        hit = r.pick(cursor)
        assert hit is not None
        eye, d = r.camera.ray(cursor, r.res[0] / r.res[1])
        p = np.array([hit[0] - r.centre[0], hit[1] - r.centre[1]])
        s = (p - eye[:2]) @ d[:2] / (d[:2] @ d[:2])      # on the ray, seen from above
        assert np.linalg.norm(eye[:2] + s * d[:2] - p) < 1e-9
        removed = plane_view.click(v, cursor, remove=True)
        assert removed <= 0 and sim.state()["h"].min() >= 0.0
        assert relative_residual(sim) <= 1e-13
    assert r.pick((0.5, 0.999)) is None or r.camera.pitch > 0    # sky, or the box's far side


def test_drags_orbit_and_zoom_and_are_no_clicks(v, sim):
    r = v.renderer
    mass = sim.mass()
    yaw, pitch, dist = r.camera.yaw, r.camera.pitch, r.camera.distance
    plane_view.on_button(v, ti.ui.LMB, (0.5, 0.5), True)
    plane_view.on_drag(v, (0.505, 0.5))                  # under DRAG_START: still a click
    assert r.camera.yaw == yaw
    plane_view.on_drag(v, (0.6, 0.45))
    assert plane_view.on_button(v, ti.ui.LMB, (0.6, 0.45), False) == 0.0
    assert sim.mass() == mass
    assert r.camera.yaw != yaw and r.camera.pitch != pitch
    plane_view.on_button(v, ti.ui.RMB, (0.5, 0.5), True)
    plane_view.on_drag(v, (0.5, 0.6))
    plane_view.on_button(v, ti.ui.RMB, (0.5, 0.6), False)
    assert math.isclose(r.camera.distance, dist * math.exp(0.2))
    assert plane_view.on_key(v, "c") == "home"
    assert (r.camera.yaw, r.camera.pitch, r.camera.distance) == (yaw, pitch, dist)
    for key in (ti.ui.LEFT, ti.ui.UP, "z"):
        plane_view.on_key(v, key)
    assert r.camera.yaw == (yaw - 15) % 360 and r.camera.pitch == pitch + 10
    assert math.isclose(r.camera.distance, 0.8 * dist)
    for _ in range(20):
        plane_view.on_key(v, ti.ui.UP)
    assert r.camera.pitch == 90.0
    assert plane_view.on_key(v, "v") == "speed" and plane_view.on_key(v, "v") == "depth"
    plane_view.on_key(v, "[")
    assert sim.options.cfl == 0.85
    plane_view.on_key(v, "]")
    assert plane_view.on_key(v, " ") == "pause" and plane_view.on_key(v, " ") == "resume"
    plane_view.click(v, (0.5, 0.5))
    assert plane_view.on_key(v, "r") == "reset" and v.added_mass == 0.0


def test_the_relief_is_drawn_readable_and_large_lattices_are_subsampled(sim):
    r = PlaneRenderer(sim, backend="matplotlib")
    assert r.exaggeration * r.relief >= plane_view.RELIEF_SHARE * r.span * (1 - 1e-12)
    assert r.exaggeration == max(1.0, plane_view.RELIEF_SHARE * r.span / r.relief)
    rng = np.random.default_rng(11)
    for nx, ny, budget in zip(rng.integers(2, 3000, 30), rng.integers(2, 3000, 30),
                              rng.integers(4, 40000, 30)):
        s = plane_view.stride_for((nx, ny), budget)
        ia, ib = plane_view.samples(nx, s), plane_view.samples(ny, s)
        assert len(ia) * len(ib) <= budget and ia[-1] == nx - 1 and ib[-1] == ny - 1
        if s > 1:
            assert len(plane_view.samples(nx, s - 1)) * len(plane_view.samples(ny, s - 1)) > budget
    for bad, name in (({"color_by": "height"}, "color_by"), ({"exaggeration": 0.0}, "exaggeration"),
                      ({"vertex_budget": 3}, "vertex_budget"), ({"wet_depth": -1.0}, "wet_depth")):
        with pytest.raises(ValueError, match=name):
            PlaneRenderer(sim, backend="matplotlib", **bad)


# ---------------------------------------------------------------- GGUI frames (lavapipe)
def is_water(img):
    rgb = img.astype(int)
    return rgb[..., 2] > rgb[..., 0] + 20


def is_ground(img):
    rgb = img.astype(int)
    return (rgb[..., 0] > rgb[..., 2] + 20) & (rgb[..., 0] >= rgb[..., 1])


@pytest.fixture(scope="module")
def gv(sim, ggui):
    sim.reset()
    viewer = PlaneViewer(sim, show_window=False, steps_per_frame=2)
    yield viewer
    viewer.renderer.close()


def particle_pixels(r, sim):
    """Each particle's pixel (column, row from the top) under a camera straight down, and
    whether its 3 x 3 neighbourhood is all wet or all dry (shores left out)."""
    st = sim.state()
    Z = st["Z"] - sim.z_datum
    wet = st["h"] > 0
    z = r.exaggeration * np.where(wet, Z + st["h"], Z)
    cam = r.camera
    height = cam.target[2] + cam.distance - z
    tan = math.tan(0.5 * math.radians(cam.fov))
    aspect = r.res[0] / r.res[1]
    cx = 0.5 + 0.5 * (st["x"] - r.centre[0]) / (tan * aspect * height)
    cy = 0.5 + 0.5 * (st["y"] - r.centre[1]) / (tan * height)
    col = np.floor(cx * r.res[0]).astype(int)
    row = (r.res[1] - 1 - np.floor(cy * r.res[1])).astype(int)
    pad = np.pad(wet, 1, mode="edge")
    window = np.stack([pad[1 + a:pad.shape[0] - 1 + a, 1 + b:pad.shape[1] - 1 + b]
                       for a in (-1, 0, 1) for b in (-1, 0, 1)])
    off_hud = ~np.vectorize(lambda a, b: plane_view.on_hud(r, (a, b)))(cx, cy)
    return col, row, window.all(0) & off_hud, (~window).all(0) & off_hud


def test_top_down_frames_are_water_over_wet_particles_and_ground_over_dry(gv, sim):
    r = gv.renderer
    top_down(r)
    for color_by in ("depth", "speed"):
        r.color_by = color_by
        img = r.image(gv.huds())
        col, row, inner_wet, inner_dry = particle_pixels(r, sim)
        assert inner_wet.sum() > 100 and inner_dry.sum() > 20
        assert is_water(img[row[inner_wet], col[inner_wet]]).all()
        assert is_ground(img[row[inner_dry], col[inner_dry]]).all()
    r.color_by = "depth"


def test_a_click_on_an_island_turns_the_pixel_under_the_cursor_to_water(gv, sim):
    """From oblique cameras: a pixel showing ground whose ray meets a dry particle's top
    inside the box (not the bed seen past the box's open sides), clicked, shows water in the
    next frame, and the balance closes."""
    r = gv.renderer
    rng = np.random.default_rng(2)
    turned = 0
    for yaw, pitch in rng.uniform((0.0, 35.0), (360.0, 80.0), size=(6, 2)):
        r.home()
        r.camera.yaw, r.camera.pitch = yaw, pitch
        img = r.image(gv.huds())
        rows, cols = np.nonzero(is_ground(img))
        for k in rng.permutation(rows.size)[:50]:
            cursor = ((cols[k] + 0.5) / r.res[0], 1.0 - (rows[k] + 0.5) / r.res[1])
            hit = r.pick(cursor)
            if hit is None or plane_view.on_hud(r, cursor):
                continue
            i = int(np.argmin(np.abs(sim.x[:, 0] - hit[0])))
            j = int(np.argmin(np.abs(sim.y[0] - hit[1])))
            if 2 <= i < sim.shape[0] - 2 and 2 <= j < sim.shape[1] - 2 and sim.state()["h"][i, j] == 0:
                break
        else:
            continue
        assert plane_view.click(gv, cursor, height=0.3) > 0
        after = r.image(gv.huds())
        assert is_water(after[rows[k] - 1:rows[k] + 2, cols[k] - 1:cols[k] + 2]).all()
        assert relative_residual(sim) <= 1e-13
        turned += 1
    assert turned >= 4


def test_record_writes_whole_frames_or_none(gv, sim, tmp_path):
    from PIL import Image
    paths = gv.record(tmp_path / "rec", 3, prefix="lake")
    assert [Path(p).name for p in paths] == ["lake_0000.png", "lake_0001.png", "lake_0002.png"]
    for p in paths:
        with Image.open(p) as im:
            assert im.size == gv.renderer.res
    window = gv.renderer.window

    def broken(path):
        Path(path).write_bytes(b"\x89PNG half")
        raise OSError("disk full")
    real, window.save_image = window.save_image, broken
    try:
        with pytest.raises(OSError):
            gv.record(tmp_path / "broken", 2)
    finally:
        window.save_image = real
    assert list((tmp_path / "broken").iterdir()) == []
    assert sorted(p.name for p in (tmp_path / "rec").iterdir()) == [Path(p).name for p in paths]


@pytest.mark.subprocess
def test_without_vulkan_the_frames_come_from_matplotlib(tmp_path):
    script = (f"import sys; sys.path.insert(0, {str(ROOT)!r});"
              "import sphsw_ti; sphsw_ti.init('cpu');"
              "from sphsw_ti.viz.plane_view import PlaneViewer;"
              "sim = sphsw_ti.Simulation2D(((0, 1), (0, 1)), (12, 12), h0=lambda x, y: 0.1 + 0.1 * (x < 0.5));"
              "v = PlaneViewer(sim, show_window=False, steps_per_frame=3);"
              f"paths = v.record({str(tmp_path)!r}, 2); print(v.renderer.backend, len(paths), sim.steps)")
    env = {**os.environ, "VK_ICD_FILENAMES": "/nonexistent.json"}
    proc = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True,
                          timeout=180)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split()[-3:] == ["matplotlib", "2", "3"]
    notices = [line for line in proc.stderr.splitlines() if line.startswith("sphsw:")]
    assert len(notices) == 1 and "matplotlib" in notices[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frame_0000.png", "frame_0001.png"]


# ---------------------------------------------------------------- particles anywhere
def particle_islands(seed, n=(30, 26)):
    """``islands`` on a lattice jittered by 0.35 spacings, with a round obstacle."""
    lattice = islands(seed, n)
    rng = np.random.default_rng(seed)
    (x0, x1), (y0, y1) = DOMAIN
    dx, dy = (x1 - x0) / n[0], (y1 - y0) / n[1]
    X, Y = lattice.x.ravel(), lattice.y.ravel()
    points = np.column_stack([X, Y]) + 0.35 * rng.uniform(-1, 1, (X.size, 2)) * (dx, dy)
    Z = lattice.state()["Z"].ravel()            # each particle keeps its lattice site's bed
    return Simulation2D(DOMAIN, positions=points, topography=Z, h0=np.maximum(0.3 - Z, 0.0),
                        mask=lambda x, y: (x - 0.5) ** 2 + (y - 1.0) ** 2 < 0.15 ** 2)


@pytest.fixture(scope="module")
def psim():
    pytest.importorskip("scipy")
    return particle_islands(7)


def test_particles_draw_pick_and_click_without_vulkan(psim, tmp_path):
    """On particles anywhere: the matplotlib figure and frame, a top-down pick where the
    pinhole puts it (the nearest particle's surface), a click that adds the bump's water
    through ``set_state`` with the balance closed."""
    from sphsw_ti.viz.plane_plots import save_plane_figure
    psim.reset()
    path = save_plane_figure(psim.state(), tmp_path / "p.png", solid=psim.solid)
    assert path.stat().st_size > 10_000
    v = PlaneViewer(psim, renderer=PlaneRenderer(psim, backend="matplotlib"), steps_per_frame=2)
    r = v.renderer
    assert r.irregular and r.px.size == psim.shape[0]
    top_down(r)
    for cursor in ((0.5, 0.5), (0.42, 0.6), (0.6, 0.35)):
        hit = r.pick(cursor)
        k = int(np.argmin(np.hypot(psim.x - hit[0], psim.y - hit[1])))
        st = psim.state()
        z = r.exaggeration * (st["Z"][k] - psim.z_datum + st["h"][k])
        assert np.allclose(hit, expected_top_down(r, cursor, z), atol=1e-6)
    added = plane_view.click(v, (0.5, 0.5), height=0.2)
    assert added > 0 and v.added_mass == added
    v.frame()
    assert abs(psim.mass_balance()["residual"]) <= 1e-13 * psim.mass()
    assert "particles" in v.hud()[0] and str(psim.shape[0]) in v.hud()[0]


def test_particle_frames_are_water_over_wet_particles_and_ground_over_dry(psim, ggui):
    """GGUI offscreen, straight down, on particles anywhere (depth and speed colours): water
    pixels over particles whose neighbours within 1.5 spacings are all wet, ground over
    those whose neighbours are all dry (shores, the mesh's rim and the HUD left out)."""
    from scipy.spatial import cKDTree
    psim.reset()
    r = PlaneRenderer(psim, show_window=False)
    try:
        top_down(r)
        st = psim.state()
        wet = st["h"] > 0
        points = np.column_stack([psim.x, psim.y])
        near = cKDTree(points).query_ball_point(points, 1.5 * r.spacing)
        (x0, x1), (y0, y1) = DOMAIN            # the mesh's rim (the particles' hull) left out
        inside = (np.minimum(psim.x - x0, x1 - psim.x) > 1.5 * r.spacing) & \
            (np.minimum(psim.y - y0, y1 - psim.y) > 1.5 * r.spacing)
        all_wet = np.array([wet[k].all() for k in near]) & ~psim.solid & inside
        all_dry = np.array([(~wet[k]).all() and not psim.solid[k].any() for k in near]) & inside
        Z = st["Z"] - psim.z_datum
        z = r.exaggeration * np.where(wet, Z + st["h"], Z)
        cam = r.camera
        height = cam.target[2] + cam.distance - z
        tan = math.tan(0.5 * math.radians(cam.fov))
        cx = 0.5 + 0.5 * (psim.x - r.centre[0]) / (tan * r.res[0] / r.res[1] * height)
        cy = 0.5 + 0.5 * (psim.y - r.centre[1]) / (tan * height)
        col = np.floor(cx * r.res[0]).astype(int)
        row = (r.res[1] - 1 - np.floor(cy * r.res[1])).astype(int)
        off_hud = ~np.array([plane_view.on_hud(r, (a, b)) for a, b in zip(cx, cy)])
        for color_by in ("depth", "speed"):
            r.color_by = color_by
            img = r.image([])
            off_hud = ~np.array([plane_view.on_hud(r, (a, b)) for a, b in zip(cx, cy)])
            inner_wet, inner_dry = all_wet & off_hud, all_dry & off_hud
            assert inner_wet.sum() > 100 and inner_dry.sum() > 10
            assert is_water(img[row[inner_wet], col[inner_wet]]).all()
            assert is_ground(img[row[inner_dry], col[inner_dry]]).all()
    finally:
        r.close()
