"""The ``sphsw`` command: ``run`` a case, ``view`` it live, ``plot`` results, ``list`` the cases,
``bench`` the scheme and ``stress`` it."""
from __future__ import annotations

import argparse
import contextlib
import io
import os
import signal
import sys
import warnings
from pathlib import Path

from ..io import cases, results

MAX_WORK_TEXT = "1e11"
_VERBOSE = [False]


def _quiet_taichi(arch="cpu"):
    """Start Taichi without its "[Taichi] Starting on arch" line and with compiler warnings
    ("Assign may lose precision", under f32) muted, unless ``--verbose``; the import banner is
    off through ``ENABLE_TAICHI_HEADER_PRINT`` (``sphsw_ti/__init__``)."""
    import taichi as ti
    from ..runtime import backend as runtime
    if _VERBOSE[0]:
        runtime.init(arch)
        return
    if not runtime.is_initialized():
        with contextlib.redirect_stdout(io.StringIO()):
            runtime.init(arch, log_level=ti.ERROR)
    runtime.set_log_level(ti.ERROR)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, no usage dump
        sys.stderr.write(f"sphsw: {message}\n")
        raise SystemExit(2)


def _fail(message: str) -> int:
    sys.stderr.write(f"sphsw: {message}\n")
    return 2


def _positive_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


def _lattice_n(text):
    """``--n N`` (an integer > 0) or ``--n NX,NY`` (a 2D case's lattice, a tuple)."""
    parts = text.split(",")
    if len(parts) > 2:
        raise argparse.ArgumentTypeError(f"must be N or NX,NY, got {text!r}")
    values = tuple(_positive_int(p.strip()) for p in parts)
    return values if len(values) == 2 else values[0]


