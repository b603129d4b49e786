"""The bench in the plane (issue 24): ``Simulation2D``'s defaults and its named alternatives
(``SPHSW_VARIANTS``: MUSCL-Hancock) beside Clawpack's ``sw_aug_2D`` order 2 on the same lattice,
all against a reference at ``REFINE`` = 4 times finer resolution, block-averaged onto each
lattice, from one run.

Problems (``PROBLEMS``, the bundled ``io.plane_problems`` at their defaults): ``dam_break_2d``
(``circular_dam_break``: h 1 in r < 0.55, 0.1 outside over a bump, walls, [-1, 1]^2, t = 0.3)
on ``n x n`` and ``leveque_2d`` (LeVeque 1998 §7: a 0.01 pulse over an elliptical hump,
transmissive sides, [0, 2] x [0, 1], t = 0.48) on ``2n x n``; ``n`` counts the particles along
y, x keeps the problem's ratio. The errors (``errors``):

- ``dam_break_2d``: ``L1 = error = mean_ij |h_ij - <h_ref>_ij|``, ``<.>_ij`` the mean of the
  reference over the ``REFINE x REFINE`` cells inside cell ``ij``;
- ``leveque_2d``: ``L1 = mean |H - <H_ref>|`` of the surface ``H = h + Z`` and ``error =
  sum |H - <H_ref>| / sum |<H_ref> - H0|``, the L1 of the perturbation relative to the
  reference perturbation's (the 1D leveque's measure, ``reference.leveque_errors``).

The reference is pyclaw at ``REFINE x`` the largest ``n`` (``peer.classic_solver``: f-wave
``sw_aug_2D``, order 2, van Leer, cfl 0.9, dimensional splitting, dry tolerance 1e-3; walls ->
``BC.wall``, transmissive -> ``BC.extrap``). sphsw's own run at that resolution, where its
predicted time is under the limit, is a second reference (``error_self`` of every row: each
solver against it) and a row of its own (its error against pyclaw's). Without pyclaw it is the
only reference and runs whatever it costs; the ``reference`` column says which was used.

Time to accuracy (``accuracy``): the warm time each solver needs for ``error`` = the pyclaw
row's error at the middle ``n`` (without pyclaw: sphsw's own there), ``harness.time_to_accuracy``
on its (warm time, error) points by ``n``: interpolated log-log between the two sizes that
bracket the target, else extrapolated from the last two, but not past ``EXTRAPOLATION`` = 10
times the solver's longest run ("not reached").
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..io import plane_problems
from .harness import Progress, _sweep, accuracy_table, measure
from .peer import _quiet_stdout, classic_solver, peer_available, steps_of

# bench name -> (plane problem, its parameters: the factory's defaults, spelled out)
PROBLEMS = {"dam_break_2d": ("circular_dam_break", {}),
            "leveque_2d": ("leveque_2d", {"H0": 1.0})}
SIZES = {"dam_break_2d": (50, 100, 200), "leveque_2d": (25, 50, 100)}
QUICK_SIZES = {"dam_break_2d": (16, 32), "leveque_2d": (8, 16)}
REFINE = 4
# sphsw's own 4x run (the second reference, once per problem) runs where predicted under this
# many times the per-size limit
SELF_REFERENCE_LIMIT = 10
EXTRAPOLATION = 10      # the time to accuracy extrapolates at most to this many times the longest run
RIEMANN = "sw_aug_2D"
PYCLAW_VARIANT = f"order=2 {RIEMANN}"
SPHSW_VARIANT = "default"
# sphsw's rows: the default and each named alternative worth a row beside it (their options)
SPHSW_VARIANTS = {SPHSW_VARIANT: {}, "hancock": {"integrator": "hancock"}}
G = 9.81
DRY_TOLERANCE = 1e-3
PYCLAW_BC = {"wall": "wall", "transmissive": "extrap"}
COLUMNS = ["problem", "n", "lattice", "solver", "variant", "L1", "error", "error_self", "steps",
           "warm_s", "first_run_s", "reference", "status"]


def setup(problem):
    """The ``PlaneSetup`` of bench problem ``problem`` (``PROBLEMS``)."""
    if problem not in PROBLEMS:
        raise ValueError(f"plane problem must be one of {sorted(PROBLEMS)}, got {problem!r}")
    name, params = PROBLEMS[problem]
    return plane_problems.PROBLEMS[name](**params, g=G)


def lattice(problem, n) -> tuple:
    """``(nx, ny)``: ``n`` along y, x in the problem's own ratio (``PlaneSetup.n``)."""
    nx0, ny0 = setup(problem).n
    if not isinstance(n, int) or n < 4 or (n * nx0) % ny0:
        raise ValueError(f"n must be an integer >= 4 with n * {nx0} / {ny0} whole (the "
                         f"problem's lattice ratio), got {n!r}")
    return (n * nx0 // ny0, n)


def block_mean(fine, shape):
    """Means of ``fine`` (``(f nx, f ny)``) over the ``f x f`` blocks of each cell of ``shape``:
    the cell means of a finer solution on the same domain (cells nest, centres at cell
    centres on both)."""
    (nx, ny), (fx, fy) = shape, fine.shape
    if fx % nx or fy % ny or fx // nx != fy // ny:
        raise ValueError(f"the reference lattice {fine.shape} must be the same whole multiple of "
                         f"{shape} along x and y")
    f = fx // nx
    return fine.reshape(nx, f, ny, f).mean(axis=(1, 3))


def errors(problem, h, Z, ref):
    """``{"L1", "error"}`` of ``h`` (bed ``Z``) against ``ref = {"h", "Z"}`` at a finer
    lattice (module docstring)."""
    if problem == "leveque_2d":
        H = h + Z
        H_ref = block_mean(ref["h"] + ref["Z"], h.shape)
        d = np.abs(H - H_ref)
        H0 = PROBLEMS[problem][1]["H0"]
        return {"L1": float(d.mean()), "error": float(d.sum() / np.abs(H_ref - H0).sum())}
    L1 = float(np.abs(h - block_mean(ref["h"], h.shape)).mean())
    return {"L1": L1, "error": L1}


# ----------------------------------------------------------------------------- solvers
def sphsw_simulation(problem, shape, variant=SPHSW_VARIANT):
    """The ``Simulation2D`` of ``problem`` on ``shape`` with the options of ``variant``
    (``SPHSW_VARIANTS``; the default: none)."""
    from ..plane.simulation import Simulation2D
    if variant not in SPHSW_VARIANTS:
        raise ValueError(f"variant must be one of {sorted(SPHSW_VARIANTS)}, got {variant!r}")
    s = setup(problem)
    return Simulation2D(s.domain, shape, g=G, **s.scene(), **SPHSW_VARIANTS[variant])


def pyclaw_controller(problem, shape):
    """pyclaw's controller of ``problem`` on ``shape`` cells (``peer.classic_solver`` in 2D,
    the problem's sides as ``PYCLAW_BC``), output kept in memory only."""
    from clawpack import pyclaw
    from ..plane.simulation import parse_sides
    s = setup(problem)
    solver = classic_solver(RIEMANN, 2, order=2)
    sides = parse_sides(s.bc)
    for dim, (lo, hi) in enumerate((("left", "right"), ("bottom", "top"))):
        for side, where in ((lo, "lower"), (hi, "upper")):
            kind = sides[side].label
            if not isinstance(kind, str) or kind not in PYCLAW_BC:
                raise ValueError(f"side {side!r} of {problem}: {kind!r} has no pyclaw boundary "
                                 f"here; allowed: {sorted(PYCLAW_BC)}")
            getattr(solver, f"bc_{where}")[dim] = getattr(pyclaw.BC, PYCLAW_BC[kind])
    dims = [pyclaw.Dimension(a, b, m, name=name)
            for (a, b), m, name in zip(s.domain, shape, ("x", "y"))]
    domain = pyclaw.Domain(dims)
    state = pyclaw.State(domain, 3, 1)
    state.problem_data.update(grav=G, dry_tolerance=DRY_TOLERANCE, sea_level=0.0)
    X, Y = state.grid.p_centers
    state.aux[0] = s.topography(X, Y)
    state.q[0] = s.h0(X, Y)
    state.q[1] = s.hu0(X, Y)
    state.q[2] = s.hv0(X, Y)
    claw = pyclaw.Controller()
    claw.solution, claw.solver = pyclaw.Solution(state, domain), solver
    claw.tfinal, claw.num_output_times = s.t_end, 1
    claw.output_format, claw.keep_copy, claw.verbosity = None, True, 0
    return claw


def _pyclaw_timed(problem, shape):
    """``(claw, seconds)``: a controller built untimed, then run (its Fortran's wet/dry
    warnings on fd 1 silenced)."""
    claw = pyclaw_controller(problem, shape)
    with _quiet_stdout():
        t0 = time.perf_counter()
        claw.run()
        return claw, time.perf_counter() - t0


def _pyclaw_final(claw):
    state = claw.frames[-1].state
    return np.array(state.q[0]), np.array(state.aux[0])


def sphsw_point(problem, n, ref, *, repeats=3, variant=SPHSW_VARIANT):
    """sphsw's row at ``n`` (``variant``'s options): errors against ``ref``, steps, the final
    ``(h, Z)`` and the warm time (run once to compile, ``reset()``, run timed;
    ``harness.measure``)."""
    t_end = setup(problem).t_end

    def run(sim):
        sim.reset()
        sim.run(t_end)

    def error(sim):
        st = sim.state()
        return _row_errors(problem, st["h"], st["Z"], ref, st["steps"])
    return measure(lambda: sphsw_simulation(problem, lattice(problem, n), variant), run, error,
                   repeats=repeats)


def pyclaw_point(problem, n, ref, *, repeats=3):
    """pyclaw's row at ``n``: errors as ``sphsw_point``'s, the time of ``claw.run()`` of a
    fresh controller (built untimed) each run."""
    holder = {}

    def run(_):
        holder["claw"], seconds = _pyclaw_timed(problem, lattice(problem, n))
        return seconds

    def error(_):
        h, Z = _pyclaw_final(holder["claw"])
        return _row_errors(problem, h, Z, ref, steps_of(holder["claw"]))
    return measure(lambda: None, run, error, repeats=repeats)


def _row_errors(problem, h, Z, ref, steps):
    return {**errors(problem, h, Z, ref), "steps": steps, "final": (h, Z)}


# ----------------------------------------------------------------------------- references
def pyclaw_reference(problem, n_ref):
    """``{"h", "Z", "solver", "seconds", "steps"}`` of pyclaw at ``lattice(problem, n_ref)``."""
    shape = lattice(problem, n_ref)
    claw, seconds = _pyclaw_timed(problem, shape)
    h, Z = _pyclaw_final(claw)
    return {"h": h, "Z": Z, "seconds": seconds, "steps": steps_of(claw),
            "solver": f"pyclaw {PYCLAW_VARIANT} {shape[0]}x{shape[1]}"}


def sphsw_reference(problem, n_ref):
    """The same of sphsw's default at ``lattice(problem, n_ref)``, one run (compile included)."""
    shape = lattice(problem, n_ref)
    t0 = time.perf_counter()
    sim = sphsw_simulation(problem, shape).run(setup(problem).t_end)
    st = sim.state()
    return {"h": st["h"], "Z": st["Z"], "seconds": time.perf_counter() - t0,
            "steps": st["steps"], "solver": f"sphsw_ti {SPHSW_VARIANT} {shape[0]}x{shape[1]}"}


def _predicted(rows, n_ref):
    """sphsw's time at ``n_ref`` from its largest measured row, scaled like ``n^3`` (particles
    ``n^2``, steps ``n`` at a fixed CFL); inf without one."""
    done = [r for r in rows if r["solver"] == "sphsw_ti" and r["variant"] == SPHSW_VARIANT
            and r["status"] == "ok"]
    if not done:
        return math.inf
    last = max(done, key=lambda r: r["n"])
    return last["warm_s"] * (n_ref / last["n"]) ** 3


# ----------------------------------------------------------------------------- the bench
def problem_sizes(problems, quick=False, sizes=None) -> dict:
    """``{problem: sorted sizes}``: ``sizes`` for every problem, else ``SIZES`` (``quick``:
    ``QUICK_SIZES``); each problem and size checked (``setup``, ``lattice``)."""
    out = {}
    for p in problems:
        setup(p)
        out[p] = sorted(sizes or (QUICK_SIZES if quick else SIZES)[p])
        for n in out[p]:
            lattice(p, n)
    return out


def count(problems, sizes_of, have_peer) -> int:
    """Progress steps of ``run`` (a reference or two per problem, a step per row)."""
    return sum(len(sizes_of[p]) * (len(SPHSW_VARIANTS) + have_peer) + 1 + have_peer
               for p in problems)


def run(problems, *, quick=False, sizes=None, peer=True, limit_s=60.0, repeats=3,
        progress=None, log_dir=".") -> dict:
    """``{"rows", "accuracy", "notes"}`` of the plane problems ``problems`` (``PROBLEMS``) at
    ``sizes`` (default ``SIZES`` / ``QUICK_SIZES``); ``peer=False`` or no importable pyclaw:
    sphsw only, against its own ``REFINE x`` run. Sizes predicted above ``limit_s`` are
    skipped (n^3 scaling), and sphsw's second reference above ``SELF_REFERENCE_LIMIT *
    limit_s``."""
    sizes_of = problem_sizes(problems, quick, sizes)
    have_peer, peer_note = peer_available(log_dir) if peer else (False, "peer disabled")
    prog = progress or Progress(count(problems, sizes_of, have_peer), enabled=False)
    notes = [f"plane: pyclaw missing or disabled ({peer_note}); each 2D problem's reference is "
             f"sphsw_ti {SPHSW_VARIANT} at {REFINE}x the largest n"] if not have_peer else []
    rows, accuracy = [], []
    for p in problems:
        n_ref = REFINE * sizes_of[p][-1]
        ref = self_ref = None
        if have_peer:
            prog.step(f"plane {p} reference: pyclaw at n={n_ref}")
            ref = pyclaw_reference(p, n_ref)
        else:
            prog.step(f"plane {p} reference: sphsw_ti at n={n_ref}")
            ref = sphsw_reference(p, n_ref)
        base = {"problem": p, "reference": ref["solver"]}
        p_rows = []
        for variant in SPHSW_VARIANTS:
            p_rows += _sweep(f"plane sphsw_ti {variant} {p}", sizes_of[p],
                             lambda n: sphsw_point(p, n, ref, repeats=repeats, variant=variant),
                             limit_s, prog, {**base, "solver": "sphsw_ti", "variant": variant},
                             power=3)
        if have_peer:
            p_rows += _sweep(f"plane pyclaw {p}", sizes_of[p],
                             lambda n: pyclaw_point(p, n, ref, repeats=repeats), limit_s,
                             prog, {**base, "solver": "pyclaw", "variant": PYCLAW_VARIANT},
                             power=3)
            prog.step(f"plane {p} second reference: sphsw_ti at n={n_ref}")
            self_ref = _second_reference(p, n_ref, p_rows, SELF_REFERENCE_LIMIT * limit_s,
                                         notes)
        _add_self_errors(p, p_rows, self_ref)
        if self_ref is not None:      # sphsw's own reference against pyclaw's
            p_rows.append({**base, "n": n_ref, "solver": "sphsw_ti", "variant": "reference",
                           **errors(p, self_ref["h"], self_ref["Z"], ref),
                           "steps": self_ref["steps"], "first_run_s": self_ref["seconds"],
                           "status": "ok"})
        p_rows.append({**base, "n": n_ref, "solver": ref["solver"].split()[0],
                       "variant": "reference", "steps": ref["steps"],
                       "first_run_s": ref["seconds"], "status": "ok"})
        for r in p_rows:
            r["lattice"] = "x".join(map(str, lattice(p, r["n"])))
        rows += p_rows
        accuracy += _accuracy(p, p_rows, sizes_of[p], have_peer)
    return {"rows": rows, "accuracy": accuracy, "notes": notes}


def _second_reference(problem, n_ref, rows, limit_s, notes):
    """sphsw at ``n_ref`` beside pyclaw's reference, when predicted under ``limit_s``."""
    predicted = _predicted(rows, n_ref)
    if predicted > limit_s:
        notes.append(f"plane {problem}: sphsw_ti's own {REFINE}x run skipped (predicted "
                     f"{predicted:.0f} s > {limit_s:g} s): no error_self")
        return None
    return sphsw_reference(problem, n_ref)


def _add_self_errors(problem, rows, self_ref):
    """Each measured row's ``error_self``: its final state (kept under ``"final"``, dropped
    here) against sphsw's own reference, or none without one."""
    for r in rows:
        final = r.pop("final", None)
        if final is not None and self_ref is not None:
            r["error_self"] = errors(problem, *final, self_ref)["error"]


def _accuracy(problem, rows, sizes, have_peer):
    """Time-to-accuracy rows (``harness.accuracy_table``) for ``error`` = the target: pyclaw's
    error at the middle size (without pyclaw: sphsw's), one target a problem."""
    middle = sizes[len(sizes) // 2]
    who = "pyclaw" if have_peer else "sphsw_ti"
    hit = [r for r in rows if r["solver"] == who and r["n"] == middle and r["status"] == "ok"]
    if not hit:
        return []
    label = (f"{'relative L1 of H - H0' if problem == 'leveque_2d' else 'L1(h)'} vs "
             f"{rows[0]['reference']}; target: {who} at n={middle}")
    curves = [r for r in rows if r["variant"] != "reference"]
    table = accuracy_table(curves, lambda _: (label, (hit[0]["error"],)))
    for t in table:     # a flat curve extrapolates to any time: past 10x its largest run, none
        longest = max(r["warm_s"] for r in curves if r["solver"] == t["solver"]
                      and r["variant"] == t["variant"] and r["status"] == "ok")
        if t["how"] == "extrapolated" and t["time_s"] > EXTRAPOLATION * longest:
            t.update(time_s=math.nan, ratio_to_pyclaw2=math.nan,
                     how=f"not reached (extrapolated past {EXTRAPOLATION:g}x its longest run)")
    return table
