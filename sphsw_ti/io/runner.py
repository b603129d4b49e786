"""Run a case to its output times and measure it: snapshots, mass drift, errors, gauges;
progress on long runs (the results files are ``results.py``'s)."""
from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from ..run.callbacks import Gauges, PlaneGauges
from ..run.options import Options
from ..validation import finite_number, integer
from . import budget, cases
from .cases import Case, sha256

# Refused before starting unless forced: more particle-steps than this (estimated from the
# initial state; about an hour at the 20-25 M particle-steps/s the defaults measured on 2 cores),
# or more frames than MAX_FRAMES.
MAX_WORK = 1e11
MAX_FRAMES = 10_000
MAX_FRAMES_FORCED = 1_000_000     # even with force: their times are held in memory


def check_frames(frames, *, force=False, option="--frames"):
    """Refuse (``ValueError``) more than ``MAX_FRAMES`` frames unless ``force`` (and more than
    ``MAX_FRAMES_FORCED`` in any case), before their times or names are built."""
    if frames is None:
        return
    if frames > MAX_FRAMES and not force:
        raise ValueError(f"{option} {frames} is over the limit of {MAX_FRAMES} frames; "
                         f"pass --force to write up to {MAX_FRAMES_FORCED}")
    if frames > MAX_FRAMES_FORCED:
        raise ValueError(f"{option} {frames} is over the limit of {MAX_FRAMES_FORCED} frames "
                         f"(with --force)")


def check_gauges(case: Case, t_final: float, steps=None):
    """The gauge records of a run of ``case`` to ``t_final`` within ``budget.MAX_GAUGE_SAMPLES``
    (``every_steps``: from the estimated ``steps``, when known)."""
    if not case.gauges:
        return
    count = len(case.gauges["points"] if case.dimension == 2 else case.gauges["x"])
    where = str(case.source or case.name)
    if case.gauges.get("every"):
        budget.check_gauges(budget.gauge_records(t_final, case.gauges["every"])
                            + len(case.output_times), count, where=where)
    if case.gauges.get("every_steps") and steps is not None:
        budget.check_gauges(steps / case.gauges["every_steps"] + len(case.output_times) + 1,
                            count, where=where, key="every_steps")


def error_norms(h, h_exact, weights=None):
    """``L1 = mean |h - h_exact|`` (the integral over the domain divided by its length; with
    ``weights``, irregular particles' ``omega_i``: ``sum omega_i |e_i| / sum omega_i``) and
    ``Linf = max |h - h_exact|``."""
    e = np.abs(np.asarray(h) - np.asarray(h_exact))
    finite = np.isfinite(np.asarray(h_exact, dtype=float))  # NaN: where an exact solution does not apply
    e = e[finite]
    if e.size == 0:
        return {"L1": math.nan, "Linf": math.nan}
    if weights is not None:
        w = np.asarray(weights, dtype=np.float64)[finite]
        return {"L1": float(np.sum(w * e) / np.sum(w)), "Linf": float(e.max())}
    return {"L1": float(e.mean()), "Linf": float(e.max())}


SHORE_DEPTH = 1e-3      # shoreline_offset: wet where h > SHORE_DEPTH max h


def shoreline_offset(h, distance, spacing, depth=None) -> float:
    """How far the computed shoreline lies from the exact one, in units of ``spacing``: the
    largest ``|distance|`` over the particles that are wet in one solution and dry in the other
    (computed wet: ``h > depth``, by default ``SHORE_DEPTH`` times the largest ``h``; exact
    wet: ``distance < 0``, ``distance`` the signed distance to the exact shoreline, negative
    in the water); 0 where the two wet sets agree."""
    h = np.asarray(h, dtype=np.float64)
    distance = np.asarray(distance, dtype=np.float64)
    if depth is None:
        depth = SHORE_DEPTH * float(h.max()) if h.size else 0.0
    differ = (h > depth) != (distance < 0.0)
    return float(np.abs(distance[differ]).max() / spacing) if differ.any() else 0.0