def _nonnegative_int(text):
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _nonnegative_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="sphsw", description="Well-balanced SPH–FV shallow water on Taichi.")
    parser.add_argument("--verbose", "-v", action="store_true",
                        help="show Taichi's banner and compiler warnings (quiet by default)")
    # --verbose is taken after the command too (sphsw run stoker --verbose)
    verbose = argparse.ArgumentParser(add_help=False)
    verbose.add_argument("--verbose", "-v", action="store_true", default=argparse.SUPPRESS,
                         help="show Taichi's banner and compiler warnings (quiet by default)")
    common = [verbose]
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    run = sub.add_parser("run", parents=common,
                         help="run a case file and write <case>.npz and <case>.json")
    run.add_argument("case", nargs="?", help="a case file, or the name of a bundled case")
    run.add_argument("--from", dest="from_json", metavar="JSON",
                     help="rerun what a results <case>.json records (its case, options, n and "
                          "t_end): the same bits")
    run.add_argument("--allow-code", action="store_true",
                     help="let the case name problem = \"module:function\" (it imports and runs "
                          "that Python code)")
    run.add_argument("--n", type=_lattice_n, metavar="N|NX,NY",
                     help="number of particles (default: the case's); a 2D case: NX,NY, or N "
                          "particles along x and ny keeping the case's ny/nx")
    run.add_argument("--t-end", type=_nonnegative_float, help="final time (default: the case's)")
    run.add_argument("--out", default="out", help="output folder (default: out)")
    run.add_argument("--frames", type=_positive_int, metavar="K",
                     help="also write K PNG frames at evenly spaced times into the output folder")
    run.add_argument("--movie", action="store_true",
                     help="with --frames: assemble them into <case>.gif (and .mp4 if ffmpeg exists)")
    run.add_argument("--force", action="store_true",
                     help=f"run even when the estimate is over {MAX_WORK_TEXT} particle-steps, "
                          "the memory over 4 GB (up to what the machine has available) or the "
                          "frames over 10000")
    run.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    run.set_defaults(func=cmd_run)

    view = sub.add_parser("view", parents=common,
                         help="watch a case live in a window (or render it offscreen)")
    view.add_argument("case", help="a case file, or the name of a bundled case")
    view.add_argument("--allow-code", action="store_true",
                      help="let the case name problem = \"module:function\" (runs that code)")
    view.add_argument("--n", type=_positive_int, help="number of particles (default: the case's)")
    view.add_argument("--steps-per-frame", type=_positive_int, metavar="K",
                      help="steps per frame (default: automatic, about 12 ms of stepping a frame)")
    view.add_argument("--particles", action="store_true", help="draw the wet particles")
    view.add_argument("--offscreen", metavar="DIR", help="no window: write PNG frames into DIR")
    view.add_argument("--frames", type=_positive_int, default=60, metavar="K",
                      help="with --offscreen: number of frames (default 60)")
    view.add_argument("--bench", type=_positive_int, metavar="FRAMES",
                      help="no window: time FRAMES offscreen frames (stepping + rendering), print fps")
    view.set_defaults(func=cmd_view)

    plot = sub.add_parser("plot", parents=common,
                         help="plot h, H and Z, u (and the error) from a <case>.npz")
    plot.add_argument("results", help="a <case>.npz written by sphsw run")
    plot.add_argument("--times", type=_nonnegative_float, nargs="+", metavar="T",
                      help="times to plot (nearest stored ones; default: up to 6 of them)")
    plot.add_argument("--out", help="output image, or a folder for <case>.png in it "
                                    "(default: the .npz path with .png)")
    plot.set_defaults(func=cmd_plot)
    sub.add_parser("list", parents=common,
                         help="list the bundled cases (1D and 2D)").set_defaults(func=cmd_list)

    bench = sub.add_parser("bench", parents=common,
                         help="work-precision, peer comparison, throughput, memory")
    bench.add_argument("--out", default="bench_out", help="output folder (default: bench_out)")
    bench.add_argument("--quick", action="store_true",
                       help="fewer sizes and variants, throughput up to n = 1e6")
    bench.add_argument("--problems", nargs="+", metavar="P",
                       help="stoker, wave, bump, bump_sub, thacker, step, leveque, and in the "
                            "plane dam_break_2d, leveque_2d (default: all)")
    bench.add_argument("--sizes", type=_positive_int, nargs="+", metavar="N",
                       help="work-precision sizes (default 100 .. 6400)")
    bench.add_argument("--plane-sizes", type=_positive_int, nargs="+", metavar="N",
                       help="the plane problems' n (particles along y; default: dam_break_2d "
                            "50 100 200, leveque_2d 25 50 100 on 2n x n)")
    bench.add_argument("--variants", nargs="+", metavar="V",
                       help="scheme variants by name, e.g. base integrator=euler dtype=f32")
    bench.add_argument("--no-peer", action="store_true", help="skip pyclaw even if installed")
    bench.add_argument("--no-throughput", action="store_true",
                       help="skip throughput, memory, the loop crossover, the live view's frame "
                            "rate and the profile")
    bench.add_argument("--no-work-precision", action="store_true",
                       help="skip the work-precision curves and the peer")
    bench.add_argument("--no-skips", action="store_true",
                       help="skip the speed-up table of the compiled-away specializations")
    bench.add_argument("--arch", default="cpu", help="Taichi backend: cpu (default), cuda, ...")
    bench.set_defaults(func=cmd_bench)

    report = sub.add_parser("report", parents=common,
                         help="the CSVs of a sphsw bench run as markdown tables")
    report.add_argument("folder", help="the --out folder of a sphsw bench run")
    report.add_argument("--out", help="write the markdown here (default: standard output)")
    report.set_defaults(func=cmd_report)

    stress = sub.add_parser("stress", parents=common,
                         help="CFL sweeps, random scenes, long lake at rest, edge cases")
    stress.add_argument("--quick", action="store_true",
                        help="60 random seeds, 2e4-step lake at rest (default: 240 seeds, 1e6 steps)")
    stress.set_defaults(func=cmd_stress)
    _add_families(sub, common)
    _add_sweep(sub, common)
    return parser


def _add_families(sub, common):
    from ..bench.families import FAMILIES
    fam = sub.add_parser("families", parents=common,
                         help="the family table: the default beside every named alternative "
                              "and Clawpack on seeded random scenes of each family")
    fam.add_argument("--families", nargs="+", metavar="F", choices=sorted(FAMILIES),
                     help=f"families to run (default: all of {', '.join(FAMILIES)})")
    fam.add_argument("--draws", type=_positive_int, default=3, help="members per family (3)")
    fam.add_argument("--seed", type=_nonnegative_int, default=22, help="seed of the draws (22)")
    fam.add_argument("--ns", type=_positive_int, nargs="+", default=[200, 800, 3200],
                     metavar="N", help="particle counts (200 800 3200)")
    fam.add_argument("--schemes", nargs="+", metavar="S",
                     help="schemes by name (default: all; see the table's first column)")
    fam.add_argument("--no-peer", action="store_true", help="skip Clawpack even if installed")
    fam.add_argument("--json", metavar="FILE", help="also write every row as JSON")
    fam.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    fam.set_defaults(func=cmd_families)


