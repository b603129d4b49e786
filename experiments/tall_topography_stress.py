"""Taichi-side checks of docs/tall_topography.md: the issue's reproducers and the stress sweep.

    python experiments/tall_topography_stress.py repro [RATIO|none]
    python experiments/tall_topography_stress.py sweep [RATIO|none] [STEPS] [all|spiky|emerged] [SKIP]

``RATIO`` sets ``operator.X_RATIO`` (``none``: the scheme before the fix). The sweep runs
3 kernels x kappa 2, 3 x order 1, 2 x HLL, Rusanov x Euler, SSP-RK2, SSP-RK3 (order 2 without
Euler, unstable on a flat bottom too) on a spiky bottom (n = 128, spikes to 0.99 H) and an
emerged one (random 0..2 under 1): STEPS steps at rest, then 1e-9 noise and STEPS more.
"""
import itertools
import sys
import time
import zlib

import numpy as np

import sphsw_ti
from sphsw_ti.scheme import operator
def repro():
    n = 40
    Z = np.full(n, 10.0)
    Z[20] = 49.0
    for kw in [dict(), dict(order=1, kappa=3, integrator="euler"), dict(cfl=0.2)]:
        sim = sphsw_ti.Simulation((0, 5), n, topography=Z, h0=50 - Z, **kw)
        sim.run(10)
        s = sim.state()
        print("spike49", kw, s["steps"], "max|hu| %.3g |H-50| %.3g"
              % (np.abs(s["hu"]).max(), np.abs(s["h"] + s["Z"] - 50).max()))
    rng = np.random.default_rng(0)
    Z = np.zeros(n)
    Z[20] = 99.0
    sim = sphsw_ti.Simulation((0, 5), n, topography=Z, h0=100 - Z + 1e-9 * rng.standard_normal(n))
    for T in (0.1, 10.0):
        sim.run(T)
        s = sim.state()
        print(f"spike99 + 1e-9 noise t={T}", s["steps"], "|H-100| %.3g max|hu| %.3g"
              % (np.abs(s["h"] + s["Z"] - 100).max(), np.abs(s["hu"]).max()))
    for seed in range(3):
        Z = np.random.default_rng(seed).uniform(0, 100, 200)
        sim = sphsw_ti.Simulation((0, 100), 200, topography=Z, h0=np.maximum(50 - Z, 0))
        sim.run(20)
        s = sim.state()
        wet = s["h"] > 0
        print("H=50 over random 0..100, seed", seed, s["steps"], "max|u| %.3g |H-50| %.3g mass %.2e"
              % (np.abs(s["hu"][wet] / s["h"][wet]).max(), np.abs(s["h"] + s["Z"] - 50)[wet].max(),
                 sim.mass_drift()))


def spiky(seed, n=128, nsp=12):
    rng=np.random.default_rng(seed)
    Z=0.3*rng.uniform()*(1+np.sin(2*np.pi*rng.uniform(1,3)*np.arange(n)/n))
    w=rng.choice(np.arange(3,n-3),nsp,replace=False)
    Z[w]=rng.uniform(0.5,0.99,nsp); Z[w[0]]=0.99; Z[w[1]+1]=0.99 if w[1]+1<n else 0.99  # pairs of tall particles too
    return Z
def emerged(seed,n=128):
    rng=np.random.default_rng(seed); return rng.uniform(0,2,n)
def sweep(steps, sel, skip):
    count = 0
    t0=time.time()
    for kernel,kappa,order,flux,integ in itertools.product(["bell","wendland_c2","cubic_spline"],[2.0,3.0],[1,2],["hll","rusanov"],["euler","ssprk2","ssprk3"]):
      if order==2 and integ=="euler": continue
      for scene in ["spiky","emerged"]:
        if sel!="all" and scene!=sel: continue
        count+=1
        if count<=skip: continue
        seed=zlib.crc32(repr((kernel,kappa,order,flux,integ)).encode())%1000
        Z=spiky(seed) if scene=="spiky" else emerged(seed)
        h0=np.maximum(1.0-Z,0.0)
        sim=sphsw_ti.Simulation((0,1),len(Z),topography=Z,h0=h0,kernel=kernel,kappa=kappa,order=order,flux=flux,integrator=integ)
        sim.run(1e9,max_steps=steps)
        s=sim.state(); wet=s["h"]>0
        rest=max(np.abs(s["h"]+s["Z"]-1)[wet].max(), np.abs(s["hu"]).max())
        rng=np.random.default_rng(seed+1)
        noise=1e-9*rng.standard_normal(len(Z))*wet
        sim.set_state(h0+noise*(h0>0), np.zeros(len(Z)))
        m_noisy=sim.mass()
        sim.run(1e9,max_steps=steps)
        s=sim.state(); wet=s["h"]>0
        Hf=(s["h"]+s["Z"])
        # deviation from rest: momentum, and (all-wet scenes) the free surface about its mean
        dev=np.abs(s["hu"]).max() if scene=="emerged" else max(np.abs(Hf-Hf.mean()).max(), np.abs(s["hu"]).max())
        ratio=dev/1e-9
        key=(scene,order,integ)
        print(f"{scene:7s} {kernel:12s} k={kappa} o={order} {flux:7s} {integ:6s} steps={s['steps']} rest={rest:.2e} noise_ratio={ratio:.2e} mass={abs(sim.mass()-m_noisy)/m_noisy:.1e} hmin={s['h'].min():.2g}",flush=True)
    print("time",time.time()-t0)


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else "repro"
    ratio = sys.argv[2] if len(sys.argv) > 2 else str(operator.X_RATIO)
    operator.X_RATIO = None if ratio == "none" else float(ratio)
    if what == "repro":
        repro()
    else:
        sweep(int(sys.argv[3]) if len(sys.argv) > 3 else 3000,
              sys.argv[4] if len(sys.argv) > 4 else "all", int(sys.argv[5]) if len(sys.argv) > 5 else 0)
