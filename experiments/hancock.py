"""MUSCL–Hancock (the order-2 default) against SSP-RK2 (the order-2 default before), on the
catalogue and on the bench's smooth wave: L1(h) against the case's exact solution, steps, warm
wall time (median of 3 after a compiling run) and the ratio of wall times; then a dam break
onto a dry slope: the fastest particle and the steps between t = 0.5 and 1 (thin films ahead
of the front), per flux and integrator.

    python experiments/hancock.py [cases|front|all] [n,n,...]
"""
import statistics
import sys
import time

import numpy as np

import sphsw_ti
from sphsw_ti import cases
from sphsw_ti.bench import scenes as bench_scenes
from sphsw_ti.io import runner
CASES = ("stoker", "ritter", "thacker", "dressler", "bump_subcritical", "bump_transcritical",
         "macdonald_subcritical", "macdonald_supercritical", "wave")
INTEGRATORS = ("ssprk2", "hancock")
LONG = {"macdonald_subcritical", "macdonald_supercritical"}    # run at the first n only


def _case(name):
    return bench_scenes.WAVE_CASE if name == "wave" else cases.load(cases.find(name))


def _timed(case, n, repeats=3):
    runner.run_case(case, n=n)
    walls, res = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = runner.run_case(case, n=n)
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), res


def compare_cases(ns=(400, 1600), names=CASES):
    print("| case | n | SSP-RK2 L1(h) | steps | wall s | Hancock L1(h) | steps | wall s | "
          "wall ratio |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |", flush=True)
    for name in names:
        for n in (ns[:1] if name in LONG else ns):
            row = []
            for integ in INTEGRATORS:
                wall, res = _timed(_case(name).with_options(integrator=integ), n,
                                   repeats=3 if n < 1600 else 1)
                row.append((res["errors"][-1]["L1"], res["steps"], wall))
            (e0, s0, w0), (e1, s1, w1) = row
            print(f"| {name} | {n} | {e0:.3e} | {s0} | {w0:.3f} | {e1:.3e} | {s1} | {w1:.3f} | "
                  f"{w1 / w0:.2f} |", flush=True)


def front(n=400):
    """Dam break (h = 1 for x < 3) onto the dry slope 0.05 x plus a bump, walls."""
    topo = lambda x: 0.4 * np.exp(-((x - 6.0) / 1.0) ** 2) + 0.05 * x
    for flux in ("hll", "rusanov"):
        for label, kw in (("poster (order 1, Euler)", dict(order=1, integrator="euler")),
                          ("SSP-RK2", dict(integrator="ssprk2")),
                          ("Hancock", dict(integrator="hancock"))):
            sim = sphsw_ti.Simulation((0.0, 10.0), n, topography=topo,
                                      h0=lambda x: np.where(x < 3.0, 1.0, 0.0), bc="wall",
                                      flux=flux, **kw)
            sim.run(0.5)
            s0 = sim.steps
            sim.run(1.0)
            st = sim.state()
            wet = st["h"] > 0
            print(f"front {flux} {label}: steps t = 0.5..1: {sim.steps - s0}, fastest |u| "
                  f"{np.max(np.abs(st['hu'][wet] / st['h'][wet])):.2f}, wettest x "
                  f"{st['x'][wet].max():.2f}, rejections {sim.rejections}", flush=True)


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "all"
    ns = tuple(int(v) for v in sys.argv[2].split(",")) if len(sys.argv) > 2 else (400, 1600)
    if what in ("cases", "all"):
        compare_cases(ns)
    if what in ("front", "all"):
        front()
