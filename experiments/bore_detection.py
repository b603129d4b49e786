"""Issue 22: where the moving-bore test (``PairScheme.moving_bore``) fires on a dam break over a
resolved (tanh) step, and what that does to the left plateau's discharge and L1(h).

Scene (as research/resolved_step.py of the issue): Z = dz (1 + tanh(x / w)) / 2, dz = 0.2,
w = 0.05, surfaces 1 | 0.5, walls on [-5, 5], t = 1. ``fires`` runs the default scheme in
slices and evaluates a numpy copy of the test on the particle states at each slice end.

    PYTHONPATH=. python experiments/bore_detection.py fires [--n 800]
    PYTHONPATH=. python experiments/bore_detection.py tanh [--ns 800,1600,3200] [--n-ref 25600]
        [--ref clawpack|none] [--balance rest|moving]
    PYTHONPATH=. python experiments/bore_detection.py runup [--ns 800,1600] [--n-ref 12800]
        [--t-star 25]

L1(h) is the mean |h - h_ref| over the particles, h_ref the block means of Clawpack order 2
(or of the rest balance with ``bore_limiter="none"``) at n_ref; the plateau discharge is the
mean of hu over -0.5 < x < -0.25 (exact.step_dam_break's sharp-step value in the limit).
"""
import argparse

import sys
from pathlib import Path

import numpy as np

import sphsw_ti
from sphsw_ti.equations import exact
from sphsw_ti.scheme import base

sys.path.insert(0, str(Path(__file__).resolve().parent))

G = 9.81
HL, HR, DZ, W, T = 1.0, 0.3, 0.2, 0.05, 1.0


def topo(x):
    return 0.5 * DZ * (1.0 + np.tanh(x / W))


def h0(x):
    return np.where(x < 0, HL, HR + DZ) - topo(x)


def detector(h, hu, shore_depth, Z, g=G):
    """The numpy copy of ``PairScheme.moving_bore`` at each middle particle of (i-1, i, i+1)."""
    h0_, h1_, h2_ = h[:-2], h[1:-1], h[2:]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.where(h > 0, hu / np.where(h > 0, h, 1), 0.0)
    u0, u2 = u[:-2], u[2:]
    hmin = np.minimum(np.minimum(h0_, h1_), h2_)
    hmax = np.maximum(np.maximum(h0_, h1_), h2_)
    dh = np.abs(h2_ - h0_)
    H = h + Z
    steep = (dh > base.BORE_JUMP * hmin) & (hmin > base.BORE_WET * hmax) & (
        hmin > base.BORE_DEPTH * shore_depth) & (np.abs(H[2:] - H[:-2]) > base.BORE_SURFACE * dh)
    with np.errstate(divide="ignore", invalid="ignore"):
        jump_u = dh * np.sqrt(g * (h0_ + h2_) / (2 * h0_ * h2_))
    jump_q = np.abs(h2_ * u2 - h0_ * u0)
    out = steep & (u0 - u2 > base.BORE_COMPRESSION * jump_u) & (
        jump_q > base.BORE_SPEED * dh * np.sqrt(0.5 * g * (h0_ + h2_)))
    return np.concatenate([[False], out, [False]])


def sim_of(n, **kw):
    return sphsw_ti.Simulation((-5.0, 5.0), n, topography=topo, h0=h0, bc="wall", **kw)


def fires(n, slices, **kw):
    sim = sim_of(n, **kw)
    shore = 1e-6 * HL
    for k in range(1, slices + 1):
        sim.run(T * k / slices)
        st = sim.state()
        f = detector(st["h"], st["hu"], shore, st["Z"])
        xs = st["x"][f]
        if xs.size:
            print(f"t={sim.t:.4f}: fires at {xs.size} particles, x in "
                  f"[{xs.min():.4f}, {xs.max():.4f}]", flush=True)
        else:
            print(f"t={sim.t:.4f}: none", flush=True)


def block_means(v, n):
    return v.reshape(n, -1).mean(axis=1)


