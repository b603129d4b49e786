"""Issue 22 item 3 / task pa: which order-2 integrator pays on moving-shoreline scenes.

Families (walls everywhere): ``thacker`` (the case), ``ritter`` (h 1 -> 0 at x = 25 on [0, 50],
t = 2), ``dryslope`` (a dam of depth d on x < 3 onto a dry bed falling as s (x - 3), [0, 10],
t = 1), ``bowl`` (Thacker's bowl with seeded random a, h0, eta/a, one period) and ``runup``
(a dam of depth d on x < 2 onto a dry plane beach of slope s from x = 4, [0, 10], t = 3);
``slosh`` starts wet everywhere (a flat lake moving in a bowl cut by walls; one end dries).
L1(h) against the exact solution (thacker, ritter, bowl) or Clawpack order 2 (sw_aug_1D) at
``n_ref`` cells block-averaged onto n; steps, warm wall time (median of ``--repeats`` after a
compiling run) and the largest |u| over particles deeper than 1e-6 of the deepest initial
water, sampled at 40 times in a separate run, against the free-fall bound
``sqrt(max u0^2 + 2 g (max H0 - min Z))``.

    PYTHONPATH=/work/pa python experiments/integrator_choice.py [--ns 400,1600] [--draws 3]
        [--integrators ssprk2,hancock,auto] [--families thacker,ritter,dryslope,bowl,runup]
        [--rules=1.0,u0.3]        (per-step choices, emulated: ``per_step``, ``front_rule``)

docs/scheme_notes.md §2d's table: ``--ns 400,1600 --draws 2 --rules=1.0,u0.3``; its n = 3200
rows: ``--ns 3200 --draws 2 --families thacker,bowl``; the sloshing bowls: ``--draws 3
--families slosh --rules=-1,1.0 --integrators ssprk2,hancock,auto``.
"""
import argparse
import math
import statistics
import time

import numpy as np

import sphsw_ti
from sphsw_ti.equations import exact

G = 9.81


def _bowl(a, h0, r, label):
    eta = r * a
    L = 2.0 * (a + eta) * 1.25
    P = exact.thacker_period(a, h0)
    ex = lambda x, t: exact.thacker_planar(x, t, a, h0, eta, L)
    return dict(label=label, domain=(0.0, L),
                topography=lambda x: exact.thacker_topography(x, a, h0, L),
                h0=lambda x: ex(x, 0.0)[0], hu0=lambda x: ex(x, 0.0)[1], t=P, exact=ex)


def scenes(family, draws, rng):
    if family == "thacker":     # cases/thacker.toml: a = 1, h0 = 0.5, eta = 0.5, L = 4
        P = exact.thacker_period(1.0, 0.5)
        ex = lambda x, t: exact.thacker_planar(x, t, 1.0, 0.5, 0.5, 4.0)
        return [dict(label="thacker", domain=(0.0, 4.0),
                     topography=lambda x: exact.thacker_topography(x, 1.0, 0.5, 4.0),
                     h0=lambda x: ex(x, 0.0)[0], hu0=lambda x: ex(x, 0.0)[1], t=P, exact=ex)]
    if family == "ritter":
        return [dict(label="ritter", domain=(0.0, 50.0), topography=lambda x: 0.0 * x,
                     h0=lambda x: np.where(x < 25.0, 1.0, 0.0), hu0=None, t=2.0,
                     exact=lambda x, t: exact.dam_break(x, t, 1.0, 0.0, 25.0))]
    out = []
    for _ in range(draws):
        if family == "bowl":
            a, h0, r = rng.uniform(0.5, 1.5), rng.uniform(0.2, 1.0), rng.uniform(0.3, 0.7)
            out.append(_bowl(a, h0, r, f"bowl a {a:.2f} h0 {h0:.2f} eta/a {r:.2f}"))
        elif family == "dryslope":
            s, d = rng.uniform(0.02, 0.2), rng.uniform(0.3, 1.0)
            out.append(dict(label=f"dryslope s {s:.3f} d {d:.2f}", domain=(0.0, 10.0),
                            topography=lambda x, s=s: -s * np.maximum(x - 3.0, 0.0),
                            h0=lambda x, d=d: np.where(x < 3.0, d, 0.0), hu0=None, t=1.0,
                            exact=None))
        elif family == "slosh":
            # wet everywhere at t = 0: a flat lake in the bowl h0 (x^2/a^2 - 1) cut by walls at
            # |x| = c = k a, moving at -U (1 - x^2/c^2); one end dries, the water runs back
            a, h0, k, U = (rng.uniform(0.8, 1.5), rng.uniform(0.2, 0.8), rng.uniform(0.85, 0.95),
                           rng.uniform(0.3, 0.6))
            U *= math.sqrt(2 * G * h0)
            Zb = lambda x, a=a, h0=h0: h0 * (x * x / (a * a) - 1.0)
            out.append(dict(label=f"slosh a {a:.2f} h0 {h0:.2f} k {k:.2f} U {U:.2f}",
                            domain=(-k * a, k * a), topography=Zb,
                            h0=lambda x, Zb=Zb: -Zb(x),
                            hu0=lambda x, Zb=Zb, U=U, c=k * a: U * Zb(x) * (1 - (x / c) ** 2),
                            t=exact.thacker_period(a, h0), exact=None))
        elif family == "runup":
            s, d = rng.uniform(0.05, 0.3), rng.uniform(0.3, 1.0)
            out.append(dict(label=f"runup s {s:.3f} d {d:.2f}", domain=(0.0, 10.0),
                            topography=lambda x, s=s: s * np.maximum(x - 4.0, 0.0),
                            h0=lambda x, d=d: np.where(x < 2.0, d, 0.0), hu0=None, t=3.0,
                            exact=None))
    return out


