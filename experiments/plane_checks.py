"""The plane's figures of docs/plane.md §3: Thacker's two paraboloids (convergence and the
shoreline at T/4 and T), the rotated dam break (0°, 30°, 45°) and the throughput at 1000 x 1000.

    python experiments/plane_checks.py
"""
import math
import time

import numpy as np

import sphsw_ti
from sphsw_ti.equations import exact
from sphsw_ti.io import plane_problems
from sphsw_ti.io.runner import shoreline_offset


def thacker():
    """Both of Thacker's paraboloids (``io.plane_problems``): L1(h), its order, the shoreline
    offset in spacings (``runner.shoreline_offset``: wet where h > 1e-3 max h) and the mass."""
    for which in ("thacker_paraboloid", "thacker_planar_paraboloid"):
        setup = plane_problems.PROBLEMS[which]()
        for t_end in (setup.t_end / 4, setup.t_end):
            prev = None
            for n in (50, 100, 200):
                sim = sphsw_ti.Simulation2D(setup.domain, (n, n), **setup.scene())
                sim.run(t_end)
                st = sim.state()
                l1 = np.abs(st["h"] - setup.exact(st["x"], st["y"], t_end)[0]).mean()
                shore = shoreline_offset(st["h"], setup.shore(st["x"], st["y"], t_end), sim.dx)
                order = "" if prev is None else f", order {math.log2(prev / l1):.2f}"
                print(f"{which} t={t_end:.3f} n={n}: L1 {l1:.3e}{order}, shoreline {shore:.2f} "
                      f"spacings, mass residual {sim.mass_balance()['residual']:.1e}")
                prev = l1


def cell_average(f, spacing, sub=8):
    offsets = (np.arange(sub) + 0.5) / sub - 0.5
    return lambda x, y: np.mean([f(x + a * spacing, y + b * spacing)
                                 for a in offsets for b in offsets], axis=0)


def rotation():
    """The rotated dam break, cell-averaged (``averaged``) or sampled at the centres."""
    for averaged in (True, False):
        for diagonal in ((0.0, 1 / 3) if averaged else (0.0,)):
            for n in (100, 200):
                rows = []
                for deg in (0, 30, 45):
                    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
                    step = lambda x, y: np.where(x * c + y * s < 0, 2.0, 1.0)        # noqa: E731
                    solution = lambda x, y: exact.dam_break(x * c + y * s, 0.1, 2.0, 1.0, 0.0)[0]  # noqa: E731
                    if averaged:
                        step, solution = cell_average(step, 2 / n), cell_average(solution, 2 / n)
                    st = sphsw_ti.Simulation2D(((-1, 1), (-1, 1)), (n, n), h0=step,
                                               diagonal=diagonal).run(0.1).state()
                    disc = st["x"] ** 2 + st["y"] ** 2 < 0.25
                    rows.append((deg, np.abs(st["h"] - solution(st["x"], st["y"]))[disc].mean()))
                print(f"rotation {'averaged' if averaged else 'sampled'} diagonal={diagonal:.2f} "
                      f"n={n}: " + ", ".join(f"{d} deg L1 {e:.3e} ({e / rows[0][1]:.2f}x)"
                                             for d, e in rows))


def throughput():
    for order, integrator in ((2, "ssprk2"), (2, "hancock"), (1, "euler")):
        sim = sphsw_ti.Simulation2D(((-1, 1), (-1, 1)), (1000, 1000), order=order,
                                    integrator=integrator,
                                    topography=lambda x, y: 0.3 * np.exp(-(x ** 2 + y ** 2) / 0.1),
                                    h0=lambda x, y: np.where(x ** 2 + y ** 2 < 0.3, 1.0, 0.5))
        sim.run(1e9, max_steps=2)                 # compiles
        start = time.perf_counter()
        sim.run(1e9, max_steps=10)
        wall = time.perf_counter() - start
        print(f"throughput order {order} {integrator}: {1e7 / wall:.3e} particle-steps/s")
    try:
        pyclaw_throughput()
    except ImportError:
        print("throughput pyclaw: clawpack not installed (pip install -e '.[compare]')")


def pyclaw_throughput(t_end=2e-3):
    """pyclaw's ``sw_aug_2D`` order 2 (the bench's solver) on the bench's circular dam break
    at 1000 x 1000 cells, a few steps, timed after a short untimed run (its first call)."""
    from sphsw_ti.bench import plane
    from sphsw_ti.bench.peer import _quiet_stdout, steps_of
    warm = plane.pyclaw_controller("dam_break_2d", (1000, 1000))
    warm.tfinal = 1e-4
    claw = plane.pyclaw_controller("dam_break_2d", (1000, 1000))
    claw.tfinal = t_end
    with _quiet_stdout():
        warm.run()
        start = time.perf_counter()
        claw.run()
        wall = time.perf_counter() - start
    steps = steps_of(claw)
    print(f"throughput pyclaw sw_aug_2D order 2: {1e6 * steps / wall:.3e} cell-steps/s "
          f"({steps} steps)")


if __name__ == "__main__":
    thacker()
    rotation()
    throughput()
