"""The tables of docs/fully_well_balanced.md §8: the bore reflected off a slope (issue 11): total variation of H = h + Z behind it against n.

    python experiments/reflected_bore.py [--balances rest,moving] [--orders 2,1]
        [--ns 400,800,1600,3200] [--n-ref 12800] [--limiter mc] [--t 2.5] [--clawpack]
        [--option NAME=VALUE ...]
    python experiments/reflected_bore.py --energy [--balances ...] [--orders ...] [--ns ...]
    python experiments/reflected_bore.py --wall K [--ns ...] [--option NAME=VALUE ...]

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
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from bores import *  # noqa: E402,F401,F403  (the scene and measures)
from bores import DOMAIN, T_END, measure, reflected_part, scene  # noqa: E402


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
