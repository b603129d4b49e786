"""Figures of docs/fully_well_balanced.md: balance="moving" against balance="rest" (order 1).

    python experiments/fully_well_balanced.py [stoker|leveque|transcritical|step|cost|transient|transient_flat|all]

- stoker: L1(h) at n = 400 and 20000 and wall time of the same run for both balances (best of 3, after a
  warm-up run that compiles), with the default specialization (Stoker's bottom is flat: both
  balances compile the same flat path) and with specialize=False (the general path, where the
  moving balance reconstructs every pair).
- leveque: the relative L1 error of the perturbation at t = 0.2, n = 400, against block means
  of Clawpack order 2 at n = 12800 (and of the moving balance at n = 12800), for both balances
  and orders and for Clawpack order 1 and 2 in the same run.
- transcritical: the bump_transcritical case (q = 1.53, h = 0.66) run to steady state at
  n = 400 from its case initial state, and started from the exact steady state; L1(h),
  max|hu - q|, NaN check, for both balances and orders.
- step: the dam break over a bottom step (depth 1 on Z = 0 | depth 0.3 on Z = 0.2, step at
  x = 0 of [-5, 5], walls, t = 1): L1(h) against exact.step_dam_break (energy-conserving
  standing wave) at n = 800, 1600, 3200 and the observed order, for both balances and orders,
  and for Clawpack's augmented solver (sw_aug_1D, f-wave, order 1 and 2, cfl 0.9); the states
  next to the step (means over 0.1 < |x| < 0.5), the discharge, and the jump relation they
  imply: the Bernoulli jump dB = B2 - B1 and the step force's mean depth
  hbar = [q^2/h + g h^2/2]_2^1 / (g dz) (energy-conserving: dB = 0, hbar = 0.6484).
- transient: order 2's self-convergence on a hump of 0.05 at x = 6 added to the discrete
  steady state (subcritical Goutal bump, q in / h out, t = 1.5; supercritical flow over the
  Gaussian 0.2 exp(-((x-10)/2)^2), q and h in, t = 0.5): |h_n - block mean of h_2n|_1 and its
  observed order, both balances, the mc limiter and unlimited central slopes.
  transient_flat: the supercritical one over a bottom of 1e-9 (mc): the scheme's own order
  on that transient, nearly without a bottom.
- cost: wall time of both balances at orders 1 and 2, measured in one process with the runs
  interleaved (median of 5 rounds after a compiling run): LeVeque's case at n = 400 (every pair
  over a varying bottom) and the step dam break at n = 3200 (only pairs astride the step).
"""
import sys
import time

import numpy as np
import taichi as ti

import sphsw_ti
from sphsw_ti import cases, exact
from sphsw_ti.io import runner
from sphsw_ti.equations import steady
def timed(case, n, repeats=3):
    runner.run_case(case, n=n)                   # compile
    best, res = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = runner.run_case(case, n=n)
        best = min(best, time.perf_counter() - t0)
    return best, res


def stoker():
    base = cases.load(cases.find("stoker"))
    for n, spec in ((400, True), (400, False), (20000, True), (20000, False)):
        for bal in ("rest", "moving"):
            case = base.with_options(order=1, balance=bal, specialize=spec)
            wall, res = timed(case, n)
            print(f"stoker n={n} order 1 specialize={spec} balance={bal}: L1(h) "
                  f"{res['errors'][-1]['L1']:.4e} steps {res['steps'] if 'steps' in res else '-'} "
                  f"wall {wall * 1e3:.1f} ms", flush=True)


