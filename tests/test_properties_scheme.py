"""Properties of the scheme over seeded random families (issue 25): compiled-away paths give the
general path's bits, a mirror-symmetric scene stays mirror symmetric, the mass balance closes
with the clipped water booked exactly, and options that cannot keep the lake at rest are refused
or warned about. Few configurations each (every one compiles); states are reloaded with
``set_state``/``set_topography``, which keep the compiled solver."""
import warnings

import numpy as np
import pytest

import sphsw_ti

N, DOMAIN = 64, (0.0, 10.0)
DX = (DOMAIN[1] - DOMAIN[0]) / N


def _same_bits(a, b):
    sa, sb = a.state(), b.state()
    return (sa["steps"] == sb["steps"] and np.array_equal(sa["h"], sb["h"])
            and np.array_equal(sa["hu"], sb["hu"]))


# ---------------------------------------------------------------------------- 1. specialization
@pytest.mark.heavy
@pytest.mark.parametrize("balance,order", [("moving", 2), ("moving", 1), ("rest", 2)])
def test_flat_specialization_gives_the_general_bits(balance, order):
    """Random wet states on a flat bed (dam breaks, jets), random limiter: ``specialize=True``
    and ``False`` the same bits. Before: the moving balance at order 2 compiled the rest
    balance's flat path, 3.2e-3 apart in h after 0.5 s of a dam break."""
    rng = np.random.default_rng(25 + order)
    limiter = str(rng.choice(["mc", "minmod", "van_albada"]))
    x = (np.arange(N) + 0.5) * DX
    sims = None
    for _ in range(2):
        h = rng.uniform(0.3, 1.5) + rng.uniform(0.2, 1.0) * (x < rng.uniform(2, 8))
        hu = h * rng.uniform(-2.0, 2.0) * np.exp(-((x - rng.uniform(2, 8)) / 1.5) ** 2)
        if sims is None:
            sims = [sphsw_ti.Simulation(DOMAIN, N, topography=0.0, h0=h, hu0=hu, bc="wall",
                                        balance=balance, order=order, limiter=limiter,
                                        integrator="ssprk2", loop="serial", specialize=s)
                    for s in (True, False)]
            assert sims[1].specialized == []
        else:
            for s in sims:
                s.set_state(h, hu)
        for s in sims:
            s.run(s.t + 0.5)
        assert _same_bits(*sims), (balance, order, limiter,
                                   np.abs(sims[0].state()["h"] - sims[1].state()["h"]).max())


# ---------------------------------------------------------------------------- 2. symmetry
def _symmetric_scene(rng):
    """A bed symmetric about the middle (smooth bump and 1-2 tall spikes), a lake with emerged
    spikes, thin films (8e-8) on some dry particles, a velocity field odd about the middle."""
    half = N // 2
    x = (np.arange(half) + 0.5) * DX
    Z = rng.uniform(0.1, 0.4) * np.exp(-((x - rng.uniform(1, 4)) / 1.0) ** 2)
    for _ in range(rng.integers(1, 3)):
        Z[rng.integers(2, half - 2)] += rng.uniform(1.0, 2.0)
    h = np.maximum(1.0 - Z, 0.0)
    h = np.where((h == 0.0) & (rng.random(half) < 0.7), 8e-8, h)
    # a moving patch, or none: still water (F^H = 0 exactly) next to films and spikes
    hu = h * rng.uniform(-0.5, 0.5) * (np.abs(x - rng.uniform(1, 4)) < 0.8) * (rng.random() < 0.5)
    return (np.concatenate([Z, Z[::-1]]), np.concatenate([h, h[::-1]]),
            np.concatenate([hu, -hu[::-1]]))


@pytest.mark.heavy
def test_a_mirror_symmetric_scene_stays_mirror_symmetric():
    """Walls both ends, every option combination drawn at random: after 5 steps
    ``max |h(mirror) - h|`` and ``|hu(mirror) + hu|`` ``<= 1e-12`` (after: 0; before: 3.0e-8 on
    the first draw, 7.6e-4 at order 1 and 1.8e-4 at order 2 after one step on a lake with
    films on its spikes: the upwind tie ``F^H = 0`` went to L)."""
    rng = np.random.default_rng(2025)
    worst = 0.0
    for _ in range(4):
        opts = dict(order=int(rng.integers(1, 3)), balance=str(rng.choice(["rest", "moving"])),
                    flux=str(rng.choice(["hll", "rusanov"])), banks=bool(rng.random() < 0.7),
                    fraction_cap=None if rng.random() < 0.3 else 1.5,
                    integrator=str(rng.choice(["euler", "ssprk2", "ssprk3"])))
        if opts["order"] == 2 and opts["integrator"] == "euler":
            opts["integrator"] = "ssprk2"
        sim = None
        for _ in range(2):
            Z, h, hu = _symmetric_scene(rng)
            if sim is None:
                sim = sphsw_ti.Simulation(DOMAIN, N, topography=Z, h0=h, hu0=hu, bc="wall",
                                          loop="serial", **opts)
            else:
                sim.set_topography(Z, h=h, hu=hu)
            sim.run(1e9, max_steps=5)
            st = sim.state()
            asym = max(np.abs(st["h"][::-1] - st["h"]).max(),
                       np.abs(st["hu"][::-1] + st["hu"]).max())
            worst = max(worst, asym)
            assert asym <= 1e-12, (opts, asym)
    print(f"\nmirror asymmetry of h: {worst:.1e}")


