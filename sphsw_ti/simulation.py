"""The user-facing ``Simulation``: validated inputs, a solver built from named parts, a run loop."""
from __future__ import annotations

import math
import numbers
import time

import numpy as np

from . import boundary, runtime
from .fluxes import FLUXES
from .integrators import STAGE_WEIGHTS
from .limiters import LIMITERS
from .smoothing import KERNELS, lattice_gradient

DTYPES = ("f64", "f32")
LOOPS = ("auto", "serial", "parallel")
# Serial many-steps-per-launch beats per-step parallel launches below this size on the
# 2-core machine this was measured on (``sphsw bench`` measures it again); see run().
SERIAL_BELOW = 20_000
# What a scene may have compiled away (``specialize``); each gives the same bits as the general path.
SPECIALIZATIONS = ("flat", "wet", "fixed_dt")
# A scene starts as "cannot dry" (no wet/dry branches) when its shallowest particle holds at least
# this fraction of the deepest; should one still fall to the shore depth, ``run`` redoes the call
# on the general path, so this threshold only decides how likely that costly switch is.
WET_FRACTION = 1e-3


def _choice(name, value, allowed):
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name} must be one of {sorted(allowed)}, got {value!r}")
    return value


def _finite_number(name, value, *, low=None, low_open=True, high=None):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    value = float(value)
    if low is not None and (value <= low if low_open else value < low):
        raise ValueError(f"{name} must be {'>' if low_open else '>='} {low}, got {value!r}")
    if high is not None and value > high:
        raise ValueError(f"{name} must be <= {high}, got {value!r}")
    return value


def _specializations(specialize):
    """``True`` (all), ``False`` (none) or a collection of names from ``SPECIALIZATIONS``."""
    if specialize is True or specialize is False:
        return set(SPECIALIZATIONS) if specialize else set()
    if isinstance(specialize, str) or not hasattr(specialize, "__iter__"):
        raise ValueError(f"specialize must be True, False or a collection of {list(SPECIALIZATIONS)}, "
                         f"got {specialize!r}")
    names = set(specialize)
    unknown = names - set(SPECIALIZATIONS)
    if unknown:
        raise ValueError(f"specialize must name only {list(SPECIALIZATIONS)}, got {sorted(unknown)}")
    return names


