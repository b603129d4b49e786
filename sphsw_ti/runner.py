"""Run a case to its output times and measure it: snapshots, mass drift, errors; progress on
long runs; outputs checked before the run and written whole or not at all."""
from __future__ import annotations

import json
import math
import os
import shutil
import signal
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .cases import Case

# Refused before starting unless forced: more particle-steps than this (estimated from the
# initial state; about an hour at the 20-25 M particle-steps/s the defaults measured on 2 cores),
# or more frames than MAX_FRAMES.
MAX_WORK = 1e11
MAX_FRAMES = 10_000


class OutputError(ValueError):
    """An output target that cannot be written; the message names it."""


def error_norms(h, h_exact):
    """``L1 = mean |h - h_exact|`` (the integral over the domain divided by its length) and
    ``Linf = max |h - h_exact|``."""
    e = np.abs(np.asarray(h) - np.asarray(h_exact))
    e = e[np.isfinite(np.asarray(h_exact, dtype=float))]  # NaN: where an exact solution does not apply
    return {"L1": float(e.mean()), "Linf": float(e.max())}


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
    return t_final / (max(sim.cfl, 1e-300) * bound) if math.isfinite(bound) else 0.0


def check_budget(sim, t_final: float, frames=None, *, force=False):
    """Refuse (``ValueError``) a run estimated above ``MAX_WORK`` particle-steps or with more
    than ``MAX_FRAMES`` frames, unless ``force``; returns the estimated steps."""
    steps = estimate_steps(sim, t_final)
    if force:
        return steps
    if not steps * sim.n <= MAX_WORK:
        raise ValueError(f"t_end={t_final:g} at n={sim.n} needs about {steps:.3g} steps "
                         f"({steps * sim.n:.3g} particle-steps; the limit is {MAX_WORK:.0e}, "
                         f"about an hour at 25 M/s); lower --t-end or --n, or pass --force")
    if frames is not None and frames > MAX_FRAMES:
        raise ValueError(f"--frames {frames} is over the limit of {MAX_FRAMES} frames; "
                         f"pass --force to write them anyway")
    return steps


class Progress:
    """Progress of a run on ``stream`` (default stderr): on a terminal one line rewritten in
    place (``\\r``) every ``interval`` s once the run has lasted ``delay`` s (default 1 s);
    otherwise plain lines (no ``\\r``, no escape codes) every ``plain_interval`` s after
    ``delay`` (default 5 s). Each shows the simulated
    time, the fraction done, steps and an estimate of the time left."""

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

    def text(self, t, steps, elapsed):
        frac = t / self.t_final if self.t_final > 0 else 1.0
        left = elapsed * (1.0 - frac) / frac if frac > 0 else math.inf
        eta = f"about {_duration(left)} left" if math.isfinite(left) else "time left unknown"
        return (f"{self.label}{': ' if self.label else ''}t={t:.4g}/{self.t_final:.4g} "
                f"({100.0 * frac:.0f}%) steps={steps} elapsed {_duration(elapsed)}, {eta}")

    def update(self, t, steps):
        now = time.perf_counter()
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


def run_case(case: Case, *, n=None, t_end=None, on_output=None, frames=None, on_frame=None,
             progress=None, sim=None) -> dict:
    """Run ``case`` (optionally at another ``n`` or final time) and collect its results.

    ``frames=K`` also calls ``on_frame(sim, k)`` at ``frame_times(t_final, K)``; the run then
    lands on those times as well (a step is shortened there), snapshots stay at output times.
    ``progress``: a :class:`Progress` told between rounds of steps (same results, see
    ``advance``). ``sim``: an already built ``case.simulation(n)``.
    """
    setup = case.setup()
    t_final, times, _ = output_times(case, t_end)
    frame_at = {} if not frames else {t: k for k, t in enumerate(frame_times(t_final, frames))}
    outputs = set(times)
    sim = case.simulation(n) if sim is None else sim
    snapshots, errors = [], []
    gauges, gauge_at, every_steps = None, set(), None
    if case.gauges:
        from .measured import Gauges
        gauges = Gauges(sim, case.gauges["x"])
        gauges.record(sim)
        if case.gauges.get("every"):
            step = case.gauges["every"]
            gauge_at = {k * step for k in range(1, int(t_final / step) + 1)}
        every_steps = case.gauges.get("every_steps")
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
        if setup.exact is not None:
            h_ex, _ = setup.exact(st["x"], st["t"])
            errors.append({"t": st["t"], **error_norms(st["h"], h_ex)})
        if on_output is not None:
            on_output(sim, st)
    if progress is not None:
        progress.close()
    wall = time.perf_counter() - start
    balance = sim.mass_balance()
    out = {"case": case.name, "n": sim.n, "steps": snapshots[-1]["steps"], "wall_time_s": wall,
           "mass_drift": sim.mass_drift(), "mass_balance": balance,
           "boundary_flux": boundary_flux(sim), "bc_events": [f"{s}: {t}" for s, t in sim.bc_events],
           "errors": errors, "snapshots": snapshots,
           "options": sim.options.to_dict(), "bc": sim.bc_labels,
           "backend": sim.backend, "sweep": sim.sweep, "loop": sim.loop,
           "integrator": sim.integrator,
           "specialized": sim.specialized, "source_volumes": sim.source_volumes()}
    if gauges is not None:
        out["gauges"] = gauges.arrays()
    return out


