"""L1(h) against the exact solution and observed orders under refinement, for the friction
cases (docs/friction.md):

    python experiments/friction_cases.py macdonald_subcritical 100 200 400 [--t-end T]
    python experiments/friction_cases.py macdonald_transcritical 100 200 400 --away 40
    python experiments/friction_cases.py thin_film        # tests/test_friction.thin_film

``--away W`` also gives L1(h) and its order where ``|x - x_jump| > W`` (the transcritical jump);
``--outflow W`` the mean rate of the water booked out over the last ``W`` seconds (rain on slope:
``rate x length`` at steady state).
"""
import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

import sphsw_ti
from sphsw_ti import cases, exact
from sphsw_ti.io import runner
if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("case")
    p.add_argument("n", type=int, nargs="*")
    p.add_argument("--t-end", type=float, default=None)
    p.add_argument("--away", type=float, default=None)
    p.add_argument("--outflow", type=float, default=None)
    a = p.parse_args()
    sphsw_ti.init("cpu")
    if a.case == "thin_film":
        sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
        from test_friction import thin_film
        print("thin film h0 = 1e-8, slope 0.01, Manning 0.033, t = 200:", thin_film())
        sys.exit(0)
    case = cases.load(cases.find(a.case))
    prev = None
    prev_away = None
    for n in a.n:
        t0 = time.perf_counter()
        sim = case.simulation(n)
        t_end = case.t_end if a.t_end is None else a.t_end
        if a.outflow is not None:
            sim.run(t_end - a.outflow)
            out0 = sim.mass_balance()["outflow"]
        sim.run(t_end)
        st = sim.state()
        setup = case.setup()
        line = f"{a.case} n={n} t={t_end:g} steps={sim.steps} wall={time.perf_counter() - t0:.1f}s"
        if setup.exact is not None:
            h_ex = setup.exact(st["x"], st["t"])[0]
            L1 = runner.error_norms(st["h"], h_ex)["L1"]
            line += f" L1(h)={L1:.3e}"
            if prev is not None:
                line += f" order={math.log(prev[1] / L1) / math.log(n / prev[0]):.2f}"
            prev = (n, L1)
            if a.away is not None:
                far = np.abs(st["x"] - exact.MACDONALD_JUMP * (case.domain[1] - case.domain[0])) > a.away
                L1a = float(np.abs(st["h"] - h_ex)[far].mean())
                line += f" L1(|x-x_jump|>{a.away:g})={L1a:.3e}"
                if prev_away is not None:
                    line += f" order={math.log(prev_away[1] / L1a) / math.log(n / prev_away[0]):.2f}"
                prev_away = (n, L1a)
        line += f" max|hu-q0|={np.abs(st['hu'] - st['hu'].mean()).max():.2e} q_out={st['hu'][-1]:.6g}"
        if a.outflow is not None:
            line += f" outflow rate={(sim.mass_balance()['outflow'] - out0) / a.outflow:.10g}"
        print(line, flush=True)