def clawpack(sc, n):
    """Clawpack classic sw_aug_1D order 2 (f-wave, van Leer, cfl 0.9, as bench.peer) -> h."""
    from clawpack import pyclaw, riemann
    from sphsw_ti.bench.peer import _quiet_stdout
    solver = pyclaw.ClawSolver1D(riemann.sw_aug_1D)
    solver.fwave = True
    solver.num_waves, solver.num_eqn = riemann.static.num_waves["sw_aug_1D"], 2
    solver.order = 2
    solver.limiters = pyclaw.limiters.tvd.vanleer
    solver.cfl_desired, solver.cfl_max = 0.9, 1.0
    solver.max_steps = 10 ** 8
    solver.bc_lower[0] = solver.bc_upper[0] = pyclaw.BC.wall
    solver.aux_bc_lower[0] = solver.aux_bc_upper[0] = pyclaw.BC.extrap
    dom = pyclaw.Domain(pyclaw.Dimension(*sc["domain"], n, name="x"))
    state = pyclaw.State(dom, 2, 1)
    state.problem_data.update(grav=G, dry_tolerance=1e-3, sea_level=0.0)
    xc = state.grid.x.centers
    state.aux[0, :] = sc["topography"](xc)
    state.q[0, :] = sc["h0"](xc)
    state.q[1, :] = sc["hu0"](xc) if sc["hu0"] is not None else 0.0
    claw = pyclaw.Controller()
    claw.solution, claw.solver = pyclaw.Solution(state, dom), solver
    claw.tfinal, claw.num_output_times = sc["t"], 1
    claw.output_format, claw.keep_copy, claw.verbosity = None, True, 0
    with _quiet_stdout():
        claw.run()
    return claw.frames[-1].state.q[0].copy()


def make(sc, n, integrator, **options):
    kw = dict(topography=sc["topography"], h0=sc["h0"], bc="wall", integrator=integrator,
              **options)
    if sc["hu0"] is not None:
        kw["hu0"] = sc["hu0"]
    return sphsw_ti.Simulation(sc["domain"], n, **kw)


def measure(sc, n, integrator, ref, repeats):
    walls, sim = [], None
    for _ in range(repeats + 1):        # the first compiles
        sim = make(sc, n, integrator)
        t0 = time.perf_counter()
        sim.run(sc["t"])
        walls.append(time.perf_counter() - t0)
    st = sim.state()
    exact_h = sc["exact"](st["x"], sc["t"])[0] if sc["exact"] is not None else ref
    l1 = float(np.mean(np.abs(st["h"] - exact_h)))
    steps = sim.steps
    # the films: a separate run, probed at 40 times
    probe = make(sc, n, integrator)
    st0 = probe.state()
    h_scale = st0["h"].max()
    H0 = np.where(st0["h"] > 0, st0["h"] + st0["Z"], -np.inf).max()
    u0 = np.where(st0["h"] > 0, np.abs(st0["hu"]) / np.maximum(st0["h"], 1e-300), 0.0).max()
    bound = math.sqrt(u0 * u0 + 2 * G * (H0 - st0["Z"].min()))
    fastest = [0.0]

    def cb(s):
        q = s.state()
        deep = q["h"] > 1e-6 * h_scale
        if deep.any():
            fastest[0] = max(fastest[0], float(np.max(np.abs(q["hu"][deep]) / q["h"][deep])))
    probe.run(sc["t"], callback=cb, every=sc["t"] / 40)
    return dict(l1=l1, steps=steps, wall=statistics.median(walls[1:]), umax=fastest[0],
                bound=bound, rej=sim.rejections, integ=sim.integrator)


def front_rule(alpha, riemann=True):
    """A step runs SSP-RK2 where a wet particle (h > 1e-6 h_scale) next to a dry one would
    advance into it at the dry-bed Riemann front speed ``u + 2 sqrt(g h)`` (towards the dry
    one; ``riemann=False``: at its velocity ``u``) above ``alpha sqrt(g h_scale)``; alpha < 0:
    wherever any particle is dry."""
    def rule(h, hu, h_scale):
        wet = h > 1e-6 * h_scale
        if alpha < 0:
            return not wet.all()
        u = np.where(wet, hu / np.where(wet, h, 1.0), 0.0)
        c2 = 2.0 * np.sqrt(G * np.where(wet, h, 0.0)) * riemann
        lim = alpha * math.sqrt(G * h_scale)
        return bool((wet[:-1] & ~wet[1:] & (u[:-1] + c2[:-1] > lim)).any()
                    or (wet[1:] & ~wet[:-1] & (c2[1:] - u[1:] > lim)).any())
    return rule