# ---------------------------------------------------------------------------- 3. clipping
@pytest.mark.heavy
def test_the_mass_balance_closes_with_the_clipped_water_booked():
    """Strong double jets between walls (drying in the middle), random options around the
    moving balance at order 2, Rusanov, kappa = 3: the mass balance residual <= 1e-12 relative
    and the clipped water is a term of it, however much is clipped. Before (n = 100, |u| = 15,
    cfl 0.2): 6.3 clipped and the balance missed 15 % (each stage's clip booked unweighted, a
    rejected attempt's kept). After, this test's first draw: 0.138 clipped (1.9 % of the
    water), residual 2.4e-16."""
    rng = np.random.default_rng(7)
    x = (np.arange(N) + 0.5) * DX
    worst, most_clipped = 0.0, 0.0
    for _ in range(2):
        opts = dict(balance="moving", order=2, flux="rusanov", kappa=3.0,
                    integrator=str(rng.choice(["ssprk2", "ssprk3"])),
                    limiter=str(rng.choice(["mc", "van_albada"])), cfl=float(rng.uniform(0.2, 0.9)))
        q = rng.uniform(8.0, 15.0)
        h0 = rng.uniform(0.5, 1.5)
        sim = sphsw_ti.Simulation(DOMAIN, N, topography=0.0, h0=h0,
                                  hu0=np.where(x < 5.0, -q, q) * h0, bc="wall", loop="serial",
                                  specialize=False, **opts)
        sim.run(1.5)
        mb = sim.mass_balance()
        assert mb["terms"]["clipped"] == sim.clipped_mass >= 0.0
        worst = max(worst, mb["relative"])
        assert mb["relative"] <= 1e-12, (opts, q, mb["relative"], sim.clipped_mass)
        most_clipped = max(most_clipped, sim.clipped_mass / mb["initial"])
    assert most_clipped > 1e-2          # the family reaches the clipping the booking must close
    print(f"\nmass balance residual (relative): {worst:.1e}, clipped up to {most_clipped:.1e}")


# ---------------------------------------------------------------------------- 4. refusals
def test_muscl_hancock_above_its_cfl_bound_is_refused():
    """cfl = 1.0 with MUSCL–Hancock (named, or chosen by "auto" on a wet scene, or set later)
    is refused with the bound in the message; 0.99 and other integrators at 1.0 are not."""
    for kw in (dict(integrator="hancock"), dict()):
        with pytest.raises(ValueError, match=r"cfl = 1 is above 0\.99"):
            sphsw_ti.Simulation(DOMAIN, N, h0=1.0, cfl=1.0, **kw)
    sim = sphsw_ti.Simulation(DOMAIN, N, h0=1.0, integrator="hancock", cfl=0.99)
    with pytest.raises(ValueError, match="cfl"):
        sim.cfl = 1.0
    sphsw_ti.Simulation(DOMAIN, N, h0=1.0, integrator="ssprk2", cfl=1.0)


def test_banks_off_on_an_emerged_bed_warns():
    rng = np.random.default_rng(4)
    x = (np.arange(N) + 0.5) * DX
    Z = rng.uniform(1.2, 2.0) * np.exp(-((x - rng.uniform(3, 7)) / 1.0) ** 2)
    lake = np.maximum(1.0 - Z, 0.0)
    with pytest.warns(RuntimeWarning, match="banks"):
        sphsw_ti.Simulation(DOMAIN, N, topography=Z, h0=lake, banks=False)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sphsw_ti.Simulation(DOMAIN, N, topography=Z, h0=lake, banks=True)
        sphsw_ti.Simulation(DOMAIN, N, topography=0.5 * Z, h0=1.0, banks=False)   # all wet
