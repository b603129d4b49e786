"""The user-facing ``Simulation``: one validated ``Scene``, a solver built from named parts on
the scene's fields, a run loop with callbacks, and the public surface every tool reads
(nothing else touches the solver)."""
from __future__ import annotations

import dataclasses
import math
import time
import weakref
from dataclasses import dataclass

import numpy as np
import taichi as ti

from ..boundaries.series import SERIES_WINDOW, CallableWindow, table_rows, write_tables
from ..boundaries.specs import EVENTS, warn_new_events
from ..boundaries.specs import PERIODIC
from ..discretization.lattice import SIDES
from ..discretization.particles import particles_for
from ..runtime import backend, memory
from ..runtime.crossover import loop_for
from ..runtime.pool import POOL
from ..validation import finite_number, integer, magnitude_limit, profile, shown
from . import mass as mass_book
from .callbacks import call_through, stops_of
from .options import check_cfl
from .scene import Scene, merge_options
from .solver import SolverParts, build, fields_shape, lattice_constants


@dataclass(frozen=True)
class FieldView:
    """The scene's Taichi fields for a renderer to read (never to write: ``set_state``).

    ``h``, ``hu``, ``Z`` (internal datum: add ``z_datum`` for the user's) hold the particles
    ``-ghosts .. n + ghosts - 1``; particle ``i`` sits at ``x0 + (i + 1/2) dx`` on the lattice,
    at ``x[i]`` on irregular particles (``x`` None on the lattice; ``dx`` is then the mean
    spacing). ``owner`` keeps the simulation (and so its fields) alive while the view is held."""
    h: object
    hu: object
    Z: object
    n: int
    ghosts: int
    x0: float
    dx: float
    z_datum: float
    owner: object
    x: object = None


