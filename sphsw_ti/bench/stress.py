"""``sphsw stress``: stress runs of the scheme, each returning what it measured.

- ``cfl_sweep``: the largest CFL (up to 1) for which a scene stays stable, per integrator
  (and ``order`` where Simulation has it). Stable = finite, ``h >= 0``, bounded
  (``max h <= 2 max H0``) and the mass drift explained by the ``h >= 0`` clip to round-off.
- ``random_scenes``: seeded random topographies with wet and dry parts and random initial
  states (humps, dry patches, velocities) between walls: finite, ``h >= 0``, mass conserved.
- ``lake_at_rest``: many steps of a lake at rest (wet, and with emerged islands).
- ``thin_film``, ``high_froude``, ``dry_channel_inflow``: the named edge cases.

Each returns a dict (or a list of dicts) with the measured numbers and an ``ok`` flag, so the
tests assert on them and ``sphsw stress`` prints them. Taichi compiles kernels per built
Simulation (seconds each), so the random scenes reuse a few simulations and rewrite their
topography and state (``Simulation.set_topography``) instead of building one per seed.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..io import cases
from ..run.options import CFL_MAX
from ..run.simulation import Simulation

MASS_TOL = 1e-12          # relative: what mass may change beyond the clipped mass (f64)
# f32 round-off: each step's sum of increments carries ~eps32 = 6e-8 relative; the f32 thin
# films measured 3e-8 and 2e-7 over 2 time units
MASS_TOL_F32 = 1e-5
INTEGRATORS = ("euler", "ssprk2", "ssprk3")
CFLS = tuple(round(0.1 * k, 2) for k in range(1, 11))
CFL_REQUIRED = 0.9        # a CFL sweep fails if any smaller CFL is unstable
LAKE_TOL = 1e-10          # |H - H0|, |hu| and the mass drift of the long lake at rest


def orders() -> tuple:
    return (1, 2)


def _order_kw(order):
    return {} if order is None else {"order": order}


# ----------------------------------------------------------------------------- checks
def check(sim, m0, *, h_bound=math.inf, mass_tol=None):
    """The measured properties of ``sim`` now, against its mass ``m0`` at the start."""
    if mass_tol is None:
        mass_tol = MASS_TOL_F32 if sim.options.dtype == "f32" else MASS_TOL
    st = sim.state()
    finite = bool(np.all(np.isfinite(st["h"])) and np.all(np.isfinite(st["hu"])))
    added = sim.clipped_mass
    m = sim.mass()
    scale = m0 if m0 > 0 else 1.0
    unexplained = abs(m - m0 - added) / scale
    out = {"finite": finite, "h_min": float(np.min(st["h"])) if finite else math.nan,
           "h_max": float(np.max(st["h"])) if finite else math.nan,
           "mass_drift": abs(m - m0) / scale, "clipped_rel": added / scale,
           "unexplained_drift": unexplained, "steps": st["steps"], "t": st["t"]}
    out["mass_tol"] = mass_tol
    out["ok"] = bool(finite and out["h_min"] >= 0.0 and out["h_max"] <= h_bound
                     and unexplained <= mass_tol)
    return out


def _run_checked(sim, t_end, *, max_steps=None, h_bound=math.inf):
    m0 = sim.mass()
    try:
        sim.run(t_end, max_steps=max_steps)
    except FloatingPointError as exc:
        return {"finite": False, "ok": False, "error": str(exc).splitlines()[0],
                "steps": sim.steps, "t": sim.t}
    return check(sim, m0, h_bound=h_bound)


# ----------------------------------------------------------------------------- CFL sweeps
def _bump(x):
    return 0.2 * np.exp(-((x - 35.0) / 3.0) ** 2) + 0.002 * x


def cfl_scenes():
    """``name -> (Simulation keywords, t_end)``: a wet dam break, a dam break onto a dry bed
    over a bump and a slope, Thacker's bowl (moving shorelines)."""
    thacker = cases.load(cases.find("thacker"))
    s = thacker.setup()
    return {
        "stoker": (dict(domain=(0.0, 50.0), n=200, h0=lambda x: np.where(x < 25.0, 2.0, 1.0),
                        bc="wall"), 3.0),
        "dry_bed_topography": (dict(domain=(0.0, 50.0), n=200, topography=_bump,
                                    h0=lambda x: np.where(x < 20.0, 1.0, 0.0), bc="wall"), 6.0),
        "thacker": (dict(domain=thacker.domain, n=200, topography=s.topography, h0=s.h0,
                         hu0=s.hu0, bc="wall"), thacker.t_end / 2),
    }


