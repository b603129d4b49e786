"""Bad input raises ValueError naming the parameter, before anything is built."""
import re

import numpy as np
import pytest

import sphsw_ti

GOOD = dict(domain=(0.0, 10.0), n=50)

# (override, the start of its message): the parameter's name and what is wrong with it, so a
# message naming another parameter (every one contains "g" or "n") does not pass
BAD = [
    (dict(h0=-1.0), "h0 must be >= 0 everywhere (min -1)"),
    (dict(h0=lambda x: np.where(x > 5, -0.1, 1.0)), "h0 must be >= 0 everywhere (min -0.1)"),
    (dict(h0=float("nan")), "h0 must be finite everywhere"),
    (dict(hu0=float("inf")), "hu0 must be finite everywhere"),
    (dict(topography=lambda x: np.where(x > 5, np.nan, 0.0)), "topography must be finite everywhere"),
    (dict(topography=np.zeros(49)), "topography must have length n=50, got shape (49,)"),
    (dict(h0=np.ones(51)), "h0 must have length n=50, got shape (51,)"),
    (dict(hu0=[1.0, 2.0]), "hu0 must have length n=50, got shape (2,)"),
    (dict(n=4), "n must be in [6, 2e8] for kernel='bell', kappa=2.0"),
    (dict(n=5, kappa=6.0), "n must be in [14, 2e8] for kernel='bell', kappa=6.0"),
    (dict(n=50.5), "n must be an integer, got 50.5"),
    (dict(domain=(1.0, 1.0)), "domain must have a < b"),
    (dict(domain=(2.0, 1.0)), "domain must have a < b"),
    (dict(domain=(0.0, float("inf"))), "domain[1] must be a finite number, got inf"),
    (dict(domain=5.0), "domain must be a pair (a, b), got 5.0"),
    (dict(cfl=0.0), "cfl must be > 0.0, got 0.0"),
    (dict(cfl=1.01), "cfl must be <= 1.0, got 1.01"),
    (dict(cfl=-0.5), "cfl must be > 0.0, got -0.5"),
    (dict(bc="open"), "bc (left) must be 'wall', 'periodic', 'transmissive'"),
    (dict(bc=("wall", "periodic")), "bc 'periodic' must be given on both sides"),
    # a string value is a CSV table of (t, value) rows: the file is named
    (dict(bc=({"discharge": "x"}, "wall")), "bc (left): discharge table x: cannot read"),
    (dict(bc=({"discharge": [1.0, 2.0]}, "wall")),
     "bc (left) discharge: a table must be rows of two numbers (t, value), got shape (2,)"),
    (dict(bc=({"height": -1.0}, "wall")), "bc (left) height must be > 0, got -1.0"),
    (dict(bc=({"speed": 1.0}, "wall")), "bc (left) must be 'wall', 'periodic', 'transmissive', "
                                        "{'discharge': q}, {'height': h} or {'discharge': q, "
                                        "'height': h} (q, h a number, a table of (t, value) rows, "
                                        "a CSV file or a callable of t); got unknown key 'speed'"),
    (dict(bc=("wall", "wall", "wall")), "bc must be one spec or a pair (left, right)"),
    (dict(flux="roe"), "flux must be one of ['hll', 'rusanov']"),
    (dict(kernel="gauss"), "kernel must be one of ['bell', 'cubic_spline', 'wendland_c2']"),
    (dict(kappa=1.0), "kappa must be in (1, 16], got 1.0"),
    (dict(bore_limiter="superbee"), "bore_limiter must be one of ['mc', 'minmod', 'van_albada'], "
                                    "'auto', 'none' (None) or your own ti.func, got 'superbee'"),
    (dict(integrator="rk4"), "integrator must be one of ['auto', 'euler', 'hancock', 'ssprk2', 'ssprk3']"),
    (dict(arch="tpu"), "arch must be one of ['auto', 'cpu', 'cuda', 'vulkan'], got 'tpu'"),
    (dict(dtype="f16"), "dtype must be one of ['f32', 'f64'], got 'f16'"),
    (dict(loop="threads"), "loop must be one of ['auto', 'parallel', 'serial'], got 'threads'"),
    (dict(dt=-1e-3), "dt must be > 0.0, got -0.001"),
    (dict(g=0.0), "g must be > 0.0, got 0.0"),
]


@pytest.mark.parametrize("override, message", BAD)
def test_bad_input_names_the_parameter(override, message, refuse_build):
    with pytest.raises(ValueError, match="^" + re.escape(message)):
        sphsw_ti.Simulation(**{**GOOD, **override})


SCENE_KEYS = ("topography", "h0", "hu0", "bc", "friction", "rain", "infiltration", "cfl")


@pytest.mark.parametrize("override, message", BAD + [(dict(n=10 ** 9), "n must be in [6, 2e8]"),
                                                     (dict(sweep="window"), "unknown option 'sweep' (renamed to 'assembly')")])
def test_an_ensemble_refuses_each_bad_input_as_a_simulation_does(override, message, refuse_build,
                                                                  monkeypatch):
    """The same input and the same error through Simulation and through an Ensemble member
    (whose scene keys are named with the member): one validation for both (run.scene)."""
    from sphsw_ti.run import ensemble
    monkeypatch.setattr(type(ensemble.POOL), "acquire", lambda *args, **shape: (_ for _ in ()).throw(
        AssertionError("no ensemble fields may be built from invalid input")))
    member = {k: v for k, v in override.items() if k in SCENE_KEYS}
    shared = {k: v for k, v in override.items() if k not in SCENE_KEYS}
    with pytest.raises(ValueError) as sim_error:
        sphsw_ti.Simulation(**{**GOOD, **override})
    with pytest.raises(ValueError) as ens_error:
        sphsw_ti.Ensemble([member], **{**GOOD, **shared})
    prefix = "member 0: " if member else ""
    assert str(ens_error.value) == prefix + str(sim_error.value)
    assert str(sim_error.value).startswith(message)