def cmd_families(args) -> int:
    import json
    from ..bench import families
    from ..bench.peer import peer_available
    ns = sorted(set(args.ns))

    def progress(row):
        if not args.no_progress:
            print(f"{row['family']} member {row['member']} n={row['n']} {row['scheme']}: "
                  f"{row['error']:.3e}", file=sys.stderr, flush=True)
    try:
        rows = families.run_families(args.families, draws=args.draws, seed=args.seed, ns=ns,
                                     scheme_names=args.schemes, peer=not args.no_peer,
                                     progress=progress)
    except ERRORS as exc:
        return _fail(_first_line(exc))
    peer = "Clawpack order 2 (pyclaw sw_aug_1D) in the same run" if (
        not args.no_peer and peer_available()[0]) else "no Clawpack (pyclaw not installed or --no-peer)"
    print(f"# Family table: seed {args.seed}, {args.draws} members per family, n = "
          f"{', '.join(map(str, ns))}; {peer}\n")
    print(families.family_table(rows))
    if args.json:
        results.atomic_write(Path(args.json), lambda tmp: Path(tmp).write_text(
            json.dumps(rows, indent=1, default=float)))
    return 0


def _add_sweep(sub, common):
    sweep = sub.add_parser("sweep", parents=common,
                         help="run a case over many parameter values as ensembles "
                                         "(in this process or on a Dask cluster)")
    sweep.add_argument("case", help="a case file, or the name of a bundled case")
    sweep.add_argument("--allow-code", action="store_true",
                       help="let the case name problem = \"module:function\" (runs that code)")
    sweep.add_argument("--param", action="append", required=True, metavar="NAME=VALUES",
                       help="a problem parameter or solver option and its values: 1.5,2,2.5 | "
                            "a:b:k (k values, both ends) | uniform(a,b,k), normal(mu,sigma,k), "
                            "lognormal(mu,sigma,k); several make a grid")
    sweep.add_argument("--samples", type=_positive_int, metavar="K",
                       help="a random design of K points instead of the grid")
    sweep.add_argument("--seed", type=_nonnegative_int, default=0,
                       help="seed of the samples, an integer >= 0 (default 0)")
    sweep.add_argument("--batch", type=_positive_int, metavar="B",
                       help="members per ensemble / Dask task (default: all, up to 1024, in "
                            "this process; about 2 tasks per worker on a cluster)")
    where = sweep.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_positive_int, metavar="K",
                       help="start a Dask LocalCluster of K worker processes")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="send the batches to a running Dask scheduler (tcp://host:8786)")
    sweep.add_argument("--out", default="out",
                       help="output folder for <case>_sweep.csv and .npz (default: out)")
    sweep.add_argument("--force", action="store_true",
                       help="run even when the memory estimate is over 4 GB (up to what the "
                            "machine has available)")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    sweep.set_defaults(func=cmd_sweep)


def cmd_sweep(args) -> int:
    from ..study import sweep as study
    try:
        path = cases.find(args.case)
        case = cases.load(path, allow_code=args.allow_code, force=args.force)
        _quiet_taichi(case.options.arch)
        table, states, result = study.sweep(
            args.case, args.param, samples=args.samples, seed=args.seed, batch=args.batch,
            workers=args.workers, scheduler=args.scheduler, out=args.out,
            progress=not args.no_progress, allow_code=args.allow_code, force=args.force)
    except ERRORS as exc:
        return _fail(_first_line(exc))
    except KeyboardInterrupt as exc:
        return _interrupted(exc)
    failed = sum(1 for r in result["rows"] if r["status"] != "ok")
    retried = sum(r["retried"] for r in result["rows"])
    print(f"wrote {table} ({len(result['rows'])} members, {failed} failed, {retried} retried) "
          f"and {states}")
    return 1 if failed else 0


