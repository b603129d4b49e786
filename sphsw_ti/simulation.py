"""The user-facing ``Simulation``: validated inputs, a solver built from named parts, a run
loop with callbacks, and the public surface every tool reads (nothing else touches the solver)."""
from __future__ import annotations

import dataclasses
import json
import math
import os
import platform
import time
import warnings
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import taichi as ti

from . import boundary, operator, runtime, sources
from .lattice import POOL
from .options import Options, finite_number, integer, magnitude_limit, profile
from .smoothing import lattice_gradient
from .solver import Scheme, build, continues_ghosts, lam_floor, lattice_shape

# Serial many-steps-per-launch beats per-step parallel launches below this size: 2e4 on the
# 2-core machine this was first measured on, else what ``sphsw bench`` measured on this
# machine (SERIAL_BELOW_FILE, keyed by host name and core count); see run().
SERIAL_BELOW_FILE = Path(os.environ.get("SPHSW_CACHE", Path.home() / ".cache" / "sphsw_ti")) \
    / "serial_below.json"


def _machine() -> str:
    return f"{platform.node()}/{os.cpu_count()}"


def measured_serial_below(default: int = 20_000) -> int:
    """The crossover ``sphsw bench`` recorded for this machine, else ``default``."""
    try:
        return int(json.loads(SERIAL_BELOW_FILE.read_text())[_machine()])
    except (OSError, ValueError, KeyError, TypeError):
        return default


def record_serial_below(n: int):
    """Keep ``n`` as this machine's crossover (read by the next process's ``SERIAL_BELOW``)."""
    try:
        table = json.loads(SERIAL_BELOW_FILE.read_text())
    except (OSError, ValueError):
        table = {}
    table[_machine()] = int(n)
    SERIAL_BELOW_FILE.parent.mkdir(parents=True, exist_ok=True)
    SERIAL_BELOW_FILE.write_text(json.dumps(table, indent=1))


SERIAL_BELOW = measured_serial_below()
# A scene starts as "cannot dry" (no wet/dry branches) when its shallowest particle holds at least
# this fraction of the deepest; should one still fall to the shore depth, ``run`` redoes the call
# on the general path, so this threshold only decides how likely that costly switch is.
WET_FRACTION = 1e-3


def wet_everywhere(h, h_scale) -> bool:
    """A scene wet everywhere: every depth at least ``WET_FRACTION`` of its deepest ``h_scale``
    (it may compile the ``wet`` path, and ``integrator="auto"`` runs MUSCL–Hancock on it)."""
    return float(np.min(h)) >= WET_FRACTION * h_scale
# Rows of the sampled window of a callable boundary value (boundary.TimeSeries): one refresh
# from Python every ~this many steps.
SERIES_WINDOW = 4096
GPU_BACKENDS = ("cuda", "vulkan", "metal", "opengl", "gles", "amdgpu", "dx11", "dx12")




@dataclass(frozen=True)
class SolverParts:
    """The scene's compiled parts, for tools that build their own kernels from the solver's
    ``ti.func`` functions (``bench_profile``'s phase loops): the ``lattice`` (fields and run scalars),
    the pair ``operator``, the ``stepper`` (its kernels ``advance_serial``, ``step_parallel``).
    Read only: writing them bypasses ``set_state`` and the run's checks. ``owner`` keeps the
    simulation alive while the parts are held."""
    lattice: object
    operator: object
    stepper: object
    owner: object


@dataclass(frozen=True)
class FieldView:
    """The scene's Taichi fields for a renderer to read (never to write: ``set_state``).

    ``h``, ``hu``, ``Z`` (internal datum: add ``z_datum`` for the user's) hold the particles
    ``-ghosts .. n + ghosts - 1``; particle ``i`` sits at ``x0 + (i + 1/2) dx``. ``owner`` keeps
    the simulation (and so its fields) alive while the view is held."""
    h: object
    hu: object
    Z: object
    n: int
    ghosts: int
    x0: float
    dx: float
    z_datum: float
    owner: object