# ---------------------------------------------------------------------- outputs
def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _atomic_write(path: Path, write):
    """Write through a temporary file in the same folder, then rename: whole or not at all.
    The file gets the mode a plain ``open`` would give (0666 less the umask), not mkstemp's 0600."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def result_paths(out_dir, name) -> tuple[Path, Path]:
    out = Path(out_dir)
    return out / f"{name}.npz", out / f"{name}.json"


def gauges_path(out_dir, name) -> Path:
    return Path(out_dir) / f"{name}_gauges.csv"


def check_output_dir(out_dir, targets=(), *, option="--out"):
    """Before a run: ``out_dir`` must be a folder (or creatable: its nearest existing parent a
    writable folder) and none of ``targets`` (file names in it) an existing folder. Creates
    nothing; raises ``OutputError`` naming the path."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"{option} {out}: is a file, not a folder")
    probe = out
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe != out and not probe.is_dir():
        raise OutputError(f"{option} {out}: {probe} is a file, not a folder")
    try:
        fd, tmp = tempfile.mkstemp(dir=probe, prefix=".sphsw-probe-")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise OutputError(f"{option} {out}: cannot write in {probe} ({exc.strerror or exc})") from None
    for name in targets:
        target = out / name
        if target.is_dir():
            raise OutputError(f"{option} {out}: {target} is a folder; the results file cannot replace it")


def save_results(results: dict, out_dir, *, case_path=None) -> tuple[Path, Path]:
    """``<case>.npz`` (x, Z, times, h and hu per output time, the case name and, if given, the
    case file's path for ``sphsw plot``) and ``<case>.json`` (figures). Both targets are checked
    before either is written."""
    out = Path(out_dir)
    npz_path, json_path = result_paths(out, results["case"])
    check_output_dir(out, (npz_path.name, json_path.name))
    out.mkdir(parents=True, exist_ok=True)
    snaps = results["snapshots"]
    try:
        source = "" if case_path is None else str(Path(os.fspath(case_path)).resolve())
    except TypeError:      # a package resource that is not a file path
        source = str(case_path)

    gauges = results.get("gauges")
    extra = {} if gauges is None else {f"gauge_{k}": v for k, v in gauges.items()}
    if gauges is not None:
        check_output_dir(out, (gauges_path(out, results["case"]).name,))

    def write_npz(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, x=snaps[0]["x"], Z=snaps[0]["Z"], times=np.array([s["t"] for s in snaps]),
                     h=np.stack([s["h"] for s in snaps]), hu=np.stack([s["hu"] for s in snaps]),
                     case=np.array(results["case"]), case_path=np.array(source), **extra)

    summary = {k: v for k, v in results.items() if k not in ("snapshots", "gauges")}
    if gauges is not None:
        summary["gauges"] = {"x": [float(v) for v in gauges["x"]], "records": int(len(gauges["t"])),
                             "csv": gauges_path(out, results["case"]).name}

    def write_json(tmp):
        with open(tmp, "w") as fh:
            json.dump(summary, fh, indent=2, default=str)

    _atomic_write(npz_path, write_npz)
    _atomic_write(json_path, write_json)
    if gauges is not None:
        from .measured import write_gauge_csv
        _atomic_write(gauges_path(out, results["case"]), lambda tmp: write_gauge_csv(gauges, tmp))
    return npz_path, json_path


class StagedFrames:
    """PNG frames written into a hidden temporary folder inside ``out_dir`` and moved to
    ``out_dir/<prefix>_0000.png``... by ``commit``; ``discard`` (or an exception inside
    ``with``) removes them, so an interrupted run leaves no partial frame set."""

    def __init__(self, out_dir, prefix):
        self.out, self.prefix = Path(out_dir), prefix
        self.tmp = None
        self.paths = []

    def folder(self) -> Path:
        """The hidden temporary folder (made on first use, with ``out_dir``)."""
        if self.tmp is None:
            self.out.mkdir(parents=True, exist_ok=True)
            self.tmp = Path(tempfile.mkdtemp(dir=self.out, prefix=f".{self.prefix}_frames."))
        return self.tmp

    def path(self, k) -> Path:
        p = self.folder() / f"{self.prefix}_{k:04d}.png"
        self.paths.append(p)
        return p

    def final(self, p) -> Path:
        return self.out / Path(p).name

    def commit(self) -> list:
        mode = 0o666 & ~_umask()
        done = []
        for p in self.paths:
            os.chmod(p, mode)
            os.replace(p, self.final(p))
            done.append(self.final(p))
        self.discard()
        return done

    def discard(self):
        if self.tmp is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.discard()
        return False


@contextmanager
def no_interrupt():
    """Defer Ctrl-C while the outputs are moved into place (milliseconds), so they land whole."""
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:            # not the main thread: nothing to defer
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
