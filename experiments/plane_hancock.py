"""MUSCL–Hancock in the plane against SSP-RK2 and Clawpack in one run (docs/plane.md §1): the
circular dam break (n = 50, 100) and LeVeque's perturbation (n = 25, 50, 100), each against
pyclaw's ``sw_aug_2D`` order 2 at 4x the largest n (``bench/plane.py``'s reference and error);
L1(h), steps and the warm run time (run once, ``reset``, run timed).

    pip install -e ".[compare]"; python experiments/plane_hancock.py
"""
import time
import warnings

from sphsw_ti.bench import plane
from sphsw_ti.plane.simulation import Simulation2D
from sphsw_ti.runtime import backend

CASES = (("dam_break_2d", (50, 100)), ("leveque_2d", (25, 50, 100)))


def main():
    warnings.simplefilter("ignore")         # the boundary events of the reference runs
    backend.init("cpu")
    for problem, sizes in CASES:
        ref = plane.pyclaw_reference(problem, plane.REFINE * sizes[-1])
        setup = plane.setup(problem)
        for n in sizes:
            shape = plane.lattice(problem, n)
            for integrator in ("ssprk2", "hancock"):
                sim = Simulation2D(setup.domain, shape, g=plane.G, integrator=integrator,
                                   **setup.scene())
                sim.run(setup.t_end)
                sim.reset()
                start = time.perf_counter()
                sim.run(setup.t_end)
                wall = time.perf_counter() - start
                st = sim.state()
                l1 = plane.errors(problem, st["h"], st["Z"], ref)["L1"]
                print(f"{problem} n={n} {integrator}: L1(h) {l1:.3e}, {sim.steps} steps, "
                      f"{wall:.2f} s", flush=True)
            claw, seconds = plane._pyclaw_timed(problem, shape)
            h, Z = plane._pyclaw_final(claw)
            l1 = plane.errors(problem, h, Z, ref)["L1"]
            print(f"{problem} n={n} pyclaw: L1(h) {l1:.3e}, {seconds:.2f} s", flush=True)


if __name__ == "__main__":
    main()
