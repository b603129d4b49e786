"""The Taichi solver against a second, independent implementation of the scheme (tests/oracle.py,
numpy, written from the formulas): a few steps over a seeded random family of scenes agree to
round-off at order 1 and 2, with both fluxes, both limiters, three kernels and both integrators.

Each configuration compiles once (one Simulation); its scenes are loaded with set_topography,
which keeps the compiled solver. Measured max relative differences over 6 steps of 4 scenes
(max |a - b| / max |b| of h, hu, and of dt): 0 to 8e-16 (h), 0 to 1.6e-15 (hu), 0 to 1e-14
(dt; the oracle computes c_k itself). The oracle's sensitivity was checked by mutating it: a
swapped limiter or flux, no banks, the bank's pressure from the dry side, X̄ unclipped or
always X_i, no clip of the midpoint values, no first-order fallback near dry particles, no
desingularized velocity, no step rejection: each fails at least one configuration by 1e-3 or
more. (The tie F^H = 0 of the upwind rule is immaterial: X F^H = 0 and, at rest, the identity
holds for either side.)
"""
import sys
from pathlib import Path

import numpy as np
import pytest

import sphsw_ti

sys.path.insert(0, str(Path(__file__).resolve().parent))
import oracle  # noqa: E402

N, DOMAIN = 96, (0.0, 10.0)
X = DOMAIN[0] + (np.arange(N) + 0.5) * (DOMAIN[1] - DOMAIN[0]) / N
STEPS, SCENES = 6, 4

# a handful of configurations (each compiles): every option value appears at least once
CONFIGS = {
    "o1-hll-bell3-euler-wall": dict(order=1, flux="hll", kernel="bell", kappa=3.0,
                                    integrator="euler", bc="wall"),
    "o1-rusanov-wendland4.5-ssprk2-periodic-nobanks": dict(
        order=1, flux="rusanov", kernel="wendland_c2", kappa=4.5, integrator="ssprk2",
        bc="periodic", banks=False),
    "o2-hll-mc-bell2-ssprk2-wall": dict(order=2, flux="hll", limiter="mc", kernel="bell",
                                        kappa=2.0, integrator="ssprk2", bc="wall"),
    "o2-rusanov-minmod-cubic3-ssprk2-periodic": dict(
        order=2, flux="rusanov", limiter="minmod", kernel="cubic_spline", kappa=3.0,
        integrator="ssprk2", bc="periodic"),
    # MC at reach 2: the pair (L, L + 2) is where the midpoint values need the clip to [q_L, q_R]
    "o2-hll-mc-bell3-euler-periodic": dict(order=2, flux="hll", limiter="mc", kernel="bell",
                                           kappa=3.0, integrator="euler", bc="periodic"),
}
TOL = 1e-12


def random_scene(rng, dry: bool):
    """Smooth plus rough random topography, a random wet state; with ``dry`` an emerged part
    (shorelines), a dry hole below the free surface (wetting), thin films (order 2's first-
    order fallback, the desingularized velocity). ``max h = 1`` (the scene's h_scale)."""
    modes = rng.integers(1, 5, size=3)
    Z = sum(rng.uniform(-0.4, 0.4) * np.sin(2 * np.pi * m * X / 10.0 + rng.uniform(0, 6))
            for m in modes)
    Z = Z + np.repeat(rng.uniform(0.0, 0.3, N // 8 + 1), 8)[:N] + rng.uniform(-0.05, 0.05, N)
    Z = Z + rng.uniform(-2.0, 2.0)                        # the datum shift matters for X
    wave = 0.1 * np.sin(2 * np.pi * X / rng.uniform(2.0, 6.0) + rng.uniform(0, 6))
    if dry:
        level = np.quantile(Z, rng.uniform(0.5, 0.8))    # part of the bed emerges
        h = np.maximum(level + np.where(Z < level, wave * 0.3, 0.0) - Z, 0.0)
        hole = rng.integers(0, N - 8)
        h[hole:hole + 5] = 0.0                            # dry below the free surface
        wet = np.flatnonzero(h > 0)
        films = rng.choice(wet, size=3, replace=False)
        h[films[0]] = 1e-12 * rng.uniform(1, 5)           # below the velocity's desingularization
        h[films[1:]] = 1e-7 * rng.uniform(1, 5)           # below order 2's shore depth
    else:
        h = Z.max() + 0.5 - Z + wave
    u = rng.uniform(-0.6, 0.6) + 0.4 * np.sin(2 * np.pi * X / rng.uniform(1.5, 5.0))
    scale = h.max()
    h = h / scale
    return Z, h, np.where(h > 0, h * u, 0.0)


def scenes(seed):
    rng = np.random.default_rng(seed)
    return [random_scene(rng, dry=(j % 2 == 0)) for j in range(SCENES)]   # the first has dry parts


def relative(a, b):
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


@pytest.mark.heavy
@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_solver_matches_the_numpy_oracle(name):
    opts = dict(CONFIGS[name])
    bc = opts.pop("bc")
    family = scenes(sorted(CONFIGS).index(name) + 11)
    Z0, h0, hu0 = family[0]
    # the oracle is the rest balance's (the poster's scheme; the default balance="auto" composes it)
    sim = sphsw_ti.Simulation(DOMAIN, N, topography=Z0, h0=h0, hu0=hu0, bc=bc, cfl=0.9,
                              balance="rest", **opts)
    assert "wet" not in sim.specialized and "flat" not in sim.specialized
    scheme = oracle.Scheme(
        coefficients=oracle.pair_coefficients(opts["kernel"], opts["kappa"], sim.dx),
        order=opts["order"], flux=opts["flux"], limiter=opts.get("limiter", "mc"), bc=bc,
        banks=opts.get("banks", True), integrator=opts["integrator"], cfl=0.9,
        h_scale=float(h0.max()))
    # the oracle's own kernel table agrees with the package's
    assert np.allclose(scheme.coefficients, sim.gradient.coefficients, rtol=1e-14, atol=0)
    worst = {"h": 0.0, "hu": 0.0, "dt": 0.0}
    rejections = clipped = 0.0
    for j, (Z, h, hu) in enumerate(family):
        if j:
            sim.set_topography(Z, h=h, hu=hu)
        st = sim.state()
        ref = oracle.Stepper(scheme, st["h"], st["hu"], Z, sim.dx)
        rej0, clip0 = sim.rejections, sim.clipped_mass
        for _ in range(STEPS):
            sim.run(1e9, max_steps=1)
            dt = ref.step()
            st = sim.state()
            worst["h"] = max(worst["h"], relative(st["h"], ref.h))
            worst["hu"] = max(worst["hu"], relative(st["hu"], ref.hu))
            worst["dt"] = max(worst["dt"], abs(sim.dt - dt) / dt)
        assert sim.rejections - rej0 == ref.rejections, (j, sim.rejections - rej0, ref.rejections)
        assert abs((sim.clipped_mass - clip0) - ref.clipped) <= 1e-15, j
        rejections += ref.rejections
        clipped += ref.clipped
    print(f"\n{name}: max rel diff h {worst['h']:.2e} hu {worst['hu']:.2e} dt {worst['dt']:.2e}"
          f", rejections {rejections:g}, clipped {clipped:.2e}")
    assert worst["h"] <= TOL and worst["hu"] <= TOL and worst["dt"] <= TOL, worst