def exact_depth(exact, x, t):
    """``h`` of an exact solution ``exact(x, t)``; numpy's overflow warnings muted (a
    similarity solution evaluates ``((x - x0)/t)^2`` on branches ``np.where`` then drops, which
    overflows at tiny ``t``; non-finite values count as "does not apply")."""
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        return np.asarray(exact(x, t)[0], dtype=np.float64)


def frame_times(t_final: float, count: int) -> list:
    """``count`` evenly spaced times from 0 to ``t_final`` (just ``t_final`` for one frame)."""
    if count <= 1:
        return [float(t_final)]
    return [float(t) for t in np.linspace(0.0, t_final, int(count))]


def output_times(case: Case, t_end=None) -> tuple[float, list, list]:
    """``(t_final, times, skipped)``: the case's output times up to ``t_final`` (the case's
    ``t_end`` or the given one), ending at ``t_final``; ``skipped`` are those after it."""
    t_final = case.t_end if t_end is None else float(t_end)
    if not (math.isfinite(t_final) and t_final >= 0):
        raise ValueError(f"t_end must be a finite number >= 0, got {t_end!r}")
    times = [t for t in case.output_times if t <= t_final]
    skipped = [t for t in case.output_times if t > t_final]
    if not times or times[-1] < t_final:
        times.append(t_final)
    return t_final, times, skipped


def estimate_steps(sim, t_final: float) -> float:
    """Steps to reach ``t_final`` from the initial state: ``t lambda_max sum_k c_k / cfl``
    (a fixed ``dt``: ``t / dt``). Waves that speed up later (a dry bed flooding) take more."""
    if sim.options.dt is not None:
        return t_final / sim.options.dt
    bound = sim.dt_bound()          # 1 / (lambda_max sum c_k), infinite on a dry, still domain
    cfl = sim.cfl if hasattr(sim, "cfl") else sim.options.cfl      # Simulation2D: its options'
    return t_final / (max(cfl, 1e-300) * bound) if math.isfinite(bound) else 0.0


def particle_count(sim) -> int:
    """The particles of a ``Simulation`` (``n``) or a ``Simulation2D`` (``nx ny``, or ``N``
    on particles anywhere)."""
    return sim.n if hasattr(sim, "n") else math.prod(sim.shape)


def check_budget(sim, t_final: float, frames=None, *, force=False, case=None):
    """Refuse (``ValueError``) a run estimated above ``MAX_WORK`` particle-steps or with more
    than ``MAX_FRAMES`` frames, unless ``force``, and (``case``) with more gauge samples than
    ``budget.MAX_GAUGE_SAMPLES``; returns the estimated steps."""
    steps = estimate_steps(sim, t_final)
    check_frames(frames, force=force)
    if case is not None:
        check_gauges(case, t_final, steps)
    if force:
        return steps
    count = particle_count(sim)
    if not steps * count <= MAX_WORK:
        shown = sim.n if hasattr(sim, "n") else f"[{', '.join(str(k) for k in sim.shape)}]"
        raise ValueError(f"t_end={t_final:g} at n={shown} needs about {steps:.3g} steps "
                         f"({steps * count:.3g} particle-steps; the limit is {MAX_WORK:.0e}, "
                         f"about an hour at 25 M/s); lower --t-end or --n, or pass --force")
    if frames is not None and frames > MAX_FRAMES:
        raise ValueError(f"--frames {frames} is over the limit of {MAX_FRAMES} frames; "
                         f"pass --force to write them anyway")
    return steps


