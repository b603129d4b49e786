"""A loop of single ``Simulation``s that differ only in data (Stoker's left depth, n = 400):
the first compiles, the second compiles on a second lattice (the first scene is still alive
while the next is built), the rest reuse both (depth thresholds and the step floor are lattice
data, ``operator.SceneValue``).

    PYTHONPATH=. python tools/compile_reuse.py
"""
import time

import numpy as np

from sphsw_ti.run.simulation import Simulation


def main(depths=(2.0, 1.7, 2.3, 1.9, 2.1)):
    for h_left in depths:
        t0 = time.perf_counter()
        sim = Simulation((0.0, 50.0), 400, h0=lambda x, hl=h_left: np.where(x < 25.0, hl, 1.0))
        sim.run(3.0)
        print(f"h_left {h_left}: {time.perf_counter() - t0:.4f} s (build + run), {sim.steps} steps")


if __name__ == "__main__":
    main()
