"""The bench's scenes: the problems of the work-precision curves, the baseline and the poster's
scheme, and the scenes of the throughput and compiled-away-path (skip) measurements."""
from __future__ import annotations

import time

import numpy as np

from ..equations import exact
from ..io import cases, problems
from ..io.runner import error_norms
from ..run.options import Options
from ..run.simulation import Simulation
from .harness import TARGETS, measure

PROBLEMS = {"stoker": "stoker", "wave": "wave", "bump": "bump_transcritical",
            "bump_sub": "bump_subcritical", "thacker": "thacker", "step": "step_dam_break",
            "leveque": "leveque_perturbation"}
# the package defaults (Options), spelled out so the tables say what ran
BASELINE = {k: Options().to_dict()[k] for k in
            ("order", "kappa", "limiter", "integrator", "kernel", "dtype", "flux")}
# the poster's first-order scheme (the rest balance is its source)
POSTER = {"order": 1, "kappa": 3.0, "integrator": "euler", "balance": "rest"}


def _case(problem):
    if problem == "wave":
        return WAVE_CASE
    if problem == "step":
        return STEP_CASE
    return cases.load(cases.find(PROBLEMS[problem]))


# The smooth periodic wave: h = 1 + a sin(2 pi x), hu = 0 on [0, 1], periodic, to t = 0.05
# (before any wave steepens into a shock). No closed form: the reference is this package's
# order-2 SSP-RK3 solution on WAVE_REFERENCE_N particles, periodic-linear interpolated (its own
# L1 error, extrapolated from the measured second-order errors, is below 1e-8).
WAVE_AMPLITUDE, WAVE_T_END, WAVE_REFERENCE_N = 0.1, 0.05, 8192
_wave_reference = {}


def _wave_exact(x, t):
    """``(h, hu)`` of the reference at ``x`` (its one stored time, ``WAVE_T_END``)."""
    if abs(t - WAVE_T_END) > 1e-12:
        raise ValueError(f"the wave's reference exists at t = {WAVE_T_END} only, got t={t}")
    if "h" not in _wave_reference:
        case = cases.Case(name="wave_reference", description="", problem=WAVE_CASE.problem,
                          domain=(0.0, 1.0), n=WAVE_REFERENCE_N, t_end=WAVE_T_END,
                          output_times=[WAVE_T_END], bc=["periodic", "periodic"],
                          options=Options(integrator="ssprk3"))
        sim = case.simulation()
        sim.run(WAVE_T_END)
        st = sim.state()
        _wave_reference.update(x=st["x"], h=st["h"], hu=st["hu"])
    ref = _wave_reference
    return tuple(np.interp(np.asarray(x) % 1.0, ref["x"], ref[k], period=1.0) for k in ("h", "hu"))


@problems.register
def periodic_wave(amplitude=WAVE_AMPLITUDE, g=9.81):
    """``h = 1 + amplitude sin(2 pi x)`` at rest on a flat periodic ``[0, 1]``."""
    return problems.Setup(lambda x: np.zeros_like(x),
                          lambda x: 1.0 + amplitude * np.sin(2.0 * np.pi * x),
                          lambda x: np.zeros_like(x), _wave_exact, domain=(0.0, 1.0),
                          bc=["periodic", "periodic"], t_end=WAVE_T_END)


WAVE_CASE = cases.Case(name="wave", description="smooth periodic wave h = 1 + 0.1 sin 2 pi x, "
                       "t = 0.05", problem="periodic_wave",
                       domain=(0.0, 1.0), n=200, t_end=WAVE_T_END, output_times=[WAVE_T_END],
                       bc=["periodic", "periodic"])


# The dam break over a sharp bottom step, wet on both sides (issue 11): depth 1 on Z = 0 |
# depth 0.3 on Z = 0.2, the step at x = 0 of [-5, 5], walls, to t = 1 (before any wave reaches
# a wall); exact: exact.step_dam_break, the energy-conserving standing wave at the step
# (problems.step_dam_break, whose defaults these are).
STEP = dict(h_left=1.0, h_right=0.3, z_step=0.2, domain=(-5.0, 5.0), t_end=1.0)


STEP_CASE = cases.Case(name="step_dam_break", description="dam break over a bottom step: h 1 | "
                       "0.3 over Z 0 | 0.2 at x = 0 of [-5, 5], walls, t = 1",
                       problem="step_dam_break", domain=STEP["domain"],
                       n=800, t_end=STEP["t_end"], output_times=[STEP["t_end"]],
                       bc=["wall", "wall"])


# "naive": the default scheme with every pair evaluated from both members (ParticleSweep,
# slopes recomputed per pair), the comparison for the window sweep's each-pair-once schedule
THROUGHPUT_SCHEMES = {"poster": POSTER, "default": {}, "naive": {"sweep": "particle"}}


def _bump(x):
    return 0.2 * np.exp(-((x - 35.0) / 3.0) ** 2)


def _dam(x):
    return np.where(x < 25.0, 2.0, 1.0)