class Progress:
    """Progress of a run on ``stream`` (default stderr): on a terminal one line rewritten in
    place (``\\r``) every ``interval`` s once the run has lasted ``delay`` s (default 1 s);
    otherwise plain lines (no ``\\r``, no escape codes) every ``plain_interval`` s after
    ``delay`` (default 5 s). Each shows the simulated time, the fraction done, steps and an
    estimate of the time left from the run's pace since the first report (the first round of
    steps compiles the kernels: counted in the elapsed time, not in the pace)."""

    def __init__(self, t_final, *, label="", stream=None, tty=None, delay=None, interval=0.5,
                 plain_interval=10.0):
        self.t_final, self.label = float(t_final), label
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)()) if tty is None else tty
        self.delay = (1.0 if self.tty else 5.0) if delay is None else delay
        self.interval = interval if self.tty else plain_interval
        self.start = time.perf_counter()
        self.last = None
        self.shown = False
        self.mark = None            # (wall time, t) of the first report: where the pace starts

    def left(self, t, now) -> float:
        """Seconds left at the pace since the first report (inf before there is one)."""
        if self.mark is None or t <= self.mark[1] or now <= self.mark[0]:
            return math.inf
        pace = (now - self.mark[0]) / (t - self.mark[1])
        return pace * max(self.t_final - t, 0.0)

    def text(self, t, steps, elapsed):
        frac = t / self.t_final if self.t_final > 0 else 1.0
        left = self.left(t, self.start + elapsed)
        eta = f"about {_duration(left)} left" if math.isfinite(left) else "time left unknown"
        return (f"{self.label}{': ' if self.label else ''}t={t:.4g}/{self.t_final:.4g} "
                f"({100.0 * frac:.0f}%) steps={steps} elapsed {_duration(elapsed)}, {eta}")

    def update(self, t, steps):
        now = time.perf_counter()
        if self.mark is None:
            self.mark = (now, t)
        elapsed = now - self.start
        if elapsed < self.delay or (self.last is not None and now - self.last < self.interval):
            return
        self.last = now
        line = self.text(t, steps, elapsed)
        if self.tty:
            self.stream.write("\r\033[K" + line)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
        self.shown = True

    def close(self):
        if self.shown and self.tty:
            self.stream.write("\r\033[K")
            self.stream.flush()


def _duration(seconds):
    if seconds < 90:
        return f"{seconds:.0f}s"
    if seconds < 5400:
        return f"{seconds / 60:.0f}min"
    return f"{seconds / 3600:.1f}h"


def advance(sim, t, progress=None, *, round_s=0.25, chunk=64, every_steps=None, on_steps=None):
    """``sim.run(t)`` in rounds of a bounded number of steps (about ``round_s`` seconds each),
    reporting to ``progress`` between rounds. A round stops after a step count, never at a new
    time, so the steps and the results are the bits of one ``sim.run(t)`` (tested).
    ``every_steps=k``: also calls ``on_steps(sim)`` whenever the step count reaches a multiple
    of ``k`` (rounds end there; the same bits)."""
    if progress is None and every_steps is None:
        sim.run(t)
        return
    while sim.t < t:
        t0 = time.perf_counter()
        budget = chunk
        if every_steps is not None:
            budget = min(budget, every_steps - sim.steps % every_steps)
        sim.run(t, max_steps=budget)
        if every_steps is not None and sim.steps % every_steps == 0 and sim.t < t:
            on_steps(sim)
        spent = time.perf_counter() - t0
        chunk = int(min(max(chunk * (round_s / max(spent, 1e-6)), 1), chunk * 4, 1 << 22))
        if progress is not None:
            progress.update(sim.t, sim.steps)


def boundary_flux(sim) -> dict:
    """The water through each end since the start: ``{side: {"in": .., "out": ..}}``."""
    bal = sim.mass_balance()
    return {side: {"in": bal["inflow_by_side"][side], "out": bal["outflow_by_side"][side]}
            for side in ("left", "right")}


def case_record(case: Case) -> dict:
    """What a results file records of the case so that ``sphsw run --from`` reruns it: the
    file's path, its hash and its tables as read, and the path and hash of each data file it
    read (a rerun checks them)."""
    source = case.source
    try:
        path = str(Path(os.fspath(source)).resolve()) if source is not None else ""
    except TypeError:       # a package resource that is not a file path
        path = str(source)
    bundled = source is not None and not isinstance(source, (str, os.PathLike))
    return {"name": case.name, "path": path, "bundled": bool(bundled), "base": case.base,
            "sha256": case.digest, "content": case.data, "files": case.files or {},
            "allow_code": case.allow_code}


