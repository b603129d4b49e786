"""The renderer, GGUI (offscreen on lavapipe) and the matplotlib fallback: pixels of real frames."""
import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import sphsw_ti
from sphsw_ti import cases
from sphsw_ti.viz import animate
from sphsw_ti.viz import render
sphsw_ti.init("cpu")
BACKENDS = ["ggui", "matplotlib"]


def is_colour(pixels, colour, tol=3):
    return np.all(np.abs(pixels.astype(int) - np.round(np.array(colour) * 255)) <= tol, axis=-1)


@pytest.fixture(scope="module")
def thacker():
    """Thacker's bowl at t = 0.5: water in the middle, dry banks on both sides."""
    sim = cases.load(cases.find("thacker")).simulation(400)
    sim.run(0.5)
    return sim


@pytest.fixture(scope="module")
def renderers(thacker, ggui):
    made = {b: render.Renderer(thacker, backend=b, particles=False) for b in BACKENDS}
    yield made
    made["ggui"].close()


def pixel_columns(r, sim):
    """Per particle: pixel column, row of Z, row of H (rows from the top), h."""
    st = sim.state()
    Z = st["Z"] - sim.z_datum
    col, row_z = r.pixel_of(0, st["x"], Z)
    _, row_h = r.pixel_of(0, st["x"], Z + st["h"])
    return col, row_z, row_h, st["h"]


def test_nothing_allocated_until_drawn(thacker, ggui):
    r = render.Renderer(thacker, backend="ggui")
    assert r.window is None and r._geometry is None and r._figure is None


@pytest.mark.parametrize("backend", BACKENDS)
def test_water_colour_exactly_over_wet_particles(renderers, thacker, backend):
    check_water_over_wet(renderers[backend], thacker)


@pytest.mark.heavy
@pytest.mark.parametrize("backend", BACKENDS)
def test_irregular_particles_are_drawn_at_their_positions(ggui, backend):
    """Thacker's bowl on particles four times as dense at the left end as at the right: the
    water still fills exactly the columns of the wet particles."""
    case = cases.load(cases.find("thacker"))
    a, b = case.domain
    sim = dataclasses.replace(case, particles={"resolution": [[a, 4.0], [b, 1.0]]}).simulation(400)
    assert sim.lattice.irregular
    sim.run(0.5)
    r = render.Renderer(sim, backend=backend, particles=False)
    try:
        check_water_over_wet(r, sim)
    finally:
        r.close()


def check_water_over_wet(r, sim):
    img = r.image()
    assert img.shape == (r.res[1], r.res[0], 3)
    col, row_z, row_h, h = pixel_columns(r, sim)
    water = is_colour(img, render.WATER)
    wet = h > 0
    assert wet.sum() > 50 and (~wet).sum() >= 30
    deep = wet & (row_z - row_h >= 6)
    assert deep.sum() > 50
    for i in np.flatnonzero(deep):   # water fills the column between Z and H (line on top)
        assert water[row_h[i] + 3:row_z[i] - 1, col[i]].all(), i
    dry_inside = ~wet & ~np.roll(wet, 1) & ~np.roll(wet, -1)
    dry_inside[[0, -1]] = False
    for i in np.flatnonzero(dry_inside):   # no water at all in the column of a dry particle
        assert not water[:, col[i]].any(), i
    # every water pixel lies within one particle spacing of a wet particle
    water_cols = np.flatnonzero(water.any(axis=0))
    wet_cols = col[wet]
    spacing = max(1, int(np.ceil(np.diff(col).max())))
    assert np.min(np.abs(water_cols[:, None] - wet_cols[None, :]), axis=1).max() <= spacing


