"""The plane against Clawpack in one run (docs/plane.md §3): a circular dam break over a bump
(h 1 inside r < 0.55, 0.1 outside over Z = 0.3 exp(-r^2 / 0.1), walls, [-1, 1]^2, t = 0.3) on
n x n, the default Simulation2D beside pyclaw's classic solver with the augmented f-wave
Riemann solver ``sw_aug_2D`` (order 2, van Leer, cfl 0.9), both against pyclaw at 4 n
(block-averaged onto each lattice): L1(h) and the warm run time.

    pip install -e ".[compare]"; python experiments/plane_vs_clawpack.py
"""
import os
import tempfile
import time

import numpy as np

import sphsw_ti

G, T = 9.81, 0.3


def bed(x, y):
    return 0.3 * np.exp(-(x ** 2 + y ** 2) / 0.1)


def depth(x, y):
    return np.where(x ** 2 + y ** 2 < 0.55 ** 2, 1.0, 0.1)


def pyclaw_run(n):
    """``(h, seconds)`` of pyclaw on ``n x n`` cells (its log goes to a temporary folder)."""
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            from clawpack import pyclaw, riemann
            rp = riemann.sw_aug_2D
            solver = pyclaw.ClawSolver2D(rp)
            solver.fwave = True
            solver.num_waves, solver.num_eqn = riemann.static.num_waves["sw_aug_2D"], 3
            solver.limiters = pyclaw.limiters.tvd.vanleer
            solver.cfl_desired, solver.cfl_max = 0.9, 1.0
            solver.max_steps = 10 ** 8
            for dim in range(2):
                solver.bc_lower[dim] = solver.bc_upper[dim] = pyclaw.BC.wall
                solver.aux_bc_lower[dim] = solver.aux_bc_upper[dim] = pyclaw.BC.extrap
            x = pyclaw.Dimension(-1.0, 1.0, n, name="x")
            y = pyclaw.Dimension(-1.0, 1.0, n, name="y")
            domain = pyclaw.Domain([x, y])
            state = pyclaw.State(domain, 3, 1)
            state.problem_data.update(grav=G, dry_tolerance=1e-3, sea_level=0.0)
            X, Y = state.grid.p_centers
            state.aux[0] = bed(X, Y)
            state.q[0] = depth(X, Y)
            state.q[1] = state.q[2] = 0.0
            claw = pyclaw.Controller()
            claw.solution, claw.solver = pyclaw.Solution(state, domain), solver
            claw.tfinal, claw.num_output_times = T, 1
            claw.output_format, claw.keep_copy, claw.verbosity = None, True, 0
            start = time.perf_counter()
            claw.run()
            wall = time.perf_counter() - start
            return np.array(claw.frames[-1].q[0]), wall
        finally:
            os.chdir(cwd)


def sphsw_run(n):
    sim = sphsw_ti.Simulation2D(((-1, 1), (-1, 1)), (n, n), topography=bed, h0=depth)
    sim.run(T)                 # compiles
    sim.reset()
    start = time.perf_counter()
    sim.run(T)
    return sim.state()["h"], time.perf_counter() - start


def block_average(h, factor):
    n = h.shape[0] // factor
    return h.reshape(n, factor, n, factor).mean(axis=(1, 3))


def main(ns=(50, 100)):
    ref_n = 4 * ns[-1]
    reference, ref_s = pyclaw_run(ref_n)
    print(f"reference: pyclaw sw_aug_2D order 2 at {ref_n} x {ref_n} ({ref_s:.1f} s)")
    for n in ns:
        target = block_average(reference, ref_n // n)
        h_sph, s_sph = sphsw_run(n)
        h_claw, s_claw = pyclaw_run(n)
        print(f"n = {n}: sphsw default L1 {np.abs(h_sph - target).mean():.3e} in {s_sph:.2f} s; "
              f"pyclaw L1 {np.abs(h_claw - target).mean():.3e} in {s_claw:.2f} s")


if __name__ == "__main__":
    main()
