"""The random symmetric family of the plane (``tests/test_plane.py::random_symmetric_scene``):
for each seed, 200 steps, then the largest departure from each symmetry relative to the
largest depth: the x mirror (``h``, ``hu``), the exchange of x and y (``h``, ``hu`` against
``hv^T``); the test asserts 0 for a few seeds, this runs as many as asked.

    python experiments/plane_symmetry.py 0 60      # seeds [0, 60)
"""
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from test_plane import random_symmetric_scene     # noqa: E402

from sphsw_ti import Simulation2D                  # noqa: E402


def departures(seed, steps=200):
    domain, n, kw = random_symmetric_scene(seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        st = Simulation2D(domain, n, **kw).run(1e9, max_steps=steps).state()
    h, hu, hv = st["h"], st["hu"], st["hv"]
    scale = max(h.max(), 1e-300)
    return kw, {"mirror h": np.abs(h - h[::-1]).max() / scale,
                "mirror hu": np.abs(hu + hu[::-1]).max() / scale,
                "exchange h": np.abs(h - h.T).max() / scale,
                "exchange hu": np.abs(hu - hv.T).max() / scale}


if __name__ == "__main__":
    lo, hi = (int(a) for a in sys.argv[1:3]) if len(sys.argv) > 2 else (0, 20)
    worst = 0.0
    for seed in range(lo, hi):
        t0 = time.perf_counter()
        kw, d = departures(seed)
        worst = max(worst, *d.values())
        options = {k: v for k, v in kw.items() if k not in ("topography", "h0")}
        print(seed, " ".join(f"{k} {v:.1e}" for k, v in d.items()),
              f"({time.perf_counter() - t0:.1f} s)", options, flush=True)
    print(f"seeds {lo}..{hi - 1}: largest departure {worst:.1e}")