def tanh(ns, n_ref, options, ref_kind):
    st_ex = exact.step_dam_break_states(HL, HR, DZ)
    print(f"sharp-step exact plateau q {st_ex['h1'] * st_ex['u1']:.5f}")
    if ref_kind == "clawpack":      # Clawpack classic, sw_aug_1D, order 2 (as the bench's peer)
        from fully_well_balanced import _pyclaw
        h_ref = _pyclaw((-5.0, 5.0), n_ref, 2, topo, h0, T, "wall")[1]
    else:
        ref = sim_of(n_ref, bore_limiter="none")
        ref.run(T)
        h_ref = ref.state()["h"]
    for label, kw in options:
        errs, qs = [], []
        for n in ns:
            sim = sim_of(n, **kw)
            sim.run(T)
            st = sim.state()
            x = st["x"]
            errs.append(float(np.mean(np.abs(st["h"] - block_means(h_ref, n)))) )
            qs.append(float(st["hu"][(x > -0.5) & (x < -0.25)].mean()))
        orders = [np.log2(a / b) for a, b in zip(errs, errs[1:])]
        print(f"{label}: L1(h) " + " ".join(f"{e:.3e}" for e in errs)
              + " | orders " + " ".join(f"{o:.2f}" for o in orders)
              + " | plateau q " + " ".join(f"{q:.5f}" for q in qs), flush=True)


# the breaking solitary wave on a 1:19.85 beach (Synolakis 1987, H/d = 0.3): d = 1, the
# shoreline at x = 0, the toe at x = -19.85, the crest at the toe plus arccosh(sqrt(20)) / gamma
RUN_D, RUN_H, RUN_SLOPE = 1.0, 0.3, 19.85
RUN_DOMAIN = (-40.0, 20.0)


def run_bed(x):
    return np.maximum(0.0, (x + RUN_SLOPE * RUN_D) / RUN_SLOPE)


def run_eta(x):
    gamma = np.sqrt(0.75 * RUN_H / RUN_D)
    x1 = -RUN_SLOPE * RUN_D - np.arccosh(np.sqrt(20.0)) / gamma
    return RUN_H / np.cosh(gamma * (x - x1)) ** 2


def run_h0(x):
    return np.maximum(RUN_D - run_bed(x), 0.0) + np.where(run_bed(x) < RUN_D, run_eta(x), 0.0)


def run_hu0(x):      # the wave's discharge c eta, c = sqrt(g (d + H)), where it starts
    return np.sqrt(G * (RUN_D + RUN_H)) * np.where(run_bed(x) < RUN_D, run_eta(x), 0.0)


def runup(ns, n_ref, t_star, options):
    """L1(h) of the run-up at t* = t sqrt(g / d) against Clawpack order 2 at n_ref, where it
    breaks (t* ~ 20) and runs up (t* ~ 25)."""
    t_end = t_star / np.sqrt(G / RUN_D)
    from fully_well_balanced import _pyclaw

    def claw(n):
        return _pyclaw(RUN_DOMAIN, n, 2, run_bed, run_h0, t_end, "wall", hu0=run_hu0)[1]

    h_ref = claw(n_ref)
    rows = {"clawpack o2": [float(np.mean(np.abs(claw(n) - block_means(h_ref, n)))) for n in ns]}
    for label, kw in options:
        errs = []
        for n in ns:
            sim = sphsw_ti.Simulation(RUN_DOMAIN, n, topography=run_bed, h0=run_h0,
                                      hu0=run_hu0, bc="wall", **kw)
            sim.run(t_end)
            errs.append(float(np.mean(np.abs(sim.state()["h"] - block_means(h_ref, n)))))
        rows[label] = errs
    for label, errs in rows.items():
        print(f"run-up t*={t_star:g} {label}: L1(h) " + " ".join(f"{e:.3e}" for e in errs)
              + " | / clawpack " + " ".join(f"{e / c:.2f}" for e, c in
                                            zip(errs, rows["clawpack o2"])), flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("what", choices=("fires", "tanh", "runup"))
    ap.add_argument("--t-star", type=float, default=25.0)
    ap.add_argument("--default-only", action="store_true", help="not bore_limiter='none' too")
    ap.add_argument("--n", type=int, default=800)
    ap.add_argument("--slices", type=int, default=20)
    ap.add_argument("--ns", default="800,1600,3200")
    ap.add_argument("--n-ref", type=int, default=25600)
    ap.add_argument("--balance", default="rest")
    ap.add_argument("--ref", choices=("clawpack", "none"), default="clawpack")
    a = ap.parse_args()
    runs = [("default", dict(balance=a.balance)),
            ("bore_limiter=none", dict(balance=a.balance, bore_limiter="none"))]
    runs = runs[:1] if a.default_only else runs
    if a.what == "fires":
        fires(a.n, a.slices, balance=a.balance)
    elif a.what == "runup":
        runup([int(v) for v in a.ns.split(",")], a.n_ref, a.t_star, runs)
    else:
        ns = [int(v) for v in a.ns.split(",")]
        tanh(ns, a.n_ref, runs, a.ref)


if __name__ == "__main__":
    main()
