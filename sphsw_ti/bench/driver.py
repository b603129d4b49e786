"""``sphsw bench``: work–precision, a peer comparison, throughput and memory per particle.

Everything measured here is wall time on the machine it runs on; nothing is asserted. Results go
to CSV files and PNG plots in one folder, and a summary table to the terminal:

- ``work_precision.csv``: L1/L∞ error of ``h`` at the final time against warm wall time, per
  problem, scheme variant and ``n``; ``error`` is what the time to accuracy reads: L1(h), but
  for ``leveque`` the relative L1 error of the perturbation, ``sum |H - H_ref| / sum |H_ref -
  H0|`` against the cell means of Clawpack order 2 (sw_aug_1D) at n = 12800, computed once per
  run (without pyclaw: this package's order 2, ``balance="moving"``; the note says which;
  leveque's ``L1``/``Linf`` are those of ``H`` against it). ``first_run_s`` is the first run of a
  configuration (Taichi compiles its kernels then), ``warm_s`` the median of repeated runs of
  the same built simulation (``reset()`` between), ``jit_s = build_s + first_run_s - warm_s``.
- ``time_to_accuracy.csv``: one row per curve and target: the warm time each solver needs for
  ``error = target`` (L1(h) = 1e-3 and 1e-4; leveque: 0.1 and 0.03), interpolated log-log
  between the two sizes that bracket it (``how``), and its ratio to Clawpack order 2's time on
  the same problem in the same run. Problems (``PROBLEMS``): ``stoker`` (dam break), ``wave``
  (smooth periodic ``h = 1 + 0.1 sin 2 pi x``, t = 0.05), ``bump`` (transcritical) and
  ``bump_sub`` (subcritical) bump flows to steady state, ``thacker``, ``step`` (dam break over a
  bottom step, h 1 | 0.3 over Z 0 | 0.2, walls, t = 1, exact: ``exact.step_dam_break``) and
  ``leveque`` (LeVeque's small perturbation, t = 0.2; sizes up to 3200). The terminal
  summary sets the balances (``base``, the default ``auto``, and ``balance=rest`` /
  ``balance=moving``; ``--quick`` runs them too) side by side with Clawpack order 2 on bump_sub,
  bump, stoker, step and leveque.
- ``plane.csv``: the plane problems ``dam_break_2d`` and ``leveque_2d`` (``bench/plane.py``):
  the default ``Simulation2D`` and ``integrator="hancock"`` beside Clawpack's ``sw_aug_2D``
  order 2 at each ``n``, all
  against pyclaw at 4 n block-averaged (and sphsw's own 4 n run where cheap); their time to
  accuracy joins ``time_to_accuracy.csv``.
- ``throughput.csv``: particle-steps per second against ``n`` for f64/f32, serial/parallel
  time loops and two schemes (``poster``: order 1, kappa 3, forward Euler; ``default``: the
  package defaults); ``memory.csv``: bytes of the solver's Taichi fields per particle.
- ``crossover.csv``: serial and parallel time loops of the default scheme around the size
  where the parallel one starts to win (``runtime.crossover.serial_below()``; ``serial_below.json``
  records it for this machine); ``frame_rate.csv``: the live view at n = 20000 offscreen;
  ``profile.csv``: microseconds per step by phase (``bench_profile.py``); the throughput
  schemes include ``naive`` (every pair evaluated from both members).
- ``skips.csv``: for each thing a scene may compile away (flat topography, a scene that cannot
  dry, fixed ``dt``), the warm time of the general path and of the specialized one on a scene
  that allows it, the speed-up, and whether both gave the same bits.

The peer is Clawpack's pyclaw (``pip install -e ".[compare]"``, needs gfortran), classic
solver at order 1 and 2 with an f-wave bathymetry Riemann solver (the augmented sw_aug_1D on
Thacker's dry bowl, the step and LeVeque's problem; shallow_bathymetry_fwave_1D elsewhere);
without it the peer is skipped with a one-line note.

The pieces: ``bench_scenes.py`` (problems, baseline, throughput and skip scenes), ``harness.py``
(timing, CSV, time to accuracy), ``peer.py`` (pyclaw), ``bench_plots.py``; this module drives them.
"""
from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

