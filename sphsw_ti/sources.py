"""Bed friction, rain and infiltration: pointwise source terms applied inside the stage update
(``stepper.StageUpdate.apply``), compiled in only when a scene has them (docs/friction.md).

Friction laws (momentum rate ``-k |q| q / h^alpha`` or ``-tau q``, ``q = hu``):

- ``{"manning": n}``: ``k = g n^2``, ``alpha = 7/3`` (``n`` in s m^(-1/3));
- ``{"darcy": f}``: ``k = f / 8``, ``alpha = 2`` (Darcy–Weisbach);
- ``{"chezy": C}``: ``k = g / C^2``, ``alpha = 2``;
- ``{"linear": tau}``: ``-tau q`` (Sampson's solution, SWASHES §4.2.2).

Each forward-Euler part of a stage is followed, particle by particle, by the backward-Euler
solve of ``dq/dt = friction(q)`` at the stage's new depth ``h'`` (Berthon, Marche & Turpault
2011): with ``q*`` the explicit discharge and ``D = dt k / h'^alpha``,

    q = 2 q* / (1 + sqrt(1 + 4 D |q*|))          (quadratic laws)
    q = q* / (1 + dt tau)                         (linear)

the root of ``q + dt k |q| q / h'^alpha = q*`` of the sign of ``q*``: ``|q| <= |q*|``, the
same sign (never reversed), ``q -> 0`` as ``h' -> 0`` and no bound on ``dt``. The steady
state of the stage (``q' = q``) is the discrete balance of the explicit rate with the
friction at that state, independent of ``dt``.

Rain adds ``dt R`` to ``h'`` before friction; infiltration removes ``min(dt I, h')`` (never
below 0). The volumes actually added and removed are summed in the kernel and carried through
the Runge–Kutta stages with the same convex weights as the state, so that
``mass = initial + rain - infiltration`` holds to round-off (``Simulation.source_volumes``).

A coefficient (and a rain rate) is a number, a callable of ``x``, or an array of length ``n``.
Rain may also be a table in time, ``{"times": [t0, t1, ...], "rates": [...]}``: rate ``k``
holds on ``[t_k, t_{k+1})`` (the last one after ``t_last``, zero before ``t0``); each rate is a
number or a profile, or ``rates`` is a callable of ``(x, t)`` sampled at the listed times.
``coefficient_column``: the hook where a column of a topography file will plug in (it is
another profile, passed as an array).
"""

import inspect
import math
import weakref
from dataclasses import dataclass

import numpy as np
import taichi as ti

from . import options

# law -> (exponent alpha of h, or None for linear; the coefficient's name in messages)
LAWS = {"manning": (7.0 / 3.0, "n"), "darcy": (2.0, "f"), "chezy": (2.0, "C"),
        "linear": (None, "tau")}


@dataclass(frozen=True)
class SourceSpec:
    """The compile-time choices of the sources (part of ``solver.Scheme``)."""
    friction: str | None = None       # a key of LAWS
    rain: bool = False
    rain_steps: int = 1               # entries of the rain table in time (1: steady)
    infiltration: bool = False

    @property
    def active(self) -> bool:
        return self.friction is not None or self.rain or self.infiltration

    def labels(self) -> list:
        out = [f"friction={self.friction}"] if self.friction else []
        if self.rain:
            out.append("rain" if self.rain_steps == 1 else f"rain({self.rain_steps} times)")
        if self.infiltration:
            out.append("infiltration")
        return out


def stage_times(weights) -> tuple:
    """``c_s`` of the stages ``u_s = a_s u_0 + (1 - a_s)(u_{s-1} + dt L(u_{s-1}))``: stage
    ``s`` reads a state at ``t + c_s dt`` with ``c_0 = 0``, ``c_{s+1} = (1 - a_s)(c_s + 1)``."""
    c = [0.0]
    for a in weights[:-1]:
        c.append((1.0 - a) * (c[-1] + 1.0))
    return tuple(c)


# ------------------------------------------------------------------ input parsing
def _bad_number(v) -> bool:
    return isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer))


def profile(name, value, x):
    """A number, callable of ``x`` or array of length ``n`` as a finite, >= 0 float64 array."""
    return options.profile(name, value, x, nonnegative=True)


def parse_friction(friction, x):
    """``None`` or ``{law: coefficient}`` -> ``(law, coefficient array)`` or ``(None, None)``."""
    if friction is None:
        return None, None
    if not isinstance(friction, dict) or len(friction) != 1:
        raise ValueError(f"friction must be one {{law: coefficient}} with law one of "
                         f"{sorted(LAWS)}, got {friction!r}")
    (law, value), = friction.items()
    if law not in LAWS:
        raise ValueError(f"friction law must be one of {sorted(LAWS)}, got unknown law {law!r}")
    coef = profile(f"friction {law} coefficient {LAWS[law][1]}", value, x)
    if law == "chezy" and np.any(coef <= 0.0):
        raise ValueError(f"friction chezy coefficient C must be > 0 everywhere "
                         f"(min {coef.min():.3g}); friction falls as C grows")
    return law, coef


