"""Parameter studies of a case: ``sphsw sweep CASE --param NAME=VALUES ...``.

A ``--param`` names a parameter of the case's problem (``h_left`` of ``stoker``) or a solver
option (``cfl``, ``flux``...) and gives its values:

- a list ``1.5,2,2.5`` (numbers, or names for options such as ``flux=hll,rusanov``);
- a range ``a:b:k``: ``k`` evenly spaced values from ``a`` to ``b``, both ends included;
- samples ``uniform(a,b,k)``, ``normal(mu,sigma,k)``, ``lognormal(mu,sigma,k)`` (numpy's
  ``Generator`` seeded with ``--seed``; the same seed gives the same values).

Several ``--param`` make the full grid (their product, the first one varying slowest); with
``--samples K`` a random design of ``K`` points instead: each parameter drawn independently, a
list by picking one of its values, a range ``a:b`` (``k`` ignored) uniformly in ``[a, b]``, a
distribution from itself (its ``k`` ignored).

Members run in batches, each one ``Ensemble`` (members of one batch share the lattice and
compile-time options; a sweep over such an option makes one group per value); the members of
a 2D case run one ``Simulation2D`` after the other (``run_plane_batch``). Batches run in
this process, or with ``workers``/``scheduler`` as Dask tasks (``dask.distributed``; the
``cluster`` extra), each task one batch, so a worker compiles once and reuses the kernels; a
batch whose worker died is run again (Dask reschedules it) and its members are marked
``retried``. Results: one row per member (``COLUMNS``, then the parameters and gauge
summaries) and the member states at the output times; every member is validated before any
runs, so bad input leaves no partial table.
"""
from __future__ import annotations

import contextlib
import csv
import inspect
import io
import dataclasses
import itertools
import math
import os
import re
import socket
import struct
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..boundaries.series import read_table
from ..discretization.particles import particles_for
from ..io import budget, cases, plane_problems, problems, runner
from ..io.results import Staged, check_output_dir
from ..plane.lattice import SIDES_2D
from ..run import ensemble
from ..run.ensemble import Ensemble
from ..run.options import Options

DISTRIBUTIONS = ("uniform", "normal", "lognormal")
MAX_MEMBERS = 1_000_000
# per-member columns of the table, after "member" and the parameters
COLUMNS = ("status", "retried", "batch", "t", "steps", "rejections", "wall_s", "mass_drift",
           "L1", "Linf")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_DIST = re.compile(r"^(\w+)\((.*)\)$")


class StudyError(ValueError):
    """Bad sweep input; the message names the parameter, value or member."""


@dataclass(frozen=True)
class Param:
    """One ``--param``: ``kind`` is ``list``, ``range`` or a distribution name; ``values`` the
    list, ``(a, b, k)`` or the distribution's ``(arg1, arg2, k)`` (``k`` None if not given)."""
    name: str
    kind: str
    values: tuple
    text: str


def _value(text):
    """A list item: an int, a float, ``true``/``false``, or a name."""
    t = text.strip()
    if re.fullmatch(r"[-+]?\d+", t):
        return int(t)
    if re.fullmatch(_NUMBER, t) or t.lower() in ("inf", "-inf", "nan"):
        return float(t)
    if t.lower() in ("true", "false"):
        return t.lower() == "true"
    return t