def case_from_results(json_path, *, allow_code=False, force=False) -> tuple[Case, dict]:
    """The case a results JSON records (``case_record``) with the options it ran with, and its
    ``run`` (``n``, ``t_end``, ``frames``): what ``sphsw run --from`` reruns. The data files it
    read must be unchanged (their hashes); a ``ValueError`` names what differs."""
    import json
    try:
        rec = json.loads(Path(json_path).read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"--from {json_path}: cannot read ({exc})") from None
    except ValueError as exc:
        raise ValueError(f"--from {json_path}: not a results JSON ({exc})") from None
    if not isinstance(rec, dict) or not isinstance(rec.get("case_file"), dict) or "run" not in rec:
        raise ValueError(f"--from {json_path}: not a results JSON of sphsw run (no case_file and "
                         f"run records; written by an older version?)")
    cf = rec["case_file"]
    _check_record(json_path, rec)
    base = Path(cf["base"])
    for role, entry in (cf.get("files") or {}).items():
        target = Path(entry["path"]) if Path(entry["path"]).is_absolute() else base / entry["path"]
        try:
            digest = sha256(target.read_bytes())
        except OSError as exc:
            raise ValueError(f"--from {json_path}: the {role} file {target} cannot be read "
                             f"({exc.strerror or exc})") from None
        if digest != entry["sha256"]:
            raise ValueError(f"--from {json_path}: the {role} file {target} changed since the "
                             f"run (sha256 {digest[:12]}.. against {entry['sha256'][:12]}..)")
    name = cf.get("name") or Path(json_path).stem
    case = cases.from_data(cf["content"], Path(cf.get("path") or f"{name}.toml"), base=base,
                           allow_code=allow_code, digest=cf.get("sha256"), force=force)
    try:
        options = Options.from_mapping(rec["options"], f"{json_path} options")
    except (TypeError, ValueError) as exc:
        raise ValueError(f"--from {json_path}: its options cannot be rebuilt ({exc}); a flux, "
                         f"kernel or limiter of your own is recorded by name only") from None
    return dataclasses.replace(case, options=options, name=name), rec["run"]


def _check_record(json_path, rec):
    """The shape of a results JSON's ``case_file``, ``options`` and ``run`` records (what
    ``case_from_results`` and ``sphsw run --from`` read); a ``ValueError`` names the field."""
    cf, run = rec["case_file"], rec["run"]
    files = cf.get("files") or {}
    checks = (
        ("case_file.base", isinstance(cf.get("base"), str), "a folder path"),
        ("case_file.files", isinstance(files, dict) and all(
            isinstance(e, dict) and isinstance(e.get("path"), str)
            and isinstance(e.get("sha256"), str) for e in files.values()),
         "a table of {path, sha256} records"),
        ("case_file.content", isinstance(cf.get("content"), dict), "the case's tables"),
        ("case_file.name", cf.get("name") is None or isinstance(cf["name"], str), "a name"),
        ("case_file.path", cf.get("path") is None or isinstance(cf["path"], str), "a path"),
        ("options", isinstance(rec.get("options"), dict), "a table of solver options"),
        ("run", isinstance(run, dict), "a table with n and t_end"))
    for field, ok, what in checks:
        if not ok:
            raise ValueError(f"--from {json_path}: not a results JSON of sphsw run ({field} must "
                             f"be {what})")
    def lattice(v):          # a 1D run's n, a 2D run's [nx, ny], or none (given particles)
        for m in (v if isinstance(v, list) and len(v) == 2 else [] if v is None else [v]):
            integer("n", m, low=1)
    for key, check in (("n", lattice),
                       ("t_end", lambda v: finite_number("t_end", v, low=0.0, low_open=False)),
                       ("frames", lambda v: v is None or integer("frames", v, low=0))):
        try:
            check(run.get(key))
        except ValueError as exc:
            raise ValueError(f"--from {json_path}: run.{exc}") from None