from ..run.options import BALANCES, Options
from ..runtime import backend as runtime
from ..runtime import crossover as crossover_rule
from .harness import (Progress, _fmt, _sweep, accuracy_table, is_peer_base, measure,
                      time_to_accuracy, timed, write_csv)  # noqa: F401 (time_to_accuracy: re-exported)
from . import plane
from .peer import _fwave_solver_name, peer_available, pyclaw_point
from .plots import plot_throughput, plot_work_precision
from .reference import LEVEQUE_REFERENCE_N, error_measure, leveque_reference, problem_errors
from .scenes import (BASELINE, POSTER, PROBLEMS, THROUGHPUT_SCHEMES, _case, _throughput_steps,
                     frame_rate_point, loop_crossover, skip_point, skip_scenes, throughput_point)

# one axis changed at a time from the baseline; an axis whose keyword the installed
# Simulation lacks is left out, see variants()
# (forward Euler only with order 1, the poster variant: order 2 + Euler is unstable)
AXES = (("integrator", ("ssprk2", "ssprk3")), ("limiter", ("minmod",)),
        ("kernel", ("wendland_c2", "cubic_spline")), ("kappa", (3.0,)),
        ("dtype", ("f32",)), ("flux", ("rusanov",)),
        ("balance", tuple(b for b in BALANCES if b != Options().balance)))
QUICK_AXES = (("integrator", ("ssprk2",)), ("dtype", ("f32",)))
SIZES = (100, 200, 400, 800, 1600, 3200, 6400, 12800)
QUICK_SIZES = (100, 200, 400, 800)
# the smooth wave reaches 1e-4 near n = 50: its curves start coarser
PROBLEM_SIZES = {"wave": (16, 32, 64, 128, 256, 512, 1024),
                 "leveque": (100, 200, 400, 800, 1600, 3200)}    # its reference: n = 12800
QUICK_PROBLEM_SIZES = {"wave": (16, 32, 64, 128)}
THROUGHPUT_SIZES = (1_000, 10_000, 100_000, 1_000_000, 10_000_000)
CROSSOVER_SIZES = (5_000, 10_000, 20_000, 40_000, 80_000)
PROFILE_SIZES = (1_000, 10_000, 1_000_000)
QUICK_PROFILE_SIZES = (1_000, 10_000)
FRAME_RATE_N = 20_000

WP_COLUMNS = ["solver", "variant", "problem", "n", "L1", "Linf", "error", "steps", "warm_s",
              "first_run_s", "build_s", "jit_s", "repeats", "mass_drift", "status"]
TTA_COLUMNS = ["problem", "solver", "variant", "error", "target", "time_s", "how",
               "ratio_to_pyclaw2"]
