"""The bore reflected off a slope (issue 11): total variation of H = h + Z behind it against n.

    PYTHONPATH=. python tools/reflected_bore.py [--balances rest,moving] [--orders 2,1]
        [--ns 400,800,1600,3200] [--n-ref 12800] [--limiter mc] [--t 2.5] [--clawpack]
        [--option NAME=VALUE ...]
    PYTHONPATH=. python tools/reflected_bore.py --energy [--balances ...] [--orders ...] [--ns ...]
    PYTHONPATH=. python tools/reflected_bore.py --wall K [--ns ...] [--option NAME=VALUE ...]

Scene (``scene()``): domain [0, 10], walls, water at rest h = 1 on x < 3, dry elsewhere, bed
``Z = clip(x - 6, 0, 2)`` (a 1:1 slope up to a plateau at 2 = u^2/2g of the dam-break tip,
u = 2 sqrt(g h0): the rest balance and Clawpack leave the plateau dry). The dam break runs up the slope (t ~ 1.5) and comes back as a bore, at t = 2.5 near
x = 4.5 moving left, with the shoreline on the slope near x = 6.7.

The reference is the rest balance (order 2, the same limiter) at ``n_ref``, for both balances
(it agrees with Clawpack's front and shoreline; the moving balance's own fine runs do not, see
docs/fully_well_balanced.md §8); its bore front ``x_b`` (largest |dH| left of the slope) and shoreline ``x_s`` (first x > 6 with
h < 1e-3) fix the reflected part ``[x_b - 0.25, x_s - 0.15]`` (both ends in smooth water; the
bore jump is inside). Printed per balance, order and n:

- ``TV``: total variation of H over that part, and ``TV/TV_ref - 1`` against the reference
  block-averaged to n (``excess``) and against Clawpack classic (``sw_aug_1D``, order 2, van
  Leer, cfl 0.9; ``--clawpack``, at ``n_ref``, block-averaged; it has its own overshoot behind
  the bore, so it is printed for contrast, not as the truth);
- ``osc``: the largest ``|H - H_ref|`` over the reflected part more than 6 dx away from the
  run's own front (the oscillation's amplitude plus the solution's error there; the front's
  position error is excluded);
- ``front``, ``shoreline`` of the run, and with ``--clawpack`` ``L1(h)``: ``sum |h - h_claw| dx``
  against Clawpack block-averaged to n;
- ``over``: the largest ``H - H(x_f + 0.35)`` over ``(x_f + 4 dx, x_f + 0.3)`` behind the run's
  own front ``x_f`` (the post-shock overshoot; the converged solution decreases there, by 0.002).

``--wall K`` prints only the wall bore's TV excess (``wall_bore_tv_excess``: uniform flow into
a wall on a flat bed, the reflected bore's exact jump) at K random depths and Froude numbers.
``--energy`` prints only the total energy ``E(t)/E(0)`` at t = 0.5, 1, ..., 3 per run.
"""
import argparse
import ast

import numpy as np

import sphsw_ti
from sphsw_ti import exact

T_END = 2.5
DOMAIN = (0.0, 10.0)


def bed(x):
    return np.clip(np.asarray(x, dtype=float) - 6.0, 0.0, 2.0)


def depth0(x):
    return np.where(np.asarray(x, dtype=float) < 3.0, 1.0, 0.0)


def scene(n, t_end=T_END, **options):
    """``(x, H, h)`` at ``t_end`` of the dam break reflected off the slope, public API only."""
    sim = sphsw_ti.Simulation(DOMAIN, n, topography=bed, h0=depth0, bc="wall", **options)
    sim.run(t_end)
    st = sim.state()
    return st["x"], st["h"] + st["Z"], st["h"]