def test_good_input_of_each_form_is_accepted():
    x = (np.arange(50) + 0.5) * 0.2
    sim = sphsw_ti.Simulation(**GOOD, topography=np.sin(x), h0=lambda x: 2.0 - np.sin(x), hu0=0,
                              bc=({"discharge": 0.5}, {"height": 2.0}))
    st = sim.state()
    assert st["h"] == pytest.approx(2.0 - np.sin(x)) and np.all(st["hu"] == 0.0)
    assert st["Z"] == pytest.approx(np.sin(x)) and st["t"] == 0.0 and st["steps"] == 0


def test_run_rejects_going_back_in_time():
    sim = sphsw_ti.Simulation(**GOOD)
    sim.run(0.1)
    with pytest.raises(ValueError, match=re.escape("t_end must be >= the current time 0.1, got 0.05")):
        sim.run(0.05)


def test_run_lands_exactly_and_continues():
    sim = sphsw_ti.Simulation(**GOOD, h0=lambda x: 1.0 + 0.1 * np.sin(x))
    sim.run(0.3)
    assert sim.state()["t"] == 0.3
    steps = sim.state()["steps"]
    sim.run(0.7)
    assert sim.state()["t"] == 0.7 and sim.state()["steps"] > steps


@pytest.mark.heavy
def test_serial_and_parallel_loops_agree_to_the_bit():
    runs = []
    for loop in ("serial", "parallel"):
        sim = sphsw_ti.Simulation((0.0, 10.0), 300, topography=lambda x: 0.3 * np.cos(x),
                                  h0=lambda x: np.where(x < 4.0, 1.5, 0.2), bc="wall", loop=loop)
        sim.run(2.0)
        runs.append(sim.state())
    assert runs[0]["steps"] == runs[1]["steps"]
    assert np.array_equal(runs[0]["h"], runs[1]["h"]) and np.array_equal(runs[0]["hu"], runs[1]["hu"])


# reach 5 (kappa = 6) compiles a large unrolled window sweep (15 s): slow; reach 2 (kappa = 3)
# keeps the multi-offset window in the default suite
@pytest.mark.parametrize("options", [dict(kappa=3.0), dict(kappa=2.0, order=2),
                                     pytest.param(dict(kappa=6.0, kernel="wendland_c2"),
                                                  marks=pytest.mark.slow)])
@pytest.mark.heavy
def test_the_particle_sweep_gives_the_window_sweeps_bits(options):
    runs = []
    for sweep in ("window", "particle"):
        sim = sphsw_ti.Simulation((0.0, 10.0), 300, topography=lambda x: 0.3 * np.cos(x) + 0.2 * (x > 6),
                                  h0=lambda x: np.where(x < 4.0, 1.5, 0.0), bc=("wall", "transmissive"),
                                  assembly=sweep, **options)
        sim.run(0.5)
        runs.append(sim.state())
    assert np.array_equal(runs[0]["h"], runs[1]["h"]) and np.array_equal(runs[0]["hu"], runs[1]["hu"])


@pytest.mark.heavy
def test_rejected_steps_give_the_same_bits_in_every_loop_and_pair_sweep():
    """Step rejection (a stage faster than the step's dt allows, here at a dry front over a
    slope with Rusanov and SSP-RK3) decides and redoes steps identically in the serial and the
    parallel loop and with either sweep (pairs evaluated once or twice)."""
    runs = []
    for loop, sweep in (("serial", "window"), ("parallel", "window"), ("serial", "particle")):
        sim = sphsw_ti.Simulation((0.0, 50.0), 200, topography=lambda x: 0.002 * x,
                                  h0=lambda x: np.where(x < 20.0, 1.0, 0.0), bc="wall",
                                  flux="rusanov", integrator="ssprk3", order=1, kappa=3.0,
                                  loop=loop, assembly=sweep)
        sim.run(3.0)
        runs.append((sim.state(), int(sim.rejections)))
    assert runs[0][1] > 0
    for st, rejections in runs[1:]:
        assert rejections == runs[0][1] and st["steps"] == runs[0][0]["steps"]
        assert np.array_equal(st["h"], runs[0][0]["h"]) and np.array_equal(st["hu"], runs[0][0]["hu"])


def test_a_scene_beyond_the_memory_available_is_refused_before_allocating(monkeypatch, refuse_build):
    """The API has no --force and no 4 GB limit, but what cannot fit is refused at once, naming
    what to lower (before: Simulation(n=2e8) allocated ~38 GB, Ensemble([{}] * 1000,
    n=200_000) took 22 GB of RSS on a 24 GB machine)."""
    from sphsw_ti.runtime import memory
    monkeypatch.setattr(memory, "available", lambda: 1e9)
    with pytest.raises(ValueError, match=r"n=10000000 needs about 2.24 GB of memory, more than "
                                         r"the 1 GB this machine has available; lower n"):
        sphsw_ti.Simulation((0.0, 1.0), 10_000_000)
    with pytest.raises(ValueError, match=r"capacity=100 at n=100000 needs about 1.3 GB .* lower "
                                         r"the members \(or their capacity\) or n"):
        sphsw_ti.Ensemble([{}] * 100, n=100_000)


def test_an_endless_specialize_iterator_is_refused():
    import itertools
    with pytest.raises(ValueError, match="specialize must name at most the 3"):
        sphsw_ti.Simulation((0.0, 1.0), 50, specialize=itertools.count())
    assert sphsw_ti.Options(specialize=iter(["wet"])).specialize == ("wet",)