# LeVeque's error is against a reference at 12800 cells: sizes above a quarter of it are dropped
MAX_SIZE = {"leveque": LEVEQUE_REFERENCE_N // 4}
# the problems whose time to accuracy the summary shows for both balances beside Clawpack's
BALANCE_PROBLEMS = ("bump_sub", "bump", "stoker", "step", "leveque")
TP_COLUMNS = ["arch", "scheme", "dtype", "loop", "n", "steps", "warm_s", "first_run_s",
              "particle_steps_per_s", "status"]
SKIP_COLUMNS = ["skip", "scene", "n", "loop", "steps", "general_s", "specialized_s", "speedup",
                "same_bits"]
SKIP_SIZES = (1_000, 100_000)
MEM_COLUMNS = ["scheme", "dtype", "integrator", "n", "field_bytes", "bytes_per_particle"]
CROSS_COLUMNS = ["scheme", "dtype", "loop", "n", "particle_steps_per_s"]
FPS_COLUMNS = ["case", "n", "frames", "fps", "steps_per_frame", "steps_per_s", "status"]


# ----------------------------------------------------------------------------- helpers


def variants(quick=False) -> list[tuple[str, dict]]:
    """``(name, Simulation keywords)``: the baseline, then one axis changed at a time."""
    available = set(Options.names())
    out = [("base", dict(BASELINE)), ("poster", {**BASELINE, **POSTER})]
    axes = QUICK_AXES if quick else AXES
    if quick:    # the balance summary needs both balances, quick or not
        axes += (("balance", tuple(b for b in BALANCES if b != Options().balance)),)
    for key, values in axes:
        if key not in available:
            continue
        for value in values:
            if f"{key}={value}" not in dict(out):
                out.append((f"{key}={value}", {**BASELINE, key: value}))
    return out



# ----------------------------------------------------------------------------- sphsw_ti
def sphsw_point(problem, n, options, *, repeats=3):
    case = _case(problem).with_options(**options)

    def run(sim):
        sim.reset()
        sim.run(case.t_end)

    def error(sim):
        st = sim.state()
        return {**problem_errors(problem, st["x"], st["h"], st["Z"], st["t"]),
                "steps": st["steps"], "mass_drift": sim.mass_drift()}
    return measure(lambda: case.simulation(n), run, error, repeats=repeats)


# ----------------------------------------------------------------------------- driver
def run_bench(out="bench_out", *, quick=False, problems=None, sizes=None, variant_names=None,
              peer=True, throughput=True, throughput_sizes=None, limit_s=None, arch="cpu",
              repeats=3, echo=print, progress=True, skips=True, skip_sizes=None,
              crossover=None, frame_rate=None, profile=None, work_precision=True,
              plane_sizes=None) -> dict:
    """Run the benchmark; returns ``{"work_precision", "accuracy", "throughput", "memory",
    "skips", "crossover", "frame_rate", "profile", "files", "notes"}`` and writes the CSVs and
    PNGs into ``out``. ``crossover``, ``frame_rate`` and ``profile`` (default: with
    ``throughput``) add the serial/parallel crossover of the default scheme, the live view's
    offscreen frame rate at n = 20000 and the profile of a step by phase. The plane problems
    (``plane.PROBLEMS``) run at ``plane_sizes`` (``sizes`` is the 1D curves'; default
    ``plane.SIZES``) into ``plane.csv`` and the time to accuracy."""
    runtime.init(arch)
    out = Path(out)
    problems = list(problems or [*PROBLEMS, *plane.PROBLEMS]) if work_precision else []
    for p in problems:
        if p not in PROBLEMS and p not in plane.PROBLEMS:
            raise ValueError(f"problem must be one of {sorted(PROBLEMS) + sorted(plane.PROBLEMS)}"
                             f", got {p!r}")
    plane_problems = [p for p in problems if p in plane.PROBLEMS]
    plane_sizes_of = plane.problem_sizes(plane_problems, quick, plane_sizes)    # checks them
    problems = [p for p in problems if p in PROBLEMS]
    size_table = QUICK_PROBLEM_SIZES if quick else PROBLEM_SIZES
    default_sizes = QUICK_SIZES if quick else SIZES
    problem_sizes = {p: [n for n in (sizes or size_table.get(p) or default_sizes)
                         if n <= MAX_SIZE.get(p, n)] for p in problems}
    crossover = throughput if crossover is None else crossover
    frame_rate = throughput if frame_rate is None else frame_rate
    profile = throughput if profile is None else profile
    limit_s = limit_s if limit_s is not None else (10.0 if quick else 60.0)
    var = variants(quick)
    if variant_names is not None:
        known = dict(var)
        missing = [v for v in variant_names if v not in known]
        all_known = dict(variants(False))
        for v in missing:
            if v not in all_known:
                raise ValueError(f"variant must be one of {sorted(all_known)}, got {v!r}")
            known[v] = all_known[v]
        var = [(v, known[v]) for v in variant_names]
    out.mkdir(parents=True, exist_ok=True)      # once the names are checked: none on a refusal
    notes = []
    have_peer, note = peer_available(out) if peer else (False, "peer disabled (--no-peer)")
    notes.append(note)
    peers = [1, 2] if have_peer else []
    tp_sizes = list(throughput_sizes or (THROUGHPUT_SIZES[:-1] if quick else THROUGHPUT_SIZES))
    tp_cfg = [(sch, d, lp) for sch in THROUGHPUT_SCHEMES for d in ("f64", "f32")
              for lp in ("serial", "parallel")] if throughput else []
    serial_below = crossover_rule.serial_below()
    skip_cfg = [(sk, n, "serial" if n < serial_below else "parallel") for sk in skip_scenes()
                for n in (skip_sizes or SKIP_SIZES)] if skips else []
    total = (sum((len(var) + len(peers)) * len(problem_sizes[p]) for p in problems)
             + len(tp_cfg) * len(tp_sizes) + len(skip_cfg) + ("leveque" in problems)
             + bool(crossover) + bool(frame_rate) + bool(profile)
             + plane.count(plane_problems, plane_sizes_of, have_peer))
    prog = Progress(total, enabled=progress)

    if "leveque" in problems:
        prog.step("leveque reference")
        ref_s, ref = timed(leveque_reference)
        notes.append(f"leveque: error = {error_measure('leveque')[0]}; the reference: "
                     f"{ref['solver']} ({ref_s:.1f} s, once in this run)")
    wp = []
    for problem in problems:
        for name, opts in var:
            wp += _sweep(f"sphsw_ti {name} {problem}", problem_sizes[problem],
                         lambda n: sphsw_point(problem, n, opts, repeats=repeats), limit_s, prog,
                         {"solver": "sphsw_ti", "variant": name, "problem": problem})
        for order in peers:
            wp += _sweep(f"pyclaw order {order} {problem}", problem_sizes[problem],
                         lambda n: pyclaw_point(problem, n, order, problem_errors, repeats=repeats), limit_s, prog,
                         {"solver": "pyclaw", "problem": problem,
                          "variant": f"order={order} {_fwave_solver_name(problem)}"})
    planar = plane.run(plane_problems, quick=quick, sizes=plane_sizes, peer=have_peer,
                       limit_s=limit_s, repeats=repeats, progress=prog, log_dir=out)
    notes += planar["notes"]
    tp, mem = [], []
    for scheme, dtype, loop in tp_cfg:
        prev = None
        for n in tp_sizes:
            prog.step(f"throughput {scheme} {dtype} {loop} n={n}")
            row = {"arch": arch, "scheme": scheme, "dtype": dtype, "loop": loop, "n": n}
            # seconds per particle-step of the last size predict this one (first run + 3 warm)
            steps = _throughput_steps(n)
            if prev is not None and 4 * prev * n * steps > (20.0 if quick else 60.0):
                tp.append({**row, "status": "skipped (predicted > limit)"})
                continue
            res = throughput_point(n, dtype, loop, arch=arch, scheme=scheme)
            prev = 1.0 / res["particle_steps_per_s"]
            tp.append({**row, **res})
            if loop == "serial":
                integ = {**BASELINE, **THROUGHPUT_SCHEMES[scheme]}["integrator"]
                mem.append({"scheme": scheme, "dtype": dtype, "integrator": integ, "n": n,
                            "field_bytes": res["mem"], "bytes_per_particle": res["mem"] / n})
    sk = []
    for skip, n, loop in skip_cfg:
        prog.step(f"skip {skip} n={n} {loop}")
        sk.append(skip_point(skip, n, loop, repeats=repeats))
    cross, cross_n, fps, prof = [], None, [], []
    if crossover:
        prog.step("serial/parallel crossover")
        cross, cross_n = loop_crossover(CROSSOVER_SIZES[:3] if quick else CROSSOVER_SIZES)
        if cross_n and arch == "cpu":
            crossover_rule.record_serial_below(cross_n)
            notes.append(f"recorded n = {cross_n} as this machine's crossover in "
                         f"{crossover_rule.serial_below_file()}")
        notes.append(f"default scheme, f64: the parallel loop is at least as fast as the serial "
                     f"one from n = {cross_n} on (runtime.crossover.serial_below() = "
                     f"{serial_below})"
                     if cross_n else "default scheme, f64: the serial loop was faster at every "
                     "measured size")
    if frame_rate:
        prog.step(f"live view n={FRAME_RATE_N}")
        fps = [frame_rate_point(FRAME_RATE_N, frames=20 if quick else 60)]
    if profile:
        from .profile import profile_rows
        prog.step("profile by phase")
        prof = profile_rows(QUICK_PROFILE_SIZES if quick else PROFILE_SIZES)
    prog.done()
    acc = accuracy_table(wp, error_measure) + planar["accuracy"]
    files = []
    for name, cols, rows in (("work_precision.csv", WP_COLUMNS, wp),
                             ("time_to_accuracy.csv", TTA_COLUMNS, acc),
                             ("throughput.csv", TP_COLUMNS, tp), ("memory.csv", MEM_COLUMNS, mem),
                             ("skips.csv", SKIP_COLUMNS, sk),
                             ("crossover.csv", CROSS_COLUMNS, cross),
                             ("frame_rate.csv", FPS_COLUMNS, fps),
                             ("plane.csv", plane.COLUMNS, planar["rows"])):
        if rows:
            write_csv(out / name, cols, rows)
            files.append(out / name)
    if wp:
        files += plot_work_precision(wp, out)
    if prof:
        from .profile import COLUMNS as PROFILE_COLUMNS
        write_csv(out / "profile.csv", PROFILE_COLUMNS, prof)
        files.append(out / "profile.csv")
    if tp:
        files.append(plot_throughput(tp, out))
    meta = run_record(notes)
    (out / "bench.json").write_text(json.dumps(meta, indent=1))
    files.append(out / "bench.json")
    result = {"work_precision": wp, "accuracy": acc, "throughput": tp, "memory": mem,
              "skips": sk, "crossover": cross, "frame_rate": fps, "profile": prof,
              "plane": planar["rows"],
              "files": files, "notes": notes,
              "balances": {name: opts.get("balance", Options().balance) for name, opts in var}}
    if echo:
        echo(summary(result))
    return result


def run_record(notes) -> dict:
    """What ran, where and when: the command line, the date, the commit (in a git checkout),
    the machine and the bench's notes (``sphsw report`` prints them)."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, timeout=10, cwd=Path(__file__).parent).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return {"command": "sphsw " + " ".join(sys.argv[1:]) if sys.argv and "sphsw" in sys.argv[0]
            else " ".join(sys.argv), "date": time.strftime("%Y-%m-%d %H:%M"),
            "commit": commit or "?", "machine": f"{platform.node()}, {os.cpu_count()} cores, "
            f"{platform.machine()}, Python {platform.python_version()}", "notes": list(notes)}


# the balances the summary sets side by side (the default and each named alternative) and
# the ratios it shows
SUMMARY_BALANCES = ("auto", "rest", "moving")
BALANCE_RATIOS = (("auto", "pyclaw2"), ("rest", "pyclaw2"), ("moving", "pyclaw2"), ("auto", "rest"),
                  ("moving", "rest"))
BALANCE_COLUMNS = (["problem", "target"] + [f"{b}_s" for b in SUMMARY_BALANCES] + ["pyclaw2_s"]
                   + [f"{a}/{b}" for a, b in BALANCE_RATIOS])


def balance_table(accuracy, balances) -> list[dict]:
    """Per problem of ``BALANCE_PROBLEMS`` and target: the time to accuracy of each balance of
    ``SUMMARY_BALANCES`` (``base`` or ``balance=B``, whichever has balance B; ``balances``:
    variant -> its balance), of Clawpack order 2, and their ratios; rows only where a balance
    was run."""
    def pick(balance):
        return next((v for v in ("base", f"balance={balance}") if balances.get(v) == balance), None)
    names = {b: pick(b) for b in SUMMARY_BALANCES}
    times, hows = {}, {}
    for r in accuracy:
        ours = r["solver"] == "sphsw_ti"
        who = "pyclaw2" if is_peer_base(r) else next(
            (b for b, v in names.items() if ours and r["variant"] == v), None)
        if who:
            times[(r["problem"], r["target"], who)] = r["time_s"]
            hows[(r["problem"], r["target"], who)] = r["how"]
    rows = []
    for problem in BALANCE_PROBLEMS:
        _, targets = error_measure(problem)
        for target in targets:
            who_all = SUMMARY_BALANCES + ("pyclaw2",)
            t = {w: times.get((problem, target, w), math.nan) for w in who_all}
            if not any((problem, target, w) in times for w in SUMMARY_BALANCES):
                continue
            row = {"problem": problem, "target": f"{target:g}"}
            for w in who_all:
                star = "*" if hows.get((problem, target, w)) == "extrapolated" else ""
                row[f"{w}_s"] = f"{t[w]:.3g}{star}" if math.isfinite(t[w]) else "-"
            for a, b in BALANCE_RATIOS:
                ratio = t[a] / t[b] if math.isfinite(t[a]) and math.isfinite(t[b]) else math.nan
                row[f"{a}/{b}"] = f"{ratio:.3g}" if math.isfinite(ratio) else "-"
            rows.append(row)
    return rows


def _table(columns, rows):
    cells = [[_fmt(r.get(c, "")) if not isinstance(r.get(c), float) else f"{r[c]:.3g}"
              for c in columns] for r in rows]
    widths = [max(len(c), *(len(str(row[i])) for row in cells)) for i, c in enumerate(columns)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(columns, widths))]
    lines += ["  ".join(str(v).ljust(w) for v, w in zip(row, widths)) for row in cells]
    return "\n".join(lines)


def summary(result) -> str:
    parts = [f"note: {n}" for n in result["notes"]]
    if result["work_precision"]:
        parts += ["", "work-precision (L1 of h at t_end; error: L1(h), leveque's the relative "
                  "error of the perturbation; warm = median warm run; jit = compile)",
                  _table(["problem", "solver", "variant", "n", "L1", "error", "warm_s", "jit_s",
                          "status"],
                         result["work_precision"])]
    if result.get("plane"):
        parts += ["", "the plane (2D) beside Clawpack sw_aug_2D order 2: error against the "
                  "reference (column), error_self against sphsw_ti's own 4x run",
                  _table(["problem", "lattice", "solver", "variant", "L1", "error", "error_self",
                          "steps", "warm_s", "first_run_s", "status"], result["plane"])]
    if result["accuracy"]:
        parts += ["", "time to accuracy: warm time to error = target (ratio = time / Clawpack "
                  "order 2's, same run)",
                  _table([c for c in TTA_COLUMNS if c != "error"], result["accuracy"])]
        balance = balance_table(result["accuracy"], result.get("balances", {}))
        if balance:
            parts += ["", "auto, rest and moving balance: time to accuracy [s] and ratio to "
                      "Clawpack order 2 (* extrapolated beyond the measured sizes; leveque: "
                      "relative error of the perturbation, others L1(h))",
                      _table(BALANCE_COLUMNS, balance)]
    if result["throughput"]:
        parts += ["", "throughput", _table(["arch", "scheme", "dtype", "loop", "n", "steps",
                                            "warm_s", "particle_steps_per_s", "status"],
                                           result["throughput"])]
    from .profile import COLUMNS as PROFILE_COLUMNS
    for key, title, columns in (
            ("skips", "skips (general = specialize=[], specialized = that skip only)", SKIP_COLUMNS),
            ("crossover", "serial/parallel crossover (default scheme, f64)", CROSS_COLUMNS),
            ("frame_rate", "live view offscreen (stepping + drawing + rendering)", FPS_COLUMNS),
            ("profile", "µs per step by phase (each phase its own loop; step = the fused solver)",
             PROFILE_COLUMNS),
            ("memory", "memory of the solver's Taichi fields", MEM_COLUMNS)):
        if result.get(key):
            parts += ["", title, _table(columns, result[key])]
    parts += ["", "wrote " + ", ".join(str(f) for f in result["files"])]
    return "\n".join(parts)
