"""Where a step of the default scheme spends its time, phase by phase (``bench_profile.py``).

    PYTHONPATH=. python tools/profile_step.py [n ...]        (default n = 1e3 1e4 1e6)
"""
import sys

from sphsw_ti.runtime import backend as runtime
from sphsw_ti.bench.driver import _table
from sphsw_ti.bench.profile import COLUMNS, profile_rows

if __name__ == "__main__":
    runtime.init("cpu")
    sizes = [int(float(a)) for a in sys.argv[1:]] or [1_000, 10_000, 1_000_000]
    print("µs per step (each phase once per stage: one for MUSCL–Hancock, two for SSP-RK2); "
          "phases as separate loops, 'step' the fused solver")
    print(_table(COLUMNS, profile_rows(sizes)))
