"""The cost of friction (and rain) in the stage update: particle-steps/s of the same scene with
and without, same run, same machine.

    python experiments/friction_cost.py [n] [steps]
"""
import sys
import time

import numpy as np

import sphsw_ti


def rate(n, steps, **sources):
    sim = sphsw_ti.Simulation((0.0, 1000.0), n, topography=lambda x: 0.001 * (1000.0 - x),
                              h0=lambda x: 1.0 + 0.1 * np.sin(x / 50.0), hu0=0.5,
                              bc="periodic" if False else "wall", **sources)
    sim.run(1e9, max_steps=20)                   # compile and warm up
    best = 0.0
    for _ in range(3):
        t0 = time.perf_counter()
        before = sim.steps
        sim.run(1e9, max_steps=steps)
        best = max(best, (sim.steps - before) * n / (time.perf_counter() - t0))
    return best, sim.specialized, sim.loop


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 100_000
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 200
    sphsw_ti.init("cpu")
    for label, kw in (("none", {}), ("manning", {"friction": {"manning": 0.03}}),
                      ("linear", {"friction": {"linear": 0.01}}),
                      ("manning+rain+infiltration", {"friction": {"manning": 0.03}, "rain": 1e-5,
                                                     "infiltration": 1e-6})):
        r, spec, loop = rate(n, steps, **kw)
        print(f"{label:28s} n={n} {r / 1e6:7.2f} M particle-steps/s  ({loop}; {spec})", flush=True)