def energy_history(n, times, **options):
    """``E(t) / E(0)`` at ``times``, ``E = sum (h u^2 / 2 + g h^2 / 2 + g h Z) dx`` (the total
    energy, which the exact solution never increases; walls: nothing leaves)."""
    sim = sphsw_ti.Simulation(DOMAIN, n, topography=bed, h0=depth0, bc="wall", **options)

    def energy():
        st = sim.state()
        h, hu, Z = st["h"], st["hu"], st["Z"]
        u = np.divide(hu, h, out=np.zeros_like(h), where=h > 1e-8)
        return np.sum(0.5 * h * u * u + 0.5 * sim.g * h * h + sim.g * h * Z) * sim.dx
    e0, out = energy(), []
    for t in times:
        sim.run(t)
        out.append(energy() / e0)
    return out


def front_and_shore(x, H, h):
    """The bore front (left node of the largest |dH| on x < 6) and the shoreline on the slope
    (first particle x > 6 with h < 1e-3)."""
    d = np.where(x[1:] < 6.0, np.abs(np.diff(H)), 0.0)
    dry = np.flatnonzero((x > 6.0) & (h < 1e-3))
    return float(x[np.argmax(d)]), float(x[dry[0]]) if dry.size else float(x[-1])


def reflected_part(x_ref, H_ref, h_ref):
    """``[x_b - 0.25, x_s - 0.15]`` from the reference's front and shoreline."""
    xb, xs = front_and_shore(x_ref, H_ref, h_ref)
    return xb - 0.25, xs - 0.15


def total_variation(x, H, part):
    m = (x > part[0]) & (x < part[1])
    return float(np.abs(np.diff(H[m])).sum())


def block_mean(H_fine, n):
    return H_fine.reshape(n, -1).mean(axis=1)


def oscillation(x, H, h, H_ref_n, part):
    """``(osc, over)`` as in the module docstring."""
    dx = x[1] - x[0]
    xf, _ = front_and_shore(x, H, h)
    m = (x > part[0]) & (x < part[1]) & (np.abs(x - xf) > 6 * dx)
    behind = (x > xf + 4 * dx) & (x < xf + 0.3)
    osc = float(np.max(np.abs(H - H_ref_n)[m]))
    over = float(np.max(H[behind]) - np.interp(xf + 0.35, x, H))
    return osc, over


def measure(n, ref, part, **options):
    """Figures of one run against a fine reference ``ref = (x, H)`` block-averaged to n."""
    x, H, h = scene(n, **options)
    H_ref_n = block_mean(ref[1], n)
    tv, tv_ref = total_variation(x, H, part), total_variation(x, H_ref_n, part)
    osc, over = oscillation(x, H, h, H_ref_n, part)
    front, shore = front_and_shore(x, H, h)
    return {"tv": tv, "tv_ref": tv_ref, "excess": tv / tv_ref - 1.0, "osc": osc, "over": over,
            "front": front, "shore": shore, "h": h}


def wall_bore_tv_excess(h0, froude, n, **options):
    """The wall bore on a flat bed (domain [0, 40], walls, uniform ``h0`` and ``u0 = Fr
    sqrt(g h0)`` toward the right wall): TV of h over ``[x_bore - 2, 40]`` at t = 1.5 against
    the exact jump ``h1 - h0``, minus 1 (the left wall's rarefaction stays left of x = 17)."""
    length, t = 40.0, 1.5
    u0 = froude * np.sqrt(9.81 * h0)
    h1, s = exact.wall_bore(h0, u0)
    sim = sphsw_ti.Simulation((0.0, length), n, h0=h0, hu0=h0 * u0, bc="wall", **options)
    sim.run(t)
    st = sim.state()
    part = st["x"] > length + s * t - 2.0
    return np.sum(np.abs(np.diff(st["h"][part]))) / (h1 - h0) - 1.0


