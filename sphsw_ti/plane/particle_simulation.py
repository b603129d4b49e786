"""``Simulation2D`` on particles anywhere (issue 24): ``Simulation2D(positions=...)`` or
``Simulation2D(resolution=f, n=(nx, ny))`` builds this (``Simulation2D.__new__``).

The pairs, their corrected vectors and the volumes are ``plane.particles.PlanePairs``'
(built once: the particles do not move), the kernels ``plane.particle_solver``'s; the run
loop, the step bound's film speed, the callbacks and the mass balance are the lattice's
(``Simulation2D``). Sides: walls and periodic (their images are pairs). Orders 1 and 2
(MUSCL along the pair), Euler / SSP-RK2 / SSP-RK3, HLL or Rusanov, friction, rain and
infiltration; obstacles (``mask``: solid particles, walls at their pairs,
``PlanePairs.build``); the view and the figures draw the particles' triangles. Not yet on
particles: open sides, MUSCL–Hancock, the diagonal option (the pairs are whatever the kernel
reaches).
"""
from __future__ import annotations

import math
import weakref

import numpy as np
import taichi as ti

from ..boundaries.specs import PERIODIC, WALL
from ..run.scene import Sources, check_bc_magnitudes, merge_options
from ..run.solver import Choices
from ..runtime import backend, memory
from ..scheme.base import depth_thresholds
from ..sources.terms import SourceTerms, fields_for
from ..stepping.integrators import STAGE_WEIGHTS, clip_weights, stage_times
from ..validation import finite_number, magnitude_limit, plane_profile
from .lattice import SIDES_2D
from .obstacles import mask_function, nearest_particle_function, solid_mask
from .particle_solver import PARTICLE_POOL, ParticleSolver, acquire_fields
from .particles import WALL_FOR_A, WALL_FOR_B, PlanePairs, particle_set
from .simulation import THIN, Simulation2D, parse_sides_series

# the kernel's support on particles anywhere, in units of the options' ``kappa``: at
# ``kappa = 2`` the pairs within ``3 d`` (13.6 a particle, against 5.7 within ``2 d``), where
# jittered particles' corrected pair vectors keep the volumes within 0.5 .. 2 of a cell and
# few vectors turn against their pair (within ``2 d``: volumes down to 0.03 of a cell)
PARTICLE_REACH = 1.5


def _box(domain) -> tuple:
    try:
        (x0, x1), (y0, y1) = domain
    except (TypeError, ValueError):
        raise ValueError(f"domain must be ((x0, x1), (y0, y1)), got {domain!r:.80}") from None
    x0, x1 = finite_number("domain x0", x0), finite_number("domain x1", x1)
    y0, y1 = finite_number("domain y0", y0), finite_number("domain y1", y1)
    if not (x1 > x0 and y1 > y0 and math.isfinite((x1 - x0) * (y1 - y0))):
        raise ValueError(f"domain must have x0 < x1, y0 < y1 and a finite area, got "
                         f"(({x0}, {x1}), ({y0}, {y1}))")
    return (x0, x1), (y0, y1)