def march(case, sim, t_final, times, *, frames=None, on_frame=None, progress=None,
          gauges=None, on_output=None) -> tuple[list, float, list]:
    """Run ``sim`` through ``times`` (and the frame and gauge times) to ``t_final``:
    ``on_frame(sim, k)`` at ``frame_times(t_final, frames)``, ``gauges.record`` at the start,
    the ``[gauges]`` times (``every`` seconds, or each ``every_steps`` steps) and the output
    times, ``on_output(sim, state)`` at each output time. Returns ``(snapshots, wall seconds,
    output times)``; the line's and the plane's runs share it."""
    frame_at = {} if not frames else {t: k for k, t in enumerate(frame_times(t_final, frames))}
    outputs = set(times)
    gauge_at, every_steps = set(), None
    if gauges is not None:
        gauges.record(sim)
        if case.gauges.get("every"):
            step = case.gauges["every"]
            gauge_at = {k * step for k in range(1, int(t_final / step) + 1)}
        every_steps = case.gauges.get("every_steps")
    snapshots = []
    start = time.perf_counter()
    for t in sorted(outputs | set(frame_at) | gauge_at):
        advance(sim, t, progress, every_steps=every_steps,
                on_steps=None if gauges is None else gauges.record)
        if t in frame_at and on_frame is not None:
            on_frame(sim, frame_at[t])
        if gauges is not None and (t in gauge_at or t in outputs):
            gauges.record(sim)
        if t not in outputs:
            continue
        st = sim.state()
        snapshots.append(st)
        if on_output is not None:
            on_output(sim, st)
    if progress is not None:
        progress.close()
    return snapshots, time.perf_counter() - start, sorted(outputs)


def _prepare(case, n, t_end, frames, sim):
    """A run's problem setup, exact status, final and output times (gauges and frames
    checked) and its simulation (``sim``, else ``case.simulation(n)``)."""
    setup = case.setup()
    t_final, times, _ = output_times(case, t_end)
    check_gauges(case, t_final)
    check_frames(frames, force=True)
    sim = case.simulation(n) if sim is None else sim
    return setup, case.exact_status(setup), t_final, times, sim


def run_case(case: Case, *, n=None, t_end=None, on_output=None, frames=None, on_frame=None,
             progress=None, sim=None) -> dict:
    """Run ``case`` (optionally at another ``n`` or final time) and collect its results; a
    2D case (``plane_cases.PlaneCase``) runs ``run_plane_case``.

    ``frames=K`` also calls ``on_frame(sim, k)`` at ``frame_times(t_final, K)``; the run then
    lands on those times as well (a step is shortened there), snapshots stay at output times.
    ``progress``: a :class:`Progress` told between rounds of steps (same results, see
    ``advance``). ``sim``: an already built ``case.simulation(n)``.
    """
    if case.dimension == 2:
        return run_plane_case(case, n=n, t_end=t_end, on_output=on_output, frames=frames,
                              on_frame=on_frame, progress=progress, sim=sim)
    setup, (exact_applies, exact_why), t_final, times, sim = _prepare(case, n, t_end, frames, sim)
    errors = []

    def measure(sim, st):
        if exact_applies:
            h_ex = exact_depth(setup.exact, st["x"], st["t"])
            errors.append({"t": st["t"], **error_norms(
                st["h"], h_ex, sim.weights if sim.lattice.irregular else None)})
        if on_output is not None:
            on_output(sim, st)
    gauges = Gauges(sim, case.gauges["x"]) if case.gauges else None
    snapshots, wall, outputs = march(case, sim, t_final, times, frames=frames, on_frame=on_frame,
                                     progress=progress, gauges=gauges, on_output=measure)
    balance = sim.mass_balance()
    out = {"case": case.name, "n": sim.n, "steps": snapshots[-1]["steps"], "wall_time_s": wall,
           "mass_drift": sim.mass_drift(), "mass_balance": balance,
           "boundary_flux": boundary_flux(sim), "bc_events": [f"{s}: {t}" for s, t in sim.bc_events],
           "errors": errors, "snapshots": snapshots,
           "options": sim.options.to_dict(), "bc": sim.bc_labels,
           "backend": sim.backend, "assembly": sim.assembly, "loop": sim.loop,
           "integrator": sim.integrator,
           "specialized": sim.specialized, "source_volumes": sim.source_volumes(),
           "exact": {"applies": exact_applies, "why": exact_why},
           "run": {"n": sim.n, "t_end": t_final, "output_times": outputs,
                   "frames": frames},
           "case_file": case_record(case)}
    if gauges is not None:
        out["gauges"] = gauges.arrays()
    return out


