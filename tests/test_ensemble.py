"""``Ensemble``: every member gives the bits of the same scene run alone through ``Simulation``
(wet, wet/dry, a wet scene that dries, different boundary values, tables, topographies,
friction and cfl in one ensemble), and bad members are refused by name before any field."""
import numpy as np
import pytest

from sphsw_ti.run import ensemble
from sphsw_ti.run.ensemble import Ensemble
from sphsw_ti.run.simulation import Simulation

N = 48
DOMAIN = (0.0, 1.0)
RNG = np.random.default_rng(20261213)
BUMP = 0.25 * np.exp(-50.0 * (np.linspace(0.5 / N, 1 - 0.5 / N, N) - 0.5) ** 2)


def _wet_dry(u):
    """Random depths, a fifth of them dry, the deepest 1 (the other wall scenes' depth scale)."""
    h = np.clip(u - 0.2, 0.0, None)
    return h / h.max()


def _step(left, right):
    return lambda x: np.where(x < 0.5, left, right)


MEMBERS = [
    dict(h0=_step(2.0, 1.0)),                                          # wet, flat (specialized)
    dict(h0=_step(1.0, 0.0)),                                          # wet/dry: a dry bed
    dict(h0=0.01, hu0=lambda x: 3.0 * np.sign(x - 0.5)),               # wet, dries: redone
    dict(topography=BUMP, h0=np.maximum(0.8 - BUMP, 0.0), hu0=0.2,     # open ends, one pair of
         bc=({"discharge": 0.2}, {"height": 0.5})),                    # values ...
    dict(topography=BUMP, h0=1.0 - BUMP, hu0=0.5,                      # ... and another
         bc=({"discharge": 0.5}, {"height": 0.9})),
    dict(topography=RNG.uniform(0.0, 0.1, N), h0=0.5 + RNG.uniform(0.0, 0.05, N),
         bc=("transmissive", {"discharge": [[0.0, 0.0], [0.1, 0.3], [1.0, 0.1]]})),
    dict(topography=RNG.uniform(0.0, 0.3, N), h0=RNG.uniform(0.0, 0.4, N),   # random, wet/dry
         hu0=RNG.uniform(-0.1, 0.1, N)),
    dict(h0=_step(2.0, 1.0), friction={"manning": 0.03}, cfl=0.5),     # friction, own cfl
]
# The default suite's variant (compiles cost 1-2 s each: few schemes, one depth scale): the
# poster's first-order scheme, general path only (specialize=False), walls for wet, dry-bed and
# random wet/dry scenes, and two open ends with different boundary values.
GENERAL = [dict(h0=_step(1.0, 0.5)), dict(h0=_step(1.0, 0.0)),
           dict(topography=RNG.uniform(0.0, 0.3, N), h0=_wet_dry(RNG.uniform(0.0, 1.0, N)),
                hu0=RNG.uniform(-0.1, 0.1, N)),
           dict(topography=BUMP, h0=1.0 - BUMP, hu0=0.5, bc=({"discharge": 0.5}, {"height": 0.9})),
           dict(topography=BUMP, h0=1.0 - BUMP, hu0=0.3, bc=({"discharge": 0.3}, {"height": 0.8}))]
FIRST_ORDER = dict(order=1, integrator="euler", kappa=3.0, specialize=False)


def check_members(members, times, **options):
    ens = Ensemble(members, domain=DOMAIN, n=N, **options)
    for t in times:
        ens.run(t)
    st = ens.state()
    sc = ens.scalars("rejections")
    mass = ens.mass()
    for k, member in enumerate(members):
        sim = Simulation(DOMAIN, N, **member, **options)
        for t in times:
            sim.run(t)
        ref = sim.state()
        assert st["steps"][k] == ref["steps"] and st["t"][k] == ref["t"], k
        assert np.array_equal(st["h"][k], ref["h"]) and np.array_equal(st["hu"][k], ref["hu"]), k
        assert sc["rejections"][k] == sim.rejections and mass[k] == sim.mass(), k
        assert ens._solvers[k].choices.wet == ("wet" in sim.specialized), k
    return ens


@pytest.mark.heavy
def test_members_match_single_runs():
    ens = check_members(GENERAL, (0.05, 0.15), **FIRST_ORDER)
    assert len({s.choices for s in ens._solvers}) == 2
    assert np.all(ens.state()["t"] == 0.15)


@pytest.mark.slow
def test_specialized_members_match_single_runs():
    """Every specialization, friction, a table, and a wet scene that dries (redone on the
    general path, as Simulation does) in one ensemble."""
    ens = check_members(MEMBERS, (0.05, 0.3))
    assert len({s.choices for s in ens._solvers}) >= 5
    assert ens.members[2].choices.wet           # it started on the wet-only path
    assert not ens._solvers[2].choices.wet        # it dried and left the wet-only path
    assert np.all(ens.mass_drift()[[0, 1, 2, 6, 7]] < 1e-13)   # walls: mass kept


def test_bad_member_is_named_before_any_field(monkeypatch):
    def refuse(*args, **shape):
        raise AssertionError("no ensemble lattice may be built from invalid members")
    monkeypatch.setattr(type(ensemble.POOL), "acquire", refuse)
    with pytest.raises(ValueError, match=r"member 1: h0 must be >= 0"):
        Ensemble([dict(h0=1.0), dict(h0=-1.0)], n=N)
    with pytest.raises(ValueError, match=r"member 0: unknown key 'hh0'"):
        Ensemble([dict(hh0=1.0)], n=N)
    with pytest.raises(ValueError, match=r"member 0: .*callable boundary value"):
        Ensemble([dict(bc=({"discharge": lambda t: 0.1 * t}, "wall"))], n=N)
    with pytest.raises(ValueError, match=r"at least one member"):
        Ensemble([], n=N)


@pytest.mark.heavy
def test_shared_dt_lockstep():
    """``shared_dt``: copies of one scene take its own steps (the same bits); different scenes
    share the smallest step, so all take as many steps as the fastest alone, or more. (One
    capacity for every ensemble here and in the test above: one lattice, compiled once.)"""
    scene = dict(h0=_step(1.0, 0.5))
    fast = dict(h0=_step(1.0, 0.1), hu0=0.3)
    kw = dict(domain=DOMAIN, n=N, capacity=len(GENERAL), **FIRST_ORDER)
    own = Ensemble([scene, fast], **kw).run(0.1).state()["steps"]
    two = Ensemble([scene, scene], shared_dt=True, **kw).run(0.1).state()
    ens = Ensemble([scene, scene, fast], shared_dt=True, **kw).run(0.1)
    st = ens.state()
    assert np.all(st["t"] == 0.1) and len(set(st["steps"])) == 1
    assert st["steps"][0] >= own.max() and st["steps"][0] > own[0]
    sim = Simulation(DOMAIN, N, **scene, **FIRST_ORDER).run(0.1)
    assert np.array_equal(two["h"][1], sim.state()["h"]) and two["steps"][0] == sim.steps == own[0]
    assert np.all(ens.mass_drift() < 1e-13)
    with pytest.raises(ValueError, match="one number for all"):
        ens.run([0.2, 0.3, 0.2])