def leveque(n=400, n_ref=12800):
    """LeVeque's perturbation at t = 0.2: the relative L1 error of the perturbation,
    ``sum |H - H_ref| / sum |H_ref - H0|``, against block means of a fine reference (Clawpack
    order 2 at n_ref; and the moving balance at order 2, n_ref, as a check on the reference),
    for both balances and orders and for Clawpack order 1 and 2 at n."""
    base = cases.load(cases.find("leveque_perturbation"))
    setup = base.setup()
    H0, f = base.parameters["H0"], n_ref // n
    t_end = base.t_end
    xr, hr, _ = _pyclaw((0.0, 2.0), n_ref, 2, setup.topography, setup.h0, t_end, "transmissive")
    refs = {"clawpack o2": (hr + setup.topography(xr)).reshape(n, f).mean(axis=1)}
    st = runner.run_case(base.with_options(order=2, balance="moving"), n=n_ref)["snapshots"][-1]
    refs["sphsw moving o2"] = (st["h"] + st["Z"]).reshape(n, f).mean(axis=1)
    print(f"leveque references at n={n_ref}: L1 between them (relative to the perturbation) "
          f"{np.sum(np.abs(refs['clawpack o2'] - refs['sphsw moving o2'])) / np.sum(np.abs(refs['clawpack o2'] - H0)):.2e}",
          flush=True)
    runs = {}
    for order, limiter in ((1, "mc"), (2, "mc"), (2, "van_albada"), (2, "minmod")):
        for bal in ("rest", "moving"):
            st = runner.run_case(base.with_options(order=order, balance=bal, limiter=limiter),
                                 n=n)["snapshots"][-1]
            runs[f"sphsw order {order} balance={bal}" + (f" limiter={limiter}" if order == 2 else "")] \
                = st["h"] + st["Z"]
        if limiter != "mc":
            continue
        x, h, _ = _pyclaw((0.0, 2.0), n, order, setup.topography, setup.h0, t_end, "transmissive")
        runs[f"clawpack sw_aug_1D order {order}"] = h + setup.topography(x)
    for label, H in runs.items():
        errs = ", ".join(f"vs {name} {np.sum(np.abs(H - ref)) / np.sum(np.abs(ref - H0)):.4f}"
                         for name, ref in refs.items())
        print(f"leveque n={n} {label}: relative L1 error of the perturbation {errs}", flush=True)


def transcritical():
    base = cases.load(cases.find("bump_transcritical"))
    q = base.parameters["q"]
    for order, bal in ((1, "rest"), (1, "moving"), (2, "rest"), (2, "moving")):
        case = base.with_options(order=order, balance=bal)
        sim = case.simulation(400)
        res = sim.run_to_steady(tol=1e-9, t_max=400.0, interval=1.0)
        st = sim.state()
        h_ex = exact.bump_steady(st["x"], q, base.parameters["h_out"])[0]
        print(f"transcritical from the case start, order {order} balance={bal}: t {sim.t:.0f} residual {res:.1e} "
              f"L1(h) {np.mean(np.abs(st['h'] - h_ex)):.3e} "
              f"max|hu-q| {np.max(np.abs(st['hu'] - q)):.2e} finite {np.isfinite(st['h']).all()}",
              flush=True)
        sim.set_state(h_ex, np.full_like(h_ex, q))
        sim.run(sim.t + 50.0)
        st = sim.state()
        dev = np.abs(st["h"] - h_ex)
        print(f"  started from the exact steady state, t += 50: max|h-h_ex| {dev.max():.2e} at "
              f"x = {st['x'][np.argmax(dev)]:.3f}, L1 {np.mean(dev):.2e}, "
              f"max|hu-q| {np.max(np.abs(st['hu'] - q)):.2e}", flush=True)


STEP = dict(h_left=1.0, h_right=0.3, z_step=0.2, domain=(-5.0, 5.0), t=1.0)


def _step_exact(x):
    return exact.step_dam_break(x, STEP["t"], STEP["h_left"], STEP["h_right"], STEP["z_step"])


def _next_to_step(x, h, hu, g=9.81):
    """Means of (h, hu) over 0.1 < -x < 0.5 and 0.1 < x < 0.5, and the implied jump relation."""
    left, right = (x > -0.5) & (x < -0.1), (x > 0.1) & (x < 0.5)
    h1, h2 = h[left].mean(), h[right].mean()
    q1, q2 = hu[left].mean(), hu[right].mean()
    dB = (0.5 * (q2 / h2) ** 2 + g * (h2 + STEP["z_step"])) - (0.5 * (q1 / h1) ** 2 + g * h1)
    force = (q1 * q1 / h1 + 0.5 * g * h1 * h1) - (q2 * q2 / h2 + 0.5 * g * h2 * h2)
    return h1, h2, q1, q2, dB, force / (g * STEP["z_step"])