def per_step(sc, n, rule, ref):
    """A per-step choice emulated from the host: one step per ``run()`` call on one
    Simulation whose fields carry both compiled solvers; each step's integrator is
    ``rule(h, hu, h_scale)`` (True: SSP-RK2) of the state it starts from. Same bits as the
    pure runs where the rule never (or always) fires (checked: Ritter n = 400)."""
    import dataclasses
    from sphsw_ti.run.solver import build, lattice_constants
    sim = make(sc, n, "hancock", specialize=False)
    fld, hancock = sim._fields, sim.solver
    ssprk2 = build(fld, dataclasses.replace(hancock.choices, integrator="ssprk2"))
    bound = {id(s): lattice_constants(s.choices, sim.lattice.coefficients, fld.real)["bound_sum"]
             for s in (hancock, ssprk2)}
    G0, h_scale, predicted, fastest = fld.G, sim.scene.h_scale, 0, 0.0
    while sim.t < sc["t"]:
        h, hu = fld.h.to_numpy()[G0:G0 + n], fld.hu.to_numpy()[G0:G0 + n]
        deep = h > 1e-6 * h_scale
        fastest = max(fastest, float(np.max(np.abs(hu[deep]) / h[deep])) if deep.any() else 0.0)
        solver = ssprk2 if rule(h, hu, h_scale) else hancock
        if solver is not sim.solver:
            sim.solver = solver
            fld.bound_sum[None] = bound[id(solver)]
        before = sim.steps
        sim.run(sc["t"], max_steps=1)
        predicted += (sim.steps - before) if solver is hancock else 0
    st = sim.state()
    exact_h = sc["exact"](st["x"], sc["t"])[0] if sc["exact"] is not None else ref
    return dict(l1=float(np.mean(np.abs(st["h"] - exact_h))), steps=sim.steps,
                share=predicted / max(sim.steps, 1), umax=fastest)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ns", default="400,1600")
    ap.add_argument("--draws", type=int, default=3)
    ap.add_argument("--seed", type=int, default=22)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--integrators", default="ssprk2,hancock")
    ap.add_argument("--families", default="thacker,ritter,dryslope,bowl,runup")
    ap.add_argument("--n-ref", type=int, default=6400)
    ap.add_argument("--rules", default="", help="per-step rules, comma-separated: alpha values "
                    "of front_rule (-1: SSP-RK2 on every step with a dry particle; u0.3: "
                    "front_rule(0.3, riemann=False))")
    a = ap.parse_args()
    sphsw_ti.init("cpu")
    ns = [int(v) for v in a.ns.split(",")]
    integs = a.integrators.split(",")
    print("| scene | n | " + " | ".join(f"{i} L1(h) | steps | wall s | max|u| films"
                                       for i in integs) + " | free-fall | L1 ratio | wall ratio |")
    rules = [v for v in a.rules.split(",") if v]
    print("|---" * (3 + 4 * len(integs) + 2) + "|")
    for fam in a.families.split(","):
        rng = np.random.default_rng(a.seed)
        for sc in scenes(fam, a.draws, rng):
            fine = clawpack(sc, a.n_ref) if sc["exact"] is None else None
            for n in ns:
                ref = fine.reshape(n, -1).mean(axis=1) if fine is not None else None
                rows = [measure(sc, n, i, ref, a.repeats) for i in integs]
                cells = " | ".join(f"{r['l1']:.3e} | {r['steps']} | {r['wall']:.3f} | "
                                   f"{r['umax']:.3g}" for r in rows)
                print(f"| {sc['label']} | {n} | {cells} | {rows[0]['bound']:.3g} | "
                      f"{rows[-1]['l1'] / rows[0]['l1']:.2f} | "
                      f"{rows[-1]['wall'] / rows[0]['wall']:.2f} |", flush=True)
                for spec in rules:
                    riemann = not spec.startswith("u")
                    r = per_step(sc, n, front_rule(float(spec.lstrip("u")), riemann), ref)
                    print(f"|   per step, {spec} | {n} | {r['l1']:.3e} | {r['steps']} "
                          f"| Hancock share {r['share']:.2f} | max|u| films (every step) "
                          f"{r['umax']:.3g} | L1 / {integs[0]} {r['l1'] / rows[0]['l1']:.2f} | "
                          f"L1 / {integs[-1]} {r['l1'] / rows[-1]['l1']:.2f} | steps / "
                          f"{integs[-1]} {r['steps'] / rows[-1]['steps']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
