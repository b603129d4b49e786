"""Throughput of many Stoker scenes (n = 400, h_left over [1.5, 2.5]) as one ``Ensemble`` vs
one by one through ``Simulation``, measured in one process (medians of repeats):

    python experiments/ensemble_speed.py [--members 1000] [--n 400] [--repeats 3]
                                               [--single 100] [--cold 3]

- one by one, cold: what a loop over h_left pays (each h_left is another depth scale, so
  another compiled ``Scheme``), timed on ``--cold`` scenes;
- one by one, warm: the same ``--single`` scenes again, their kernels compiled (build + run);
- ensemble: build + run of all ``--members`` (its kernels compiled by an earlier ensemble of
  the same capacity).

Scaled per scene; particle-steps per second are steps x n / run time. CPU seconds (this
process, all threads) show what the machine gave: on a shared machine cpu/wall says how many
cores were really ours.
"""
import argparse
import dataclasses
import gc
import resource
import statistics
import time

import numpy as np

from sphsw_ti import cases
from sphsw_ti.run.ensemble import Ensemble
from sphsw_ti.run.simulation import Simulation


def scenes(count):
    case = cases.load(cases.find("stoker"))
    out = []
    for h_left in np.linspace(1.5, 2.5, count):
        s = dataclasses.replace(case, parameters={**case.parameters, "h_left": float(h_left)}).setup()
        out.append(dict(topography=s.topography, h0=s.h0, hu0=s.hu0))
    return case, out


def cpu_seconds():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def one_by_one(members, kw, t_end):
    """Per-scene wall and CPU seconds, and the steps of all."""
    t0, c0 = time.perf_counter(), cpu_seconds()
    steps = 0
    for m in members:
        sim = Simulation(**kw, **m)
        sim.run(t_end)
        steps += sim.steps
        del sim
    return (time.perf_counter() - t0) / len(members), steps, (cpu_seconds() - c0) / len(members)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--members", type=int, default=1000)
    ap.add_argument("--n", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--single", type=int, default=100)
    ap.add_argument("--cold", type=int, default=3)
    args = ap.parse_args()
    case, members = scenes(args.members)
    kw = dict(domain=case.domain, n=args.n, options=case.options)
    t_end = case.t_end
    Simulation(**kw, **members[0]).run(t_end)             # Taichi up, shared kernels
    cold = one_by_one(members[1:1 + args.cold], kw, t_end)[0]
    sub = members[:args.single]
    one_by_one(sub, kw, t_end)                            # compile each scene's scheme
    warm = [one_by_one(sub, kw, t_end) for _ in range(args.repeats)]
    s_warm, steps_warm = statistics.median(w[0] for w in warm), warm[0][1]
    c_warm = statistics.median(w[2] for w in warm)
    t0 = time.perf_counter()
    Ensemble(members, **kw).run(t_end)                    # compile the ensemble's kernels
    compile_s = time.perf_counter() - t0
    gc.collect()
    ens_times = []
    for _ in range(args.repeats):
        t0, c0 = time.perf_counter(), cpu_seconds()
        ens = Ensemble(members, **kw)
        t1 = time.perf_counter()
        ens.run(t_end)
        t2, c2 = time.perf_counter(), cpu_seconds()
        steps_ens = int(ens.state()["steps"].sum())
        del ens
        gc.collect()
        ens_times.append((t2 - t0, t1 - t0, t2 - t1, c2 - c0))
    e, e_build, e_run, e_cpu = (statistics.median(t[i] for t in ens_times) for i in range(4))
    run_warm = None
    sim = Simulation(**kw, **members[0])
    t0 = time.perf_counter()
    sim.run(t_end)
    run_warm = time.perf_counter() - t0
    M = args.members
    print(f"one by one, cold (a compile per depth scale): {cold * 1e3:.1f} ms/scene "
          f"({args.cold} scenes)")
    print(f"one by one, warm: {s_warm * 1e3:.2f} ms/scene, {c_warm * 1e3:.2f} CPU-ms/scene "
          f"(build + run, median of {args.repeats} x {args.single}); one warm run alone "
          f"{run_warm * 1e3:.2f} ms, "
          f"{sim.steps * args.n / run_warm / 1e6:.1f} M particle-steps/s; "
          f"{steps_warm * args.n / (s_warm * args.single) / 1e6:.1f} M particle-steps/s "
          f"with the build")
    print(f"ensemble of {M}: {e:.2f} s = {e / M * 1e3:.2f} ms/scene (build {e_build:.2f} s, "
          f"run {e_run:.2f} s, median of {args.repeats}; first one with its compile "
          f"{compile_s:.2f} s); {steps_ens * args.n / e_run / 1e6:.1f} M particle-steps/s; "
          f"{e_cpu / M * 1e3:.2f} CPU-ms/scene, {steps_ens * args.n / e_cpu / 1e6:.1f} M "
          f"particle-steps per CPU-second (cpu/wall {e_cpu / e:.2f})")
    print(f"speed-up vs one by one warm: {s_warm * M / e:.2f}x wall, {c_warm * M / e_cpu:.2f}x "
          f"CPU time; vs cold: {cold * M / e:.0f}x wall")


if __name__ == "__main__":
    main()