ERRORS = (ValueError, OSError, ArithmeticError, RuntimeError, EOFError)
INTERRUPTED = 130       # the shell's code for a process ended by SIGINT (128 + 2)


def _first_line(exc) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def cmd_list(_args) -> int:
    for dimension in (1, 2):
        for path in cases.bundled(dimension):
            name = path.name[:-len(".toml")]
            try:
                print(f"{name:28s} {dimension}D  {cases.load(path).description}")
            except cases.CaseError as exc:
                print(f"{name:28s} {dimension}D  (invalid: {exc})")
    return 0


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where Python next runs, so that a terminated command cleans up
    as an interrupted one does (no partial outputs, no temporary folders)."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def _terminate(signum, _frame):
    raise Terminated(signum)


@contextlib.contextmanager
def _terminable():
    """SIGTERM and SIGHUP raise ``Terminated`` while a command runs (main thread only)."""
    previous = {}
    try:
        for sig in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
            if sig is not None:
                previous[sig] = signal.signal(sig, _terminate)
    except ValueError:        # not the main thread
        pass
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _interrupted(exc=None) -> int:
    if isinstance(exc, Terminated):
        sys.stderr.write(f"sphsw: terminated ({signal.Signals(exc.signum).name})\n")
        return 128 + exc.signum
    sys.stderr.write("sphsw: interrupted\n")
    return INTERRUPTED


def _load_for_run(args):
    """``(path, case)`` of ``sphsw run``: the case named, or the one a ``--from`` JSON records
    (with its options, and its n, t_end and frames unless given)."""
    from ..io import runner
    if args.from_json is None:
        if args.case is None:
            raise ValueError("run needs a case (a bundled name or a .toml file) or --from JSON")
        path = cases.find(args.case)
        return path, cases.load(path, allow_code=args.allow_code, force=args.force)
    case, run = runner.case_from_results(args.from_json, allow_code=args.allow_code,
                                         force=args.force)
    if args.case is not None and args.case != case.name and Path(args.case).stem != case.name:
        raise ValueError(f"--from {args.from_json} records case {case.name!r}, not {args.case!r}")
    recorded = tuple(run["n"]) if isinstance(run["n"], list) else run["n"]   # 2D: [nx, ny]
    args.n = recorded if args.n is None else args.n
    args.t_end = run["t_end"] if args.t_end is None else args.t_end
    if args.frames is None and run.get("frames"):
        args.frames = run["frames"]
    return case.source, case