def _pyclaw(domain, n, order, topography, h0, t_end, bc, hu0=None):
    """Clawpack classic (f-wave, the augmented Riemann solver sw_aug_1D, van Leer limiter at
    order 2, cfl 0.9, as sphsw_ti.peer) on ``n`` cells -> ``(x, h, hu)`` at ``t_end``; at rest
    initially unless ``hu0`` (a function of x) is given."""
    from clawpack import pyclaw, riemann
    from sphsw_ti.bench.peer import _quiet_stdout
    solver = pyclaw.ClawSolver1D(riemann.sw_aug_1D)
    solver.fwave = True
    solver.num_waves, solver.num_eqn = riemann.static.num_waves["sw_aug_1D"], 2
    solver.order = order
    solver.limiters = pyclaw.limiters.tvd.vanleer
    solver.cfl_desired, solver.cfl_max = 0.9, 1.0
    solver.max_steps = 10 ** 8
    solver.bc_lower[0] = solver.bc_upper[0] = {"wall": pyclaw.BC.wall,
                                               "transmissive": pyclaw.BC.extrap}[bc]
    solver.aux_bc_lower[0] = solver.aux_bc_upper[0] = pyclaw.BC.extrap
    dom = pyclaw.Domain(pyclaw.Dimension(*domain, n, name="x"))
    state = pyclaw.State(dom, 2, 1)
    state.problem_data.update(grav=9.81, dry_tolerance=1e-3, sea_level=0.0)
    xc = state.grid.x.centers
    state.aux[0, :] = topography(xc)
    state.q[0, :], state.q[1, :] = h0(xc), 0.0 if hu0 is None else hu0(xc)
    claw = pyclaw.Controller()
    claw.solution, claw.solver = pyclaw.Solution(state, dom), solver
    claw.tfinal, claw.num_output_times = t_end, 1
    claw.output_format, claw.keep_copy, claw.verbosity = None, True, 0
    with _quiet_stdout():
        claw.run()
    q = claw.frames[-1].state.q
    return xc, q[0].copy(), q[1].copy()


def _pyclaw_step(n, order):
    return _pyclaw(STEP["domain"], n, order, lambda x: exact.step_topography(x, STEP["z_step"]),
                   _step_exact_t0, STEP["t"], "wall")


def _step_exact_t0(x):
    return exact.step_dam_break(x, 0.0, STEP["h_left"], STEP["h_right"], STEP["z_step"])[0]


def step(ns=(800, 1600, 3200)):
    st = exact.step_dam_break_states(STEP["h_left"], STEP["h_right"], STEP["z_step"])
    print(f"step exact: h1 {st['h1']:.4f} | h2 {st['h2']:.4f}, q {st['h1'] * st['u1']:.4f}, "
          f"shock speed {st['s']:.4f}", flush=True)
    runs = [(f"sphsw order {o} balance={b}", o, b) for o in (1, 2) for b in ("rest", "moving")]
    runs += [("clawpack sw_aug_1D order 1", 1, None), ("clawpack sw_aug_1D order 2", 2, None)]
    for label, order, bal in runs:
        errs = []
        for n in ns:
            if bal is None:
                x, h, hu = _pyclaw_step(n, order)
            else:
                sim = _step_simulation(n, order, bal)
                sim.run(STEP["t"])
                s_ = sim.state()
                x, h, hu = s_["x"], s_["h"], s_["hu"]
            errs.append(runner.error_norms(h, _step_exact(x)[0])["L1"])
            h1, h2, q1, q2, dB, hbar = _next_to_step(x, h, hu)
            order_txt = (f" order {np.log2(errs[-2] / errs[-1]):.2f}" if len(errs) > 1 else "")
            print(f"{label} n={n}: L1(h) {errs[-1]:.3e}{order_txt}; next to the step h "
                  f"{h1:.4f} | {h2:.4f}, hu {q1:.4f} | {q2:.4f}, dB {dB:+.2e}, hbar {hbar:.4f}",
                  flush=True)
        print(f"  {label}: observed order {ns[0]}->{ns[-1]}: "
              f"{np.log(errs[0] / errs[-1]) / np.log(ns[-1] / ns[0]):.2f}", flush=True)