@pytest.mark.parametrize("backend", BACKENDS)
def test_ground_colour_below_Z(renderers, thacker, backend):
    r = renderers[backend]
    img = r.image()
    ground = is_colour(img, render.GROUND)
    col, row_z, _, _ = pixel_columns(r, thacker)
    _, bottom = r.pixel_of(0, 0.0, r.panels[0].box[2])
    left, _ = r.pixel_of(0, r.panels[0].box[0], 0.0)
    inside = np.flatnonzero((col > left + 10) & (col < r.pixel_of(0, r.panels[0].box[1], 0.0)[0] - 2))
    assert inside.size > thacker.n * 0.9
    for i in inside:   # clear of the tick marks (8 px); 4 px below Z clears the surface line on the banks
        assert ground[row_z[i] + 4:bottom - 8, col[i]].all(), i
    sky = is_colour(img, render.BACKGROUND)
    _, top = r.pixel_of(0, 0.0, r.panels[0].box[3])
    assert sky[top + 3, col[thacker.n // 2]]       # above the water: background


@pytest.mark.parametrize("backend", BACKENDS)
def test_saved_png_reads_back(renderers, backend, tmp_path):
    from matplotlib.image import imread
    r = renderers[backend]
    path = r.save(tmp_path / "frame.png")
    back = np.round(imread(path)[:, :, :3] * 255).astype(np.uint8)
    assert back.shape == (r.res[1], r.res[0], 3)
    assert np.mean(np.all(back == r.image(), axis=-1)) > 0.99


def test_frames_at_times_and_every_k_steps_then_movies(renderers, thacker, tmp_path):
    r = renderers["ggui"]
    times = [0.6, 0.7, 0.8]
    paths = render.write_frames(thacker, tmp_path / "a", times=times, renderer=r)
    assert [p.name for p in map(Path, paths)] == ["frame_0000.png", "frame_0001.png", "frame_0002.png"]
    assert abs(thacker.t - 0.8) < 1e-12
    steps0 = thacker.steps
    more = render.write_frames(thacker, tmp_path / "b", every=5, t_end=thacker.t + 1e-9 + 0.01,
                               renderer=r, prefix="k")
    assert len(more) == 1 + -(-(thacker.steps - steps0) // 5)
    from PIL import Image
    for p in paths + more:
        with Image.open(p) as im:
            assert im.size == r.res
    outs = animate.movies(paths, tmp_path / "movie", fps=5)
    assert animate.frame_count(outs[0]) == len(paths)
    if animate.ffmpeg_available():
        assert outs[1].suffix == ".mp4" and outs[1].stat().st_size > 0


def test_auto_falls_back_to_matplotlib_with_one_line(thacker, monkeypatch, capsys):
    monkeypatch.setattr(render, "_GGUI_STATE", {"ok": False, "why": "Vulkan must be available for GGUI"})
    r = render.Renderer(thacker, backend="auto")
    assert r.backend == "matplotlib"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Vulkan" in err and "matplotlib" in err
    with pytest.raises(RuntimeError):
        render.Renderer(thacker, backend="ggui")


@pytest.mark.subprocess
def test_no_vulkan_process_still_writes_frames(tmp_path):
    """A real machine without a Vulkan driver (the ICD pointed at nothing): one notice, a PNG."""
    script = ("import sphsw_ti; from sphsw_ti import cases; from sphsw_ti.viz import render; sphsw_ti.init('cpu');"
              "sim = cases.load(cases.find('stoker')).simulation(100);"
              f"print(render.write_frames(sim, {str(tmp_path)!r}, times=[0.5]))")
    env = {**__import__("os").environ, "VK_ICD_FILENAMES": "/nonexistent.json"}
    proc = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    notices = [line for line in proc.stderr.splitlines() if line.startswith("sphsw:")]
    assert len(notices) == 1 and "matplotlib" in notices[0]
    assert (tmp_path / "frame_0000.png").stat().st_size > 0


@pytest.mark.subprocess
def test_ggui_leaves_no_imgui_ini_in_the_working_directory(tmp_path, ggui):
    """GGUI's ImGui wrote imgui.ini into the user's folder when a window was destroyed."""
    script = (f"import sys; sys.path.insert(0, {str(Path(__file__).resolve().parent.parent)!r});"
              "import sphsw_ti; from sphsw_ti import cases; from sphsw_ti.viz import render; sphsw_ti.init('cpu');"
              "sim = cases.load(cases.find('stoker')).simulation(100);"
              "r = render.Renderer(sim, backend='ggui'); r.save('a.png'); r.close(); r.save('b.png')")
    proc = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.png"]