def clawpack_reference(n_ref, t_end=T_END):
    import os
    import sys
    sys.path.insert(0, os.path.dirname(__file__))
    from fully_well_balanced import _pyclaw
    x, h, _ = _pyclaw(DOMAIN, n_ref, 2, bed, depth0, t_end, "wall")
    return x, h + bed(x)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--balances", default="rest,moving")
    ap.add_argument("--orders", default="2,1")
    ap.add_argument("--ns", default="400,800,1600,3200")
    ap.add_argument("--n-ref", type=int, default=12800)
    ap.add_argument("--limiter", default="mc")
    ap.add_argument("--t", type=float, default=T_END)
    ap.add_argument("--clawpack", action="store_true")
    ap.add_argument("--energy", action="store_true", help="only E(t)/E(0), t = 0.5 ... 3")
    ap.add_argument("--wall", type=int, default=0, metavar="K",
                    help="only the wall bore's TV excess at K random (h0, Fr) (seed 11)")
    ap.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                    help="another Options field for every run and the reference (flux=rusanov, "
                         "cfl=0.45, banks=False, ...)")
    a = ap.parse_args()
    extra = {}
    for item in a.option:
        name, _, value = item.partition("=")
        try:
            extra[name] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            extra[name] = value
    sphsw_ti.init("cpu")
    ns = [int(v) for v in a.ns.split(",")]
    if a.wall:
        rng = np.random.default_rng(11)
        for h0, fr in zip(rng.uniform(0.3, 2.0, a.wall), rng.uniform(0.3, 1.5, a.wall)):
            ex = [wall_bore_tv_excess(h0, fr, n, limiter=a.limiter, **extra) for n in ns]
            print(f"wall bore h0 {h0:.3f} Fr {fr:.3f} h1/h0 {exact.wall_bore(h0, fr * np.sqrt(9.81 * h0))[0] / h0:.2f}:"
                  f" TV excess at n = {a.ns}: " + " ".join(f"{v:+.1%}" for v in ex), flush=True)
        return
    if a.energy:
        times = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]
        for bal in a.balances.split(","):
            for order in (int(v) for v in a.orders.split(",")):
                for n in ns:
                    e = energy_history(n, times, balance=bal, order=order, limiter=a.limiter, **extra)
                    print(f"balance={bal} order={order} n={n}: E/E0 at t = 0.5 ... 3: "
                          + " ".join(f"{v:.4f}" for v in e), flush=True)
        return
    claw = clawpack_reference(a.n_ref, a.t) if a.clawpack else None
    x_r, H_r, h_r = scene(a.n_ref, a.t, balance="rest", order=2, limiter=a.limiter, **extra)
    part = reflected_part(x_r, H_r, h_r)
    xb, xs = front_and_shore(x_r, H_r, h_r)
    print(f"reference balance=rest order 2 limiter={a.limiter} {extra} n={a.n_ref} t={a.t}: front "
          f"{xb:.4f}, shoreline {xs:.4f}, reflected part [{part[0]:.4f}, {part[1]:.4f}], "
          f"TV {total_variation(x_r, H_r, part):.4f}", flush=True)
    if claw is not None:
        xc, Hc = claw
        xb, xs = front_and_shore(xc, Hc, Hc - bed(xc))
        print(f"clawpack n={a.n_ref}: front {xb:.4f}, shoreline {xs:.4f}", flush=True)
    for bal in a.balances.split(","):
        for order in (int(v) for v in a.orders.split(",")):
            for n in ns:
                r = measure(n, (x_r, H_r), part, balance=bal, order=order, limiter=a.limiter,
                            **extra)
                txt = l1 = ""
                if claw is not None:
                    tv_c = total_variation(block_mean(claw[0], n), block_mean(claw[1], n), part)
                    txt = f", vs clawpack {r['tv'] / tv_c - 1:+.1%}"
                    err = np.abs(r["h"] - block_mean(claw[1] - bed(claw[0]), n))
                    l1 = f", L1(h) vs clawpack {np.sum(err) * (DOMAIN[1] - DOMAIN[0]) / n:.3e}"
                print(f"  balance={bal} order={order} n={n}: TV {r['tv']:.4f} (ref {r['tv_ref']:.4f}, "
                      f"excess {r['excess']:+.1%}{txt}), osc {r['osc']:.4f}, over {r['over']:+.4f}, "
                      f"front {r['front']:.4f}, shoreline {r['shore']:.4f}{l1}", flush=True)


if __name__ == "__main__":
    main()