def cfl_sweep(integrator, order=None, *, scenes=None, cfls=CFLS, flux="hll"):
    """``{"integrator", "order", "largest_stable_cfl", "first_failure", "runs": [...]}``;
    the largest stable CFL is the largest value with every smaller swept value stable in
    every scene."""
    scenes = scenes or cfl_scenes()
    cfls = tuple(c for c in cfls if c <= CFL_MAX.get(integrator, 1.0))   # refused above
    runs = []
    for name, (kw, t_end) in scenes.items():
        kw = dict(kw)
        domain, n = kw.pop("domain"), kw.pop("n")
        sim = Simulation(domain, n, integrator=integrator, flux=flux, cfl=cfls[0], **kw,
                         **_order_kw(order))
        H0 = float(np.max(sim.state()["h"] + sim.state()["Z"] - sim.z_datum))
        for cfl in cfls:
            sim.reset()
            sim.cfl = cfl
            res = _run_checked(sim, t_end, h_bound=2.0 * max(H0, 1e-300))
            runs.append({"scene": name, "cfl": cfl, **res})
    largest, first_failure = 0.0, None
    for cfl in cfls:
        bad = [r for r in runs if r["cfl"] == cfl and not r["ok"]]
        if bad:
            first_failure = bad[0]
            break
        largest = cfl
    # every integrator is SSP with coefficient >= 1 on the Euler step: cfl 0.9 must hold
    return {"integrator": integrator, "order": order, "flux": flux,
            "largest_stable_cfl": largest, "first_failure": first_failure, "runs": runs,
            "ok": largest >= CFL_REQUIRED}


# ----------------------------------------------------------------------------- random scenes
def retopograph(sim, Z, h, hu):
    """Give a built ``sim`` a new topography and initial state (same n, domain, options): its
    compiled kernels are reused, so many seeds cost one compile."""
    sim.set_topography(Z, h=h, hu=hu)
    sim.reset()
    return sim


