"""The family table (issue 22): the default scheme beside every named alternative and Clawpack
order 2, on seeded random members of each family of scenes, L1 and order at each n.

A family draws its members from a seeded generator (``Family.draw``), builds each member's
scene (``Family.scene``: domain, profiles, boundaries, end time) and measures a solution
against the member's exact solution (``Family.errors``, whose ``"error"`` is the number the
table shows; the rest are reported beside it). ``run_families`` runs every scheme and the peer
on every member at every n; ``family_table`` prints, per family, the geometric mean of the
error over the members at each n, the observed order between the first and last n, and the
worst ratio to Clawpack over members and n (``sphsw families``).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..equations import exact
from ..io.runner import error_norms
from ..run.options import BALANCES, Options

G = 9.81


@dataclass(frozen=True)
class Family:
    """Seeded random scenes of one kind: ``draw(rng) -> params`` (``None`` to redraw),
    ``scene(params) -> dict(domain, topography, h0, hu0, bc, t_end)``, ``errors(params, x, h,
    hu, Z, t, history) -> dict`` with ``"error"``; ``history`` holds the solution ``lag``
    seconds before ``t`` (steady families measure their residual from it), else None;
    ``extras``: other keys of ``errors`` the table reports (their largest value over the
    members at the largest n)."""
    name: str
    title: str
    measure: str
    draw: Callable
    scene: Callable
    errors: Callable
    lag: float = 0.0
    extras: tuple = ()


# ------------------------------------------------------------------ steps
def _draw_step(rng, k):
    up, dry = k % 2 == 0, (k // 2) % 2 == 1
    dz = rng.uniform(0.05, 0.6) * (1.0 if up else -1.0)
    hr = 0.0 if dry else rng.uniform(0.05, 0.8) * (1.0 - max(dz, 0.0))
    try:
        exact.step_dam_break_general_states(1.0, hr, dz)
    except ValueError:
        return None
    return {"h_left": 1.0, "h_right": float(hr), "z_step": float(dz)}


def _step_scene(p):
    base = -min(p["z_step"], 0.0)          # keeps Z >= 0; the datum does not matter
    dz, hl, hr = p["z_step"], p["h_left"], p["h_right"]
    return dict(domain=(-5.0, 5.0), t_end=0.6, bc="wall",
                topography=lambda x: np.where(x >= 0.0, dz, 0.0) + base,
                h0=lambda x: np.where(x < 0.0, hl, hr), hu0=lambda x: np.zeros_like(x))


def _step_errors(p, x, h, hu, Z, t, history):
    he = exact.step_dam_break_general(x, t, p["h_left"], p["h_right"], p["z_step"])[0]
    return {"error": error_norms(h, he)["L1"]}


# ------------------------------------------------------------------ steady flows over bumps
BUMP_DOMAIN = (0.0, 25.0)
JUMP_MARGIN = 0.5            # L1 away from the jump: |x - x_s| > JUMP_MARGIN


def _bump_params(rng, goutal_maurel):
    if goutal_maurel:
        return 0.2, 10.0, 2.0
    return float(rng.uniform(0.12, 0.3)), 10.0, float(rng.uniform(1.5, 3.0))


def _draw_jump(rng, k):
    A, c, w = _bump_params(rng, k == 0)
    q = 0.18 if k == 0 else float(rng.uniform(0.12, 0.4))
    hc = (q * q / G) ** (1.0 / 3.0)
    h_out = 0.33 if k == 0 else float(hc + rng.uniform(0.3, 1.0) * A)
    xs = exact.bump_shock_position(q, h_out, G, A, c, w)
    if xs is None or not (c + 0.15 * w < xs < c + 0.85 * w):
        return None
    return {"q": q, "h_out": h_out, "amplitude": A, "center": c, "half_width": w, "x_jump": xs}


def _draw_sonic(rng, k):
    A, c, w = _bump_params(rng, k == 0)
    q = 1.53 if k == 0 else float(rng.uniform(0.8, 2.0))
    hc = (q * q / G) ** (1.0 / 3.0)
    h_out = 0.66 if k == 0 else float(hc * rng.uniform(1.01, 1.08))
    e_out = h_out + q * q / (2 * G * h_out ** 2)
    if e_out >= 1.5 * hc + A or exact.bump_shock_position(q, h_out, G, A, c, w) is not None:
        return None
    return {"q": q, "h_out": h_out, "amplitude": A, "center": c, "half_width": w}


def _bump(p):
    return p["amplitude"], p["center"], p["half_width"]


def _bump_scene(p, t_end):
    A, c, w = _bump(p)
    q, h_out = p["q"], p["h_out"]
    return dict(domain=BUMP_DOMAIN, t_end=t_end, bc=[{"discharge": q}, {"height": h_out}],
                topography=lambda x: exact.bump_topography(x, A, c, w),
                h0=lambda x: np.maximum(h_out - exact.bump_topography(x, A, c, w), 0.0),
                hu0=lambda x: np.full_like(x, q))


def _residual(h, history, lag, depth):
    """``max |h(t) - h(t - lag)| / lag`` relative to ``depth``."""
    if history is None:
        return math.nan
    return float(np.max(np.abs(h - history)) / lag / depth)


def _jump_errors(p, x, h, hu, Z, t, history):
    he = exact.bump_steady(x, p["q"], p["h_out"], G, *_bump(p))[0]
    xs, dx = p["x_jump"], (x[-1] - x[0]) / (len(x) - 1)
    away = np.abs(x - xs) > JUMP_MARGIN
    # the numerical jump: where h crosses the mean of the exact depths on both sides of it
    near = np.abs(x - xs) <= 1.0
    mid = 0.5 * (np.interp(xs - JUMP_MARGIN, x, he) + np.interp(xs + JUMP_MARGIN, x, he))
    xn, s = x[near], h[near] - mid
    cross = np.nonzero((s[:-1] < 0.0) & (s[1:] >= 0.0))[0]
    at = (xn[cross[0]] - s[cross[0]] * (xn[cross[0] + 1] - xn[cross[0]])
          / (s[cross[0] + 1] - s[cross[0]])) if cross.size else math.nan
    return {"error": error_norms(h[away], he[away])["L1"], "L1": error_norms(h, he)["L1"],
            "jump_spacings": float(abs(at - xs) / dx),
            "residual": _residual(h, history, STEADY_LAG, p["h_out"])}


def _sonic_errors(p, x, h, hu, Z, t, history):
    he = exact.bump_steady(x, p["q"], p["h_out"], G, *_bump(p))[0]
    return {"error": error_norms(h, he)["L1"],
            "residual": _residual(h, history, STEADY_LAG, p["h_out"])}


STEADY_LAG = 10.0


# ------------------------------------------------------------------ moving shorelines
def _draw_bowl(rng, k):
    a = float(rng.uniform(0.6, 1.4))
    return {"a": a, "h0": float(rng.uniform(0.2, 0.8)), "eta": float(a * rng.uniform(0.2, 0.5))}


def _bowl_length(p):
    return 2.0 * (p["a"] + p["eta"]) + 0.5 * p["a"]


def _bowl_scene(p):
    a, h0, eta, L = p["a"], p["h0"], p["eta"], _bowl_length(p)
    return dict(domain=(0.0, L), t_end=exact.thacker_period(a, h0, G), bc="wall",
                topography=lambda x: exact.thacker_topography(x, a, h0, L),
                h0=lambda x: exact.thacker_planar(x, 0.0, a, h0, eta, L, G)[0],
                hu0=lambda x: exact.thacker_planar(x, 0.0, a, h0, eta, L, G)[1])


def _film_speed(h, hu, depth, H0):
    """The fastest ``|u|`` in water deeper than ``1e-6 depth``, over the free-fall bound
    ``sqrt(2 g H0)``."""
    wet = h > 1e-6 * depth
    if not wet.any():
        return 0.0
    return float(np.max(np.abs(hu[wet] / h[wet])) / math.sqrt(2.0 * G * H0))


def _bowl_errors(p, x, h, hu, Z, t, history):
    he = exact.thacker_planar(x, t, p["a"], p["h0"], p["eta"], _bowl_length(p), G)[0]
    return {"error": error_norms(h, he)["L1"],
            "film_speed": _film_speed(h, hu, p["h0"], p["h0"] * (1 + p["eta"] / p["a"]) ** 2)}


def _draw_ritter(rng, k):
    return {"h_left": float(rng.uniform(0.5, 2.0))}


def _ritter_scene(p):
    hl = p["h_left"]
    return dict(domain=(-5.0, 5.0), t_end=1.5 / math.sqrt(G * hl), bc="wall",
                topography=lambda x: np.zeros_like(x),
                h0=lambda x: np.where(x < 0.0, hl, 0.0), hu0=lambda x: np.zeros_like(x))


def _ritter_errors(p, x, h, hu, Z, t, history):
    he = exact.dam_break(x, t, p["h_left"], 0.0, 0.0, G)[0]
    return {"error": error_norms(h, he)["L1"],
            "film_speed": _film_speed(h, hu, p["h_left"], p["h_left"])}


# ------------------------------------------------------------------ sharp small features
PERTURBATION_REFERENCE_N = 25600      # the fine reference's cells (8x the table's largest n)
_perturbation_reference = {}


def _draw_perturbation(rng, k):
    width = float(rng.uniform(10.0, 40.0)) * 2.0 / 400.0       # 10-40 spacings at n = 400
    xc = float(rng.uniform(0.6, 0.9))
    x_left = xc + 0.5 * width + float(rng.uniform(0.05, 0.2))
    return {"bump_height": float(rng.uniform(0.3, 0.8)), "bump_center": xc, "bump_width": width,
            "amplitude": float(10.0 ** rng.uniform(-3.0, -2.0)), "x_left": x_left,
            "x_right": x_left + 0.1}


def _perturbation_bed(p):
    A, c, w = p["bump_height"], p["bump_center"], p["bump_width"]
    return lambda x: np.where(np.abs(x - c) < 0.5 * w,
                              0.5 * A * (1.0 + np.cos(2.0 * np.pi * (x - c) / w)), 0.0)


def _perturbation_scene(p):
    Z = _perturbation_bed(p)
    a, lo, hi = p["amplitude"], p["x_left"], p["x_right"]
    return dict(domain=(0.0, 2.0), t_end=0.2, bc="transmissive", topography=Z,
                h0=lambda x: 1.0 + np.where((x > lo) & (x < hi), a, 0.0) - Z(x),
                hu0=lambda x: np.zeros_like(x))


def perturbation_reference(p):
    """``H`` on ``PERTURBATION_REFERENCE_N`` cells at ``t_end``: Clawpack order 2 where pyclaw
    is installed, else this package's order 2 with ``balance="moving"`` (cached per member)."""
    from .peer import peer_available
    key = tuple(sorted(p.items()))
    if key not in _perturbation_reference:
        scene = _perturbation_scene(p)
        if peer_available()[0]:
            x, h, hu, Z, *_ = _run_peer(scene, PERTURBATION_REFERENCE_N, 0.0)
        else:
            x, h, hu, Z, *_ = _run_sphsw(scene, PERTURBATION_REFERENCE_N, {"balance": "moving"}, 0.0)
        _perturbation_reference[key] = h + Z
    return _perturbation_reference[key]


