"""Particles anywhere in the plane (issue 24): the figures of docs/plane.md's section.

    python experiments/plane_particles.py [sections: 1 2 3 4 5; default all]

1. The pairs' build (neighbours, Shepard volumes, the corrected vectors' sparse LU) against
   the number of particles, jittered 0.4 spacings, and the volumes' spread.
2. Throughput: particle-steps per second of the default scheme on 100 x 100 jittered
   particles beside the lattice at the same n (both after a warm-up run).
3. A y-invariant dam break (periodic in y) against a fine 1D solution: L1 on the lattice's
   positions, on particles jittered 0.3 and 0.45, and the lattice solver, n = 25, 50, 100.
4. Thacker's radial paraboloid at T/4 (exact, SWASHES): L1(h) on jittered particles and on
   the lattice, n = 25, 50, 100, with the observed orders.
5. Obstacles as walls: a dam break along a channel whose banks are a mask, at 0, 30 and 45
   degrees to the axes, on particles jittered 0.3 spacings, against a fine 1D solution
   along the channel: L1(h) over the channel's fluid particles within 0.35 of the dam, and
   the same channel between box walls (no mask) at 0 degrees.
"""
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import sphsw_ti as sw                                          # noqa: E402
from sphsw_ti.equations import exact                            # noqa: E402
from sphsw_ti.plane.particles import PlanePairs                 # noqa: E402
from test_plane_particles import jittered                       # noqa: E402


def build_times():
    print("1. build: N, pairs per particle, seconds, volumes / mean cell (min, max)")
    for n in (25, 50, 100, 150):
        points = jittered(n, n, 0.4, n)
        t0 = time.perf_counter()
        pairs = PlanePairs.build(points, ((0.0, 1.0), (0.0, 1.0)), (False, False), "bell", 3.0)
        dt = time.perf_counter() - t0
        cell = 1.0 / points.shape[0]
        print(f"   {points.shape[0]:6d} {pairs.count / points.shape[0]:5.2f} {dt:7.2f} "
              f"{pairs.omega.min() / cell:.3f} {pairs.omega.max() / cell:.3f}  "
              f"conditions {np.abs(pairs.conditions()).max():.1e}")


def throughput():
    print("2. throughput (particle-steps/s), 100 x 100, dam break, 0.05 s after a warm-up")
    h0 = lambda x, y: np.where(x + y < 1.0, 1.0, 0.3)       # noqa: E731
    for label, kw in (("particles", dict(positions=jittered(100, 100, 0.4, 7))),
                      ("lattice", dict(n=(100, 100)))):
        sim = sw.Simulation2D(h0=h0, **kw)
        sim.run(0.005)
        steps0, t0 = sim.steps, time.perf_counter()
        sim.run(0.055)
        rate = 1e4 * (sim.steps - steps0) / (time.perf_counter() - t0)
        print(f"   {label:10s} {rate:.3g}")


def dam_break():
    print("3. y-invariant dam break at t = 0.1, L1(h): n, lattice positions, jitter 0.3, "
          "jitter 0.45, the lattice solver")
    ref = sw.Simulation(domain=(0.0, 1.0), n=4000, h0=lambda x: np.where(x < 0.5, 1.0, 0.2))
    ref.run(0.1)
    xr, hr = ref.state()["x"], ref.state()["h"]
    h0 = lambda x, y: np.where(x < 0.5, 1.0, 0.2)           # noqa: E731
    for n in (25, 50, 100):
        domain = ((0.0, 1.0), (0.0, 8.0 / n))
        row = []
        for amp in (0.0, 0.3, 0.45):
            sim = sw.Simulation2D(domain=domain, positions=jittered(n, 8, amp, n, domain), h0=h0,
                                  bc={"bottom": "periodic", "top": "periodic"}).run(0.1)
            st = sim.state()
            row.append(np.sum(np.abs(st["h"] - np.interp(st["x"], xr, hr)) * sim.volumes)
                       / np.sum(sim.volumes))
        sim = sw.Simulation2D(domain=domain, n=(n, 8), h0=h0,
                              bc={"bottom": "periodic", "top": "periodic"}).run(0.1)
        st = sim.state()
        row.append(np.mean(np.abs(st["h"] - np.interp(st["x"], xr, hr))))
        print(f"   {n:4d} " + " ".join(f"{e:.3e}" for e in row))