def throughput_simulation(n, dtype, loop, arch="cpu", scheme="poster", **options):
    """A wet dam break over a smooth bump with walls (non-flat topography, so the source runs)."""
    return Simulation((0.0, 50.0), n, topography=_bump, h0=_dam, bc="wall", dtype=dtype,
                      loop=loop, arch=arch, **THROUGHPUT_SCHEMES[scheme], **options)


def _throughput_steps(n, target_s=1.0, est_rate=3e7):
    return int(max(5, min(20_000, target_s * est_rate / n)))


def throughput_point(n, dtype, loop, *, arch="cpu", scheme="poster"):
    steps = _throughput_steps(n)
    holder = {}

    def build():
        sim = throughput_simulation(n, dtype, loop, arch, scheme)
        holder["sim"] = sim
        return sim

    def run(sim):              # the steps only: reset() (a host round trip at large n) is not timed
        sim.reset()
        t0 = time.perf_counter()
        sim.run(1e9, max_steps=steps)
        return time.perf_counter() - t0
    res = measure(build, run, lambda sim: {"steps": steps}, repeats=3)
    res["particle_steps_per_s"] = n * steps / res["warm_s"]
    res["mem"] = holder["sim"].field_bytes
    return res


def skip_scenes():
    """``{skip: (scene label, Simulation keywords)}``: a scene that allows each skip."""
    return {"flat": ("wet dam break, flat bed", dict(topography=0.0, h0=_dam)),
            "wet": ("wet dam break over a bump", dict(topography=_bump, h0=_dam)),
            "fixed_dt": ("wet dam break over a bump, dt fixed",
                         dict(topography=_bump, h0=_dam, dt=None))}


def skip_point(skip, n, loop, *, repeats=3):
    """Warm time of ``specialize=[]`` and ``specialize=[skip]`` on the same scene and steps."""
    label, kw = skip_scenes()[skip]
    steps = _throughput_steps(n, target_s=0.5)
    if "dt" in kw:       # the adaptive step of this scene at t = 0, fixed
        probe = Simulation((0.0, 50.0), n, bc="wall", **{**kw, "dt": None})
        probe.run(1e9, max_steps=1)
        kw = {**kw, "dt": 0.5 * probe.dt}      # half: the flow speeds up, a fixed dt must not break the bound
    times, states = {}, {}
    for name, specialize in (("general", []), ("specialized", [skip])):
        sim = Simulation((0.0, 50.0), n, bc="wall", loop=loop, specialize=specialize, **kw)
        assert sim.specialized == specialize, (skip, sim.specialized)

        def run(sim=sim):       # the steps only, as in throughput_point
            sim.reset()
            t0 = time.perf_counter()
            sim.run(1e9, max_steps=steps)
            return time.perf_counter() - t0
        res = measure(lambda sim=sim: sim, run, lambda _: {}, repeats=repeats)
        times[name] = res["warm_s"]
        states[name] = sim.state()
    same = all(np.array_equal(states["general"][k], states["specialized"][k]) for k in ("h", "hu"))
    return {"skip": skip, "scene": label, "n": n, "loop": loop, "steps": steps,
            "general_s": times["general"], "specialized_s": times["specialized"],
            "speedup": times["general"] / times["specialized"], "same_bits": same}



def loop_crossover(sizes, *, scheme="default", dtype="f64", repeats=3):
    """``(rows, n)``: serial and parallel particle-steps/s of ``scheme`` at each size, and the
    smallest measured size from which the parallel loop is at least as fast (None if never)."""
    rows, crossover = [], None
    for n in sizes:
        rate = {}
        for loop in ("serial", "parallel"):
            res = throughput_point(n, dtype, loop, scheme=scheme)
            rate[loop] = res["particle_steps_per_s"]
            rows.append({"scheme": scheme, "dtype": dtype, "loop": loop, "n": n,
                         "particle_steps_per_s": rate[loop]})
        if crossover is None and rate["parallel"] >= rate["serial"]:
            crossover = n
    return rows, crossover


def frame_rate_point(n=20_000, frames=60, case="stoker", timeout=600):
    """The live view's offscreen frame rate (``sphsw view CASE --n N --bench FRAMES``: stepping,
    drawing and rendering, the frame read back) in a fresh process, as
    ``{"n", "fps", "steps_per_frame", "steps_per_s", "status"}`` (``steps_per_s``: the viewer's
    own running figure, not the bench's frames)."""
    import re
    import subprocess
    import sys
    cmd = [sys.executable, "-m", "sphsw_ti.cli", "view", case, "--n", str(n), "--bench", str(frames)]
    row = {"case": case, "n": n, "frames": frames}
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {**row, "status": f"failed: timeout {timeout} s"}
    m = re.search(r"([\d.]+) frames/s at (\d+) steps/frame.*?, ([\d.]+) steps/s", out.stdout)
    if out.returncode != 0 or not m:
        lines = [ln for ln in (out.stdout + out.stderr).splitlines() if ln.strip()]
        return {**row, "status": f"failed: {lines[-1] if lines else out.returncode}"}
    return {**row, "fps": float(m.group(1)), "steps_per_frame": int(m.group(2)),
            "steps_per_s": float(m.group(3)), "status": "ok"}