def _profile(name, value, x, *, nonnegative=False):
    """A number, a callable of x, or an array of length n, as a finite float64 array."""
    if callable(value):
        try:
            arr = value(x.copy())
        except Exception as exc:  # a user callable failing is a bad parameter
            raise ValueError(f"{name}: calling it on the particle positions failed: {exc}") from exc
    else:
        arr = value
    try:
        arr = np.asarray(arr, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, a callable of x, or an array of length {x.size}") from None
    if arr.ndim == 0:
        arr = np.full(x.size, float(arr))
    if arr.shape != x.shape:
        raise ValueError(f"{name} must have length n={x.size}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite everywhere (found NaN or Inf)")
    if nonnegative and np.any(arr < 0.0):
        raise ValueError(f"{name} must be >= 0 everywhere (min {arr.min():.3g})")
    return arr


class Simulation:
    """Shallow water with topography by the well-balanced SPH–FV hybrid scheme.

    Particles sit at ``x_i = a + (i + 1/2) dx``, ``dx = (b - a)/n``. ``topography``, ``h0`` and
    ``hu0`` are each a number, a callable of ``x`` or an array of length ``n``. ``bc`` is one
    boundary spec or ``(left, right)`` (see ``sphsw_ti.boundary``). ``dt=None`` adapts the step
    to ``cfl`` (``dt * lambda_max * sum_k c_k = cfl``); a number fixes it. ``loop`` picks the
    time loop: ``"serial"`` (many steps per kernel launch), ``"parallel"`` (a launch a step,
    parallel loops) or ``"auto"``; both give the same numbers. ``order=1`` is the poster's
    scheme (with ``kappa=3``, ``integrator="euler"`` its prototype); ``order=2`` (default) adds
    a MUSCL reconstruction of ``(H, u, X)`` along each pair with ``limiter`` ``"mc"``,
    ``"minmod"`` or ``"van_albada"`` (smooth: use it to run a flow to steady state); with ``kappa=2`` (default) it measured the lowest error for the cost. ``cfl``
    is the fraction of each order's positivity bound: MUSCL's is half the first-order step.
    ``shore_walls=True`` (default) makes a pair whose dry member stands at or above the wet
    member's free surface a bank for both (no mass flux, the wet member's hydrostatic
    pressure), so the lake at rest with emerged topography is kept to round-off; ``False`` is
    the poster's scheme at shorelines. With adaptive ``dt`` a step whose intermediate stage
    breaks the positivity bound is redone with a smaller ``dt`` (``solver.rejections`` counts
    them); a fixed ``dt`` is used as given.
    ``specialize`` compiles away what the scene does not need, each giving the same numbers as
    the general path: ``"flat"`` (constant topography: no source), ``"wet"`` (every particle
    holds at least ``WET_FRACTION`` of the deepest: no wet/dry branches; if one still dries,
    ``run`` redoes that call on the general path) and ``"fixed_dt"`` (``dt`` given: no
    wave-speed reduction each step). ``True`` allows all, ``False`` none, or name a subset.
    ``pairs_once=False`` evaluates every pair from both of its particles instead of once (same
    numbers, twice the flux work).
    """

    def __init__(self, domain=(0.0, 1.0), n=400, *, topography=0.0, h0=1.0, hu0=0.0,
                 bc="wall", flux="hll", kernel="bell", kappa=2.0, cfl=0.9,
                 integrator="ssprk2", arch="cpu", dtype="f64", g=9.81, dt=None, loop="auto",
                 specialize=True, order=2, limiter="mc", shore_walls=True, pairs_once=True):
        # ---- validate everything before touching Taichi: nothing is half-built on error
        try:
            a, b = domain
        except (TypeError, ValueError):
            raise ValueError(f"domain must be a pair (a, b), got {domain!r}") from None
        a = _finite_number("domain[0]", a)
        b = _finite_number("domain[1]", b)
        if not b > a:
            raise ValueError(f"domain must have b > a, got ({a}, {b})")
        _choice("flux", flux, FLUXES)
        _choice("kernel", kernel, KERNELS)
        _choice("integrator", integrator, STAGE_WEIGHTS)
        _choice("arch", arch, runtime.ARCHS)
        _choice("dtype", dtype, DTYPES)
        _choice("loop", loop, LOOPS)
        _choice("limiter", limiter, LIMITERS)
        if isinstance(order, bool) or order not in (1, 2):
            raise ValueError(f"order must be 1 (the poster's scheme) or 2 (MUSCL along pairs), got {order!r}")
        cfl = _finite_number("cfl", cfl, low=0.0, high=1.0)
        g = _finite_number("g", g, low=0.0)
        if dt is not None:
            dt = _finite_number("dt", dt, low=0.0)
        if isinstance(kappa, bool) or not isinstance(kappa, numbers.Real):
            raise ValueError(f"kappa must be a number in (1, 16], got {kappa!r}")
        allowed = _specializations(specialize)
        if isinstance(n, bool) or not isinstance(n, numbers.Integral):
            raise ValueError(f"n must be an integer, got {n!r}")
        n = int(n)
        gradient = lattice_gradient(kernel, kappa, (b - a) / max(n, 1))
        n_min = 2 * (gradient.reach + (order == 2)) + 2
        if not n_min <= n <= 200_000_000:
            raise ValueError(f"n must be in [{n_min}, 2e8] for kernel={kernel!r}, kappa={kappa} "
                             f"(the kernel reaches {gradient.reach} neighbours), got {n}")
        left, right = boundary.parse_bc(bc)
        dx = (b - a) / n
        x = a + (np.arange(n) + 0.5) * dx
        Z = _profile("topography", topography, x)
        h = _profile("h0", h0, x, nonnegative=True)
        hu = _profile("hu0", hu0, x)

        self.domain, self.n, self.dx, self.g = (a, b), n, dx, g
        self.options = dict(flux=flux, kernel=kernel, kappa=float(kappa), cfl=cfl,
                            integrator=integrator, order=order, limiter=limiter, arch=arch,
                            dtype=dtype, dt=dt, loop=loop,
                            bc=(left.label, right.label))
        self.gradient = gradient
        self.x = x
        self.z_datum = float(Z.min())      # internal Z = Z - z_datum >= 0 keeps H > 0 where wet
        self._Z_user = Z
        self._initial = (h.copy(), hu.copy())
        self.backend = runtime.init(arch)
        h_scale = float(h.max()) if h.max() > 0 else 1.0
        self._solver_args = dict(n=n, gradient=gradient, flux=flux, integrator=integrator,
                                 bc=(left, right), g=g, dtype=dtype, h_scale=h_scale,
                                 fixed_dt="fixed_dt" in allowed and dt is not None, order=order,
                                 limiter=limiter, shore_walls=bool(shore_walls),
                                 pairs_once=bool(pairs_once))
        self._np_real = np.float64 if dtype == "f64" else np.float32
        self.solver = None
        self._build_solver(flat="flat" in allowed and bool(np.all(Z == Z[0])),
                           wet="wet" in allowed and float(h.min()) >= WET_FRACTION * h_scale)
        self.solver.cfl[None] = cfl
        self.solver.fixed_dt[None] = 0.0 if dt is None else dt
        self.wall_time = 0.0
        self.reset()

    def _build_solver(self, *, flat, wet):
        """(Re)build the solver; a rebuild keeps the state fields (a renderer may hold them)."""
        from .solver import HybridSolver
        old = self.solver
        self.solver = HybridSolver(Z_internal=self._Z_user - self.z_datum, flat=flat, wet=wet,
                                   fields=None if old is None else (old.h, old.hu, old.Z),
                                   **self._solver_args)
        if old is not None:
            for name in old.RUN_STATE + old.SETTINGS:
                getattr(self.solver, name)[None] = getattr(old, name)[None]

    @property
    def specialized(self) -> list:
        """The specializations the current solver has compiled in."""
        sv = self.solver
        return [name for name, on in (("flat", sv.flat), ("wet", sv.wet),
                                      ("fixed_dt", sv.fixed_step)) if on]

    def state_modified(self, h=None):
        """Call after writing the solver's ``h``/``hu`` fields directly (as the viewer does):
        refreshes the wave speed and leaves the wet-only path if a particle became (nearly) dry.
        ``h``: the interior depths just written, if the caller has them (saves a read-back)."""
        if self.solver.wet and float((self._interior(self.solver.h) if h is None else h).min()) \
                <= self.solver.shore_depth:
            self._build_solver(flat=self.solver.flat, wet=False)
        self.solver.refresh_speed()

    # ------------------------------------------------------------------ state
    def reset(self):
        """Back to the initial state at t = 0."""
        self.set_state(*self._initial)
        self.solver.t[None] = 0.0
        self.solver.steps[None] = 0
        self.solver.clipped_mass[None] = 0.0
        self.solver.rejections[None] = 0
        self.initial_mass = self.mass()

    def set_state(self, h, hu):
        """Overwrite ``h`` and ``hu`` (arrays of length n, user units); time is kept."""
        h = _profile("h", h, self.x, nonnegative=True)
        hu = _profile("hu", hu, self.x)
        G = self.solver.G
        pad = np.zeros(self.n + 2 * G, dtype=self._np_real)
        pad[G:G + self.n] = h
        self.solver.h.from_numpy(pad.copy())
        pad[G:G + self.n] = np.where(h > 0.0, hu, 0.0)
        self.solver.hu.from_numpy(pad)
        self.state_modified(h)

    def _interior(self, field):
        G = self.solver.G
        return field.to_numpy()[G:G + self.n].astype(np.float64)

    def state(self) -> dict:
        """``x, Z, h, hu`` (float64 arrays, Z in the user's datum), ``t`` and ``steps``."""
        return {"x": self.x.copy(), "Z": self._Z_user.copy(), "h": self._interior(self.solver.h),
                "hu": self._interior(self.solver.hu), "t": float(self.solver.t[None]),
                "steps": int(self.solver.steps[None])}

    @property
    def t(self) -> float:
        return float(self.solver.t[None])

    @property
    def cfl(self) -> float:
        return float(self.solver.cfl[None])

    @cfl.setter
    def cfl(self, value):
        self.solver.cfl[None] = _finite_number("cfl", value, low=0.0, high=1.0)

    def mass(self) -> float:
        """``sum_i omega_i h_i`` over the real particles."""
        return float(math.fsum(self._interior(self.solver.h))) * self.dx

    def mass_drift(self) -> float:
        """``|mass - initial mass| / initial mass`` (absolute where the initial mass is 0)."""
        m0 = self.initial_mass
        return abs(self.mass() - m0) / (m0 if m0 > 0 else 1.0)

    # ------------------------------------------------------------------ time loop
    @property
    def loop(self) -> str:
        """The time loop ``run`` uses: the requested one, or the measured default for ``auto``."""
        if self.options["loop"] != "auto":
            return self.options["loop"]
        return "serial" if self.n < SERIAL_BELOW else "parallel"

    def run_to_steady(self, *, tol: float = 1e-8, t_max: float = 1e3, interval: float = 1.0):
        """Run until the state stops changing: ``max_i |h_i(t + tau) - h_i(t)| / tau`` and the
        same for ``hu`` are both below ``tol`` (checked every ``interval``), or until ``t_max``.
        Returns the last residual (a time-derivative estimate, units of h or hu per second)."""
        tol = _finite_number("tol", tol, low=0.0)
        interval = _finite_number("interval", interval, low=0.0)
        t_max = _finite_number("t_max", t_max, low=self.t)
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

    def run(self, t_end: float, *, max_steps: int | None = None) -> "Simulation":
        """Advance to exactly ``t_end`` (or until ``max_steps`` more steps); may be called again."""
        t_end = _finite_number("t_end", t_end)
        if t_end < self.t:
            raise ValueError(f"t_end must be >= the current time {self.t}, got {t_end}")
        budget = math.inf if max_steps is None else int(max_steps)
        solver, start = self.solver, time.perf_counter()
        if solver.wet:      # to redo this call on the general path if a particle dries
            saved = (solver.h.to_numpy(), solver.hu.to_numpy(),
                     {k: getattr(solver, k)[None] for k in solver.RUN_STATE})
        chunk = 64
        while self.t < t_end and budget > 0:
            before, steps_before = self.t, int(solver.steps[None])
            rejections_before = int(solver.rejections[None])
            attempts = int(min(chunk, budget))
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
            budget -= int(solver.steps[None]) - steps_before
            if solver.wet and solver.dried[None]:
                self._build_solver(flat=solver.flat, wet=False)
                self.solver.h.from_numpy(saved[0])
                self.solver.hu.from_numpy(saved[1])
                for k, v in saved[2].items():
                    getattr(self.solver, k)[None] = v
                self.wall_time += time.perf_counter() - start
                return self.run(t_end, max_steps=max_steps)
            if solver.fixed_step:
                solver.refresh_speed()      # no reduction each step: once a round for the check
            lam = float(solver.lam[None])
            # a round of only rejected attempts (each with a smaller dt) still makes progress
            stalled = self.t <= before and int(solver.rejections[None]) == rejections_before
            if not (math.isfinite(lam) and math.isfinite(solver.total_depth())) or stalled:
                raise FloatingPointError(
                    f"the solution stopped being finite or advancing near t={self.t:.6g} "
                    f"(lambda_max={lam}); lower cfl or check the initial state")
        self.wall_time += time.perf_counter() - start
        return self