def thacker():
    print("4. Thacker radial at T/4, L1(h) over the box: n, jitter 0.3 (order), lattice (order)")
    period = exact.thacker_paraboloid_period()
    t_end = 0.25 * period
    prev = None
    for n in (25, 50, 100):
        row = []
        for kw in (dict(positions=jittered(n, n, 0.3, n, ((0, 4), (0, 4)))), dict(n=(n, n))):
            sim = sw.Simulation2D(((0, 4), (0, 4)), topography=exact.thacker_paraboloid_topography,
                                  h0=lambda x, y: exact.thacker_paraboloid(x, y, 0.0)[0], **kw)
            sim.run(t_end)
            st = sim.state()
            he = exact.thacker_paraboloid(st["x"], st["y"], t_end)[0]
            w = getattr(sim, "volumes", None)
            err = (np.sum(np.abs(st["h"] - he) * w) if w is not None
                   else np.sum(np.abs(st["h"] - he)) * sim.dx * sim.dy)
            row.append(err)
        orders = "" if prev is None else " orders " + " ".join(
            f"{math.log2(p / e):.2f}" for p, e in zip(prev, row))
        print(f"   {n:4d} " + " ".join(f"{e:.3e}" for e in row) + orders)
        prev = row


def channel():
    print("5. dam break along a masked channel at t = 0.1, L1(h) within 0.35 of the dam: n, "
          "0 / 30 / 45 degrees (mask), 0 degrees between box walls; build seconds")
    ref = sw.Simulation(domain=(-1.0, 1.0), n=4000, h0=lambda x: np.where(x < 0.0, 1.0, 0.2))
    ref.run(0.1)
    xr, hr = ref.state()["x"], ref.state()["h"]
    half = 0.12
    for n in (50, 100):
        row, build = [], []
        for degrees in (0.0, 30.0, 45.0):
            c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
            along = lambda x, y: c * (x - 0.5) + s * (y - 0.5)         # noqa: E731
            across = lambda x, y: -s * (x - 0.5) + c * (y - 0.5)       # noqa: E731
            t0 = time.perf_counter()
            sim = sw.Simulation2D(positions=jittered(n, n, 0.3, n),
                                  mask=lambda x, y: np.abs(across(x, y)) >= half,
                                  h0=lambda x, y: np.where(along(x, y) < 0.0, 1.0, 0.2))
            build.append(time.perf_counter() - t0)
            sim.run(0.1)
            st = sim.state()
            s_at = along(st["x"], st["y"])
            near = ~sim.solid & (np.abs(s_at) < 0.35)
            err = np.abs(st["h"] - np.interp(s_at, xr, hr))[near]
            row.append(np.sum(err * sim.volumes[near]) / np.sum(sim.volumes[near]))
        domain = ((0.0, 1.0), (0.5 - half, 0.5 + half))
        m = int(round(2 * half * n))
        sim = sw.Simulation2D(domain=domain, positions=jittered(n, m, 0.3, n, domain),
                              h0=lambda x, y: np.where(x < 0.5, 1.0, 0.2)).run(0.1)
        st = sim.state()
        near = np.abs(st["x"] - 0.5) < 0.35
        err = np.abs(st["h"] - np.interp(st["x"] - 0.5, xr, hr))[near]
        row.append(np.sum(err * sim.volumes[near]) / np.sum(sim.volumes[near]))
        print(f"   {n:4d} " + " ".join(f"{e:.3e}" for e in row) + "   build "
              + " ".join(f"{b:.1f}" for b in build))


if __name__ == "__main__":
    chosen = sys.argv[1:] or ["1", "2", "3", "4", "5"]
    for key, section in (("1", build_times), ("2", throughput), ("3", dam_break), ("4", thacker),
                         ("5", channel)):
        if key in chosen:
            section()