def cmd_run(args) -> int:
    from ..io import runner
    if args.movie and not args.frames:
        return _fail("--movie needs --frames K (the frames it assembles into the movie)")
    try:
        runner.check_frames(args.frames, force=args.force)     # before anything is read
        path, case = _load_for_run(args)
        if isinstance(args.n, tuple) and case.dimension == 1:
            raise ValueError(f"--n {args.n[0]},{args.n[1]}: NX,NY is for 2D cases; "
                             f"{case.name} is 1D (give --n N)")
        t_final, _, skipped = runner.output_times(case, args.t_end)
        runner.check_gauges(case, t_final)
        out = Path(args.out)
        targets = [f"{case.name}.npz", f"{case.name}.json"]
        if case.gauges:
            targets.append(f"{case.name}_gauges.csv")
        if args.movie:
            targets += [f"{case.name}.gif", f"{case.name}.mp4"]
        if args.frames:
            targets += [f"{case.name}_{k:04d}.png" for k in range(args.frames)]
        results.check_output_dir(out, targets)
        _quiet_taichi(case.options.arch)
        sim = case.simulation(args.n)
        runner.check_budget(sim, t_final, args.frames, force=args.force, case=case)
    except ERRORS as exc:
        return _fail(_first_line(exc))
    except KeyboardInterrupt as exc:
        return _interrupted(exc)
    if skipped:
        sys.stderr.write(f"sphsw: output times after t_end={t_final:g} skipped: "
                         f"{', '.join(f'{t:g}' for t in skipped)}\n")
    staged = results.StagedFrames(out, case.name)
    renderer = []

    def on_frame(sim, k):
        if case.dimension == 2:
            from ..viz.plane_plots import save_plane_figure
            save_plane_figure(sim.state(), staged.path(k), title=case.name,
                              solid=getattr(sim, "solid", None))
            return
        from ..viz.render import Renderer, hud_lines
        if not renderer:
            renderer.append(Renderer(sim, title=case.name))
        renderer[0].save(staged.path(k), [hud_lines(sim, renderer[0])])

    progress = None if args.no_progress else runner.Progress(t_final, label=case.name)
    movies = []
    try:
        with staged:        # results, movies and frames: moved into place together, or removed
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", RuntimeWarning)
                outcome = runner.run_case(case, n=args.n, t_end=args.t_end, frames=args.frames,
                                          on_frame=on_frame, progress=progress, sim=sim)
            for w in caught:      # boundary events: one line each (docs/open_boundaries.md)
                sys.stderr.write(f"sphsw: warning: {w.message}\n")
            if args.movie and staged.paths:
                from ..viz.animate import movies as make_movies
                for m in make_movies(staged.paths, staged.frames_folder() / case.name):
                    staged.add(m, m.name)
                    movies.append(out / m.name)
            npz, js = results.stage_results(outcome, staged, case_path=path)
            frames = staged.commit()
    except (*ERRORS, KeyboardInterrupt) as exc:
        if progress is not None:
            progress.close()        # a terminal's progress line is cleared first
        if isinstance(exc, KeyboardInterrupt):
            return _interrupted(exc)
        return _fail(_first_line(exc))
    err = outcome["errors"][-1] if outcome["errors"] else None
    n = outcome["n"]
    shown = "x".join(str(k) for k in n) if case.dimension == 2 else n   # [N]: particles anywhere
    line = (f"{case.name}: n={shown} "
            f"t={outcome['snapshots'][-1]['t']:g} "
            f"steps={outcome['steps']} wall={outcome['wall_time_s']:.2f}s "
            f"mass balance residual={outcome['mass_balance']['relative']:.1e}")
    if outcome.get("open_sides") if case.dimension == 2 else any(spec.is_open for spec in sim.bc):
        line += f" net boundary inflow={outcome['mass_balance']['net_boundary_inflow']:+.4g}"
    if err:
        line += f" L1(h)={err['L1']:.3e} Linf(h)={err['Linf']:.3e}"
        if "shoreline" in err:
            line += f" shoreline={err['shoreline']:.2f} spacings"
    elif not outcome["exact"]["applies"]:
        line += f" no exact solution: {outcome['exact']['why']}"
    print(line)
    print(f"wrote {npz} and {js}" + (f" and {results.gauges_path(out, case.name)}"
                                     if "gauges" in outcome else ""))
    if frames:
        print(_frames_line(frames))
    for movie in movies:
        print(f"wrote {movie}")
    return 0


def _frames_line(frames) -> str:
    if len(frames) == 1:
        return f"wrote 1 frame {frames[0]}"
    return f"wrote {len(frames)} frames {frames[0]} .. {Path(frames[-1]).name}"


def cmd_view(args) -> int:
    try:
        case = cases.load(cases.find(args.case), allow_code=args.allow_code)
        plane = case.dimension == 2
        if plane:                      # the 3D view, frames stepped as the live one steps
            from ..viz.plane_view import PlaneViewer as Viewer
        else:
            from ..viz.viewer import Viewer
        if args.offscreen is not None and args.bench is None and not plane:
            return _record(case, args)
        _quiet_taichi(case.options.arch)
        sim = case.simulation(args.n)
        offscreen = args.offscreen is not None or args.bench is not None
        viewer = Viewer(sim, steps_per_frame=args.steps_per_frame, particles=args.particles,
                        title=case.name, show_window=not offscreen)
        if args.bench is not None:
            fps = viewer.bench(args.bench)
            size = "x".join(map(str, sim.shape)) if plane else sim.n
            print(f"{case.name}: n={size} {viewer.renderer.res[0]}x{viewer.renderer.res[1]} "
                  f"{viewer.renderer.backend}: {fps:.1f} frames/s at {viewer.steps_per_frame} "
                  f"steps/frame{' (auto)' if viewer.auto_steps else ''}, "
                  f"{viewer.stats['steps_per_s']:.0f} steps/s")
        elif offscreen:
            paths = viewer.record(args.offscreen, args.frames, prefix=case.name)
            print(f"wrote {len(paths)} frames {paths[0]} .. {Path(paths[-1]).name}")
        else:
            summary = viewer.loop()
            print(f"{case.name}: {summary['frames']} frames, t={summary['t']:.4g}, "
                  f"steps={summary['steps']}, mass drift={summary['mass_drift']:.2e}")
    except ERRORS as exc:
        return _fail(_first_line(exc))
    except KeyboardInterrupt as exc:
        return _interrupted(exc)
    return 0