@ti.func
def central(a, b):
    """Unlimited central slope (a test limiter: not TVD)."""
    return 0.5 * (a + b)


def _hump_run(kind, n, balance, limiter):
    L = 25.0
    x = (np.arange(n) + 0.5) * L / n
    if kind == "sub":
        Z, q = exact.bump_topography(x), 4.42
        h, hu = steady.state(Z, q, h_at=(-1, 2.0), branch="sub")
        bc, t_end = [{"discharge": q}, {"height": 2.0}], 1.5
    else:              # "super"; "super_flat": the same over a bottom of 1e-9 (not constant: the general path)
        amp = 1e-9 if kind == "super_flat" else 0.2
        Z, q = amp * np.exp(-((x - 10.0) / 2.0) ** 2), 25.0567
        h, hu = steady.state(Z, q, h_at=(0, 2.0), branch="super")
        bc, t_end = [{"discharge": q, "height": 2.0}, "transmissive"], 0.5
    sim = sphsw_ti.Simulation((0.0, L), n, topography=Z, h0=h + 0.05 * np.exp(-((x - 6.0) / 0.8) ** 2),
                              hu0=hu, bc=bc, order=2, balance=balance, limiter=limiter)
    sim.run(t_end)
    return sim.state()["h"]


def transient(ns=(100, 200, 400, 800, 1600), kinds=("sub", "super"), limiters=("mc", central)):
    for kind in kinds:
        for balance in ("rest", "moving"):
            for limiter in limiters:
                hs = {n: _hump_run(kind, n, balance, limiter) for n in ns}
                errs = [np.mean(np.abs(hs[n] - hs[2 * n].reshape(-1, 2).mean(axis=1)))
                        for n in ns[:-1]]
                orders = " ".join(f"{np.log2(a / b):.2f}" for a, b in zip(errs, errs[1:]))
                name = limiter if isinstance(limiter, str) else "central"
                print(f"transient {kind} balance={balance} limiter={name}: |h_n - h_2n|_1 "
                      f"{' '.join(f'{e:.3e}' for e in errs)} (n = {ns[:-1]}); orders {orders}",
                      flush=True)


def _step_simulation(n, order, balance):
    return sphsw_ti.Simulation(STEP["domain"], n,
                               topography=lambda x: exact.step_topography(x, STEP["z_step"]),
                               h0=_step_exact_t0, bc="wall", order=order, balance=balance)


def cost(rounds=5):
    base = cases.load(cases.find("leveque_perturbation"))
    keys = [(o, b) for o in (1, 2) for b in ("rest", "moving")]
    lev = {k: base.with_options(order=k[0], balance=k[1]) for k in keys}
    sims = {k: _step_simulation(3200, *k) for k in keys}
    times = {(name, k): [] for name in ("leveque", "step") for k in keys}
    for r in range(rounds + 1):
        for k in keys:
            t0 = time.perf_counter()
            runner.run_case(lev[k], n=400)
            t1 = time.perf_counter()
            sims[k].reset()
            sims[k].run(STEP["t"])
            t2 = time.perf_counter()
            if r > 0:                       # round 0 compiles
                times[("leveque", k)].append(t1 - t0)
                times[("step", k)].append(t2 - t1)
    for name, label in (("leveque", "LeVeque n=400"), ("step", "step dam break n=3200")):
        for order in (1, 2):
            rest = np.median(times[(name, (order, "rest"))])
            moving = np.median(times[(name, (order, "moving"))])
            print(f"cost {label} order {order}: rest {rest * 1e3:.1f} ms, moving "
                  f"{moving * 1e3:.1f} ms, ratio {moving / rest:.2f}", flush=True)


if __name__ == "__main__":
    which = sys.argv[1] if len(sys.argv) > 1 else "all"
    sphsw_ti.init("cpu")
    for name, f in (("stoker", stoker), ("leveque", leveque), ("transcritical", transcritical),
                    ("step", step), ("cost", cost), ("transient", transient),
                    ("transient_flat", lambda: transient(kinds=("super_flat",), limiters=("mc",)))):
        if which in (name, "all"):
            f()