def friction_factor(law, coef, g):
    """The per-particle ``k`` of ``-k |q| q / h^alpha`` (or ``tau`` for linear)."""
    if law == "manning":
        return g * coef * coef
    if law == "darcy":
        return coef / 8.0
    if law == "chezy":
        return g / (coef * coef)
    return coef.copy()


def parse_rain(rain, x):
    """``None``, a profile, or a table in time -> ``(times (m,), rates (m, n))`` or ``None``."""
    if rain is None:
        return None
    if isinstance(rain, dict):
        unknown = sorted(set(rain) - {"times", "rates"})
        if unknown or "times" not in rain or "rates" not in rain:
            raise ValueError(f"rain as a table must be {{'times': [...], 'rates': [...]}}, got "
                             f"keys {sorted(rain)}")
        times = rain["times"]
        if not isinstance(times, (list, tuple, np.ndarray)) or len(times) == 0 or any(
                _bad_number(t) or not math.isfinite(t) for t in times):
            raise ValueError(f"rain times must be a non-empty list of finite numbers, got {times!r}")
        times = np.asarray(times, dtype=np.float64)
        if np.any(np.diff(times) <= 0.0):
            raise ValueError(f"rain times must be increasing, got {times.tolist()}")
        rates = rain["rates"]
        if callable(rates):
            try:
                n_params = len(inspect.signature(rates).parameters)
            except (TypeError, ValueError):
                n_params = 2
            rows = []
            for t in times:
                f = ((lambda xx, t=t: rates(xx, t)) if n_params >= 2
                     else (lambda xx, t=t: np.full_like(xx, rates(t))))
                rows.append(profile(f"rain rate at t={t:g}", f, x))
        else:
            if not isinstance(rates, (list, tuple)) or len(rates) != len(times):
                raise ValueError(f"rain rates must be a list as long as times ({len(times)}) "
                                 f"or a callable of (x, t), got {rates!r}")
            rows = [profile(f"rain rate at t={t:g}", r, x) for t, r in zip(times, rates)]
        return times, np.stack(rows)
    return np.array([-math.inf]), profile("rain", rain, x)[None, :]


def parse_infiltration(infiltration):
    if infiltration is None:
        return None
    if _bad_number(infiltration) or not math.isfinite(infiltration) or infiltration < 0.0:
        raise ValueError(f"infiltration must be a finite number >= 0 (a rate, m/s), "
                         f"got {infiltration!r}")
    return float(infiltration)


# ------------------------------------------------------------------ fields and kernel code
_FIELDS = weakref.WeakKeyDictionary()     # lattice -> {rain_steps: SourceFields}


def fields_for(lattice, rain_steps: int) -> "SourceFields":
    """The source fields of ``lattice`` (one set per rain-table length), built once and freed
    with the lattice, so solvers compiled on them and cached on the lattice stay valid."""
    per = _FIELDS.setdefault(lattice, {})
    if rain_steps not in per:
        per[rain_steps] = SourceFields(lattice, rain_steps)
    return per[rain_steps]


@ti.data_oriented
class SourceFields:
    """Per-particle coefficients and the run's source volumes, in a tree of their own."""

    STAGES = 3

    def __init__(self, lattice, rain_steps):
        n, real = lattice.n, lattice.real
        self.n, self.m = n, rain_steps
        fb = ti.FieldsBuilder()
        self.k = ti.field(real)                  # friction factor per particle
        self.infil = ti.field(real)              # infiltration rate (one value)
        self.rain = ti.field(real)               # rain table, rates (m, n)
        self.rain_t = ti.field(ti.f64)           # its times (m,)
        self.row = ti.field(ti.i32)              # the table row of the current stage
        self.vol = ti.field(ti.f64)              # committed depth sums: [0] rain, [1] infiltration
        self.stage_vol = ti.field(ti.f64)        # per stage and kind
        self.sums = ti.field(ti.f64)             # sums of the stage being swept, per kind
        fb.dense(ti.i, n).place(self.k)
        fb.dense(ti.ij, (rain_steps, n)).place(self.rain)
        fb.dense(ti.i, rain_steps).place(self.rain_t)
        fb.dense(ti.i, 2).place(self.vol, self.sums)
        fb.dense(ti.ij, (self.STAGES, 2)).place(self.stage_vol)
        fb.place(self.infil, self.row)
        self._tree = fb.finalize()
        weakref.finalize(lattice, self._tree.destroy)

    def write(self, k=None, rain=None, infiltration=None):
        real = np.float64 if self.k.dtype == ti.f64 else np.float32
        self.k.from_numpy((np.zeros(self.n) if k is None else k).astype(real))
        if rain is not None:
            times, rates = rain
            self.rain_t.from_numpy(np.asarray(times, dtype=np.float64))
            self.rain.from_numpy(rates.astype(real))
        self.infil[None] = 0.0 if infiltration is None else infiltration
        self.clear()

    def clear(self):
        for j in range(2):
            self.vol[j] = 0.0
            self.sums[j] = 0.0

    def volumes(self, dx) -> tuple:
        """``(rain, infiltration)`` volumes so far (depth sums times ``dx``)."""
        return float(self.vol[0]) * dx, float(self.vol[1]) * dx