def _float(spec, text):
    try:
        v = float(text)
    except ValueError:
        raise StudyError(f"--param {spec}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise StudyError(f"--param {spec}: {text!r} must be finite")
    return v


def _count(spec, text):
    if not re.fullmatch(r"\+?\d+", text.strip()) or int(text) < 1:
        raise StudyError(f"--param {spec}: the count k must be an integer >= 1, got {text!r}")
    return int(text)


def parse_param(spec: str) -> Param:
    """``NAME=VALUES`` (see the module docstring); ``StudyError`` says what is wrong."""
    name, sep, rest = spec.partition("=")
    name, rest = name.strip(), rest.strip()
    if not sep or not _NAME.match(name):
        raise StudyError(f"--param {spec!r} must be NAME=VALUES, e.g. h_left=1.5:2.5:11")
    if not rest:
        raise StudyError(f"--param {spec}: the value list of {name!r} is empty")
    m = _DIST.match(rest)
    if m:
        dist, args = m.group(1), [a for a in m.group(2).split(",")]
        if dist not in DISTRIBUTIONS:
            raise StudyError(f"--param {spec}: unknown distribution {dist!r}; allowed: "
                             f"{list(DISTRIBUTIONS)}")
        if len(args) not in (2, 3) or not all(a.strip() for a in args):
            raise StudyError(f"--param {spec}: {dist}(a, b[, k]) takes two numbers and an "
                             f"optional count k")
        a, b = _float(spec, args[0]), _float(spec, args[1])
        if dist == "uniform" and not b > a:
            raise StudyError(f"--param {spec}: uniform(a, b) needs b > a")
        if dist != "uniform" and not b > 0:
            raise StudyError(f"--param {spec}: {dist}(mu, sigma) needs sigma > 0")
        k = _count(spec, args[2]) if len(args) == 3 else None
        return Param(name, dist, (a, b, k), spec)
    if ":" in rest:
        parts = rest.split(":")
        if len(parts) not in (2, 3):
            raise StudyError(f"--param {spec}: a range is a:b:k (k values, both ends)")
        a, b = _float(spec, parts[0]), _float(spec, parts[1])
        k = _count(spec, parts[2]) if len(parts) == 3 else None
        if k == 1 and a != b:
            raise StudyError(f"--param {spec}: a range a:b:k with a != b needs k >= 2")
        return Param(name, "range", (a, b, k), spec)
    items = [item for item in rest.split(",")]
    if any(not item.strip() for item in items):
        raise StudyError(f"--param {spec}: empty value in the list of {name!r}")
    return Param(name, "list", tuple(_value(item) for item in items), spec)


def _draw(rng, p: Param, count):
    a, b, _ = p.values
    if p.kind == "uniform":
        return rng.uniform(a, b, count)
    if p.kind == "normal":
        return rng.normal(a, b, count)
    return rng.lognormal(a, b, count)


def count_of(p: Param) -> int:
    """How many grid values ``p`` gives (known before any is built)."""
    if p.kind == "list":
        return len(p.values)
    k = p.values[2]
    if k is None:
        a, b = (f"{v:g}" for v in p.values[:2])
        form = f"{a}:{b}:k" if p.kind == "range" else f"{p.kind}({a},{b},k)"
        raise StudyError(f"--param {p.text}: give a count k ({p.name}={form}) or use "
                         f"--samples K for a random design")
    return k


def values_of(p: Param, rng) -> list:
    """The grid values of ``p``: the list, the range, or ``k`` draws."""
    k = count_of(p)
    if p.kind == "list":
        return list(p.values)
    a, b, _ = p.values
    if p.kind == "range":
        return [float(v) for v in np.linspace(a, b, k)]
    return [float(v) for v in _draw(rng, p, k)]


def design_size(params, *, samples=None) -> int:
    """The number of design points, known before any is built; ``StudyError`` over
    ``MAX_MEMBERS`` (or for a parameter without its count)."""
    if not params:
        raise StudyError("a sweep needs at least one --param NAME=VALUES")
    names = [p.name for p in params]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise StudyError(f"--param {dup[0]!r} is given twice")
    if samples is not None:
        if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= MAX_MEMBERS:
            raise StudyError(f"--samples must be an integer in [1, {MAX_MEMBERS}], got {samples!r}")
        return samples
    counts = [count_of(p) for p in params]
    total = math.prod(counts)
    if total > MAX_MEMBERS:
        shape = f"{' x '.join(map(str, counts))} = " if len(counts) > 1 else ""
        raise StudyError(f"the grid has {shape}{total} points; "
                         f"the limit is {MAX_MEMBERS} members")
    return total


def check_memory(case, members: int, *, force=False):
    """The sweep's memory (``budget.sweep_bytes`` at the case's ``n``, output times and gauges)
    within ``budget``; ``StudyError`` says what it needs."""
    _, times, _ = runner.output_times(case)
    samples = 0.0
    if case.gauges and case.gauges.get("every"):
        where = case.gauges["points" if case.dimension == 2 else "x"]
        samples = budget.gauge_records(times[-1], case.gauges["every"]) * len(where)
    if case.dimension == 2:
        need = budget.plane_sweep_bytes(members, case.n, len(times), samples)
    else:
        need = budget.sweep_bytes(members, case.n, len(times), samples)
    try:
        budget.check_memory(f"a sweep of {members} members at n={case.n} with {len(times)} "
                            f"output times", need, force=force,
                            hint="the members (--param counts, --samples) or n")
    except ValueError as exc:
        raise StudyError(str(exc)) from None


def design(params, *, samples=None, seed=0) -> list[dict]:
    """The design points: the grid of ``params`` or ``samples`` random points (seeded)."""
    design_size(params, samples=samples)          # before any value is built
    names = [p.name for p in params]
    rng = np.random.default_rng(seed)
    if samples is None:
        lists = [values_of(p, rng) for p in params]
        return [dict(zip(names, combo)) for combo in itertools.product(*lists)]
    columns = []
    for p in params:
        if p.kind == "list":
            columns.append([p.values[i] for i in rng.integers(0, len(p.values), samples)])
        elif p.kind == "range":
            columns.append([float(v) for v in rng.uniform(p.values[0], p.values[1], samples)])
        else:
            columns.append([float(v) for v in _draw(rng, p, samples)])
    return [dict(zip(names, row)) for row in zip(*columns)]


# ------------------------------------------------------------------ members of a case
def allowed_names(case) -> tuple[list, list]:
    """``(problem parameters, solver options)`` a sweep may vary."""
    known = plane_problems.PROBLEMS if case.dimension == 2 else None
    factory = problems.resolve(case.problem, allow_code=case.allow_code, known=known)
    try:
        params = inspect.signature(factory).parameters
        prob = [p for p in params if p != "g" and params[p].kind in (
            inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)]
    except (TypeError, ValueError):
        prob = sorted(case.parameters)
    opts = [n for n in Options.names() if n not in ("arch",)]
    return prob, opts


def check_names(case, params):
    prob, opts = allowed_names(case)
    for p in params:
        if p.name not in prob and p.name not in opts:
            raise StudyError(f"unknown parameter {p.name!r} for case {case.name!r}; allowed: "
                             f"problem parameters {prob}, solver options {opts}")


def member_case(case, point: dict):
    """The case with the design point's parameters and options."""
    prob, _ = allowed_names(case)
    params = {k: v for k, v in point.items() if k in prob}
    opts = {k: v for k, v in point.items() if k not in prob}
    out = dataclasses.replace(case, parameters={**case.parameters, **params})
    if opts:
        out = dataclasses.replace(out, options=out.options.replace(**opts))
    return out


def member_spec(case) -> dict:
    """The ``Ensemble`` member of a case (``Case.simulation``'s inputs)."""
    spec = case.scene()
    for name in ("friction", "rain", "infiltration"):     # absent: not a member key
        if spec[name] is None:
            del spec[name]
    return dict(spec, cfl=case.options.cfl, max_retries=case.options.max_retries)


def _group_key(case):
    """Members with the same key share an ensemble (cfl and max_retries are per member)."""
    o = case.options.replace(cfl=Options().cfl, max_retries=Options().max_retries)
    # [particles]: positions by their bytes (the plane: its lattice only)
    where = case.particle_keywords() if case.dimension == 1 else {}
    return (case.n, case.domain, o, case.base,
            tuple(sorted((k, v.tobytes() if isinstance(v, np.ndarray) else repr(v))
                         for k, v in where.items())))


def _label(point):
    return ", ".join(f"{k}={v!r}" for k, v in point.items())


def _inline_tables(bc, base):
    """``bc`` with its CSV tables read here (rows of ``(t, value)``): a worker on another
    machine then needs none of the case's files."""
    def side(spec):
        if not isinstance(spec, dict):
            return spec
        out = {}
        for key, value in spec.items():
            if isinstance(value, (str, os.PathLike)):
                path = os.fspath(value)
                path = path if os.path.isabs(path) or base is None else os.path.join(base, path)
                value = read_table(path, "bc", key)
            out[key] = value
        return out
    if isinstance(bc, dict) and set(bc) <= set(SIDES_2D):       # the plane's sides
        return {name: side(spec) for name, spec in bc.items()}
    if isinstance(bc, (str, dict)):
        return side(bc)
    return [side(spec) for spec in bc]


def validate(case, points) -> list:
    """Every member's case, checked as a run checks it (``StudyError`` names the member)."""
    if case.gauges and case.gauges.get("every_steps"):
        raise StudyError(f"case {case.name!r}: [gauges] every_steps is not supported by a sweep "
                         f"(members take different steps); use every = seconds")
    lattices = {}
    out = []
    for k, point in enumerate(points):
        try:
            mc = member_case(case, point)
            mc = dataclasses.replace(mc, bc=_inline_tables(mc.bc, mc.base))
            mc.check_lattice()
            if mc.dimension == 2:         # every input checked as a run checks it
                mc.simulation()           # (its fields back to the pool: nothing compiled)
                out.append(mc)
                continue
            key = _group_key(mc)
            if key not in lattices:
                o = mc.options
                where = {"n": None, "positions": None, "resolution": None,
                         **mc.particle_keywords()}
                lattices[key] = particles_for(mc.domain, where["n"], where["positions"],
                                              where["resolution"], o.kernel, o.kappa, o.order)
            lattice = lattices[key]
            problems.check_profiles(mc.setup(), lattice.x, mc.problem, mc.options.g, mc.options.dtype)
            ensemble.member_scene(lattice, mc.options, k, member_spec(mc), mc.base)
        except ValueError as exc:
            text = str(exc)
            text = text.split(": ", 1)[1] if text.startswith(f"member {k}: ") else text
            raise StudyError(f"member {k} ({_label(point)}): {text}") from None
        out.append(mc)
    return out


def batches(member_cases, size) -> list[list[int]]:
    """Member indices in batches of at most ``size``, each within one group."""
    groups = {}
    for k, mc in enumerate(member_cases):
        groups.setdefault(_group_key(mc), []).append(k)
    out = []
    for idx in groups.values():
        out += [idx[i:i + size] for i in range(0, len(idx), size)]
    return out


# ------------------------------------------------------------------ one batch
def run_batch(member_cases, indices, capacity, progress=None) -> dict:
    """Run the members ``indices`` of ``member_cases`` as one ``Ensemble``; returns their
    rows and arrays (``rows``, ``h``, ``hu`` at the output times, ``errors``, ``gauges``).
    2D members: ``run_plane_batch``."""
    cs = [member_cases[k] for k in indices]
    first = cs[0]
    if first.dimension == 2:
        return run_plane_batch(member_cases, indices, progress)
    _, times, _ = runner.output_times(first)
    gauge_at = set()
    if first.gauges and first.gauges.get("every"):
        step = first.gauges["every"]
        gauge_at = {j * step for j in range(1, int(times[-1] / step) + 1)}
    start = time.perf_counter()
    ens = Ensemble([member_spec(c) for c in cs], domain=first.domain, options=first.options,
                   bc_base=first.base, capacity=capacity, **first.particle_keywords())
    setups = [c.setup() for c in cs]
    exact = [s.exact if c.exact_status(s)[0] else None for c, s in zip(cs, setups)]
    x = ens.x
    gauge_x = None if not first.gauges else np.asarray(first.gauges["x"], dtype=np.float64)
    h_out, hu_out, err, g_rows = [], [], [], []

    def record_gauges():
        st = ens.state()
        H = st["h"] + st["Z"]
        g_rows.append((st["t"], np.stack([np.interp(gauge_x, x, r) for r in st["h"]]),
                       np.stack([np.interp(gauge_x, x, r) for r in st["hu"]]),
                       np.stack([np.interp(gauge_x, x, r) for r in H])))

    if gauge_x is not None:
        record_gauges()
    stops = sorted(set(times) | gauge_at)
    weights = ens.weights if ens.lattice.irregular else None     # the L1's omega_i, per member
    for j, t in enumerate(stops):
        ens.run(t, errors="mark", progress=None if progress is None else
                (lambda f, j=j: progress((j + f) / len(stops))))
        if gauge_x is not None and (t in gauge_at or t in times):
            record_gauges()
        if t not in times:
            continue
        st = ens.state()
        h_out.append(st["h"])
        hu_out.append(st["hu"])
        row = []
        for k, solution in enumerate(exact):
            if solution is None:      # none, or not this member's (Case.exact_status)
                row.append((math.nan, math.nan))
            else:
                e = runner.error_norms(st["h"][k],
                                       runner.exact_depth(solution, x, float(st["t"][k])),
                                       None if weights is None else weights[k])
                row.append((e["L1"], e["Linf"]))
        err.append(row)
    wall = time.perf_counter() - start
    st = ens.state()
    sc = ens.scalars("rejections")
    drift = ens.mass_drift()
    steps = st["steps"].astype(np.int64)
    share = steps / max(int(steps.sum()), 1)
    rows = []
    for k, member in enumerate(indices):
        failed = ens.failures.get(k)
        rows.append({"member": member, "status": "ok" if failed is None else f"failed: {failed}",
                     "t": float(st["t"][k]), "steps": int(steps[k]),
                     "rejections": int(sc["rejections"][k]), "wall_s": float(wall * share[k]),
                     "mass_drift": float(drift[k]), "L1": err[-1][k][0], "Linf": err[-1][k][1]})
    out = {"indices": list(indices), "rows": rows, "h": np.stack(h_out, axis=1),
           "hu": np.stack(hu_out, axis=1), "errors": np.array(err).transpose(1, 0, 2),
           "Z": st["Z"], "x": x, "times": np.array(times)}
    if gauge_x is not None:
        out["gauges"] = {"x": gauge_x, "t": np.stack([r[0] for r in g_rows], axis=1),
                         "h": np.stack([r[1] for r in g_rows], axis=1),
                         "hu": np.stack([r[2] for r in g_rows], axis=1),
                         "H": np.stack([r[3] for r in g_rows], axis=1)}
    return out


def run_plane_batch(member_cases, indices, progress=None) -> dict:
    """The 2D members ``indices``, one ``Simulation2D`` after the other through
    ``runner.run_plane_case`` (the path of ``sphsw run``; members of one lattice shape reuse
    the fields and kernels of the one before, ``PLANE_POOL``): the rows and
    arrays of ``run_batch``, with ``hv`` and the particles' ``y``, the shoreline's offset
    where the problem knows it, gauges at points. A member that raises is marked ``failed``
    with the reason (its arrays NaN); the others run on."""
    cs = [member_cases[k] for k in indices]
    _, times, _ = runner.output_times(cs[0])
    shape, count = tuple(cs[0].n), len(times)
    arrays = {name: np.full((len(cs), count) + shape, np.nan) for name in ("h", "hu", "hv")}
    arrays["Z"] = np.full((len(cs),) + shape, np.nan)
    errors = np.full((len(cs), count, 2), np.nan)
    rows, gauge_rows, x = [], {}, None
    shore = cs[0].setup().shore is not None         # a column for every member, or for none
    for k, (member, mc) in enumerate(zip(indices, cs)):
        start = time.perf_counter()
        row = {"member": member, "status": "ok", "t": math.nan, "steps": 0, "rejections": 0,
               "wall_s": math.nan, "mass_drift": math.nan, "L1": math.nan, "Linf": math.nan,
               **({"shoreline": math.nan} if shore else {})}
        try:
            res = runner.run_plane_case(mc)
        except Exception as exc:        # a member's failure is its row's, the sweep runs on
            row["status"] = f"failed: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            res = None
        if res is not None:
            snaps = res["snapshots"]
            for name in ("h", "hu", "hv"):
                arrays[name][k] = np.stack([st[name] for st in snaps])
            arrays["Z"][k] = snaps[-1]["Z"]
            x, y = snaps[-1]["x"], snaps[-1]["y"]
            row.update(t=float(snaps[-1]["t"]), steps=int(res["steps"]),
                       mass_drift=float(res["mass_balance"]["relative"]))
            for j, e in enumerate(res["errors"]):
                errors[k, j] = (e["L1"], e["Linf"])
            if res["errors"]:
                row.update(L1=res["errors"][-1]["L1"], Linf=res["errors"][-1]["Linf"])
                if shore:
                    row["shoreline"] = res["errors"][-1].get("shoreline", math.nan)
            if not all(np.all(np.isfinite(st["h"])) for st in snaps):
                row["status"] = "failed: a non-finite depth"
            if "gauges" in res:
                gauge_rows[k] = res["gauges"]
        row["wall_s"] = time.perf_counter() - start
        rows.append(row)
        if progress is not None:
            progress((k + 1) / len(cs))
    if x is None:                       # every member failed: the lattice's positions
        X, Y = cs[0].check_lattice().grid()
        x, y = X, Y
    out = {"indices": list(indices), "rows": rows, **arrays, "errors": errors, "x": x, "y": y,
           "times": np.array(times)}
    if gauge_rows:
        first = next(iter(gauge_rows.values()))
        samples = max(len(g["t"]) for g in gauge_rows.values())
        g_out = {"points": np.stack([first["x"], first["y"]], axis=1)}
        for name in ("t", "h", "hu", "hv", "H"):
            tail = () if name == "t" else (first["x"].size,)
            arr = np.full((len(cs), samples) + tail, np.nan)
            for k, g in gauge_rows.items():
                arr[k, :len(g["t"])] = g[name]
            g_out[name] = arr
        out["gauges"] = g_out
    return out


def worker_taichi(arch="cpu"):
    """Taichi on a Dask worker, once: quiet (no "[Taichi] Starting on" banner on the worker's
    stdout, errors only) and with an offline cache of its own per worker name beside Taichi's
    (``backend.offline_cache_path``), so that workers compiling at the same time do not
    contend for one cache's lock (Taichi's "Lock .../ticache.lock failed") and a worker slot
    finds its kernels again in the next sweep."""
    from distributed import get_worker
    from ..runtime import backend
    if backend.is_initialized():
        return
    import taichi as ti
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", str(get_worker().name))
    cache = os.path.join(os.path.dirname(backend.offline_cache_path()), f"sphsw-worker-{name}")
    with contextlib.redirect_stdout(io.StringIO()):
        backend.init(arch, log_level=ti.ERROR, offline_cache_file_path=cache)


def dask_batch(member_cases, indices, capacity, queue, batch, progress=None):
    """The Dask task of one batch: note its start in the sweep's ``distributed.Queue`` (a
    batch started twice was rerun after its worker died), run it, say where it ran.
    ``member_cases``: a list or ``{index: case}`` holding at least ``indices``."""
    from distributed import Queue, get_worker
    worker_taichi(member_cases[indices[0]].options.arch)
    Queue(queue).put(batch)
    out = run_batch(member_cases, indices, capacity, progress)
    out["worker"] = get_worker().address
    return out


# ------------------------------------------------------------------ the sweep
class SweepProgress(runner.Progress):
    """``sweep: 120/1000 members (12%), elapsed 3s, about 22s left`` on stderr, shown as
    ``runner.Progress`` shows a run (in place on a terminal, plain lines otherwise)."""

    def __init__(self, total, stream=None):
        super().__init__(total, label="sweep", stream=stream)

    def text(self, done, _steps, elapsed):
        frac = done / self.t_final
        seconds = self.left(done, self.start + elapsed)
        left = f"about {seconds:.0f}s left" if math.isfinite(seconds) else "time left unknown"
        return (f"sweep: {done:.0f}/{self.t_final:.0f} members ({100 * frac:.0f}%), elapsed "
                f"{elapsed:.0f}s, {left}")


MAX_HANDSHAKE = 1 << 20      # bytes: a Dask scheduler's first message is a few hundred


def _recv(sock, count, deadline):
    data = b""
    while len(data) < count:
        sock.settimeout(max(deadline - time.monotonic(), 0.001))
        chunk = sock.recv(count - len(data))
        if not chunk:
            break
        data += chunk
    return data


def probe_scheduler(address, timeout=10.0):
    """Check that ``tcp://host:port`` answers as a Dask scheduler before Dask is let at it:
    a scheduler speaks first, an 8-byte little-endian length and a message of that many bytes
    (``distributed.comm.tcp``). Dask itself reads any 8 bytes as a length (an HTTP server's
    "HTTP/1.1" asks for exabytes) and waits without end on a server that stays silent.
    ``StudyError`` says what answered; other schemes (``tls://``...) are not probed."""
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme != "tcp":
        return
    host, _, port = rest.rpartition(":")
    host = host.strip("[]") or "127.0.0.1"
    if not port.isdigit():
        raise StudyError(f"--scheduler {address!r} must be tcp://HOST:PORT")
    deadline = time.monotonic() + timeout
    try:
        with socket.create_connection((host, int(port)), timeout=timeout) as sock:
            head = _recv(sock, 8, deadline)
            if len(head) < 8:
                raise StudyError(f"the server at {address!r} is not a Dask scheduler: it "
                                 + ("closed the connection" if len(head) == 0 or not head else
                                    f"sent {len(head)} bytes and closed")
                                 + " without a handshake")
            (length,) = struct.unpack("<Q", head)
            if not 0 < length <= MAX_HANDSHAKE:
                raise StudyError(f"the server at {address!r} is not a Dask scheduler: it "
                                 f"answered {head[:8]!r}..., not a Dask handshake")
            if len(_recv(sock, length, deadline)) < length:
                raise StudyError(f"the server at {address!r} is not a Dask scheduler: its "
                                 f"handshake stopped short")
    except socket.timeout:
        raise StudyError(f"the server at {address!r} is not a Dask scheduler: it sent no "
                         f"handshake within {timeout:g} s") from None
    except OSError as exc:
        raise StudyError(f"cannot reach the Dask scheduler at {address!r}: "
                         f"{exc.strerror or exc}") from None


def connect(workers=None, scheduler=None, timeout=10.0):
    """A ``dask.distributed.Client``: to ``scheduler`` (an address, ``probe_scheduler`` first),
    else a ``LocalCluster`` of ``workers`` processes (one thread each). ``StudyError`` if Dask
    is missing or the scheduler cannot be reached or is none."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise StudyError("--workers/--scheduler need Dask: pip install 'sphsw_ti[cluster]'") from None
    if scheduler is not None:
        probe_scheduler(scheduler, timeout)
        try:
            return Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError, MemoryError) as exc:
            why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise StudyError(f"cannot reach the Dask scheduler at {scheduler!r}: {why}") from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None)
    return Client(cluster)


def run_sweep(case, points, *, batch=None, client=None, progress=None, on_batch=None,
              member_cases=None, task=dask_batch) -> dict:
    """Run every design point of ``case``: in this process, or on the Dask ``client``.
    Returns ``{"rows": [...] (member order), "arrays": {...}, "names": [...]}``.
    ``on_batch(done, client, batch_result)`` is called after each finished batch;
    ``member_cases``: ``validate(case, points)`` if already done; ``task``: the Dask task
    (``dask_batch``, or a wrapper of it)."""
    member_cases = validate(case, points) if member_cases is None else member_cases
    m = len(points)
    if batch is None:
        if client is None:
            batch = min(m, 1024)
        else:
            workers = max(1, len(client.scheduler_info().get("workers", {})))
            batch = max(1, min(256, math.ceil(m / (2 * workers))))
    jobs = batches(member_cases, batch)
    capacity = max(len(j) for j in jobs)
    results, starts = [], {}
    done_members = 0
    if client is None:
        for b, idx in enumerate(jobs):
            sub = None if progress is None else (
                lambda f, base=done_members, size=len(idx): progress.update(base + f * size, None))
            out = run_batch(member_cases, idx, capacity, sub)
            out["batch"] = b
            results.append(out)
            done_members += len(idx)
            if progress is not None:
                progress.update(done_members, None)
            if on_batch is not None:
                on_batch(b + 1, None, out)
    else:
        from distributed import Queue, as_completed
        queue = f"sphsw-sweep-{uuid.uuid4().hex}"
        q = Queue(queue, client=client)
        # each batch carries its own members ({index: case}) in its task, which the scheduler
        # keeps: scattered data dies with the worker holding it, and a batch rerun after its
        # worker was killed then found its cases "already forgotten"
        futures = {client.submit(task, {k: member_cases[k] for k in idx}, idx, capacity,
                                 queue, b, pure=False, key=f"{queue}-batch-{b}"): b
                   for b, idx in enumerate(jobs)}
        try:
            for fut in as_completed(futures):
                out = fut.result()
                out["batch"] = futures[fut]
                results.append(out)
                done_members += len(out["indices"])
                if progress is not None:
                    progress.update(done_members, None)
                if on_batch is not None:
                    on_batch(len(results), client, out)
        except Exception as exc:
            for fut in futures:
                fut.cancel()
            raise StudyError(f"the sweep on the Dask cluster failed: {type(exc).__name__}: "
                             f"{exc}") from None
        while q.qsize():
            b = q.get()
            starts[b] = starts.get(b, 0) + 1
    if progress is not None:
        progress.close()
    return _assemble(points, results, starts, m)


def _assemble(points, results, starts, m) -> dict:
    rows = [None] * m
    arrays = {}
    for out in sorted(results, key=lambda o: o["batch"]):
        retried = starts.get(out["batch"], 1) > 1
        for k, row in zip(out["indices"], out["rows"]):
            rows[k] = {**row, "retried": int(retried), "batch": out["batch"]}
        for name in ("h", "hu", "hv", "errors", "Z"):
            if name not in out:               # hv: 2D members only
                continue
            arr = out[name]
            if name not in arrays:
                arrays[name] = np.full((m,) + arr.shape[1:], np.nan)
            arrays[name][out["indices"]] = arr
        if "gauges" in out:
            where = "points" if "points" in out["gauges"] else "x"
            for name in ("t", "h", "hu", "hv", "H"):
                if name not in out["gauges"]:
                    continue
                key = f"gauge_{name}"
                arr = out["gauges"][name]
                if key not in arrays:
                    arrays[key] = np.full((m,) + arr.shape[1:], np.nan)
                elif arrays[key].shape[1] < arr.shape[1]:       # 2D batches: more samples
                    wider = np.full((m,) + arr.shape[1:], np.nan)
                    wider[:, :arrays[key].shape[1]] = arrays[key]
                    arrays[key] = wider
                arrays[key][out["indices"], :arr.shape[1]] = arr
            arrays[f"gauge_{where}"] = out["gauges"][where]
        arrays["x"], arrays["times"] = out["x"], out["times"]
        if "y" in out:
            arrays["y"] = out["y"]
    if any(r is None for r in rows):
        missing = [k for k, r in enumerate(rows) if r is None]
        raise StudyError(f"members {missing[:5]} have no result")
    names = list(points[0])
    for k, row in enumerate(rows):
        row.update({name: points[k][name] for name in names})
        if "gauge_h" in arrays:
            for j in range(arrays["gauge_h"].shape[2]):
                h = arrays["gauge_h"][k, :, j]
                row[f"gauge{j}_h_max"] = float(np.max(h))
                row[f"gauge{j}_t_max"] = float(arrays["gauge_t"][k, int(np.argmax(h))])
                row[f"gauge{j}_h_final"] = float(h[-1])
    for name in names:
        arrays[f"param_{name}"] = np.array([p[name] for p in points])
    return {"rows": rows, "arrays": arrays, "names": names}


def header(result) -> list:
    names = result["names"]
    extra = [k for k in result["rows"][0] if k not in ("member", *names, *COLUMNS)]
    return ["member", *names, *COLUMNS, *extra]


def _cell(v):
    return repr(float(v)) if isinstance(v, (float, np.floating)) else str(v)


def write(result, out_dir, name) -> tuple[Path, Path]:
    """``<name>_sweep.csv`` (one row per member; floats as ``repr``, so the file is the bits)
    and ``<name>_sweep.npz`` (parameters, states at the output times, errors, gauges)."""
    out_dir = Path(out_dir)
    table, states = out_dir / f"{name}_sweep.csv", out_dir / f"{name}_sweep.npz"
    cols = header(result)

    def write_csv(path):
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(cols)
            for row in result["rows"]:
                w.writerow([_cell(row[c]) for c in cols])

    def write_npz(path):
        with open(path, "wb") as fh:
            np.savez_compressed(fh, **result["arrays"])

    with Staged(out_dir) as staged:      # both files land, or neither (nor the folder)
        staged.write(states.name, write_npz)
        staged.write(table.name, write_csv)
        staged.commit()
    return table, states


def sweep(case_name, params, *, samples=None, seed=0, batch=None, workers=None,
          scheduler=None, out="out", progress=True, on_batch=None,
          connect_timeout=10.0, allow_code=False, force=False) -> tuple[Path, Path, dict]:
    """``sphsw sweep``: parse, validate, run, write; returns the table and states paths.
    ``allow_code``: the case may name ``problem = "module:function"``; ``force``: past
    ``budget.MAX_MEMORY`` (up to the memory available)."""
    case = cases.load(cases.find(case_name), allow_code=allow_code, force=force)
    parsed = [parse_param(p) if isinstance(p, str) else p for p in params]
    check_names(case, parsed)
    check_memory(case, design_size(parsed, samples=samples), force=force)
    points = design(parsed, samples=samples, seed=seed)
    member_cases = validate(case, points)     # before a cluster starts or any member runs
    check_output_dir(out, (f"{case.name}_sweep.csv", f"{case.name}_sweep.npz"))
    client = None
    if workers is not None or scheduler is not None:
        client = connect(workers, scheduler, connect_timeout)
    try:
        bar = SweepProgress(len(points)) if progress else None
        result = run_sweep(case, points, batch=batch, client=client, progress=bar,
                           on_batch=on_batch, member_cases=member_cases)
    finally:
        if client is not None:
            cluster = getattr(client, "cluster", None)
            client.close()
            if cluster is not None and scheduler is None:
                cluster.close()
    table, states = write(result, out, case.name)
    return table, states, result
