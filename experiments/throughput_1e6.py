"""Particle-steps per second at n = 1e6 of the default scheme (MUSCL–Hancock on this wet scene),
SSP-RK2 (the order-2 default before) and the poster's, f64 and f32, and the default's simulated
time per second (its steps are twice SSP-RK2's):
a smooth periodic wave (wet, flat: the specialized path), the parallel loop, medians of 3 runs
of 40 steps after a warm-up (a quick check; `sphsw bench` has the full table).

    python experiments/throughput_1e6.py [n]
"""
import statistics
import sys
import time

import numpy as np

import sphsw_ti

SCHEMES = [("default", {}), ("ssprk2", dict(integrator="ssprk2")),
           ("poster", dict(order=1, kappa=3.0, integrator="euler"))]


def main(n=1_000_000, runs=3, steps=40):
    for label, kw in SCHEMES:
        for dtype in ("f64", "f32"):
            sim = sphsw_ti.Simulation((0.0, 1.0), n, h0=lambda x: 1 + 0.1 * np.sin(2 * np.pi * x),
                                      bc="periodic", dtype=dtype, **kw)
            sim.run(t_end=1.0, max_steps=5)                     # compile and warm up
            rates = []
            for _ in range(runs):
                s0, t0 = sim.steps, time.perf_counter()
                sim.run(t_end=1.0, max_steps=steps)
                rates.append((sim.steps - s0) * n / (time.perf_counter() - t0) / 1e6)
            print(f"{label} ({sim.integrator}) {dtype} n={n:g} loop={sim.loop}: "
                  f"{statistics.median(rates):.1f} M particle-steps/s (runs "
                  f"{[round(r, 1) for r in rates]}), dt {sim.dt:.3g}", flush=True)
            del sim


if __name__ == "__main__":
    main(int(float(sys.argv[1])) if len(sys.argv) > 1 else 1_000_000)