class Simulation:
    """Shallow water with topography by the well-balanced SPH–FV hybrid scheme.

    Particles sit at ``x_i = a + (i + 1/2) dx``, ``dx = (b - a)/n``. ``topography``, ``h0`` and
    ``hu0`` are each a number, a callable of ``x`` or an array of length ``n``. ``bc`` is one
    boundary spec or ``(left, right)`` (``sphsw_ti.boundary``; values may be time series,
    ``bc_base`` the folder a CSV table path is read from). The scheme, time loop and
    backend are ``Options`` (``sphsw_ti.options``): pass ``options=Options(...)`` or the same
    names as keywords (``order=1, flux="rusanov"``...). ``source``: an optional pointwise
    source term, a ``ti.func (i, h, u, H) -> (dh/dt, dhu/dt)`` compiled into the rates
    (``operator.py``); it may read the caller's own fields at particle ``i``.
    ``friction`` (``{"manning": n}``, ``{"darcy": f}``, ``{"chezy": C}``, ``{"linear": tau}``),
    ``rain`` and ``infiltration``: source terms solved in the stage update (``sources.py``,
    docs/friction.md); ``source_volumes()`` gives the rain and infiltration volumes.

    With adaptive ``dt`` a step whose intermediate stage breaks the positivity bound is redone
    with a smaller ``dt`` (``rejections`` counts them); a fixed ``dt`` above the bound for the
    current state is refused. What the scene does not need is compiled away (``specialized``).
    """

    def __init__(self, domain=(0.0, 1.0), n=400, *, topography=0.0, h0=1.0, hu0=0.0,
                 bc="wall", source=None, friction=None, rain=None, infiltration=None,
                 options: Options | None = None, bc_base=None, **option_values):
        # ---- validate everything before touching Taichi: nothing is half-built on error
        options = Options() if options is None else options
        if not isinstance(options, Options):
            raise ValueError(f"options must be an Options, got {type(options).__name__}")
        if option_values:
            unknown = sorted(set(option_values) - set(Options.names()))
            if unknown:
                hint = " (renamed to 'banks')" if unknown[0] == "shore_walls" else ""
                raise ValueError(f"unknown option {unknown[0]!r}{hint}; allowed: {sorted(Options.names())}")
            options = dataclasses.replace(options, **option_values)
        try:
            a, b = domain
        except (TypeError, ValueError):
            raise ValueError(f"domain must be a pair (a, b), got {domain!r}") from None
        a = finite_number("domain[0]", a)
        b = finite_number("domain[1]", b)
        if not b > a or not math.isfinite(b - a):
            raise ValueError(f"domain must have a < b and a finite length, got ({a}, {b})")
        n = integer("n", n, low=1)
        dx = (b - a) / n
        try:
            gradient = lattice_gradient(options.kernel, options.kappa, dx)
        except ValueError as exc:
            where = f"domain ({a}, {b}) with n={n}: " if "dx" in str(exc) else ""
            raise ValueError(f"{where}{exc}") from None
        n_min = 2 * (gradient.reach + (options.order == 2)) + 2
        if not n_min <= n <= 200_000_000:
            raise ValueError(f"n must be in [{n_min}, 2e8] for kernel={options.kernel!r}, "
                             f"kappa={options.kappa} (the kernel reaches {gradient.reach} "
                             f"neighbours), got {n}")
        (left, right), series = boundary.parse_bc_series(bc, base=bc_base)
        x = a + (np.arange(n) + 0.5) * dx
        limit = magnitude_limit(options.g, options.dtype)
        Z = profile("topography", topography, x, limit=limit)
        if Z.max() - Z.min() > limit:
            raise ValueError(f"topography must span at most {limit:g}, got {Z.max() - Z.min():.3g}")
        h = profile("h0", h0, x, nonnegative=True, limit=limit)
        hu = profile("hu0", hu0, x, limit=limit)
        law, coef = sources.parse_friction(friction, x)
        rain_table = sources.parse_rain(rain, x)
        infiltration = sources.parse_infiltration(infiltration)
        spec = sources.SourceSpec(friction=law, rain=rain_table is not None,
                                  rain_steps=1 if rain_table is None else len(rain_table[0]),
                                  infiltration=infiltration is not None)
        self._sources = (spec if spec.active else None,
                         None if law is None else sources.friction_factor(law, coef, options.g),
                         rain_table, infiltration)
        if source is not None and not callable(source):
            raise ValueError(f"source must be a ti.func (i, h, u, H) -> (dh/dt, dhu/dt), got {source!r}")

        h_scale = float(h.max()) if h.max() > 0 else 1.0
        starts_wet = wet_everywhere(h, h_scale)
        # the integrator that runs (Options.integrator_for: "auto" picks by the initial state)
        self.integrator = options.integrator_for(starts_wet)
        if options.order == 2 and self.integrator == "euler":
            warnings.warn("order=2 with integrator='euler' is linearly unstable: on a lake at "
                          "rest 1e-10 noise grows to |hu| ~ 1 in 3000 steps at cfl 0.9 (5e-2 at "
                          "cfl 0.5); use integrator='ssprk2' or 'ssprk3', or order=1",
                          RuntimeWarning, stacklevel=2)
        self.domain, self.n, self.dx, self.g = (a, b), n, dx, options.g
        self.options = options
        self.bc = (left, right)
        self._series = series
        self.gradient = gradient
        self.x = x
        self.z_datum = self._datum(Z)      # internal Z = Z - z_datum >= 0 keeps H > 0 where wet
        self._Z_user = Z
        self._initial = (h.copy(), hu.copy())
        self._source = source
        self.backend = runtime.init(options.arch)
        gpu = self.backend in GPU_BACKENDS
        self.sweep = ("particle" if gpu else "window") if options.sweep == "auto" else options.sweep
        self.loop = (("parallel" if gpu or n >= SERIAL_BELOW else "serial")
                     if options.loop == "auto" else options.loop)
        self._h_scale = h_scale
        self._np_real = np.float64 if options.dtype == "f64" else np.float32
        allowed = set(options.specialize)
        self._fixed = "fixed_dt" in allowed and options.dt is not None
        scheme = self._scheme(flat="flat" in allowed and bool(np.all(Z == Z[0])),
                              wet="wet" in allowed and starts_wet)
        self._lattice = POOL.acquire(**lattice_shape(scheme, n, options.dtype, self._table_rows()))
        weakref.finalize(self, POOL.release, self._lattice)
        self.solver = build(self._lattice, scheme)
        lat = self._lattice
        lat.cfl[None] = options.cfl
        lat.dt_given[None] = 0.0 if options.dt is None else options.dt
        lat.max_retries[None] = options.max_retries
        self._thresholds = operator.depth_thresholds(self._h_scale, lat.real)
        for name, value in self._thresholds.items():
            getattr(lat, name)[None] = value
        lat.lam_floor[None] = self._lam_floor()
        self._write_topography()
        if self._sources[0] is not None:
            self.solver.source_fields.write(*self._sources[1:])
        self._sample_dt = None
        self._window = None
        self._reported = set()
        self._write_tables()
        self.reset()
        if any(s.is_callable for s in series.values()):
            # the grid of a callable: the first step's dt unless given (boundary.TimeSeries);
            # half of it for MUSCL–Hancock, which reads the boundary between its steps' ends
            bound = self.dt_bound()
            guess = (options.cfl * bound if math.isfinite(bound)
                     else dx / math.sqrt(options.g * self._h_scale) / self.solver.scheme.abs_sum)
            if self.solver.scheme.predicted:
                guess *= 0.5
            given = [s.sample_dt for s in series.values() if s.is_callable and s.sample_dt]
            self._sample_dt = float(min(given)) if given else float(guess)
            self._ensure_window(0.0)

    def _table_rows(self) -> int:
        """Rows of the lattice's series tables: a power of two (so scenes share lattices)."""
        if not self._series:
            return 0
        need = max([SERIES_WINDOW if s.is_callable else len(s.times) for s in self._series.values()])
        return 1 << max(4, (need - 1).bit_length())

    def _write_tables(self):
        """The table series into the lattice (callables: ``_ensure_window``)."""
        lat = self._lattice
        if not self._series:
            return
        R = lat.table_rows
        T = np.zeros((4, R))
        V = np.zeros((4, R))
        rows = np.ones(4, dtype=np.int32)
        for (side, key), s in self._series.items():
            if s.is_callable:
                continue
            slot = boundary.SLOT[(side, key)]
            m = len(s.times)
            T[slot, :m], V[slot, :m], rows[slot] = s.times, s.values, m
        lat.bc_t.from_numpy(T)
        lat.bc_v.from_numpy(V)
        lat.bc_rows.from_numpy(rows)
        lat.series_end[None] = math.inf

    def _ensure_window(self, t):
        """Callable series: sample them on ``k * sample_dt`` from the grid point at or before
        ``t`` on, ``SERIES_WINDOW`` rows, unless the current window already covers ``t`` with
        room for a step. The grid is fixed, so the values do not depend on when this runs."""
        if self._sample_dt is None:
            return
        tau, R = self._sample_dt, SERIES_WINDOW
        if self._window is not None:
            k0 = self._window
            if k0 * tau <= t and t + 4 * tau + self.dt < (k0 + R - 1) * tau:
                return
        k0 = int(math.floor(t / tau))
        grid = (k0 + np.arange(R, dtype=np.float64)) * tau
        lat = self._lattice
        T, V = lat.bc_t.to_numpy(), lat.bc_v.to_numpy()
        rows = lat.bc_rows.to_numpy()
        for (side, key), s in self._series.items():
            if s.is_callable:
                slot = boundary.SLOT[(side, key)]
                T[slot, :R], V[slot, :R], rows[slot] = grid, s.sample(grid, f"bc ({side}) {key}"), R
        lat.bc_t.from_numpy(T)
        lat.bc_v.from_numpy(V)
        lat.bc_rows.from_numpy(rows)
        lat.series_end[None] = float(grid[-1])
        self._window = k0

    def _window_shift(self):
        """Sample the callable series from the current time on (the window ran out)."""
        self._window = None
        self._ensure_window(self.t)

    def _report_events(self):
        """Warn once per side and event about a spec the flow's regime did not let hold."""
        for side, text in self.bc_events:
            if (side, text) not in self._reported:
                self._reported.add((side, text))
                warnings.warn(f"bc ({side}): {text}", RuntimeWarning, stacklevel=3)

    @property
    def bc_events(self) -> list:
        """``(side, text)`` of every boundary event since ``reset`` (``boundary.EVENTS``)."""
        lat = self._lattice
        out = []
        for side in ("left", "right"):
            bits = int(getattr(lat, f"bc_events_{side}")[None])
            out += [(side, text) for bit, text in boundary.EVENTS.items() if bits & bit]
        return out

    @property
    def bc_labels(self) -> list:
        """Each side's spec as written, time series included (for results files)."""
        out = []
        for name, spec in zip(("left", "right"), self.bc):
            label = spec.label
            if isinstance(label, dict):
                label = {k: (self._series[(name, k)].label if v == "series" else v)
                         for k, v in label.items()}
            out.append(label)
        return out

    def _lam_floor(self) -> float:
        """The step floor (``solver.lam_floor``) of the current topography and boundaries."""
        o = self.options
        Z_internal = self._Z_user - self.z_datum
        rain = self._sources[0] is not None and self._sources[0].rain
        return lam_floor(self.bc, Z_internal, o.g, self._series,
                         rain_depth=self._h_scale if rain else None)

    def _scheme(self, *, flat, wet) -> Scheme:
        o = self.options
        return Scheme(flux=o.flux, limiter=o.limiter, order=o.order, integrator=self.integrator,
                      banks=o.banks, g=o.g, sweep=self.sweep,
                      coefficients=tuple(self.gradient.coefficients), bc=self.bc,
                      flat=flat, wet=wet, fixed_step=self._fixed, source=self._source,
                      sources=self._sources[0], x_ratio=operator.X_RATIO,
                      balance=o.balance, bore_limiter=o.bore_limiter)

    def _switch(self, **changes):
        """Rebuild the solver with other specializations; the fields (and state) stay."""
        self.solver = build(self._lattice, dataclasses.replace(self.solver.scheme, **changes))

    def _datum(self, Z):
        """The lowest bed, the ghosts' continued bed at open ends included (``boundary.datum``)."""
        o = self.options
        return boundary.datum(Z, len(self.gradient.coefficients) + (1 if o.order == 2 else 0),
                              *self.bc, extend=continues_ghosts(o.order, o.balance))

    def _write_topography(self):
        scheme = self.solver.scheme
        Z_all = boundary.ghost_topography(self._Z_user - self.z_datum, scheme.ghost_width,
                                          *self.bc, extend=scheme.continues_ghosts)
        self._lattice.Z.from_numpy(Z_all.astype(self._np_real))

    # ------------------------------------------------------------------ what tools read
    @property
    def specialized(self) -> list:
        """The specializations the current solver has compiled in."""
        s = self.solver.scheme
        return [name for name, on in (("flat", s.flat), ("wet", s.wet),
                                      ("fixed_dt", s.fixed_step)) if on] + (
            s.sources.labels() if s.sources is not None else [])

    @property
    def fields(self) -> FieldView:
        """The Taichi fields, for renderers (read only; write through ``set_state``)."""
        lat = self._lattice
        return FieldView(lat.h, lat.hu, lat.Z, self.n, lat.G, self.domain[0], self.dx,
                         self.z_datum, self)

    @property
    def parts(self) -> SolverParts:
        """The current solver's lattice, operator and stepper (instrumentation, read only)."""
        return SolverParts(self._lattice, self.solver.op, self.solver.stepper, self)

    @property
    def field_bytes(self) -> int:
        """Bytes of the scene's particle fields (state, topography, stage buffers, halos)."""
        return self._lattice.bytes

    @property
    def t(self) -> float:
        return float(self._lattice.t[None])

    @property
    def dt(self) -> float:
        """The last step taken (or the next to try after a rejection)."""
        return float(self._lattice.dt[None])

    @property
    def steps(self) -> int:
        """Accepted steps since the start (``reset`` zeroes it)."""
        return int(self._lattice.steps[None])

    @property
    def rejections(self) -> int:
        """Step attempts thrown away because an intermediate stage broke the positivity bound."""
        return int(self._lattice.rejections[None])

    @property
    def clipped_mass(self) -> float:
        """Mass added by clipping ``h < 0`` to 0 (``sum dx * (-h)``): 0 under the CFL bound."""
        return float(self._lattice.clipped_mass[None]) * self.dx

    @property
    def wave_speed(self) -> float:
        """``max |u| + sqrt(g H)`` seen by the last stage (adaptive dt), or of the state."""
        return float(self._lattice.lam[None])

    @property
    def cfl(self) -> float:
        return float(self._lattice.cfl[None])

    @cfl.setter
    def cfl(self, value):
        self._lattice.cfl[None] = finite_number("cfl", value, low=0.0, high=1.0)

    @property
    def max_retries(self) -> int:
        return int(self._lattice.max_retries[None])

    @max_retries.setter
    def max_retries(self, value):
        self._lattice.max_retries[None] = integer("max_retries", value, low=0, high=1 << 20)

    def dt_bound(self) -> float:
        """The positivity bound ``1 / (lambda_max * abs_sum)`` for the current state."""
        self.solver.refresh_speed()
        lam = max(float(self._lattice.lam[None]), float(self._lattice.lam_floor[None]))
        return math.inf if lam <= 0.0 else 1.0 / (lam * self.solver.scheme.abs_sum)

    # ------------------------------------------------------------------ state
    def reset(self):
        """Back to the initial state at t = 0 (the far field and the mass balance start over)."""
        lat = self._lattice
        lat.clear_run_state()
        self._added = 0.0
        self.set_state(*self._initial, far_field=True)
        self._added = 0.0
        self.initial_mass = self.mass()
        if self._sources[0] is not None:
            self.solver.source_fields.clear()
        if getattr(self, "_window", None) is not None:
            self._ensure_window(0.0)

    def source_volumes(self) -> dict:
        """Water added by rain and removed by infiltration since ``reset``, summed in the
        kernel stage by stage: ``mass = initial + rain - infiltration`` (to round-off, plus
        ``clipped_mass``)."""
        if self._sources[0] is None:
            return {"rain": 0.0, "infiltration": 0.0}
        rain, infil = self.solver.source_fields.volumes(self.dx)
        return {"rain": rain, "infiltration": infil}

    def set_state(self, h, hu, *, far_field=False):
        """Overwrite ``h`` and ``hu`` (arrays of length n, user units); time is kept. Leaves the
        wet-only path if a particle is (nearly) dry. The change of mass counts as water added by
        hand (``mass_balance()["added"]``). ``far_field=True`` also makes the new edge states
        the far field of the transmissive ends (``far_field``); by default it is kept."""
        h = profile("h", h, self.x, nonnegative=True, limit=magnitude_limit(self.g, self.options.dtype))
        hu = profile("hu", hu, self.x, limit=magnitude_limit(self.g, self.options.dtype))
        before = self.mass() if hasattr(self, "_added") else 0.0
        G = self._lattice.G
        pad = np.zeros(self.n + 2 * G, dtype=self._np_real)
        pad[G:G + self.n] = h
        self._lattice.h.from_numpy(pad.copy())
        pad[G:G + self.n] = np.where(h > 0.0, hu, 0.0)
        self._lattice.hu.from_numpy(pad)
        if self.solver.scheme.wet and float(h.min()) <= self._thresholds["shore_depth"]:
            self._switch(wet=False)
        self.solver.refresh_speed()
        if far_field:
            self.set_far_field()
        self._added = getattr(self, "_added", 0.0) + self.mass() - before

    @property
    def far_field(self) -> dict:
        """The far field ``(h, hu)`` each transmissive end opens onto (docs/open_boundaries.md
        §2): its incoming characteristic is taken from this state while the end is subcritical.
        It is the edge particle's state of the initial state (``reset``, ``set_topography``) and
        stays so through ``set_state`` unless that is called with ``far_field=True``, or set
        here with ``set_far_field``."""
        lat = self._lattice
        return {"left": (float(lat.bc_far_h_left[None]), float(lat.bc_far_hu_left[None])),
                "right": (float(lat.bc_far_h_right[None]), float(lat.bc_far_hu_right[None]))}

    def set_far_field(self, left=None, right=None):
        """Set the far field of each side (``(h, hu)``, user units; None: the current edge state)."""
        lat = self._lattice
        h, hu = self._interior(lat.h), self._interior(lat.hu)
        for name, value, edge in (("left", left, 0), ("right", right, -1)):
            hf, huf = (h[edge], hu[edge]) if value is None else value
            hf = finite_number(f"far field ({name}) h", hf, low=0.0, low_open=False)
            huf = finite_number(f"far field ({name}) hu", huf)
            getattr(lat, f"bc_far_h_{name}")[None] = hf
            getattr(lat, f"bc_far_hu_{name}")[None] = huf

    def set_topography(self, topography, *, h=None, hu=None):
        """New topography (a number, callable of x or array; user's datum). The state keeps
        ``h`` and ``hu`` unless given (e.g. to keep a lake's free surface: ``h = H0 - Z``); the
        initial state for ``reset`` becomes the given one."""
        Z = profile("topography", topography, self.x, limit=magnitude_limit(self.g, self.options.dtype))
        current = self.state()
        h = current["h"] if h is None else h
        hu = current["hu"] if hu is None else hu
        self._Z_user, self.z_datum = Z, self._datum(Z)
        scheme = self.solver.scheme
        self._lattice.lam_floor[None] = self._lam_floor()
        changes = {}
        if scheme.flat and not np.all(Z == Z[0]):
            changes["flat"] = False
        self._switch(**changes)
        self._write_topography()
        self.set_state(h, hu, far_field=True)
        self._initial = (self.state()["h"], self.state()["hu"])

    def _interior(self, field):
        G = self._lattice.G
        return field.to_numpy()[G:G + self.n].astype(np.float64)

    def state(self) -> dict:
        """``x, Z, h, hu`` (float64 arrays, Z in the user's datum), ``t`` and ``steps``."""
        lat = self._lattice
        return {"x": self.x.copy(), "Z": self._Z_user.copy(), "h": self._interior(lat.h),
                "hu": self._interior(lat.hu), "t": self.t, "steps": self.steps}

    def mass(self) -> float:
        """``sum_i omega_i h_i`` over the real particles."""
        return float(math.fsum(self._interior(self._lattice.h))) * self.dx

    def _mass_terms(self) -> dict:
        """Every amount of water that entered (+) or left (-) the domain since ``reset``, other
        than the moves between particles (which conserve mass to round-off). The one place a
        source term is added: a term is an in-kernel accumulator (like ``bc_in_*``) read here.
        ``clipped`` is the water added by clipping ``h < 0`` (0 under the CFL bound; summed
        over stages without their weights, so only approximately booked)."""
        lat, dx = self._lattice, self.dx
        terms = {}
        for side in ("left", "right"):
            terms[f"inflow_{side}"] = float(getattr(lat, f"bc_in_{side}")[None]) * dx
            terms[f"outflow_{side}"] = -float(getattr(lat, f"bc_out_{side}")[None]) * dx
        terms["added"] = self._added
        terms["clipped"] = self.clipped_mass
        volumes = self.source_volumes()
        terms["rain"] = volumes["rain"]
        terms["infiltration"] = -volumes["infiltration"]
        return terms

    def mass_balance(self) -> dict:
        """``initial + inflow - outflow + added (+ other terms) - now = residual``: the water
        through the open ends is booked in the kernels with the stages' weights, so the residual
        is round-off. Amounts are ``sum omega h`` (m^2 in 1D); ``relative`` is the residual over
        the largest of the initial mass, the mass now and the water that went through."""
        terms = self._mass_terms()
        now = self.mass()
        inflow = {s: terms[f"inflow_{s}"] for s in ("left", "right")}
        outflow = {s: -terms[f"outflow_{s}"] for s in ("left", "right")}
        residual = self.initial_mass + math.fsum(terms.values()) - now
        scale = max(self.initial_mass, now, sum(inflow.values()), sum(outflow.values()), 1e-300)
        return {"initial": self.initial_mass, "now": now,
                "inflow": sum(inflow.values()), "outflow": sum(outflow.values()),
                "inflow_by_side": inflow, "outflow_by_side": outflow,
                "net_boundary_inflow": sum(inflow.values()) - sum(outflow.values()),
                "added": terms["added"], "terms": terms, "residual": residual,
                "relative": abs(residual) / scale}

    def mass_drift(self) -> float:
        """``|mass - initial mass| / initial mass`` (absolute where the initial mass is 0)."""
        m0 = self.initial_mass
        return abs(self.mass() - m0) / (m0 if m0 > 0 else 1.0)

    # ------------------------------------------------------------------ time loop
    def run_to_steady(self, *, tol: float = 1e-8, t_max: float = 1e3, interval: float = 1.0):
        """Run until the state stops changing: ``max_i |h_i(t + tau) - h_i(t)| / tau`` and the
        same for ``hu`` are both below ``tol`` (checked every ``interval``), or until ``t_max``.
        Returns the last residual (a time-derivative estimate, units of h or hu per second)."""
        tol = finite_number("tol", tol, low=0.0)
        interval = finite_number("interval", interval, low=0.0)
        t_max = finite_number("t_max", t_max, low=self.t)
        residual = math.inf
        previous = self.state()
        while self.t < t_max and residual >= tol:
            t0 = self.t
            self.run(min(t0 + interval, t_max))
            current = self.state()
            tau = self.t - t0
            residual = max(np.max(np.abs(current["h"] - previous["h"])),
                           np.max(np.abs(current["hu"] - previous["hu"]))) / tau
            previous = current
        self.steady_residual = float(residual)
        return self.steady_residual

    def run(self, t_end: float, *, max_steps: int | None = None, callback=None, at=(),
            every=None) -> "Simulation":
        """Advance to exactly ``t_end`` (or until ``max_steps`` more steps); may be called again.

        ``callback(sim)`` is called at each time of ``at`` and every ``every`` time units up to
        ``t_end`` (the run lands exactly on each, shortening one step there) and at ``t_end``.
        A callback costs a return to Python (~0.1 ms) and a shortened step each time.
        """
        t_end = finite_number("t_end", t_end)
        if t_end < self.t:
            raise ValueError(f"t_end must be >= the current time {self.t}, got {t_end}")
        if max_steps is not None:
            max_steps = integer("max_steps", max_steps, low=0)
        if callback is None:
            if at or every is not None:
                raise ValueError("at and every need a callback")
            self._advance(t_end, math.inf if max_steps is None else max_steps)
            self._report_events()
            return self
        if not callable(callback):
            raise ValueError(f"callback must be callable, got {callback!r}")
        stops = {t_end}
        for t in at:
            stops.add(finite_number("at", t, low=self.t, low_open=False, high=t_end))
        if every is not None:
            every = finite_number("every", every, low=0.0)
            count = int((t_end - self.t) / every)
            if count > 10_000_000:
                raise ValueError(f"every={every} gives {count} callbacks up to t_end; at most 1e7")
            stops.update(self.t + k * every for k in range(1, count + 1))
        budget = math.inf if max_steps is None else max_steps
        for t in sorted(s for s in stops if s >= self.t):
            before = self.steps
            self._advance(t, budget)
            self._report_events()
            budget -= self.steps - before
            callback(self)
            if budget <= 0 and self.t < t_end:
                break
        return self

    def _advance(self, t_end: float, budget) -> "Simulation":
        solver = self.solver
        lat = self._lattice
        budget0 = budget
        if solver.scheme.fixed_step or self.options.dt is not None:
            bound = self.dt_bound()
            if self.options.dt > bound and self.t < t_end:
                raise ValueError(f"dt={self.options.dt:g} is above the positivity bound "
                                 f"{bound:.4g} for the current state (1 / (lambda_max * "
                                 f"sum c_k), lambda_max={float(lat.lam[None]):.4g}); lower dt or "
                                 f"leave it adaptive (dt=None)")
        if solver.scheme.wet:      # to redo this call on the general path if a particle dries
            if getattr(self, "_saved", None) is None:     # device arrays: no host round trip
                size = lat.n + 2 * lat.G
                self._saved = (ti.ndarray(lat.real, size), ti.ndarray(lat.real, size))
            solver.stepper.save_state(*self._saved)
            saved = (*self._saved,
                     {k: getattr(lat, k)[None] for k in lat.RUN_STATE},
                     self.solver.source_fields.vol.to_numpy() if self._sources[0] else None)
        chunk = 64
        while self.t < t_end and budget > 0:
            before, steps_before = self.t, self.steps
            rejections_before = self.rejections
            attempts = int(min(chunk, budget))
            self._ensure_window(self.t)
            t0 = time.perf_counter()
            if self.loop == "serial":
                solver.advance_serial(t_end, attempts)
            else:
                for _ in range(attempts):
                    if solver.step_parallel(t_end) >= t_end:
                        break
            # grow the chunk to ~0.05 s per round so Ctrl-C and callers stay responsive
            if time.perf_counter() - t0 < 0.05:
                chunk = min(chunk * 2, 1 << 20)
            budget -= self.steps - steps_before
            if solver.scheme.wet and lat.dried[None]:
                lat.dried[None] = 0
                self._switch(wet=False)
                self.solver.stepper.restore_state(saved[0], saved[1])
                for k, v in saved[2].items():
                    getattr(lat, k)[None] = v
                if saved[3] is not None:
                    self.solver.source_fields.vol.from_numpy(saved[3])
                return self._advance(t_end, budget0)
            if solver.scheme.fixed_step:
                solver.refresh_speed()      # no reduction each step: once a round for the check
            lam = float(lat.lam[None])
            if self.options.dt is not None and self.options.dt * lam * solver.scheme.abs_sum > 1.0:
                raise FloatingPointError(
                    f"near t={self.t:.6g} the fixed dt={self.options.dt:g} broke the positivity "
                    f"bound {1.0 / (lam * solver.scheme.abs_sum):.4g} (the flow sped up to "
                    f"lambda_max={lam:.4g}); lower dt or leave it adaptive (dt=None)")
            waited = False
            if lat.series_stall[None]:      # the next step needs more of a callable's samples
                lat.series_stall[None] = 0
                waited = True
                if self._window is not None and self.t < self._window * self._sample_dt + 1e-12 \
                        and self.t <= before:
                    raise ValueError(f"near t={self.t:.6g} a step (dt={self.dt:.3g}) is longer than "
                                     f"the {SERIES_WINDOW} samples of a callable boundary value "
                                     f"(sample_dt={self._sample_dt:.3g}); pass a "
                                     f"boundary.TimeSeries(key, func=f, sample_dt=...) with a "
                                     f"larger sample_dt")
                self._window_shift()
            # a round of only rejected attempts (each with a smaller dt) still makes progress
            stalled = self.t <= before and self.rejections == rejections_before and not waited
            if not (math.isfinite(lam) and math.isfinite(solver.total_depth())) or stalled:
                advice = (f"the fixed dt={self.options.dt:g} may be above the positivity bound; "
                          f"lower dt" if self.options.dt is not None else
                          "lower cfl or check the initial state")
                raise FloatingPointError(
                    f"the solution stopped being finite or advancing near t={self.t:.6g} "
                    f"(lambda_max={lam}); {advice}")
        return self