def plane_balance(bal: dict) -> dict:
    """``Simulation2D.mass_balance()`` with the line's summary keys: ``net_boundary_inflow``
    (the sum of the sides' net inflows) and ``relative`` (``|residual|`` over the largest of
    the initial mass, the mass now and the water through the sides, as ``run.mass.balance``)."""
    inflows = [v for k, v in bal.items() if k.startswith("inflow_")]
    through = max(math.fsum(v for v in inflows if v > 0), -math.fsum(v for v in inflows if v < 0))
    scale = max(bal["initial"], bal["now"], through, 1e-300)
    return {**bal, "net_boundary_inflow": math.fsum(inflows),
            "relative": abs(bal["residual"]) / scale}


def _rerun_n(case, n, shape):
    """The ``n`` a rerun (``--from``) gives ``case``: the lattice's shape, a jittered set's
    lattice (``[particles] jitter``), none for particles given as points."""
    particles = getattr(case, "particles", None)
    if particles is None:
        return shape
    return None if "positions" in particles else [int(v) for v in case.lattice_n(n)]


def run_plane_case(case, *, n=None, t_end=None, on_output=None, frames=None, on_frame=None,
                   progress=None, sim=None) -> dict:
    """``run_case`` of a 2D case: the same march (``march``), the plane's records: ``n`` as
    ``[nx, ny]``, ``mass_balance`` (``plane_balance``) at the end and at each output time
    (``mass_at_outputs``), the errors against the exact solution where it applies
    (``error_norms`` over the cells: the lattice is uniform; on particles anywhere weighted by
    their volumes; ``shoreline``, the ``shoreline_offset`` in spacings (on particles the mean
    spacing ``sqrt(mean omega)``), where the problem knows its exact shoreline)."""
    setup, (exact_applies, exact_why), t_final, times, sim = _prepare(case, n, t_end, frames, sim)
    errors, at_outputs = [], []
    volumes = getattr(sim, "volumes", None)        # particles anywhere: omega_i weigh the L1
    spacing = math.sqrt(float(np.mean(volumes))) if volumes is not None else max(sim.dx, sim.dy)

    def measure(sim, st):
        at_outputs.append({"t": st["t"], **plane_balance(sim.mass_balance())})
        if exact_applies:
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                h_ex = np.asarray(setup.exact(st["x"], st["y"], st["t"])[0], dtype=np.float64)
            errors.append({"t": st["t"], **error_norms(st["h"], h_ex, volumes)})
            if setup.shore is not None:      # in spacings (the larger of dx, dy)
                errors[-1]["shoreline"] = shoreline_offset(
                    st["h"], setup.shore(st["x"], st["y"], st["t"]), spacing)
        if on_output is not None:
            on_output(sim, st)
    gauges = PlaneGauges(sim, case.gauges["points"]) if case.gauges else None
    snapshots, wall, outputs = march(case, sim, t_final, times, frames=frames, on_frame=on_frame,
                                     progress=progress, gauges=gauges, on_output=measure)
    balance = plane_balance(sim.mass_balance())
    shape = [int(v) for v in sim.shape]
    out = {"case": case.name, "dimension": 2, "n": shape, "steps": snapshots[-1]["steps"],
           "wall_time_s": wall, "mass_balance": balance, "mass_at_outputs": at_outputs,
           "errors": errors, "snapshots": snapshots, "options": sim.options.to_dict(),
           "diagonal": sim.diagonal, "bc": {side: spec.label for side, spec in sim.bc.items()},
           "open_sides": [side for side, spec in sim.bc.items() if spec.is_open],
           "bc_events": [f"{s}: {t}" for s, t in sim.bc_events],
           "integrator": sim.integrator,
           "exact": {"applies": exact_applies, "why": exact_why},
           "run": {"n": _rerun_n(case, n, shape), "t_end": t_final, "output_times": outputs,
                   "frames": frames},
           "case_file": case_record(case)}
    if gauges is not None:
        out["gauges"] = gauges.arrays()
    return out