def _perturbation_errors(p, x, h, hu, Z, t, history):
    from .reference import cell_means
    ref = cell_means(perturbation_reference(p), (0.0, 2.0), len(x))
    return {"error": float(np.sum(np.abs(h + Z - ref)) / np.sum(np.abs(ref - 1.0)))}


FAMILIES = {f.name: f for f in (
    Family("steps", "dam breaks over up- and down-steps of 5-60 % of the upstream depth, wet "
           "and dry downstream (exact.step_dam_break_general)", "L1(h)",
           _draw_step, _step_scene, _step_errors),
    Family("jumps", "transcritical flows with a stationary jump over the Goutal-Maurel bump "
           "and random parabolic bumps, t = 400 (exact.bump_steady)",
           f"L1(h) away from the jump (|x - x_s| > {JUMP_MARGIN})",
           _draw_jump, lambda p: _bump_scene(p, 400.0), _jump_errors, lag=STEADY_LAG,
           extras=("residual", "jump_spacings")),
    Family("sonic", "transcritical flows without a jump over the Goutal-Maurel bump and random "
           "parabolic bumps, t = 100 (exact.bump_steady)", "L1(h)",
           _draw_sonic, lambda p: _bump_scene(p, 100.0), _sonic_errors, lag=STEADY_LAG,
           extras=("residual",)),
    Family("bowls", "Thacker's planar oscillation in parabolic bowls of random (a, h0, swing "
           "0.2-0.5 a), one period (exact.thacker_planar)", "L1(h)",
           _draw_bowl, _bowl_scene, _bowl_errors, extras=("film_speed",)),
    Family("perturbations", "a small square hump (1e-3 to 1e-2) on a lake at rest crossing a "
           "cosine bump 10-40 spacings of n = 400 wide, t = 0.2, against the cell means of a "
           f"reference on {PERTURBATION_REFERENCE_N} cells (Clawpack order 2, or balance=moving)",
           "relative L1 of H - H0", _draw_perturbation, _perturbation_scene,
           _perturbation_errors),
    Family("dry_dam_breaks", "Ritter's dam break onto a dry flat bed, random depth "
           "(exact.dam_break)", "L1(h)", _draw_ritter, _ritter_scene, _ritter_errors,
           extras=("film_speed",)),
)}


