"""Does resolution pay? The bed-step dam break (the bench's ``step``: h 1 | 0.3, a 0.2 step at
x = 0 of [-5, 5], walls, t = 1, exact ``exact.step_dam_break``) on the uniform lattice at
n = 800, 1600, 3200 against particles refined (``resolution=``) at the final time's features
(the rarefaction's head and tail, the step, the shock), L1(h) weighted by omega and the warm
run time, from one run; then a shock crossing a spacing jump of ratio 1, 2, 4 (what the
refined sets lose). docs/irregular_particles.md section 4.

    python experiments/resolution_pays.py
"""
import math
import time

import numpy as np

import sphsw_ti
from sphsw_ti.equations import exact
from sphsw_ti.io.runner import error_norms

STEP = dict(h_left=1.0, h_right=0.3, z_step=0.2)
DOMAIN, T = (-5.0, 5.0), 1.0
FEATURES = (-3.132, -1.939, 0.0, 2.670)     # head, tail, step, shock at t = 1


def step_run(n, resolution=None):
    """``(L1, warm seconds, steps)`` of the step dam break with the defaults."""
    kw = {} if resolution is None else {"resolution": resolution}
    sim = sphsw_ti.Simulation(DOMAIN, n, topography=lambda x: exact.step_topography(x, 0.2),
                              h0=lambda x: np.where(x >= 0.0, 0.3, 1.0), **kw)
    sim.run(T)                       # compiles; the second run is timed
    sim.reset()
    start = time.perf_counter()
    sim.run(T)
    wall = time.perf_counter() - start
    st = sim.state()
    weights = sim.weights if sim.lattice.irregular else None
    return error_norms(st["h"], exact.step_dam_break(st["x"], T, **STEP)[0], weights)["L1"], wall, sim.steps


def bumps(peak, width):
    """Resolution 1 plus Gaussian peaks of ``peak`` at the features."""
    return lambda x: 1.0 + peak * sum(np.exp(-((np.asarray(x) - f) / width) ** 2) for f in FEATURES)


def plateaus(regions, peak, ramp):
    """Resolution ``1 + peak`` on ``regions``, 1 elsewhere, linear ramps of width ``ramp``."""
    rows = [(DOMAIN[0], 1.0)]
    for a, b in sorted(regions):
        rows += [(a - ramp, 1.0), (a, 1.0 + peak), (b, 1.0 + peak), (b + ramp, 1.0)]
    return rows + [(DOMAIN[1], 1.0)]


def shock_through_jump(ratio, fine=0.005, order=2):
    """A 2-shock (h 0.6 behind, 0.3 ahead) from x = -3 across a spacing jump at x = 0 (spacing
    ``fine`` left, ``ratio * fine`` right) to t = 1.5: the largest error behind it."""
    g, hr, hl = 9.81, 0.3, 0.6
    ul = (hl - hr) * math.sqrt(0.5 * g * (1.0 / hl + 1.0 / hr))
    speed = hl * ul / (hl - hr)
    x = np.concatenate([np.arange(-5 + fine / 2, 0, fine), np.arange(ratio * fine / 2, 5, ratio * fine)])
    sim = sphsw_ti.Simulation(DOMAIN, positions=x, h0=lambda s: np.where(s < -3, hl, hr),
                              hu0=lambda s: np.where(s < -3, hl * ul, 0.0), bc="transmissive", order=order)
    sim.run(1.5)
    st = sim.state()
    behind = (st["x"] > -4.0) & (st["x"] < -3 + 1.5 * speed - 0.3)
    err = st["h"][behind] - hl
    return float(np.abs(err).max()), float(np.sum(np.abs(err) * sim.weights[behind]))


def main():
    print("step dam break, defaults: particles, L1(h), warm s, steps")
    base = None
    for n in (800, 1600, 3200):
        e, wall, steps = step_run(n)
        base = (e, wall) if n == 3200 else base
        print(f"  uniform n={n:5d}             L1 {e:.3e}  {wall:.3f} s  {steps} steps")
    designs = [(1067, "peaks 8, width 0.15", bumps(8, 0.15)),
               (1067, "plateaus 6, ramps 0.4", plateaus([(-3.3, -1.8), (-0.1, 0.1), (2.55, 2.8)], 5, 0.4)),
               (1067, "plateaus 16, ramps 0.1", plateaus([(-3.3, -1.8), (-0.15, 0.15), (2.5, 2.85)], 15, 0.1)),
               (1600, "plateaus 4, ramps 0.6", plateaus([(-3.3, -1.8), (-0.1, 0.1), (2.55, 2.8)], 3, 0.6))]
    for n, label, res in designs:
        e, wall, steps = step_run(n, res)
        print(f"  graded  n={n:5d} {label:24s} L1 {e:.3e}  {wall:.3f} s  {steps} steps  "
              f"(L1 {e / base[0]:.2f}x, time {wall / base[1]:.2f}x uniform n=3200)")
    print("a shock crossing a spacing jump (fine 0.005): max |h - h_behind|, L1 behind it")
    for ratio in (1, 2, 4):
        for order in (1, 2):
            peak, l1 = shock_through_jump(ratio, order=order)
            print(f"  ratio {ratio} order {order}: max {peak:.2e}  L1 {l1:.2e}")


if __name__ == "__main__":
    main()