class ParticleSimulation2D(Simulation2D):
    """A scene on particles anywhere in ``domain``: ``positions`` (an ``(N, 2)`` array,
    strictly inside, distinct) or ``resolution`` (a positive density of ``(x, y)``; ``n =
    (nx, ny)`` particles placed by it, ``plane.particles.place_by_resolution``). The other
    arguments as ``Simulation2D``'s (``mask``: the solid particles, ``obstacles.solid_mask``);
    ``state()`` gives ``(N,)`` arrays and ``volumes`` the particles' ``omega_i`` (``mass =
    sum omega_i h_i``)."""

    def __init__(self, domain=((0.0, 1.0), (0.0, 1.0)), n=(64, 64), *, positions=None,
                 resolution=None, topography=0.0, h0=1.0, hu0=0.0, hv0=0.0, bc="wall",
                 mask=None, friction=None, rain=None, infiltration=None, far_field=None,
                 diagonal=None, options=None, bc_base=None, **option_values):
        options = merge_options(options, option_values)
        if options.balance not in ("auto", "rest"):
            raise ValueError(f"balance={options.balance!r} is not built in the plane yet; "
                             f"use 'rest' (or 'auto', which is 'rest' here)")
        integrator = "ssprk2" if options.integrator == "auto" else options.integrator
        if integrator == "hancock":
            raise ValueError("integrator='hancock' is not built on particles anywhere yet; use "
                             "'ssprk2' (the default), 'ssprk3' or 'euler'")
        for name, value in (("far_field", far_field), ("diagonal", diagonal or None)):
            if value is not None:          # (diagonal = 0, the lattice's default, means none)
                raise ValueError(f"{name}= is not built on particles anywhere yet (walls and "
                                 f"periodic sides); leave it out or use the lattice (n=)")
        domain = _box(domain)
        self.bc, self._series = parse_sides_series(bc, base=bc_base)
        for side in SIDES_2D:
            if self.bc[side].kind not in (WALL, PERIODIC):
                raise ValueError(f"bc {side}: particles anywhere take walls and periodic sides "
                                 f"only yet, got {self.bc[side].kind!r}; open sides run on the "
                                 f"lattice (n=)")
        points = particle_set(domain, n, positions, resolution)
        count = points.shape[0]
        real_bytes = 8 if options.dtype == "f64" else 4
        memory.check_fits(f"{count} particles", count * (memory.PLANE_PARTICLE_BYTES
                                                         + 40 * real_bytes * 14), hint="n")
        periodic = (self.bc["left"].kind == PERIODIC, self.bc["bottom"].kind == PERIODIC)
        self.solid, solid_at = None, None
        if mask is not None:
            self.solid = solid_mask(mask, points[:, 0].copy(), points[:, 1].copy(), domain)
            solid_at = mask_function(mask, domain) or \
                nearest_particle_function(points, self.solid)
        self.pairs = PlanePairs.build(points, domain, periodic, options.kernel,
                                      PARTICLE_REACH * options.kappa, self.solid, solid_at)
        self.options, self.integrator, self.domain = options, integrator, domain
        self.diagonal = 0.0
        X, Y = points[:, 0].copy(), points[:, 1].copy()
        self.x, self.y = X, Y
        limit = magnitude_limit(options.g, options.dtype)
        check_bc_magnitudes([self.bc[side] for side in SIDES_2D], self._series, limit,
                            sides=SIDES_2D)
        Z = plane_profile("topography", topography, X, Y, limit=limit)
        h = plane_profile("h0", h0, X, Y, low=0.0, limit=limit)
        hu = plane_profile("hu0", hu0, X, Y, limit=limit)
        hv = plane_profile("hv0", hv0, X, Y, limit=limit)
        if self.solid is not None:
            h = np.where(self.solid, 0.0, h)        # an obstacle holds no water
        self.sources = Sources.parse((X, Y), options.g, friction=friction, rain=rain,
                                     infiltration=infiltration, limit=limit)
        self.shape = (count,)
        self.volumes = self.pairs.omega.copy()
        self._cell = 1.0                      # the depth sums are volumes (times omega_i)
        self.z_datum = float(Z.min())
        self._initial = (Z, h, np.where(h > 0, hu, 0.0), np.where(h > 0, hv, 0.0))
        self._far_is_edge, self._far = False, self._initial[1:]
        h_scale = float(h.max()) if h.max() > 0 else 1.0
        # ---- Taichi from here on
        backend.init(options.arch)
        self._np_real = np.float64 if options.dtype == "f64" else np.float32
        real = {"f64": ti.f64, "f32": ti.f32}[options.dtype]
        self._fields = fld = acquire_fields(count, self.pairs.count, options.dtype)
        weakref.finalize(self, PARTICLE_POOL.release, fld)
        fld.write_pairs(self.pairs, count, self.solid)
        self._G = 0
        choices = Choices.of(options.replace(integrator=integrator, balance="rest"),
                             integrator=integrator, assembly="particle", reach=1, bc=(),
                             flat=False, wet=False, fixed_step=options.dt is not None)
        spec = self.sources.spec
        self._source_fields = None if spec is None else fields_for(fld, spec.rain_steps)
        bound_factor = choices.bound_sum([1.0])
        key = (choices, spec, bound_factor)
        self._solver = fld.solvers.get(key)
        if self._solver is None:
            terms = None if spec is None else SourceTerms(fld, spec, self._source_fields,
                                                          STAGE_WEIGHTS[integrator])
            self._solver = fld.solvers[key] = ParticleSolver(fld, choices, bound_factor, terms)
        # each particle's sum |n_ij| over omega_i: what its step bound multiplies the speeds by
        size = np.hypot(self.pairs.n[:, 0], self.pairs.n[:, 1])     # over the pairs each lists
        sums = np.bincount(self.pairs.a, size * (self.pairs.wall != WALL_FOR_B), minlength=count) \
            + np.bincount(self.pairs.b, size * (self.pairs.wall != WALL_FOR_A), minlength=count)
        self._lam_floor, self._rain_depth = 0.0, 0.0
        if spec is not None and spec.rain:
            self._rain_depth = max(float(Z.max()) - self.z_datum, h_scale)
            self._lam_floor = math.sqrt(options.g * self._rain_depth) * bound_factor * \
                float(np.max(sums / self.volumes))
        eps = float(np.finfo(self._np_real).eps)
        for name, value in {**depth_thresholds(h_scale, real), "thin_depth": THIN * h_scale,
                            "xbar_tol": 64.0 * eps * float(sums.max())}.items():
            getattr(fld, name)[None] = value
        self._film_speed, self._running, self._bound_terms = 0.0, False, (0.0, 0.0)
        self._segments, self._profiles = {}, {}
        self._raise_film_speed(h, hu, hv, Z)
        self._weights = STAGE_WEIGHTS[integrator]
        self._stage_times = stage_times(self._weights)
        self._clip_weights = clip_weights(self._weights)
        self._negative = float(self._solver.scheme.negative_ratio * fld.shore_depth[None])
        self.reset()

    # ------------------------------------------------------------------ state
    def _write(self, name, values):
        field = getattr(self._fields, name)
        out = np.zeros(field.shape, dtype=self._np_real)
        out[:values.size] = values
        field.from_numpy(out)

    def reset(self):
        """Back to the initial state at ``t = 0``."""
        self._not_running("reset()")
        Z, h, hu, hv = self._initial
        for name, values in (("Z", Z - self.z_datum), ("h", h), ("hu", hu), ("hv", hv)):
            self._write(name, values)
        self._restart()

    def set_state(self, h, hu=0.0, hv=0.0):
        """Overwrite ``h``, ``hu``, ``hv`` (numbers, callables of ``(x, y)`` or ``(N,)``
        arrays); as ``Simulation2D.set_state``."""
        self._not_running("set_state()")
        limit = magnitude_limit(self.options.g, self.options.dtype)
        X, Y = self.x, self.y
        h = plane_profile("h", h, X, Y, low=0.0, limit=limit)
        if self.solid is not None:
            h = np.where(self.solid, 0.0, h)        # an obstacle holds no water
        hu = np.where(h > 0, plane_profile("hu", hu, X, Y, limit=limit), 0.0)
        hv = np.where(h > 0, plane_profile("hv", hv, X, Y, limit=limit), 0.0)
        before = self.mass()
        for name, values in (("h", h), ("hu", hu), ("hv", hv)):
            self._write(name, values)
        self._added += self.mass() - before
        self._raise_film_speed(h, hu, hv, self._initial[0])
        return self

    def _interior(self, field) -> np.ndarray:
        return field.to_numpy()[:self.shape[0]].astype(np.float64)

    def mass(self) -> float:
        """``sum_i omega_i h_i`` (``math.fsum``: exactly rounded)."""
        return math.fsum(self.volumes * self._interior(self._fields.h))

    @property
    def fields(self):
        """The particles' Taichi fields (``h``, ``hu``, ``hv``, ``Z`` as ``(N,)``: the view
        draws them)."""
        return self._fields


Simulation2D.particle_class = ParticleSimulation2D