class Simulation:
    """Shallow water with topography by the well-balanced SPH–FV hybrid scheme.

    Particles sit at ``x_i = a + (i + 1/2) dx``, ``dx = (b - a)/n`` (the uniform lattice,
    ``discretization.lattice``), or anywhere: ``positions`` (an increasing array inside the
    domain; ``n`` follows from it) or ``resolution`` (a density of ``x``, a callable or a table
    ``[(x, r), ...]``: ``n`` particles with spacing proportional to ``1 / resolution``), on
    which the poster's operator runs with its quadrature weights (``discretization.particles``,
    ``weights``). ``topography``, ``h0`` and ``hu0`` are each a number, a
    callable of ``x`` or an array of length ``n``. ``bc`` is one boundary spec or
    ``(left, right)`` (``boundaries.specs``; values may be time series, ``bc_base`` the folder
    a CSV table path is read from). The scheme, time loop and backend are ``Options``: pass
    ``options=Options(...)`` or the same names as keywords (``order=1, flux="rusanov"``...).
    ``source``: an optional pointwise source term, a ``ti.func (i, h, u, H) -> (dh/dt,
    dhu/dt)`` compiled into the rates; it may read the caller's own fields at particle ``i``.
    ``friction`` (``{"manning": n}``, ``{"darcy": f}``, ``{"chezy": C}``, ``{"linear": tau}``),
    ``rain`` and ``infiltration``: source terms solved in the stage update (``sources``,
    docs/friction.md); ``source_volumes()`` gives the rain and infiltration volumes.

    With adaptive ``dt`` a step whose intermediate stage breaks the positivity bound is redone
    with a smaller ``dt`` (``rejections`` counts them); a fixed ``dt`` above the bound for the
    current state is refused. What the scene does not need is compiled away (``specialized``).
    """

    def __init__(self, domain=(0.0, 1.0), n=None, *, positions=None, resolution=None,
                 topography=0.0, h0=1.0, hu0=0.0,
                 bc="wall", source=None, friction=None, rain=None, infiltration=None,
                 options=None, bc_base=None, **option_values):
        # ---- validate everything before touching Taichi: nothing is half-built on error
        options = merge_options(options, option_values)
        lattice = particles_for(domain, n, positions, resolution, options.kernel, options.kappa,
                                options.order)
        memory.check_fits(f"n={lattice.n}", lattice.n * memory.PARTICLE_BYTES, hint="n")
        scene = Scene.build(lattice, options, topography=topography, h0=h0, hu0=hu0, bc=bc,
                            source=source, friction=friction, rain=rain,
                            infiltration=infiltration, bc_base=bc_base)
        scene.warn_unstable()
        self.scene, self.lattice, self.options = scene, lattice, options
        self.integrator = scene.integrator
        self.domain, self.n, self.dx, self.g = lattice.domain, lattice.n, lattice.dx, options.g
        self.gradient = lattice.gradient
        self.x = lattice.x
        self.bc = scene.bc
        self._series = scene.series
        self._Z_user = scene.Z
        self.z_datum = scene.datum()      # internal Z = Z - z_datum >= 0 keeps H > 0 where wet
        self._initial = (scene.h.copy(), scene.hu.copy())
        self.backend = backend.init(options.arch)
        gpu = backend.is_gpu(self.backend)
        self.assembly = ("particle" if gpu else "window") if options.assembly == "auto" else options.assembly
        self.loop = loop_for(self.n, gpu, options.loop)
        self._np_real = np.float64 if options.dtype == "f64" else np.float32
        real = {"f64": ti.f64, "f32": ti.f32}[options.dtype]
        choices = scene.choices(self.assembly, real)
        self._fields = POOL.acquire(**fields_shape(choices, self.n, options.dtype,
                                                   table_rows(self._series)))
        weakref.finalize(self, POOL.release, self._fields)
        self.solver = build(self._fields, choices)
        fld = self._fields
        fld.count[None] = self.n
        self.weights = self._write_particles()
        fld.coefficients.from_numpy(np.array(lattice.coefficients, dtype=np.float64))
        for name, value in lattice_constants(choices, lattice.coefficients, fld.real).items():
            getattr(fld, name)[None] = value
        fld.cfl[None] = options.cfl
        fld.dt_given[None] = 0.0 if options.dt is None else options.dt
        fld.max_retries[None] = options.max_retries
        self._thresholds = scene.thresholds(fld.real)
        for name, value in self._thresholds.items():
            getattr(fld, name)[None] = value
        fld.lam_floor[None] = self._lam_floor(self._Z_user)
        self._write_topography()
        if scene.sources.spec is not None:
            self.solver.write_sources(scene.sources.friction, scene.sources.rain,
                                      scene.sources.infiltration)
        self._window = None
        self._reported = set()
        self._running = False
        write_tables(fld, self._series)
        self.reset()
        if any(s.is_callable for s in self._series.values()):
            # the grid of a callable: the first step's dt unless given (series.TimeSeries);
            # half of it for MUSCL–Hancock, which reads the boundary between its steps' ends
            bound = self.dt_bound()
            spacing = float(self.weights.min()) if lattice.irregular else self.dx
            guess = (options.cfl * bound if math.isfinite(bound)
                     else spacing / math.sqrt(options.g * scene.h_scale) / self._bound_sum)
            if self.choices.predicted:
                guess *= 0.5
            given = [s.sample_dt for s in self._series.values() if s.is_callable and s.sample_dt]
            self._window = CallableWindow(fld, self._series,
                                          float(min(given)) if given else float(guess))
            self._window.ensure(0.0, self.dt)

    @property
    def _sample_dt(self):
        """The grid step of the callable boundary values (None without one)."""
        return None if self._window is None else self._window.sample_dt

    def _report_events(self):
        """Warn once per side and event about a spec the flow's regime did not let hold."""
        warn_new_events(self.bc_events, self._reported, stacklevel=4)

    @property
    def bc_events(self) -> list:
        """``(side, text)`` of every boundary event since ``reset`` (``boundaries.specs.EVENTS``)."""
        out = []
        for side in SIDES:
            bits = int(self._fields.side("bc_events", side)[None])
            out += [(side, text) for bit, text in EVENTS.items() if bits & bit]
        return out

    @property
    def bc_labels(self) -> list:
        """Each side's spec as written, time series included (for results files)."""
        out = []
        for name, spec in zip(SIDES, self.bc):
            label = spec.label
            if isinstance(label, dict):
                label = {k: (self._series[(name, k)].label if v == "series" else v)
                         for k, v in label.items()}
            out.append(label)
        return out

    def _switch(self, **changes):
        """Rebuild the solver with other specializations; the fields (and state) stay."""
        self.solver = build(self._fields, dataclasses.replace(self.choices, **changes))

    def _write_particles(self) -> np.ndarray:
        """Irregular particles: their positions, weights ``omega_i`` and step-bound scales
        into the fields (ghosts mirrored, or periodic); returns the real particles' weights
        (``dx`` each on the lattice)."""
        lattice, fld = self.lattice, self._fields
        if not lattice.irregular:
            return np.full(self.n, self.dx)
        G = fld.G
        x_all, w_all, scale = lattice.kernel_arrays(G, self.bc[0].kind == PERIODIC)
        fld.x.from_numpy(fld.padded(x_all, np.float64))
        fld.weight.from_numpy(fld.padded(w_all, self._np_real))
        fld.speed_scale.from_numpy(fld.padded(scale, self._np_real))
        self._speed_scale = float(scale.max())
        return w_all[G:G + self.n].copy()

    @property
    def _volume_unit(self) -> float:
        """What the kernels' booked depths are multiplied by on the host: ``dx`` on the
        lattice; 1 on irregular particles, whose kernels book volumes."""
        return 1.0 if self.lattice.irregular else self.dx

    def _lam_floor(self, Z) -> float:
        floor = self.scene.lam_floor(Z, self.scene.datum(Z))
        return floor * self._speed_scale if self.lattice.irregular else floor

    def _write_topography(self):
        Z_all = self.scene.ghost_bed(self._Z_user, self.z_datum, self.choices.ghost_width)
        self._fields.Z.from_numpy(self._fields.padded(Z_all, self._np_real))

    # ------------------------------------------------------------------ what tools read
    @property
    def specialized(self) -> list:
        """The specializations the current solver has compiled in."""
        c = self.choices
        return [name for name, on in (("flat", c.flat), ("wet", c.wet),
                                      ("fixed_dt", c.fixed_step)) if on] + (
            c.sources.labels() if c.sources is not None else [])

    @property
    def fields(self) -> FieldView:
        """The Taichi fields, for renderers (read only; write through ``set_state``)."""
        fld = self._fields
        return FieldView(fld.h, fld.hu, fld.Z, self.n, fld.G, self.domain[0], self.dx,
                         self.z_datum, self, fld.x if self.lattice.irregular else None)

    @property
    def choices(self):
        """The compile-time choices of the current solver (``run.solver.Choices``; read only)."""
        return self.solver.choices

    @property
    def parts(self) -> SolverParts:
        """The current solver's fields, pair scheme and stepper (instrumentation, read only)."""
        return self.solver.parts(self)

    @property
    def field_bytes(self) -> int:
        """Bytes of the scene's particle fields (state, topography, stage buffers, halos)."""
        return self._fields.bytes

    @property
    def t(self) -> float:
        return float(self._fields.t[None])

    @property
    def dt(self) -> float:
        """The last step taken (or the next to try after a rejection)."""
        return float(self._fields.dt[None])

    @property
    def steps(self) -> int:
        """Accepted steps since the start (``reset`` zeroes it)."""
        return int(self._fields.steps[None])

    @property
    def rejections(self) -> int:
        """Step attempts thrown away because an intermediate stage broke the positivity bound."""
        return int(self._fields.rejections[None])

    @property
    def clipped_mass(self) -> float:
        """Mass added by clipping ``h < 0`` to 0 (``sum dx * (-h)``): 0 under the CFL bound."""
        return float(self._fields.clipped_mass[None]) * self._volume_unit

    @property
    def wave_speed(self) -> float:
        """``max |u| + sqrt(g H)`` seen by the last stage (adaptive dt), or of the state."""
        return float(self._fields.lam[None])

    @property
    def cfl(self) -> float:
        return float(self._fields.cfl[None])

    @cfl.setter
    def cfl(self, value):
        self._fields.cfl[None] = check_cfl(value, self.integrator)

    @property
    def max_retries(self) -> int:
        return int(self._fields.max_retries[None])

    @max_retries.setter
    def max_retries(self, value):
        self._fields.max_retries[None] = integer("max_retries", value, low=0, high=1 << 20)

    @property
    def _bound_sum(self) -> float:
        """The positivity bound's ``sum_k c_k`` (doubled where the solver's order needs it)."""
        return self.choices.bound_sum(self.lattice.coefficients)

    def dt_bound(self) -> float:
        """The positivity bound ``1 / (lambda_max * abs_sum)`` for the current state."""
        self.solver.refresh_speed()
        lam = max(float(self._fields.lam[None]), float(self._fields.lam_floor[None]))
        return math.inf if lam <= 0.0 else 1.0 / (lam * self._bound_sum)

    # ------------------------------------------------------------------ state
    def _not_running(self, what):
        if self._running:
            raise RuntimeError(f"{what} cannot be called while run() is running (from a callback)")

    def reset(self):
        """Back to the initial state at t = 0 (the far field and the mass balance start over)."""
        self._not_running("reset()")
        self._fields.clear_run_state()
        self._added = 0.0
        self.set_state(*self._initial, far_field=True)
        self._added = 0.0
        self.initial_mass = self.mass()
        self.solver.clear_sources()
        if self._window is not None:
            self._window.ensure(0.0, self.dt)

    def source_volumes(self) -> dict:
        """Water added by rain and removed by infiltration since ``reset``, summed in the
        kernel stage by stage: ``mass = initial + rain - infiltration`` (to round-off, plus
        ``clipped_mass``)."""
        rain, infil = self.solver.source_volumes(self._volume_unit)
        return {"rain": rain, "infiltration": infil}

    def set_state(self, h, hu, *, far_field=False):
        """Overwrite ``h`` and ``hu`` (arrays of length n, user units); time is kept. Leaves the
        wet-only path if a particle is (nearly) dry. The change of mass counts as water added by
        hand (``mass_balance()["added"]``). ``far_field=True`` also makes the new edge states
        the far field of the transmissive ends (``far_field``); by default it is kept."""
        self._not_running("set_state()")
        limit = magnitude_limit(self.g, self.options.dtype)
        h = profile("h", h, self.x, nonnegative=True, limit=limit)
        hu = profile("hu", hu, self.x, limit=limit)
        before = self.mass() if hasattr(self, "_added") else 0.0
        G = self._fields.G
        pad = np.zeros(self._fields.size + 2 * G, dtype=self._np_real)
        pad[G:G + self.n] = h
        self._fields.h.from_numpy(pad.copy())
        pad[G:G + self.n] = np.where(h > 0.0, hu, 0.0)
        self._fields.hu.from_numpy(pad)
        if self.choices.wet and float(h.min()) <= self._thresholds["shore_depth"]:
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
        fld = self._fields
        return {side: (float(fld.side("bc_far_h", side)[None]), float(fld.side("bc_far_hu", side)[None]))
                for side in SIDES}

    def set_far_field(self, left=None, right=None):
        """Set the far field of each side (``(h, hu)``, user units; None: the current edge state)."""
        fld = self._fields
        h, hu = self._interior(fld.h), self._interior(fld.hu)
        for name, value, edge in zip(SIDES, (left, right), (0, -1)):
            if value is None:
                hf, huf = h[edge], hu[edge]
            else:
                try:
                    if isinstance(value, (str, bytes, bytearray)):    # b"ab" unpacks to 97, 98
                        raise TypeError
                    hf, huf = value
                except (TypeError, ValueError):
                    raise ValueError(f"far field ({name}) must be a pair (h, hu), got {shown(value)}") from None
            hf = finite_number(f"far field ({name}) h", hf, low=0.0, low_open=False)
            huf = finite_number(f"far field ({name}) hu", huf)
            fld.side("bc_far_h", name)[None] = hf
            fld.side("bc_far_hu", name)[None] = huf

    def set_topography(self, topography, *, h=None, hu=None):
        """New topography (a number, callable of x or array; user's datum). The state keeps
        ``h`` and ``hu`` unless given (e.g. to keep a lake's free surface: ``h = H0 - Z``); the
        initial state for ``reset`` becomes the given one."""
        self._not_running("set_topography()")
        Z = profile("topography", topography, self.x, limit=magnitude_limit(self.g, self.options.dtype))
        current = self.state()
        h = current["h"] if h is None else h
        hu = current["hu"] if hu is None else hu
        self._Z_user, self.z_datum = Z, self.scene.datum(Z)
        self._fields.lam_floor[None] = self._lam_floor(Z)
        changes = {}
        if self.choices.flat and not np.all(Z == Z[0]):
            changes["flat"] = False
        self._switch(**changes)
        self._write_topography()
        self.set_state(h, hu, far_field=True)
        self._initial = (self.state()["h"], self.state()["hu"])

    def _interior(self, field):
        G = self._fields.G
        return field.to_numpy()[G:G + self.n].astype(np.float64)

    def state(self) -> dict:
        """``x, Z, h, hu`` (float64 arrays, Z in the user's datum), ``t`` and ``steps``."""
        fld = self._fields
        return {"x": self.x.copy(), "Z": self._Z_user.copy(), "h": self._interior(fld.h),
                "hu": self._interior(fld.hu), "t": self.t, "steps": self.steps}

    def mass(self) -> float:
        """``sum_i omega_i h_i`` over the real particles."""
        if self.lattice.irregular:
            return float(math.fsum(self.weights * self._interior(self._fields.h)))
        return self.lattice.mass(self._interior(self._fields.h))

    def mass_balance(self) -> dict:
        """The mass balance since ``reset`` (``run.mass.balance``): residual to round-off."""
        terms = mass_book.terms_of(lambda name: getattr(self._fields, name)[None], self._volume_unit,
                                   added=self._added, clipped=self.clipped_mass,
                                   volumes=self.source_volumes())
        return mass_book.balance(self.initial_mass, self.mass(), terms)

    def mass_drift(self) -> float:
        """``|mass - initial mass| / initial mass`` (absolute where the initial mass is 0)."""
        return mass_book.drift(self.mass(), self.initial_mass)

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
            every=None, callbacks=()) -> "Simulation":
        """Advance to exactly ``t_end`` (or until ``max_steps`` more steps); may be called again.

        ``callback(sim)`` is called at each time of ``at`` and every ``every`` time units up to
        ``t_end`` (the run lands exactly on each, shortening one step there) and at ``t_end``.
        ``callbacks``: objects called as ``cb(sim)`` at the times they name themselves
        (``run.callbacks``: their ``every`` and ``at``) and at ``t_end``. A callback costs a
        return to Python (~0.1 ms) and a shortened step each time. From inside a callback,
        ``run``, ``reset``, ``set_state`` and ``set_topography`` are refused.
        """
        self._not_running("run()")
        t_end = finite_number("t_end", t_end)
        if t_end < self.t:
            raise ValueError(f"t_end must be >= the current time {self.t}, got {t_end}")
        if max_steps is not None:
            max_steps = integer("max_steps", max_steps, low=0)
        calls = stops_of(self.t, t_end, callback=callback, at=at, every=every, callbacks=callbacks)
        budget = math.inf if max_steps is None else max_steps
        self._running = True
        try:
            if not calls:
                self._advance(t_end, budget)
                self._report_events()
                return self
            def advance(t, steps):
                before = self.steps
                self._advance(t, steps)
                self._report_events()
                return self.steps - before
            call_through(self, calls, t_end, budget, advance)
        finally:
            self._running = False
        return self

    def _advance(self, t_end: float, budget) -> "Simulation":
        solver = self.solver
        fld = self._fields
        budget0 = budget
        if self.choices.fixed_step or self.options.dt is not None:
            bound = self.dt_bound()
            if self.options.dt > bound and self.t < t_end:
                raise ValueError(f"dt={self.options.dt:g} is above the positivity bound "
                                 f"{bound:.4g} for the current state (1 / (lambda_max * "
                                 f"sum c_k), lambda_max={float(fld.lam[None]):.4g}); lower dt or "
                                 f"leave it adaptive (dt=None)")
        if self.choices.wet:      # to redo this call on the general path if a particle dries
            if getattr(self, "_saved", None) is None:     # device arrays: no host round trip
                size = fld.size + 2 * fld.G
                self._saved = (ti.ndarray(fld.real, size), ti.ndarray(fld.real, size))
            volumes = solver.save_state(*self._saved)
            saved = (*self._saved, fld.save_run_state(), volumes)
        chunk = 64
        while self.t < t_end and budget > 0:
            before, steps_before = self.t, self.steps
            rejections_before = self.rejections
            attempts = int(min(chunk, budget))
            if self._window is not None:
                self._window.ensure(self.t, self.dt)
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
            if self.choices.wet and fld.dried[None]:
                fld.dried[None] = 0
                self._switch(wet=False)
                self.solver.restore_state(saved[0], saved[1], saved[3])
                fld.restore_run_state(saved[2])
                return self._advance(t_end, budget0)
            if self.choices.fixed_step:
                solver.refresh_speed()      # no reduction each step: once a round for the check
            lam = float(fld.lam[None])
            if self.options.dt is not None and self.options.dt * lam * self._bound_sum > 1.0:
                raise FloatingPointError(
                    f"near t={self.t:.6g} the fixed dt={self.options.dt:g} broke the positivity "
                    f"bound {1.0 / (lam * self._bound_sum):.4g} (the flow sped up to "
                    f"lambda_max={lam:.4g}); lower dt or leave it adaptive (dt=None)")
            waited = False
            if fld.series_stall[None]:      # the next step needs more of a callable's samples
                fld.series_stall[None] = 0
                waited = True
                if self.t < self._window.starts_at() + 1e-12 and self.t <= before:
                    raise ValueError(f"near t={self.t:.6g} a step (dt={self.dt:.3g}) is longer than "
                                     f"the {SERIES_WINDOW} samples of a callable boundary value "
                                     f"(sample_dt={self._sample_dt:.3g}); pass a "
                                     f"boundaries.series.TimeSeries(key, func=f, sample_dt=...) "
                                     f"with a larger sample_dt")
                self._window.shift(self.t, self.dt)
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
