"""What a scene does not need is compiled away, and gives the general path's bits."""
import re

import numpy as np
import pytest

import sphsw_ti


def bump(x):
    return 0.3 * np.exp(-((x - 6.0) / 1.5) ** 2)


def wet_dam(x):
    return np.where(x < 4.0, 1.5, 0.4)


SCENES = {   # name: (keyword arguments, specialization the scene allows)
    "flat": (dict(topography=0.0, h0=lambda x: np.where(x < 4.0, 1.5, 0.0)), "flat"),
    "wet": (dict(topography=bump, h0=wet_dam), "wet"),
    # wet: a fixed dt cannot follow a wetting front (a newly wet particle may move fast)
    "fixed_dt": (dict(topography=bump, h0=wet_dam, dt=2e-3), "fixed_dt"),
}


def _run(specialize, loop="serial", n=300, t_end=1.0, **kw):
    sim = sphsw_ti.Simulation((0.0, 10.0), n, bc="wall", specialize=specialize, loop=loop, **kw)
    sim.run(t_end)
    return sim


def _same_bits(a, b):
    sa, sb = a.state(), b.state()
    return sa["steps"] == sb["steps"] and np.array_equal(sa["h"], sb["h"]) \
        and np.array_equal(sa["hu"], sb["hu"])


@pytest.mark.heavy
@pytest.mark.parametrize("scene", sorted(SCENES))
@pytest.mark.parametrize("options", [dict(), dict(order=1, kappa=3.0, integrator="euler")])
def test_each_specialization_gives_the_general_bits(scene, options):
    kw, name = SCENES[scene]
    fast = _run(True, **kw, **options)
    general = _run(False, **kw, **options)
    assert name in fast.specialized and general.specialized == []
    # each alone, too: the others off
    alone = _run([name], **kw, **options)
    assert alone.specialized == [name]
    assert _same_bits(fast, general) and _same_bits(alone, general)


@pytest.mark.heavy
@pytest.mark.parametrize("integrator", ["ssprk2", "hancock"])
def test_a_wet_scene_that_dries_redoes_the_run_on_the_general_path(monkeypatch, integrator):
    # A film of 4e-6 (above the shore depth 1.5e-6) runs away from the left wall and thins
    # there to the shore depth; the threshold is lowered so that this scene starts as wet.
    # (MUSCL-Hancock's first step is twice as long: the film dries in it, and that step is
    # redone on the general path.)
    monkeypatch.setattr(sphsw_ti.run.scene, "WET_FRACTION", 1e-6)
    film = 4e-6
    kw = dict(topography=bump, h0=lambda x: np.where(x > 6.0, 1.5, film),
              hu0=lambda x: np.where(x > 6.0, 0.0, 5.0 * film), integrator=integrator)
    fast = sphsw_ti.Simulation((0.0, 10.0), 300, bc="wall", **kw)
    assert "wet" in fast.specialized
    fast.run(1.0, max_steps=1)
    if integrator == "ssprk2":
        assert "wet" in fast.specialized and fast.state()["h"].min() > 1.5e-6
    fast.run(1.0)
    assert "wet" not in fast.specialized
    general = sphsw_ti.Simulation((0.0, 10.0), 300, bc="wall", specialize=False, **kw)
    general.run(1.0, max_steps=1).run(1.0)
    assert _same_bits(fast, general)


def test_removing_water_by_hand_leaves_the_wet_path():
    sim = sphsw_ti.Simulation((0.0, 10.0), 200, topography=bump, h0=1.0)
    assert "wet" in sim.specialized
    h = sim.state()["h"]
    h[90:110] = 0.0
    sim.set_state(h, sim.state()["hu"])
    assert "wet" not in sim.specialized
    sim.run(0.5)
    assert np.all(sim.state()["h"] >= 0.0)


@pytest.mark.heavy
@pytest.mark.parametrize("options", [dict(order=1, kappa=3.0), dict()])
def test_forward_euler_in_place_across_chunks(options):
    """n spans three chunks of the sweep: the in-place update reads its neighbours' halos."""
    kw = dict(topography=bump, h0=lambda x: np.where(x < 4.0, 1.5, 0.0), integrator="euler",
              n=20_000, t_end=1e9, **options)
    runs = [sphsw_ti.Simulation((0.0, 10.0), kw["n"], bc="wall", loop=loop, assembly=sweep,
                                topography=bump, h0=kw["h0"], integrator="euler", **options)
            for loop, sweep in (("serial", "window"), ("parallel", "window"), ("serial", "particle"))]
    for sim in runs:
        sim.run(1e9, max_steps=30)
    assert _same_bits(runs[0], runs[1]) and _same_bits(runs[0], runs[2])
    assert runs[0].state()["steps"] == 30


@pytest.mark.heavy
@pytest.mark.parametrize("specialize", [True, False])
def test_a_fixed_dt_above_the_positivity_bound_is_refused(specialize):
    sim = sphsw_ti.Simulation((0.0, 10.0), 200, topography=bump, h0=wet_dam, dt=0.5,
                              specialize=specialize)
    assert ("fixed_dt" in sim.specialized) == specialize
    bound = sim.dt_bound()
    assert 0.0 < bound < 0.5
    with pytest.raises(ValueError, match=r"dt=0.5 is above the positivity bound"):
        sim.run(50.0)
    assert sim.t == 0.0 and sim.steps == 0              # refused before any step
    ok = sphsw_ti.Simulation((0.0, 10.0), 200, topography=bump, h0=wet_dam, dt=0.5 * bound)
    ok.run(0.2)
    assert np.all(ok.state()["h"] >= 0.0) and ok.mass_drift() < 1e-15   # measured 0 (was 1e-13)


def test_specialize_rejects_unknown_names():
    with pytest.raises(ValueError, match=re.escape("specialize must name only ['flat', 'wet', "
                                                   "'fixed_dt'], got ['no_render']")):
        sphsw_ti.Simulation((0.0, 1.0), 50, specialize=["flat", "no_render"])
    with pytest.raises(ValueError, match=re.escape("specialize must be True, False or a collection")):
        sphsw_ti.Simulation((0.0, 1.0), 50, specialize="flat")
