"""Viewer handlers as plain functions on a Simulation: water by mouse, keys, pause, frames."""
import math
from pathlib import Path

import numpy as np
import pytest

import sphsw_ti
from sphsw_ti.viz import render
from sphsw_ti.viz import viewer
sphsw_ti.init("cpu")


def valley(x):
    return 4.0 * (x - 0.5) ** 2


@pytest.fixture(scope="module")
def sim():
    """A valley with a little water at the bottom and dry banks (the sandbox)."""
    return sphsw_ti.Simulation((0.0, 1.0), 200, topography=valley,
                               h0=lambda x: np.maximum(0.2 - valley(x), 0.0), bc="wall")


@pytest.fixture()
def v(sim, tmp_path):
    sim.reset()
    sim.cfl = 0.9
    return viewer.Viewer(sim, show_window=False, steps_per_frame=8, snapshot_dir=tmp_path)


def test_adding_water_raises_mass_by_what_was_added(v, sim):
    m0 = sim.mass()
    added = viewer.add_water(v, 0.85)            # on a dry bank
    assert added > 0
    assert math.isclose(sim.mass() - m0, added, rel_tol=1e-12)
    assert v.added_mass == added
    assert v.mass_drift() < 1e-15                # measured 1.1e-16 (the bound was 1e-14)
    h = sim.state()["h"]
    assert h[np.abs(sim.x - 0.85) < 0.5 * v.hump_width].min() > 0
    for _ in range(5):                           # walls: the water stays accounted for
        viewer.step(v)
    assert v.mass_drift() < 1e-15                # measured 1.1e-16 (the bound was 1e-12)


def test_removing_water_lowers_mass_and_keeps_depth_nonnegative(v, sim):
    m0 = sim.mass()
    removed = viewer.add_water(v, 0.5, remove=True, height=1.0)
    h = sim.state()["h"]
    assert removed < 0 and h.min() >= 0.0
    assert math.isclose(sim.mass() - m0, removed, rel_tol=1e-12)
    assert v.mass_drift() < 1e-15                # measured 1.4e-16 (the bound was 1e-14)


def test_mouse_maps_the_cursor_to_x_and_ignores_clicks_outside_the_plot(v, sim):
    panel = v.renderer.panels[0]
    ax0, ay0, ax1, ay1 = panel.area
    assert viewer.on_mouse(v, (0.5 * (ax0 + ax1), ay1 + 0.05)) == 0.0      # on the HUD
    before = sim.state()["h"]
    cx = ax0 + 0.25 * (ax1 - ax0)
    assert viewer.on_mouse(v, (cx, 0.5 * (ay0 + ay1))) > 0
    gained = sim.state()["h"] - before
    assert abs(sim.x[np.argmax(gained)] - 0.25) < 2 * sim.dx
    assert viewer.on_mouse(v, (cx, 0.5 * (ay0 + ay1)), remove=True) < 0


def test_pause_stops_time_and_resume_restarts_it(v, sim):
    assert viewer.on_key(v, " ") == "pause"
    t = sim.t
    assert viewer.step(v) == 0 and sim.t == t
    assert viewer.on_key(v, " ") == "resume"
    assert viewer.step(v) == 8 and sim.t > t


def test_reset_restores_the_initial_state_and_clears_the_added_mass(v, sim):
    h0 = sim.state()["h"]
    viewer.add_water(v, 0.3)
    viewer.step(v)
    assert viewer.on_key(v, "r") == "reset"
    st = sim.state()
    assert st["t"] == 0.0 and v.added_mass == 0.0 and np.array_equal(st["h"], h0)


def test_step_and_cfl_keys_and_quit(v, sim):
    viewer.on_key(v, "+")
    assert v.steps_per_frame == 16 and not v.auto_steps
    viewer.on_key(v, "-")
    viewer.on_key(v, "-")
    assert v.steps_per_frame == 4
    for _ in range(5):
        viewer.on_key(v, "-")
    assert v.steps_per_frame == 1
    viewer.on_key(v, "[")
    assert math.isclose(sim.cfl, 0.85)
    viewer.on_key(v, "]")
    viewer.on_key(v, "]")
    viewer.on_key(v, "]")
    assert sim.cfl == 1.0
    assert viewer.on_key(v, "x") == ""
    assert viewer.on_key(v, "q") == "quit" and not v.running


def test_automatic_steps_per_frame_follow_the_step_budget(sim, monkeypatch):
    """The controller picks the count whose stepping takes STEP_BUDGET_S from the measured cost
    of a step, growing at most 4x a frame. A fake clock makes every step cost exactly ``cost``
    (the viewer times a frame with time.perf_counter)."""
    cost = [viewer.STEP_BUDGET_S / 100.0]                  # the budget holds 100 steps
    monkeypatch.setattr(viewer.time, "perf_counter", lambda: cost[0] * sim.steps)
    auto = viewer.Viewer(sim, show_window=False)
    assert auto.auto_steps and auto.steps_per_frame == 4
    counts = []
    for _ in range(5):
        assert viewer.step(auto) == (counts[-1] if counts else 4)   # it takes what it chose
        counts.append(auto.steps_per_frame)
    assert counts[:2] == [16, 64]                          # 4x a frame, not at once
    assert all(99 <= c <= 100 for c in counts[2:]), counts  # then the budget: 100 steps
    cost[0] /= 1e4                  # steps got much cheaper: the cost estimate follows smoothly
    grown = []
    for _ in range(20):
        viewer.step(auto)
        grown.append(auto.steps_per_frame)
    assert all(a < b <= 4 * a for a, b in zip([counts[-1]] + grown[:5], grown[:5])), grown
    assert grown[-1] == viewer.MAX_STEPS_PER_FRAME, grown   # and stops at the cap
    cost[0] = 100.0 * viewer.STEP_BUDGET_S                 # a step costs 100 budgets
    viewer.step(auto)
    assert auto.steps_per_frame == 1


def test_save_key_and_recorded_frames_read_back(v, sim, tmp_path):
    from PIL import Image
    assert viewer.on_key(v, "s") == "save"
    paths = v.record(tmp_path / "rec", 3, script={1: lambda w: viewer.add_water(w, 0.5)})
    for p in v.saved + paths:
        with Image.open(p) as im:
            assert im.size == v.renderer.res
    assert len(paths) == 3 and v.added_mass > 0
    lines = v.hud()
    assert any("fps" in line for line in lines) and any("mass drift" in line for line in lines)
    v.renderer.close()


def test_live_window_without_a_display_fails_in_one_sentence(sim, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="no display"):
        render.Renderer(sim, show_window=True)


def test_recorded_frames_spread_over_the_duration(sim, tmp_path):
    """Offscreen demo frames advanced a few steps each (Stoker's 5th frame at t = 0.08 of 3)."""
    sim.reset()
    seen = []
    rec = viewer.Viewer(sim, show_window=False, steps_per_frame=8, snapshot_dir=tmp_path)
    rec.on_step = lambda v, steps: seen.append(v.sim.t)
    paths = rec.record(tmp_path / "frames", 5, duration=2.0)
    assert len(paths) == 5 and all(Path(p).stat().st_size > 0 for p in paths)
    assert seen == [0.5, 1.0, 1.5, 2.0] or seen == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert sim.t == 2.0