@ti.data_oriented
class SourceTerms:
    """The kernel code of one ``SourceSpec`` over one lattice's ``SourceFields``."""

    def __init__(self, lattice, spec: SourceSpec, fields: SourceFields, stage_weights):
        self.lattice, self.spec, self.f = lattice, spec, fields
        self.real = lattice.real
        self.law = spec.friction
        self.alpha = LAWS[self.law][0] if self.law else None
        self.has_law = self.law is not None
        self.linear = self.law == "linear"
        self.weights = tuple(stage_weights)
        self.c = stage_times(self.weights)
        f64 = self.real == ti.f64
        # below this h^alpha (underflow territory) the quadratic friction stops the flow
        self.tiny = 1e-300 if f64 else 1e-37

    @ti.func
    def begin_stage(self, s: ti.template()):
        """Zero the stage sums; pick the rain table's row for the stage time."""
        if ti.static(self.spec.rain):
            self.f.sums[0] = 0.0
            if ti.static(self.spec.rain_steps > 1):
                t = self.lattice.t[None] + ti.static(self.c[s]) * self.lattice.dt[None]
                row = -1
                for k in range(self.spec.rain_steps):
                    if self.f.rain_t[k] <= t:
                        row = k
                self.f.row[None] = row
        if ti.static(self.spec.infiltration):
            self.f.sums[1] = 0.0

    @ti.func
    def end_stage(self, s: ti.template()):
        """Carry the volumes through the stage as the state is carried:
        ``V_s = V_0 + (1 - a_s)(V_{s-1} + sum_s - V_0)``."""
        a = ti.static(self.weights[s])
        for j in ti.static(range(2)):
            if ti.static((j == 0 and self.spec.rain) or (j == 1 and self.spec.infiltration)):
                prev = self.f.vol[j]
                if ti.static(s > 0):
                    prev = self.f.stage_vol[s - 1, j]
                self.f.stage_vol[s, j] = self.f.vol[j] + (1.0 - a) * (
                    prev + self.f.sums[j] - self.f.vol[j])

    @ti.func
    def commit(self):
        """An accepted step: its last stage's volumes become the run's."""
        last = ti.static(len(self.weights) - 1)
        for j in ti.static(range(2)):
            if ti.static((j == 0 and self.spec.rain) or (j == 1 and self.spec.infiltration)):
                self.f.vol[j] = self.f.stage_vol[last, j]

    @ti.func
    def apply(self, i, dt, h, hu):
        """Rain, infiltration and implicit friction on the forward-Euler values ``(h, hu)`` of
        particle ``i``; returns the new pair (see the module docstring) and books the volumes
        rained and infiltrated in the stage sums."""
        h, hu, rained, removed = self.local(i, dt, h, hu)
        if ti.static(self.spec.rain):
            ti.atomic_add(self.f.sums[0], ti.cast(rained, ti.f64))
        if ti.static(self.spec.infiltration):
            ti.atomic_add(self.f.sums[1], ti.cast(removed, ti.f64))
        return h, hu

    @ti.func
    def local(self, i, dt, h, hu):
        """``apply`` without the booking: ``(h, hu, rained, infiltrated)`` after ``dt`` of the
        sources alone (MUSCL–Hancock's predictor uses it for its half step)."""
        rained = ti.cast(0.0, self.real)
        removed = ti.cast(0.0, self.real)
        if ti.static(self.spec.rain):
            rate = ti.cast(0.0, self.real)
            if ti.static(self.spec.rain_steps > 1):
                row = self.f.row[None]
                if row >= 0:
                    rate = self.f.rain[row, i]
            else:
                rate = self.f.rain[0, i]
            before = h
            h = h + dt * rate
            rained = h - before
        if ti.static(self.spec.infiltration):
            removed = ti.min(dt * self.f.infil[None], ti.max(h, 0.0))
            h = h - removed
        if ti.static(self.has_law):
            if h <= 0.0:
                hu = 0.0
            elif ti.static(self.linear):
                hu = hu / (1.0 + dt * self.f.k[i])
            else:
                h_a = ti.pow(h, self.real(self.alpha))
                if h_a <= self.real(self.tiny):
                    hu = 0.0
                elif hu != 0.0:       # (0 * inf would be NaN where dt k / h^alpha overflows)
                    d4 = 4.0 * dt * self.f.k[i] / h_a * ti.abs(hu)
                    hu = 2.0 * hu / (1.0 + ti.sqrt(1.0 + d4))
        return h, hu, rained, removed