def random_scene(seed, x):
    """Seeded topography (bumps, steps, noise) with a lake level that leaves dry land, plus
    random humps, dry patches and velocities."""
    rng = np.random.default_rng(seed)
    L = x[-1] - x[0] + (x[1] - x[0])
    Z = np.zeros_like(x)
    for _ in range(rng.integers(2, 6)):
        c, w, a = rng.uniform(x[0], x[-1]), rng.uniform(0.03, 0.2) * L, rng.uniform(-0.5, 1.0)
        Z += a * np.exp(-((x - c) / w) ** 2)
    if rng.random() < 0.5:   # a step
        Z += np.where(x > rng.uniform(x[0], x[-1]), rng.uniform(-0.4, 0.4), 0.0)
    Z += rng.uniform(0.0, 0.02) * rng.standard_normal(x.size)
    level = np.quantile(Z, rng.uniform(0.3, 0.85))          # some land stays dry
    H = level + rng.uniform(0.0, 0.3) * np.exp(-((x - rng.uniform(x[0], x[-1])) / (0.1 * L)) ** 2)
    h = np.maximum(H - Z, 0.0)
    for _ in range(rng.integers(0, 3)):                     # dry patches inside the water
        c, w = rng.uniform(x[0], x[-1]), rng.uniform(0.02, 0.1) * L
        h[np.abs(x - c) < w] = 0.0
    u = rng.uniform(-2.0, 2.0) * np.sin(2 * np.pi * rng.integers(1, 4) * (x - x[0]) / L
                                        + rng.uniform(0, 2 * np.pi))
    hu = np.where(h > 0.0, h * u, 0.0)
    if h.sum() == 0.0:
        h[x.size // 2] = 0.1
    return Z, h, hu


RANDOM_CONFIGS = tuple({"integrator": i, "flux": f} for i in INTEGRATORS for f in ("hll", "rusanov"))


def random_scenes(seeds, *, configs=RANDOM_CONFIGS, n=128, t_end=2.0, cfl=0.9, order=None):
    """Run ``random_scene(seed)`` for each seed, cycling over ``configs`` (a simulation per
    config, built once and re-topographed); a result dict per seed."""
    sims, results = {}, []
    x = (np.arange(n) + 0.5) * (10.0 / n)
    for k, seed in enumerate(seeds):
        cfg = configs[k % len(configs)]
        key = tuple(sorted(cfg.items()))
        Z, h, hu = random_scene(seed, x)
        if key not in sims:
            Z0, h0, hu0 = random_scene(0, x)
            sims[key] = Simulation((0.0, 10.0), n, topography=Z0, h0=h0, hu0=hu0, bc="wall",
                                   cfl=cfl, **cfg, **_order_kw(order))
        sim = retopograph(sims[key], Z, h, hu)
        res = _run_checked(sim, t_end)
        results.append({"seed": seed, **cfg, "order": order, **res})
    return results


# ----------------------------------------------------------------------------- lake at rest
def lake_at_rest(steps, *, emerged=False, n=100, integrator="ssprk2", order=None, seed=3):
    """``steps`` steps of water at rest over rough topography (with dry islands if
    ``emerged``): max |H - H0| over wet particles, max |hu| and the mass drift."""
    rng = np.random.default_rng(seed)
    x = (np.arange(n) + 0.5) * (4.0 / n)
    Z = 0.5 * np.sin(3 * x) + 0.2 * np.repeat(rng.uniform(0, 1, n // 10 + 1), 10)[:n]
    H0 = 1.5 if not emerged else 0.45
    h0 = np.maximum(H0 - Z, 0.0)
    sim = Simulation((0.0, 4.0), n, topography=Z, h0=h0, bc="wall", integrator=integrator,
                     cfl=0.9, **_order_kw(order))
    t0 = time.perf_counter()
    sim.run(1e12, max_steps=steps)
    st = sim.state()
    wet = h0 > 0
    res = {"steps": st["steps"], "emerged": emerged, "integrator": integrator, "order": order,
            "dry_particles": int((~wet).sum()),
            "surface_dev": float(np.max(np.abs(st["h"][wet] + Z[wet] - H0))),
            "dry_h_max": float(np.max(st["h"][~wet])) if (~wet).any() else 0.0,
            "hu_max": float(np.max(np.abs(st["hu"]))), "mass_drift": sim.mass_drift(),
            "wall_s": time.perf_counter() - t0}
    res["ok"] = bool(res["steps"] == steps and max(res["surface_dev"], res["hu_max"],
                                                   res["mass_drift"]) <= LAKE_TOL)
    return res


# ----------------------------------------------------------------------------- edge cases
def thin_film(*, dtype="f64", h_film=1e-10, t_end=2.0, order=None):
    """A film ``h ~ h_film`` on a sloping, wavy bed, and a dam break onto such a film."""
    out = []
    x = (np.arange(200) + 0.5) * 0.05
    rng = np.random.default_rng(11)
    scenes = {
        "film_on_slope": (0.05 * x + 0.1 * np.sin(2 * x), h_film * (1 + rng.uniform(0, 1, x.size)),
                          h_film * rng.uniform(-1, 1, x.size)),
        "dam_break_onto_film": (0.1 * np.sin(x), np.where(x < 3.0, 0.5, h_film), 0.0),
    }
    for name, (Z, h, hu) in scenes.items():
        sim = Simulation((0.0, 10.0), x.size, topography=Z, h0=h, hu0=hu, bc="wall", dtype=dtype,
                         **_order_kw(order))
        res = _run_checked(sim, t_end)
        st = sim.state()
        if res.get("finite"):
            u = np.where(st["h"] > 0, st["hu"] / np.where(st["h"] > 0, st["h"], 1.0), 0.0)
            res["u_max"] = float(np.max(np.abs(u)))
            # a film cannot outrun free fall down the bed: |u| <= sqrt(2 g drop) + initial
            drop = float(np.max(Z) - np.min(Z) + np.max(h))
            res["u_bound"] = math.sqrt(2 * 9.81 * drop) + 1.0
            res["ok"] = res["ok"] and res["u_max"] <= res["u_bound"]
        out.append({"scene": name, "dtype": dtype, "h_film": h_film, **res})
    return out


def high_froude(*, order=None, t_end=1.0):
    """Fast shallow flows: a periodic Fr ~ 20 stream over a bump, and two jets colliding
    head-on (Fr ~ 10) between walls."""
    out = []
    x = (np.arange(200) + 0.5) * 0.1
    scenes = {
        "periodic_Fr20_over_bump": (dict(topography=0.05 * np.exp(-(x - 10) ** 2), h0=0.1 - 0.05 * np.exp(-(x - 10) ** 2),
                                         hu0=0.1 * 20 * math.sqrt(9.81 * 0.1), bc="periodic")),
        "colliding_jets_Fr10": (dict(topography=0.01 * x, h0=0.1,
                                     hu0=np.where(x < 10, 1.0, -1.0) * 0.1 * 10 * math.sqrt(0.981),
                                     bc="wall")),
    }
    for name, kw in scenes.items():
        sim = Simulation((0.0, 20.0), x.size, **kw, **_order_kw(order))
        res = _run_checked(sim, t_end)
        out.append({"scene": name, "Fr": 20 if "20" in name else 10, **res})
    return out


def dry_channel_inflow(*, q=0.5, t_end=4.0, order=None, slope=0.0):
    """Discharge ``q`` into a fully dry channel (transmissive outlet far away): the channel
    must fill, mass(t) = q t while the front is inside; finite and ``h >= 0``."""
    sim = Simulation((0.0, 50.0), 200, topography=lambda x: -slope * x, h0=0.0, hu0=0.0,
                     bc=({"discharge": q}, "transmissive"), **_order_kw(order))
    try:
        sim.run(t_end)
        finite = True
    except FloatingPointError:
        finite = False
    st = sim.state()
    mass = sim.mass()
    wet = st["h"] > 1e-8
    front = float(st["x"][wet].max()) if wet.any() else 0.0
    res = {"q": q, "t": st["t"], "slope": slope, "mass": mass, "expected_mass": q * st["t"],
           "mass_ratio": mass / (q * st["t"]) if st["t"] > 0 else math.nan, "front_x": front,
           "finite": finite and bool(np.all(np.isfinite(st["h"]))),
           "h_min": float(np.min(st["h"])), "steps": st["steps"]}
    res["ok"] = bool(res["finite"] and res["h_min"] >= 0 and abs(res["mass_ratio"] - 1) <= 0.05)
    return res


# ----------------------------------------------------------------------------- driver
def run_all(*, quick=False, echo=print):
    """Everything above (``quick``: fewer seeds/steps); returns ``{section: results}``."""
    report = {}
    t0 = time.perf_counter()
    sweeps = []
    for order in orders():
        for integ in INTEGRATORS:
            sweeps.append(cfl_sweep(integ, order))
            s = sweeps[-1]
            f = s["first_failure"]
            why = "" if f is None else (f" (first failure: {f['scene']} cfl={f['cfl']}: "
                                        f"{_why(f)})")
            echo(f"cfl sweep {integ} order={order}: largest stable cfl {s['largest_stable_cfl']}{why}")
    report["cfl"] = sweeps
    seeds = range(1, (61 if quick else 241))
    rnd = []
    for order in orders():
        rnd += random_scenes(seeds, configs=RANDOM_CONFIGS[:2] if quick else RANDOM_CONFIGS,
                             order=order)
    bad = [r for r in rnd if not r["ok"]]
    echo(f"random scenes: {len(rnd) - len(bad)}/{len(rnd)} ok "
         f"(max unexplained drift {max(r.get('unexplained_drift', math.inf) for r in rnd):.2e}, "
         f"max drift {max(r.get('mass_drift', math.inf) for r in rnd):.2e})")
    for r in bad[:10]:
        echo(f"  failed: seed={r['seed']} {r['integrator']} {r['flux']} order={r['order']}: {_why(r)}")
    report["random"] = rnd
    steps = 20_000 if quick else 1_000_000
    report["lake"] = [lake_at_rest(steps, emerged=e, order=o) for o in orders() for e in (False, True)]
    for r in report["lake"]:
        echo(f"lake at rest {'emerged' if r['emerged'] else 'wet'} order={r['order']}: "
             f"{r['steps']} steps, |H-H0| {r['surface_dev']:.2e}, |hu| {r['hu_max']:.2e}, "
             f"mass drift {r['mass_drift']:.2e} ({r['wall_s']:.1f} s)")
    report["thin_film"] = [r for d in ("f64", "f32") for r in thin_film(dtype=d)]
    report["high_froude"] = high_froude()
    report["inflow"] = [dry_channel_inflow(), dry_channel_inflow(slope=0.01)]
    for key in ("thin_film", "high_froude"):
        for r in report[key]:
            echo(f"{key} {r['scene']} {r.get('dtype', '')}: {'ok' if r['ok'] else 'FAILED ' + _why(r)}")
    for r in report["inflow"]:
        echo(f"dry channel inflow q={r['q']} slope={r['slope']}: mass {r['mass']:.4g} vs q t "
             f"{r['expected_mass']:.4g} (ratio {r['mass_ratio']:.3f}), front at x={r['front_x']:.3g}: "
             f"{'ok' if r['ok'] else 'FAILED'}")
    echo(f"stress done in {time.perf_counter() - t0:.0f} s")
    for line in failures(report):
        echo(f"FAILED {line}")
    return report


def failures(report) -> list:
    """One line per failed check of a ``run_all`` report (empty: everything passed)."""
    out = []
    for section, entries in report.items():
        for r in entries if isinstance(entries, list) else [entries]:
            if not r.get("ok", False):
                what = {k: r[k] for k in ("scene", "seed", "integrator", "order", "flux",
                                           "emerged", "dtype", "q", "slope") if k in r}
                if section == "cfl":
                    detail = f"largest stable cfl {r['largest_stable_cfl']} < {CFL_REQUIRED}"
                elif section == "lake":
                    detail = (f"{r['steps']} steps, |H-H0| {r['surface_dev']:.2e}, |hu| "
                              f"{r['hu_max']:.2e}, mass drift {r['mass_drift']:.2e} > {LAKE_TOL}")
                else:
                    detail = _why(r)
                out.append(f"{section} {what}: {detail}")
    return out


def _why(r) -> str:
    if "error" in r:
        return r["error"]
    if not r.get("finite", True):
        return "non-finite values"
    parts = []
    if r.get("h_min", 0) < 0:
        parts.append(f"h_min={r['h_min']:.3g}")
    if r.get("unexplained_drift", 0) > r.get("mass_tol", MASS_TOL):
        parts.append(f"unexplained mass drift {r['unexplained_drift']:.3g}")
    if "u_max" in r and r["u_max"] > r["u_bound"]:
        parts.append(f"|u| {r['u_max']:.3g} > {r['u_bound']:.3g}")
    if not parts:
        parts.append(f"h_max={r.get('h_max', math.nan):.3g} (unbounded)")
    return ", ".join(parts)
