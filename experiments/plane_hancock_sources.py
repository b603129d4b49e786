"""MUSCL–Hancock with sources in the plane (docs/plane.md §1): a circular dam break (depth 2
inside r = 0.5, 1 outside, walls) under Manning friction n = 0.05 and rain 0.05, to t = 0.2,
at n = 50, 100, 200 under SSP-RK2 and MUSCL–Hancock, L1(h) against SSP-RK2 at n = 400
(cell-averaged onto each n; the reference shares SSP-RK2's scheme, which favours it), steps,
the warm run time and the mass balance's residual.

    python experiments/plane_hancock_sources.py
"""
import time

import numpy as np

from sphsw_ti import Simulation2D

SCENE = dict(h0=lambda x, y: np.where(x * x + y * y < 0.25, 2.0, 1.0),
             friction={"manning": 0.05}, rain=0.05, bc="wall")
T_END, REF = 0.2, 400


def run(n, integrator):
    sim = Simulation2D(((-1, 1), (-1, 1)), (n, n), integrator=integrator, **SCENE)
    sim.run(1e-9)                               # compiles the kernels before the timing
    start = time.perf_counter()
    sim.run(T_END)
    return sim, time.perf_counter() - start


def main():
    ref = run(REF, "ssprk2")[0].state()["h"]
    for n in (50, 100, 200):
        f = REF // n
        coarse = ref.reshape(n, f, n, f).mean(axis=(1, 3))
        for integrator in ("ssprk2", "hancock"):
            sim, seconds = run(n, integrator)
            booked = sim.mass_balance()
            print(f"n={n} {integrator:8s} L1 {np.abs(sim.state()['h'] - coarse).mean():.3e} "
                  f"steps {sim.steps} time {seconds:.2f} s "
                  f"residual {booked['residual'] / booked['now']:.1e}")


if __name__ == "__main__":
    main()