def members(family: Family, draws: int, seed: int) -> list[dict]:
    """``draws`` members of ``family`` from ``numpy.random.default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    out, k = [], 0
    while len(out) < draws:
        if k > 100 * draws:
            raise RuntimeError(f"family {family.name!r}: no member drawn in {k} tries")
        p = family.draw(rng, len(out))
        k += 1
        if p is not None:
            out.append(p)
    return out


# ------------------------------------------------------------------ schemes
def schemes() -> dict[str, dict]:
    """The default (``Options()``) and every named alternative to one of its choices: each
    other balance, minmod at every moving bore (or the bore limiter off), van Albada
    everywhere, and SSP-RK2 / MUSCL–Hancock where the default integrator would pick the
    other."""
    d = Options()
    out = {"default": {}}
    for b in BALANCES:
        if b != d.balance:
            out[f"balance={b}"] = {"balance": b}
    if d.bore_limiter == "auto":
        out["bore_limiter=minmod"] = {"bore_limiter": "minmod"}
    elif d.bore_limiter is not None:
        out["bore_limiter=none"] = {"bore_limiter": None}
    if d.limiter != "van_albada":
        out["limiter=van_albada"] = {"limiter": "van_albada"}
    out["integrator=ssprk2"] = {"integrator": "ssprk2"}
    out["integrator=hancock"] = {"integrator": "hancock"}
    return out


PEER = "clawpack order 2"


def _run_sphsw(scene, n, options, lag):
    from ..run.simulation import Simulation
    sim = Simulation(domain=scene["domain"], n=n, topography=scene["topography"],
                     h0=scene["h0"], hu0=scene["hu0"], bc=scene["bc"], **options)
    t0 = time.perf_counter()
    history = None
    if lag:
        sim.run(scene["t_end"] - lag)
        history = sim.state()["h"].copy()
    sim.run(scene["t_end"])
    wall = time.perf_counter() - t0
    st = sim.state()
    return st["x"], st["h"], st["hu"], st["Z"], sim.t, history, {"steps": sim.steps, "wall_s": wall}


def _run_peer(scene, n, lag):
    """Clawpack order 2 on ``scene``; with ``lag``, run to ``t_end - lag``, keep ``h``, and
    go on from that state to ``t_end`` (``history``; the steps of both legs are counted)."""
    from .peer import _quiet_stdout, scene_controller, steps_of

    def leg(h0, hu0, t):
        claw = scene_controller(scene["domain"], n, 2, scene["topography"], h0, hu0,
                                scene["bc"], t)
        with _quiet_stdout():
            claw.run()
        return claw.frames[-1].state, steps_of(claw)
    t0 = time.perf_counter()
    h0, hu0, t, history, steps = scene["h0"], scene["hu0"], scene["t_end"], None, 0
    if lag:
        st, steps = leg(h0, hu0, t - lag)
        q = st.q.copy()
        h0, hu0, t, history = (lambda x: q[0]), (lambda x: q[1]), lag, q[0]
    st, more = leg(h0, hu0, t)
    wall = time.perf_counter() - t0
    return (st.grid.x.centers, st.q[0].copy(), st.q[1].copy(), st.aux[0].copy(),
            scene["t_end"], history, {"steps": steps + more, "wall_s": wall})


MAX_N = 100_000          # particles (and Clawpack cells) per run; the fine reference is separate
MAX_DRAWS = 1000


def check_size(draws, ns):
    """``draws`` an integer in ``[1, MAX_DRAWS]`` and every n an integer in ``[6, MAX_N]``,
    else a ``ValueError`` naming the bad one, before anything is drawn or allocated."""
    if isinstance(draws, bool) or not isinstance(draws, (int, np.integer)) or not 1 <= draws <= MAX_DRAWS:
        raise ValueError(f"draws must be an integer in [1, {MAX_DRAWS}], got {draws!r}")
    if len(ns) == 0:
        raise ValueError("ns must name at least one particle count")
    for n in ns:
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 6 <= n <= MAX_N:
            raise ValueError(f"each n must be an integer in [6, {MAX_N}], got {n!r}")


def run_families(names=None, *, draws=3, seed=22, ns=(200, 800, 3200), scheme_names=None,
                 peer=True, progress=None) -> list[dict]:
    """Rows ``{family, member, scheme, n, error, ...}`` of every scheme (``schemes()``, or
    those named) and, with ``peer`` and pyclaw installed, Clawpack order 2 on every member
    of each family at every n."""
    from .peer import peer_available
    from ..runtime.backend import init
    check_size(draws, ns)
    init("cpu")
    table = schemes()
    chosen = scheme_names or list(table)
    unknown = [s for s in chosen if s not in table]
    if unknown:
        raise ValueError(f"unknown scheme {unknown[0]!r}; allowed: {sorted(table)}")
    fams = [FAMILIES[k] for k in (names or FAMILIES)]
    with_peer = peer and peer_available()[0]
    rows = []
    for fam in fams:
        for m, p in enumerate(members(fam, draws, seed)):
            scene = fam.scene(p)
            for n in ns:
                runs = [(s, lambda s=s: _run_sphsw(scene, n, table[s], fam.lag)) for s in chosen]
                if with_peer:
                    runs.append((PEER, lambda: _run_peer(scene, n, fam.lag)))
                for label, go in runs:
                    try:
                        x, h, hu, Z, t, history, info = go()
                        res = fam.errors(p, x, h, hu, Z, t, history)
                    except Exception as exc:      # a scheme that fails is a row, not a crash
                        res, info = {"error": math.nan, "failure": str(exc).splitlines()[0]}, {}
                    rows.append({"family": fam.name, "member": m, "scheme": label, "n": n,
                                 **p, **res, **info})
                    if progress:
                        progress(rows[-1])
    return rows


def _gmean(values):
    v = np.asarray(values, dtype=float)
    if v.size == 0 or not np.all(np.isfinite(v)) or np.any(v <= 0):
        return math.nan
    return float(np.exp(np.mean(np.log(v))))


def _largest(values):
    v = np.asarray(values, dtype=float)
    return float(np.max(v)) if v.size and np.all(np.isfinite(v)) else math.nan


def family_table(rows) -> str:
    """Markdown: per family, the geometric mean of ``error`` over its members at each n, the
    order between the first and last n, the worst ratio to the peer's error over members
    and n (``-`` without the peer), the steps at the largest n (geometric mean) and the
    family's extras (largest over the members at the largest n)."""
    out = []
    for fam in dict.fromkeys(r["family"] for r in rows):
        fr = [r for r in rows if r["family"] == fam]
        ns = sorted({r["n"] for r in fr})
        labels = list(dict.fromkeys(r["scheme"] for r in fr))
        members_ = sorted({r["member"] for r in fr})
        F = FAMILIES[fam]
        extras = " | ".join(F.extras)
        out += [f"### {fam}: {F.title}", "",
                f"{len(members_)} members; {F.measure}, geometric mean over the members; "
                "order between the first and last n; worst ratio to Clawpack over members and n"
                f"; steps at n = {ns[-1]}" + (f"; largest {', '.join(F.extras)} at n = {ns[-1]}"
                                              if F.extras else "") + ".",
                "", "| scheme | " + " | ".join(f"n = {n}" for n in ns)
                + " | order | worst / Clawpack | steps |" + (f" {extras} |" if extras else ""),
                "| --- |" + " --- |" * (len(ns) + 3 + len(F.extras))]
        peer = {(r["member"], r["n"]): r["error"] for r in fr if r["scheme"] == PEER}
        for lab in labels:
            by = {n: _gmean([r["error"] for r in fr if r["scheme"] == lab and r["n"] == n])
                  for n in ns}
            order = (math.log(by[ns[0]] / by[ns[-1]]) / math.log(ns[-1] / ns[0])
                     if len(ns) > 1 and by[ns[0]] > 0 and by[ns[-1]] > 0 else math.nan)
            ratios = [r["error"] / peer[(r["member"], r["n"])] for r in fr
                      if r["scheme"] == lab and (r["member"], r["n"]) in peer
                      and peer[(r["member"], r["n"])] > 0]
            worst = f"{max(ratios):.2f}" if ratios and lab != PEER else "-"
            cells = " | ".join("failed" if math.isnan(by[n]) else f"{by[n]:.3e}" for n in ns)
            last = [r for r in fr if r["scheme"] == lab and r["n"] == ns[-1]]
            steps = _gmean([r.get("steps", math.nan) for r in last])
            more = "".join(f" {_largest([r.get(k, math.nan) for r in last]):.2e} |"
                           for k in F.extras)
            order_text = "-" if math.isnan(order) else f"{order:.2f}"
            out.append(f"| {lab} | {cells} | {order_text} | {worst} | {steps:.0f} |{more}")
        out.append("")
    return "\n".join(out)