def _record(case, args) -> int:
    """``view --offscreen DIR --frames K``: K frames spread over the case's run, at
    ``runner.frame_times(t_end, K)`` as ``run --frames`` does, written whole or not at all."""
    from ..io import runner
    from ..viz.render import Renderer, hud_lines, write_frames
    out = Path(args.offscreen)
    runner.check_frames(args.frames)
    results.check_output_dir(out, [f"{case.name}_{k:04d}.png" for k in range(args.frames)],
                            option="--offscreen")
    _quiet_taichi(case.options.arch)
    sim = case.simulation(args.n)
    times = runner.frame_times(case.t_end, args.frames)
    runner.check_budget(sim, times[-1], args.frames)
    renderer = Renderer(sim, particles=args.particles, title=case.name)
    with results.StagedFrames(out, case.name) as staged:
        paths = write_frames(sim, staged.frames_folder(), times=times, prefix=case.name,
                             renderer=renderer, hud=lambda s: hud_lines(s, renderer))
        staged.paths = [Path(p) for p in paths]
        paths = staged.commit()
    print(f"wrote {len(paths)} frames {paths[0]} .. {Path(paths[-1]).name} "
          f"(t = 0 .. {times[-1]:g})")
    return 0


def cmd_plot(args) -> int:
    from ..viz.plots import plot_results
    notes = []
    try:
        out = plot_results(args.results, times=args.times, out=args.out, notes=notes)
    except ERRORS as exc:
        return _fail(_first_line(exc))
    except KeyboardInterrupt as exc:
        return _interrupted(exc)
    for note in notes:
        sys.stderr.write(f"sphsw: {note}\n")
    paths = out if isinstance(out, list) else [out]      # a 2D run: an image per time
    print(f"wrote {paths[0]}" if len(paths) == 1 else
          f"wrote {len(paths)} images {paths[0]} .. {Path(paths[-1]).name}")
    return 0


def cmd_bench(args) -> int:
    from ..bench import driver as bench
    try:
        bench.run_bench(args.out, quick=args.quick, problems=args.problems, sizes=args.sizes,
                        plane_sizes=args.plane_sizes, variant_names=args.variants,
                        peer=not args.no_peer,
                        throughput=not args.no_throughput, skips=not args.no_skips,
                        work_precision=not args.no_work_precision,
                        arch=args.arch)
    except ERRORS as exc:
        return _fail(_first_line(exc))
    return 0


def cmd_report(args) -> int:
    from ..bench.report import markdown
    try:
        text = markdown(args.folder)
        if args.out:
            results.atomic_write(Path(args.out), lambda tmp: Path(tmp).write_text(text))
        else:
            sys.stdout.write(text)
    except ERRORS as exc:
        return _fail(_first_line(exc))
    if args.out:
        print(f"wrote {args.out}")
    return 0


def cmd_stress(args) -> int:
    from ..runtime import backend as runtime
    from ..bench import stress
    try:
        runtime.init("cpu")
        report = stress.run_all(quick=args.quick)
    except ERRORS as exc:
        return _fail(_first_line(exc))
    failed = stress.failures(report)      # run_all has printed each as a FAILED line
    return 1 if failed else 0


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    _VERBOSE[0] = args.verbose
    if args.verbose and os.environ.get("ENABLE_TAICHI_HEADER_PRINT", "") in ("0", "False", "false"):
        from ..runtime import shims
        shims.print_taichi_header()
    if args.command is None:
        return _fail("a command is required: run, view, plot, list, bench, report, stress, sweep "
                     "(see sphsw --help)")
    with _terminable():
        try:
            return args.func(args)
        except KeyboardInterrupt as exc:      # between a command's own handlers
            return _interrupted(exc)


if __name__ == "__main__":
    raise SystemExit(main())
