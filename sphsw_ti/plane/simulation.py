"""``Simulation2D``: a scene in the plane on the Cartesian lattice (issue 24, first piece).

The scheme is the 1D rest balance along each axis (``plane.solver``): first or second order
(MUSCL along the pair), HLL or Rusanov, Euler / SSP-RK2 / SSP-RK3, walls or periodic sides.
Sides: walls, periodic, or open by the 1D characteristic rules (``transmissive``, a
discharge, a height, constants). Friction, rain and infiltration by the 1D sources' code.
Side values: constants, in time (tables, CSV files, callables of ``t``) and along the side
(callables of ``(s, t)``: ``SideProfile``), on the whole side or a segment of it; what a
side's rule could not impose is warned about once (``bc_events``, as in 1D).
Integrators: Euler, SSP-RK2/3 and MUSCL–Hancock (``integrator="hancock"``: one stage from
members predicted to ``t + dt/2``, ``PlaneSolver._predicted_members``; not with sources yet).
Particles anywhere (``positions=``, ``resolution=``): ``plane.particle_simulation``.
Not yet: the moving and auto balances.
"""
from __future__ import annotations

import inspect
import math
import weakref
from dataclasses import dataclass, replace

import numpy as np
import taichi as ti

from ..boundaries.specs import EVENTS, PERIODIC, TRANSMISSIVE, WALL, _parse_side, warn_new_events
from ..run.callbacks import call_through, stops_of
from ..run.scene import Sources, check_bc_magnitudes, merge_options
from ..run.solver import Choices
from ..runtime import backend, memory
from ..scheme.base import depth_thresholds
from ..sources.terms import SourceTerms, fields_for
from ..boundaries.series import MAX_TABLE_ROWS, check_values
from ..stepping.integrators import STAGE_WEIGHTS, clip_weights, stage_times
from ..validation import (finite_number, integer, magnitude_limit, plane_profile, real_array,
                          shown, within_limit)
from .lattice import SIDES_2D, PlaneLattice
from .obstacles import solid_mask
from .solver import PLANE_POOL, PlaneSolver, cached_reals

DIAGONAL = 0.0      # the share of the diagonal pairs in the gradient (pair_directions)
THIN = 1e-3         # layers thinner than THIN times the scene's depth scale: the film bound


def pair_directions(lattice, diagonal) -> tuple:
    """The pair directions ``(di, dj, k, n_x, n_y)`` and their coefficients ``c_d``: the 1D
    lattice's pairs along each axis (``c_k`` of its spacing), and with ``diagonal = s > 0``
    the pairs to the four diagonal neighbours, ``d = (dx, +-dy)``, ``n = d / |d|``, with
    ``c_g = s |d| / (2 max(dx, dy)^2)``. The gradient stays consistent, ``sum_d c_d |d|
    n_d n_d^T = I``: the diagonals carry ``s dx^2 / max^2`` of the ``xx`` moment
    (``s dy^2 / max^2`` of ``yy``) and the axis coefficients the rest."""
    (ax, ay), (dx, dy) = lattice.axes, lattice.spacing
    length = math.hypot(dx, dy)
    c_g = diagonal * length / (2.0 * max(dx, dy) ** 2)
    share_x, share_y = 2.0 * c_g * dx * dx / length, 2.0 * c_g * dy * dy / length
    directions, coef = [], []
    for k, (cx, cy) in enumerate(zip(ax.coefficients, ay.coefficients), start=1):
        directions += [(1, 0, k, 1.0, 0.0), (0, 1, k, 0.0, 1.0)]
        coef += [cx * (1.0 - share_x) if share_x else cx, cy * (1.0 - share_y) if share_y else cy]
    if diagonal > 0.0:
        directions += [(1, 1, 1, dx / length, dy / length), (1, -1, 1, dx / length, -dy / length)]
        coef += [c_g, c_g]
    return tuple(directions), coef


def parse_sides(bc, *, base=None) -> dict:
    """``bc``: one spec for every side, or a dict ``{left, right, bottom, top}`` (missing sides:
    walls) -> ``{side: BoundarySpec}`` (``parse_sides_series`` for the values in time too)."""
    return parse_sides_series(bc, base=base)[0]


def parse_sides_series(bc, *, base=None) -> tuple:
    """``({side: BoundarySpec}, {(side, key): TimeSeries})``. A side is ``"wall"``,
    ``"periodic"`` (in pairs), ``"transmissive"``, ``{"discharge": q}``, ``{"height": h}`` or
    both (``q`` per unit width along +x on the left and right sides, +y on the bottom and
    top); each value a number or in time, as the 1D ends take it (``boundaries.series``: a
    table ``[(t, v), ...]``, a CSV file read from ``base``, a callable of ``t``), the same
    value all along the side, or with ``"segment": (a, b)`` on the particles whose coordinate
    along the side (``y`` on the left and right, ``x`` on the bottom and top) lies in
    ``[a, b]``, a wall elsewhere (an inflow through a gap, a breach, an outlet;
    ``{"transmissive": True, "segment": (a, b)}`` for an open gap). A value varying along
    the side is a callable of ``(s, t)`` (``SideProfile``; the spec then reads ``"series"``),
    or, as case files write it, ``"discharge_along"`` / ``"height_along"``: a table ``[(s,
    factor), ...]`` that scales the side's value (``q(s, t) = q(t) factor(s)``, linear in
    ``s``, held at its ends)."""
    if isinstance(bc, str) or (isinstance(bc, dict) and bc and set(bc) <= SIDE_KEYS):
        bc = {side: bc for side in SIDES_2D}
    if not isinstance(bc, dict):
        raise ValueError(f"bc must be a side spec or a dict of {list(SIDES_2D)}, got {shown(bc)}")
    unknown = sorted(set(bc) - set(SIDES_2D), key=str)
    if unknown:
        raise ValueError(f"bc: unknown side {unknown[0]!r}; allowed: {list(SIDES_2D)}")
    out, in_time = {}, {}
    for side in SIDES_2D:
        given = bc.get(side, "wall")
        segment = None
        if isinstance(given, dict) and "segment" in given:
            given = dict(given)
            segment = _segment(side, given.pop("segment"), given)
            if "transmissive" in given:          # {"transmissive": True, "segment": (a, b)}
                given = "transmissive"
        given, tables = _along_tables_of(side, given)
        if tables:        # value(t) times the table's factor(s): values along the side
            _, base_series = _parse_side(given, side, base)
            given = {**given, **{key: _along_product(key, base_series.get(key), given[key],
                                                     table) for key, table in tables.items()}}
        given, profiles = _profiles_of(given)
        spec, series = _parse_side(given, side, base)
        series.update({key: SideProfile(key, func) for key, func in profiles.items()})
        out[side] = spec if segment is None else replace(spec, segment=segment)
        in_time.update({(side, key): value for key, value in series.items()})
    for a, b in (("left", "right"), ("bottom", "top")):
        if (out[a].kind == PERIODIC) != (out[b].kind == PERIODIC):
            raise ValueError(f"bc: {a} and {b} must both be periodic or neither")
    return out, in_time


class SideProfile:
    """A side's discharge or height varying along it and in time: ``func(s, t)``, ``s`` the
    coordinates along the side (``y`` on the left and right, ``x`` on the bottom and top) of
    the particles its rule holds on (the segment's, or the whole side's), returning one value
    per particle or one for all (a tide whose phase runs along a coast, a river's inflow
    profile). Called on the host at every stage's time, as callables of ``t`` are; each value
    is checked as theirs are (finite, a height ``> 0``) and within the fluxes' range."""

    is_callable = True

    def __init__(self, key, func):
        self.key, self.func = key, func

    @property
    def label(self):
        return f"callable {getattr(self.func, '__name__', 'f')}(s, t)"

    def peak(self):
        """Not known ahead (a table's largest ``|value|``: ``TimeSeries.peak``)."""
        return None

    def at(self, s, t, where, limit) -> np.ndarray:
        """The values at the side's particles ``s`` and time ``t``, checked."""
        try:
            out = np.asarray(self.func(s.copy(), t), dtype=np.float64)
        except Exception as exc:
            raise ValueError(f"{where} {self.key}: calling it at t={t:g} failed: {exc}") from exc
        if out.ndim == 0:
            out = np.full(s.shape, float(out))
        if out.shape != s.shape:
            raise ValueError(f"{where} {self.key}: a callable of (s, t) must return one value or "
                             f"one per particle of the side ({s.size}), got shape {out.shape}")
        check_values(where, self.key, out, np.full(s.shape, t))
        within_limit(f"{where} {self.key}", float(np.abs(out).max()), limit, at=f" at t={t:g}")
        return out


def _takes_s_and_t(value) -> bool:
    """Whether ``value`` is a callable of two positional arguments ``(s, t)`` (a callable of
    ``t`` alone is a time series)."""
    if not callable(value) or hasattr(value, "times"):
        return False
    try:
        params = inspect.signature(value).parameters.values()
    except (TypeError, ValueError):
        return False
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    return len(positional) >= 2 and all(p.default is p.empty for p in positional[:2])


def _profiles_of(given) -> tuple:
    """``(given, {key: func})``: a side's callables of ``(s, t)`` taken out of its spec (a
    placeholder series of ``t`` takes their place, so the spec parses as a side with values
    in time)."""
    if not isinstance(given, dict):
        return given, {}
    profiles = {key: v for key, v in given.items()
                if key in ("discharge", "height") and _takes_s_and_t(v)}
    if not profiles:
        return given, {}
    return {**given, **{key: _placeholder_in_time for key in profiles}}, profiles


SIDE_KEYS = {"discharge", "height", "segment", "transmissive", "discharge_along", "height_along"}


def _along_tables_of(side, given) -> tuple:
    """``(given, {key: (s, factor)})``: a side's tables ``discharge_along`` / ``height_along``
    (``[(s, factor), ...]``, ``s`` increasing along the side) taken out of its spec, each
    checked; its value (``discharge`` / ``height``) must be given beside it."""
    if not isinstance(given, dict):
        return given, {}
    tables = {}
    for key in ("discharge", "height"):
        name = f"{key}_along"
        if name not in given:
            continue
        if key not in given:
            raise ValueError(f"bc ({side}) {name} needs {key} beside it (the value it scales)")
        if _takes_s_and_t(given[key]):
            raise ValueError(f"bc ({side}) {name} cannot scale a {key} that is already a "
                             f"callable of (s, t)")
        what = "a table [(s, factor), ...]"
        rows = len(given[name]) if hasattr(given[name], "__len__") else 0
        if rows > MAX_TABLE_ROWS:
            raise ValueError(f"bc ({side}) {name}: a table may have at most {MAX_TABLE_ROWS} "
                             f"rows, got {rows}")
        table = real_array(f"bc ({side}) {name}", given[name], what)
        if table.ndim != 2 or table.shape[1] != 2 or len(table) < 1:
            raise ValueError(f"bc ({side}) {name} must be {what}, got {shown(given[name])}")
        if not np.isfinite(table).all() or (np.diff(table[:, 0]) <= 0).any():
            raise ValueError(f"bc ({side}) {name} must hold finite numbers with s increasing, "
                             f"got {shown(given[name])}")
        if key == "height" and (table[:, 1] <= 0).any():
            raise ValueError(f"bc ({side}) {name} factors must be > 0 (a height stays > 0)")
        tables[key] = (table[:, 0].copy(), table[:, 1].copy())
    if not tables:
        return given, {}
    return {k: v for k, v in given.items() if not k.endswith("_along")}, tables


def _along_product(key, series, constant, table):
    """The callable of ``(s, t)`` a tabled side value is: its value at ``t`` (``series``, or
    the number ``constant``) times the table's factor at ``s`` (linear, held at its ends)."""
    s_table, factor = table

    def along_table(s, t):
        value = series(t) if series is not None else float(constant)
        return value * np.interp(s, s_table, factor)
    along_table.__name__ = f"{key}_along"
    return along_table


def _placeholder_in_time(t):
    return 1.0


def _segment(side, segment, rest) -> tuple:
    """``(a, b)``, ``a < b`` finite, of a side that has a discharge, a height or both, or is
    ``{"transmissive": True}``."""
    valued = isinstance(rest, dict) and rest and set(rest) <= SIDE_KEYS - {"segment",
                                                                         "transmissive"}
    if not (valued or rest == {"transmissive": True}):
        raise ValueError(f"bc ({side}) segment needs a discharge, a height or both on the side, "
                         f"or transmissive = true (the side is a wall beyond the segment); got "
                         f"{shown(rest)}")
    try:
        a, b = (float(v) for v in segment)
    except (TypeError, ValueError):
        raise ValueError(f"bc ({side}) segment must be a pair (a, b) of numbers along the side, "
                         f"got {shown(segment)}") from None
    if not (math.isfinite(a) and math.isfinite(b) and a < b):
        raise ValueError(f"bc ({side}) segment must be (a, b) with finite a < b, got {shown(segment)}")
    return (a, b)


def segment_range(side, segment, along) -> tuple:
    """The particles ``[lo, hi)`` of a side whose coordinate ``along`` (increasing) lies in the
    ``segment = (a, b)``; ``(0, len(along))`` for ``None``."""
    if segment is None:
        return 0, len(along)
    a, b = segment
    lo, hi = int(np.searchsorted(along, a, "left")), int(np.searchsorted(along, b, "right"))
    if lo >= hi:
        raise ValueError(f"bc ({side}) segment ({a:g}, {b:g}) holds no particle of the side: "
                         f"its particles lie at {along[0]:g} ... {along[-1]:g}, "
                         f"{along[1] - along[0]:g} apart")
    return lo, hi


@dataclass(frozen=True)
class PlaneFieldView:
    """The scene's Taichi fields for a renderer to read (never to write: ``set_state``):
    ``h``, ``hu``, ``hv``, ``Z`` (internal datum: add ``z_datum`` for the user's) over
    ``(-ghosts .. nx + ghosts - 1) x (-ghosts .. ny + ghosts - 1)``; ``owner`` keeps the
    simulation (and so its fields) alive while the view is held."""
    h: object
    hu: object
    hv: object
    Z: object
    ghosts: int
    z_datum: float
    owner: object


class Simulation2D:
    """A scene on ``domain = ((x0, x1), (y0, y1))`` with ``n = (nx, ny)`` particles.

    ``topography``, ``h0``, ``hu0``, ``hv0``: a number, a callable of ``(x, y)`` or an
    ``(nx, ny)`` array; ``far_field``: the state transmissive sides open onto (``h`` or
    ``(h, hu, hv)``, profiles; its values at the edge particles; default the initial state's:
    a transient that starts along a side keeps entering through it, so a scene whose sides lie
    in a still sea gives that sea), or ``"edge"``: each edge particle's current state, the
    ghost then its copy (zero-gradient extrapolation, Clawpack's ``extrap``: the scene
    continues unchanged beyond the side); ``mask``: the solid particles (obstacles: walls around them;
    ``obstacles.solid_mask``: a callable of ``(x, y)``, a boolean array or an image), their
    water removed; ``friction``, ``rain``, ``infiltration``: the 1D forms
    (``sources.specs``: ``{"manning": n}``..., a rain rate or table), their profiles of
    ``(x, y)``, friction on the discharge vector (``SourceTerms.apply_plane``); ``bc``: one side spec or ``{"left", "right", "bottom", "top"}``
    (``parse_sides_series``: constants or values in time, CSV files read from ``bc_base``);
    solver options as for ``Simulation`` (``Options``: ``order``, ``flux``,
    ``limiter``, ``integrator``, ``cfl``, ``dt``, ``banks``, ``kappa``, ``g``, ``dtype``...;
    ``balance`` and ``integrator`` ``"auto"`` are the rest balance and SSP-RK2 here,
    ``integrator="hancock"`` MUSCL–Hancock at order 2);
    ``diagonal``: the diagonal pairs' share of the gradient (``pair_directions``; 0: the
    axis pairs only).

    ``positions=`` (an ``(N, 2)`` array) or ``resolution=`` (a density of ``(x, y)``, ``n``
    particles placed by it) run the scene on particles anywhere instead
    (``plane.particle_simulation.ParticleSimulation2D``, whose arrays are ``(N,)``)."""

    particle_class = None    # ParticleSimulation2D: plane.particle_simulation sets it

    def __new__(cls, *args, positions=None, resolution=None, **kwargs):
        if cls is Simulation2D and (positions is not None or resolution is not None):
            return super().__new__(Simulation2D.particle_class)
        return super().__new__(cls)

    def __init__(self, domain=((0.0, 1.0), (0.0, 1.0)), n=(64, 64), *, topography=0.0, h0=1.0,
                 hu0=0.0, hv0=0.0, bc="wall", mask=None, friction=None, rain=None,
                 infiltration=None, far_field=None, diagonal=DIAGONAL, options=None,
                 bc_base=None, **option_values):
        options = merge_options(options, option_values)
        if options.balance not in ("auto", "rest"):
            raise ValueError(f"balance={options.balance!r} is not built in the plane yet; "
                             f"use 'rest' (or 'auto', which is 'rest' here)")
        integrator = "ssprk2" if options.integrator == "auto" else options.integrator
        lattice = PlaneLattice.build(domain, n, options.kernel, options.kappa, options.order)
        self.diagonal = finite_number("diagonal", diagonal, low=0.0, low_open=False, high=0.9)
        self.lattice, self.options, self.integrator = lattice, options, integrator
        self.bc, self._series = parse_sides_series(bc, base=bc_base)
        nx, ny = lattice.shape
        directions = 2 * lattice.reach + (2 if self.diagonal > 0.0 else 0)    # of the pairs
        steps = 2 + (2 if self.diagonal > 0.0 else 0)
        cached = cached_reals(options.order, directions, steps,
                              predicted=integrator == "hancock" and options.order == 2)
        real_bytes = 8 if options.dtype == "f64" else 4
        memory.check_fits(f"n=({nx}, {ny})",
                          nx * ny * (memory.PLANE_PARTICLE_BYTES + real_bytes * cached), hint="n")
        X, Y = lattice.grid()
        self.x, self.y = X, Y
        limit = magnitude_limit(options.g, options.dtype)     # as the 1D Scene's profiles
        check_bc_magnitudes([self.bc[side] for side in SIDES_2D], self._series, limit,
                            sides=SIDES_2D)
        Z = plane_profile("topography", topography, X, Y, limit=limit)
        h = plane_profile("h0", h0, X, Y, low=0.0, limit=limit)
        self.solid = None if mask is None else solid_mask(mask, X, Y, lattice.domain)
        if self.solid is not None:
            if lattice.reach != 1:
                raise ValueError(f"mask needs pairs to the nearest neighbours only (a kernel "
                                 f"reach of 1, kappa={options.kappa:g} reaches "
                                 f"{lattice.reach}); lower kappa or leave mask out")
            h = np.where(self.solid, 0.0, h)        # an obstacle holds no water
        hu = plane_profile("hu0", hu0, X, Y, limit=limit)
        hv = plane_profile("hv0", hv0, X, Y, limit=limit)
        self.sources = Sources.parse((X, Y), options.g, friction=friction, rain=rain,
                                     infiltration=infiltration, limit=limit)
        self.shape, self.dx, self.dy = lattice.shape, *lattice.spacing
        self._cell = self.dx * self.dy       # what a depth sum is multiplied by: a volume
        self.z_datum = float(Z.min())          # X = h / H needs H = h + Z >= 0: Z shifted
        self._initial = (Z, h, np.where(h > 0, hu, 0.0), np.where(h > 0, hv, 0.0))
        self._far_is_edge = isinstance(far_field, str) and far_field == "edge"
        self._far = self._initial[1:] if far_field is None or self._far_is_edge else \
            self._far_field(far_field, X, Y, limit)
        h_scale = float(h.max()) if h.max() > 0 else 1.0
        # ---- Taichi from here on
        backend.init(options.arch)
        real = {"f64": ti.f64, "f32": ti.f32}[options.dtype]
        self._np_real = np.float64 if options.dtype == "f64" else np.float32
        G, K = lattice.ghost_width(options.order), lattice.reach
        self._G = G
        # a tree of the same shape a dropped scene left, with the solvers compiled on it
        self._fields = fld = PLANE_POOL.acquire(shape=lattice.shape, G=G, dtype=options.dtype,
                                                directions=directions)
        weakref.finalize(self, PLANE_POOL.release, fld)
        choices = Choices.of(options.replace(integrator=integrator, balance="rest"),
                             integrator=integrator, assembly="particle", reach=K, bc=(),
                             flat=False, wet=False, fixed_step=options.dt is not None)
        pairs, coef = pair_directions(lattice, self.diagonal)
        spec = self.sources.spec
        self._source_fields = None if spec is None else fields_for(fld, spec.rain_steps)
        bound_factor = choices.bound_sum([1.0])
        specs = tuple(self.bc[side] for side in SIDES_2D)
        # the particles [lo, hi) of each side its open rule holds on (a wall beyond)
        self._segments = {side: segment_range(side, self.bc[side].segment,
                                              Y[0, :] if side in ("left", "right") else X[:, 0])
                          for side in SIDES_2D}
        segments = tuple(self._segments[side] for side in SIDES_2D)
        # values along a side: each profile's particles' coordinates, the host's copy of the
        # fields the ghosts read them from
        self._limit = limit
        coords = {side: (Y[0, :] if side in ("left", "right") else X[:, 0])
                  [slice(*self._segments[side])] for side in SIDES_2D}
        self._profiles = {(side, key): (SIDES_2D.index(side), *self._segments[side], coords[side])
                          for (side, key), series in self._series.items()
                          if isinstance(series, SideProfile)}
        along = tuple(tuple((side, key) in self._profiles for key in ("discharge", "height"))
                      for side in SIDES_2D)
        self._along_values = {key: np.zeros(fld.side_q_along.shape)
                              for key in ("discharge", "height")}
        key = (choices, specs, segments, pairs, bound_factor, spec, self.solid is not None,
               self._far_is_edge, along)
        self._solver = fld.solvers.get(key)
        if self._solver is None:
            terms = None if spec is None else SourceTerms(fld, spec, self._source_fields,
                                                          STAGE_WEIGHTS[integrator])
            self._solver = fld.solvers[key] = PlaneSolver(
                fld, choices, specs, pairs, bound_factor, terms, segments=segments,
                obstacles=self.solid is not None, far_is_edge=self._far_is_edge, along=along)
        solid = np.zeros(lattice.shape) if self.solid is None else self.solid.astype(float)
        fld.solid.from_numpy(self._padded(solid).astype(np.uint8))
        # rain on a dry, still scene: the step of a lake as deep as the relief or the water
        # scale (the 1D ``ghosts.step_floor``), else nothing would bound it
        self._lam_floor, self._rain_depth = 0.0, 0.0
        if spec is not None and spec.rain:
            self._rain_depth = max(float(Z.max()) - self.z_datum, h_scale)
            self._lam_floor = math.sqrt(options.g * self._rain_depth) * bound_factor * sum(coef)
        fld.coef.from_numpy(np.array(coef, dtype=np.float64))
        eps = float(np.finfo(self._np_real).eps)
        for name, value in {**depth_thresholds(h_scale, real), "thin_depth": THIN * h_scale,
                            "xbar_tol": 64.0 * eps * sum(coef)}.items():
            getattr(fld, name)[None] = value
        self._film_speed, self._running, self._bound_terms = 0.0, False, (0.0, 0.0)
        self._raise_film_speed(h, hu, hv, Z)
        self._weights = STAGE_WEIGHTS[integrator]
        self._stage_times = stage_times(self._weights)
        self._clip_weights = clip_weights(self._weights)
        # MUSCL–Hancock: dt / 2dx and dt / 2dy per unit dt (the 1D ``half_inv_dx`` of each
        # axis), the depth below which a predicted attempt is redone
        self._half_inv = tuple(0.5 * sum(k * c for k, c in enumerate(axis.coefficients, start=1))
                               for axis in lattice.axes)
        self._negative = float(self._solver.scheme.negative_ratio * fld.shore_depth[None])
        self.reset()

    # ------------------------------------------------------------------ state
    def _padded(self, arr, sign=(1.0, 1.0)):
        """``arr`` (nx, ny) with ``G`` ghosts a side: mirrored at walls (times ``sign`` per axis),
        wrapped on periodic axes, the edge's values at open sides (on an open segment's
        particles, ``self._segments``; mirrored beyond it); corners as the axes give them (x
        first)."""
        G = self._G
        out = np.asarray(arr, dtype=np.float64)
        for axis, (lo, hi) in enumerate((("left", "right"), ("bottom", "top"))):
            out = np.moveaxis(out, axis, 0)
            parts = []
            for side, block in ((lo, out[:G][::-1]), (hi, out[-G:][::-1])):
                kind = self.bc[side].kind
                if kind == PERIODIC:
                    block = out[-G:] if side == lo else out[:G]
                elif kind == WALL:
                    block = sign[axis] * block
                else:
                    edge = np.repeat(out[:1] if side == lo else out[-1:], G, axis=0)
                    a, b = self._segments[side]
                    if (a, b) != (0, self.shape[1 - axis]):     # lines along x padded by then
                        block = sign[axis] * block
                        shift = 0 if axis == 0 else G
                        block[:, a + shift:b + shift] = edge[:, a + shift:b + shift]
                    else:
                        block = edge
                parts.append(block)
            out = np.moveaxis(np.concatenate([parts[0], out, parts[1]]), 0, axis)
        return out.astype(self._np_real)

    def _raise_film_speed(self, h, hu, hv, Z):
        """``film_speed``, the fastest a film may run: ``max |u| + 2 sqrt(g H_top)``, ``H_top``
        the highest surface above the lowest bed (of the water of this state, or of a height
        an open side imposes: a constant or a table's highest value plus the highest bed; with
        rain at least the relief or the depth scale, the rain's step floor's lake), and
        at least the speed of the water a discharge side brings (``|q| / h`` with a height,
        else ``(g |q|)^(1/3)``, its critical flow; a table at its peak). The Riemann invariant
        ``u + 2 sqrt(g h)`` bounds a front by the first term on a flat bed (Ritter's front
        runs at ``2 sqrt(g h0)``), water falling from ``H_top`` gains less; a film beyond it
        is one the discretization accelerated (docs/plane.md §1). Values given as callables
        of ``t`` are not known ahead: they raise it as each stage meets them
        (``_raise_for_sides``). It only rises (``set_state``)."""
        g, wet = self.options.g, h > 0
        relief = float(Z.max()) - self.z_datum
        H_top = float((h + Z - self.z_datum)[wet].max()) if wet.any() else 0.0
        H_top = max(H_top, self._rain_depth)     # rain may fall on the highest bed
        u_max = float((np.hypot(hu, hv)[wet] / h[wet]).max()) if wet.any() else 0.0
        far_h, far_hu, far_hv = self._far               # what transmissive sides let in
        if any(spec.kind == TRANSMISSIVE for spec in self.bc.values()) and (far_h > 0).any():
            far = far_h > 0
            u_max = max(u_max, float((np.hypot(far_hu, far_hv)[far] / far_h[far]).max()))
        self._bound_terms = (max(u_max, self._bound_terms[0]), relief)   # for _raise_for_sides
        inflow = 0.0
        for side, spec in self.bc.items():
            if not spec.is_open:
                continue
            q, depth = abs(spec.q), spec.h
            series_q, series_h = (self._series.get((side, key)) for key in ("discharge", "height"))
            if series_q is not None:
                q = 0.0 if series_q.is_callable else series_q.peak()
            if series_h is not None:
                depth = 0.0 if series_h.is_callable else float(series_h.values.min())
                if not series_h.is_callable:
                    H_top = max(H_top, float(series_h.values.max()) + relief)
            elif depth > 0.0:
                H_top = max(H_top, depth + relief)
            inflow = max(inflow, self._inflow_speed(q, depth))
        self._raise_to(max(u_max + 2.0 * math.sqrt(g * H_top), inflow))

    def _raise_to(self, speed):
        if speed > self._film_speed:
            self._film_speed = speed
            self._fields.film_speed[None] = speed

    def _raise_for_sides(self, values):
        """The film bound raised for the callable side values a stage meets (``values``:
        ``{(side, key): value}``): a height ``h_b`` as a surface ``h_b`` above the highest bed,
        a discharge ``q`` as water entering at ``|q| / h_b`` (with a height) or at its critical
        speed ``(g |q|)^(1/3)``, as ``_raise_film_speed`` counts constants and tables."""
        g = self.options.g
        u_max, relief = self._bound_terms
        for side in {side for side, _ in values}:
            q = np.abs(values.get((side, "discharge"), self.bc[side].q))
            depth = np.asarray(values.get((side, "height"), self.bc[side].h), dtype=np.float64)
            top = float(depth.max())                    # a value along the side: per particle
            speed = u_max + 2.0 * math.sqrt(g * (top + relief)) if top > 0.0 else 0.0
            self._raise_to(max(speed, self._inflow_speed(q, depth)))

    def _inflow_speed(self, q, depth) -> float:
        """The speed of the water a side's ``|q|`` brings: ``|q| / h_b`` with a height, else
        its critical flow's ``(g |q|)^(1/3)``; 0 without a discharge (the fastest, for values
        along the side)."""
        if np.ndim(q) or np.ndim(depth):
            return max(map(self._inflow_speed, *np.broadcast_arrays(q, depth)), default=0.0)
        q = abs(float(q))
        if q <= 0.0:
            return 0.0
        return q / depth if depth > 0.0 else (self.options.g * q) ** (1.0 / 3.0)

    def _far_field(self, far_field, X, Y, limit):
        """``far_field``: ``h`` or ``(h, hu, hv)`` (profiles as ``h0``) -> the three arrays."""
        if isinstance(far_field, str):
            raise ValueError(f"far_field must be 'edge', h or (h, hu, hv), got {far_field!r}")
        parts = far_field if isinstance(far_field, (tuple, list)) else (far_field, 0.0, 0.0)
        if len(parts) != 3:
            raise ValueError(f"far_field must be h or (h, hu, hv), got {len(parts)} profiles")
        h = plane_profile("far_field h", parts[0], X, Y, low=0.0, limit=limit)
        return (h, *(np.where(h > 0, plane_profile(f"far_field {name}", part, X, Y, limit=limit),
                              0.0) for name, part in zip(("hu", "hv"), parts[1:])))

    def reset(self):
        """Back to the initial state at ``t = 0``."""
        self._not_running("reset()")
        Z, h, hu, hv = self._initial
        fld = self._fields
        fld.Z.from_numpy(self._padded(Z - self.z_datum))
        fld.h.from_numpy(self._padded(h))
        fld.hu.from_numpy(self._padded(hu, (-1.0, 1.0)))
        fld.hv.from_numpy(self._padded(hv, (1.0, -1.0)))
        far_h, far_q = np.zeros(fld.far_h.shape), np.zeros(fld.far_q.shape)
        h, hu, hv = self._far
        for s, (edge_h, edge_q) in enumerate(((h[0], hu[0]), (h[-1], hu[-1]),
                                               (h[:, 0], hv[:, 0]), (h[:, -1], hv[:, -1]))):
            far_h[s, :edge_h.size], far_q[s, :edge_q.size] = edge_h, edge_q
        fld.far_h.from_numpy(far_h.astype(self._np_real))
        fld.far_q.from_numpy(far_q.astype(self._np_real))
        self._restart()

    def _restart(self):
        """What ``reset`` clears once the state is written: the clipped and booked volumes,
        the boundary events, the sources' volumes, time and steps; the initial mass is the
        state's."""
        fld = self._fields
        fld.clipped[None] = 0.0
        for name in ("inflow_rate", "inflow_step", "inflow_total"):
            getattr(fld, name).from_numpy(np.zeros(4))
        fld.bc_events.from_numpy(np.zeros(4, dtype=np.int32))
        self._reported = set()
        if self._source_fields is not None:
            self._source_fields.write(self.sources.friction, self.sources.rain,
                                      self.sources.infiltration)
        self.t, self.steps, self.rejections = 0.0, 0, 0
        self.initial_mass = self.mass()
        self._added = 0.0

    def set_state(self, h, hu=0.0, hv=0.0):
        """Overwrite ``h``, ``hu``, ``hv`` (numbers, callables of ``(x, y)`` or ``(nx, ny)``
        arrays, checked as the initial profiles); time, steps and the far fields of
        transmissive sides are kept. The change of mass counts as water added by hand
        (``mass_balance()["added"]``); discharges at dry particles are set to 0."""
        self._not_running("set_state()")
        limit = magnitude_limit(self.options.g, self.options.dtype)
        X, Y = self.x, self.y
        h = plane_profile("h", h, X, Y, low=0.0, limit=limit)
        if self.solid is not None:
            h = np.where(self.solid, 0.0, h)        # an obstacle holds no water
        hu = np.where(h > 0, plane_profile("hu", hu, X, Y, limit=limit), 0.0)
        hv = np.where(h > 0, plane_profile("hv", hv, X, Y, limit=limit), 0.0)
        before = self.mass()
        fld = self._fields
        fld.h.from_numpy(self._padded(h))
        fld.hu.from_numpy(self._padded(hu, (-1.0, 1.0)))
        fld.hv.from_numpy(self._padded(hv, (1.0, -1.0)))
        self._added += self.mass() - before
        self._raise_film_speed(h, hu, hv, self._initial[0])
        return self

    def _interior(self, field) -> np.ndarray:
        G = self._fields.G
        nx, ny = self.shape
        return field.to_numpy()[G:G + nx, G:G + ny].astype(np.float64)

    def state(self) -> dict:
        """``x``, ``y``, ``Z`` (your datum), ``h``, ``hu``, ``hv`` as ``(nx, ny)`` arrays,
        ``t``, ``steps``."""
        fld = self._fields
        return {"x": self.x.copy(), "y": self.y.copy(), "Z": self._initial[0].copy(),
                "h": self._interior(fld.h), "hu": self._interior(fld.hu),
                "hv": self._interior(fld.hv), "t": self.t, "steps": self.steps}

    @property
    def fields(self) -> PlaneFieldView:
        """The Taichi fields, for renderers (read only; write through ``set_state``)."""
        fld = self._fields
        return PlaneFieldView(fld.h, fld.hu, fld.hv, fld.Z, fld.G, self.z_datum, self)

    def mass(self) -> float:
        """``sum_ij h_ij dx dy`` (``math.fsum``: exactly rounded)."""
        return math.fsum(self._interior(self._fields.h).ravel()) * self._cell

    def mass_balance(self) -> dict:
        """``initial``, ``now``, the net ``inflow_<side>`` through each open side, ``clipped``
        (negative round-off depths set to 0), ``added`` (by ``set_state``), ``rain`` and
        ``infiltration`` (``source_volumes``) and the ``residual`` ``now - initial - inflows -
        clipped - added - rain + infiltration``."""
        now = self.mass()
        cell = self._cell
        clipped = float(self._fields.clipped[None]) * cell
        inflow = {f"inflow_{side}": float(v) * cell
                  for side, v in zip(SIDES_2D, self._fields.inflow_total.to_numpy())}
        volumes = self.source_volumes()
        rain, infiltration = volumes["rain"], volumes["infiltration"]
        return {"initial": self.initial_mass, "now": now, **inflow, "clipped": clipped,
                "added": self._added, "rain": rain, "infiltration": infiltration,
                "residual": now - self.initial_mass - sum(inflow.values()) - clipped
                - self._added - rain + infiltration}

    def source_volumes(self) -> dict:
        """``rain`` and ``infiltration``: the volumes rained and infiltrated since ``reset``,
        summed in the kernel stage by stage as in 1D (0 without them)."""
        rain, infiltration = (0.0, 0.0) if self._source_fields is None else \
            self._source_fields.volumes(self._cell)
        return {"rain": rain, "infiltration": infiltration}

    def _side_values(self, t):
        """The sides' values in time at ``t`` into the fields the ghosts read (a table
        interpolated linearly, held at its ends; a callable called), checked as 1D checks
        them."""
        fld = self._fields
        now, called = {}, set()
        for (side, key), series in self._series.items():
            where = f"bc ({side})"
            if (side, key) in self._profiles:              # along the side: per particle
                index, lo, hi, s = self._profiles[(side, key)]
                now[(side, key)] = value = series.at(s, t, where, self._limit)
                self._along_values[key][index, lo:hi] = value
            else:
                value = series(t)
                check_values(f"{where} {key}", key, np.array([value]), np.array([t]))
                if series.is_callable:
                    within_limit(f"{where} {key}", abs(value), self._limit, at=f" at t={t:g}")
                (fld.side_q if key == "discharge" else fld.side_h)[SIDES_2D.index(side)] = value
                now[(side, key)] = float(value)
            if series.is_callable:
                called.add(side)
        for key, field in (("discharge", fld.side_q_along), ("height", fld.side_h_along)):
            if any(k == key for _, k in self._profiles):
                field.from_numpy(self._along_values[key].astype(self._np_real))
        if called:                 # the sides with a callable: their values now
            self._raise_for_sides({k: v for k, v in now.items() if k[0] in called})

    def dt_bound(self) -> float:
        """The largest first-order positive step for the current state."""
        if self._series:
            self._side_values(self.t)
        self._solver.fill_ghosts()
        lam = max(self._solver.speed(), self._lam_floor)
        return math.inf if lam == 0.0 else 1.0 / lam

    # ------------------------------------------------------------------ running
    def run(self, t_end, *, max_steps=None, callback=None, at=(), every=None, callbacks=()):
        """Advance to ``t_end`` (landing on it), or ``max_steps`` more steps; returns ``self``.

        ``callback(sim)`` is called at each time of ``at``, every ``every`` time units and at
        ``t_end``; ``callbacks``: objects called as ``cb(sim)`` at their own ``at`` and
        ``every`` and at ``t_end`` (``run.callbacks.stops_of``, as in 1D: the run lands on
        each time, e.g. ``PlaneGauges``). From inside a callback ``run``, ``reset`` and
        ``set_state`` are refused."""
        self._not_running("run()")
        t_end = finite_number("t_end", t_end)
        if t_end < self.t:
            raise ValueError(f"t_end must be >= the current time {self.t}, got {t_end}")
        if max_steps is not None:
            max_steps = integer("max_steps", max_steps, low=0)
        calls = stops_of(self.t, t_end, callback=callback, at=at, every=every,
                         callbacks=callbacks)
        budget = math.inf if max_steps is None else max_steps
        self._running = True
        try:
            if not calls:
                self._advance(t_end, budget)
            call_through(self, calls, t_end, budget, self._advance)
        finally:
            self._running = False
        self._report_events()
        return self

    @property
    def bc_events(self) -> list:
        """``(side, text)`` of every boundary event since ``reset``: what an open side's rule
        could not impose in the regime met (``boundaries.specs.EVENTS``, as in 1D)."""
        bits = self._fields.bc_events.to_numpy()
        return [(side, text) for side, b in zip(SIDES_2D, bits)
                for bit, text in EVENTS.items() if int(b) & bit]

    def _report_events(self):
        """Warn once per side and event (as ``Simulation.run`` does)."""
        warn_new_events(self.bc_events, self._reported, stacklevel=4)

    def _predicted_step(self, dt, t_end, adaptive):
        """One MUSCL–Hancock step: the sides' values at ``t + dt/2`` in the ghosts, the pairs of
        the members predicted to then (``PlaneSolver._predicted_members``), one forward-Euler
        update. An adaptive attempt that would leave a depth below round-off is redone
        without the predictor at half the step, as in 1D (``stepping.control``): MUSCL's
        positive bound is half the first-order one Hancock runs at. Sources act over half the
        step on the predicted members (``PlaneSolver._sources_half_step``) and over the step on
        the update, booked there."""
        solver, fld = self._solver, self._fields
        sources = self._source_fields is not None
        for attempt in (0, 1):
            if self._series:
                self._side_values(self.t + 0.5 * dt)
            if sources:                # the predictor's half step reads t, dt and the rain rows
                fld.t[None], fld.dt[None] = self.t, dt
                solver.begin_sources(0)
            solver.fill_ghosts()
            fx, fy = ((0.0, 0.0) if attempt else (self._half_inv[0] * dt, self._half_inv[1] * dt))
            fld.predict_x[None], fld.predict_y[None] = fx, fy
            solver.rates()
            if attempt or not adaptive or solver.lowest_depth(dt) >= -self._negative:
                break
            solver.discard()
            dt *= 0.5
            self.rejections += 1
        solver.stage(dt, 0.0, self._clip_weights[0])
        solver.book(dt, 0.0)
        if sources:
            solver.end_sources(0)
        solver.commit()
        if sources:
            solver.commit_sources()
        self.t = self.t + dt if self.t + dt < t_end else float(t_end)
        self.steps += 1

    def _not_running(self, what):
        if self._running:
            raise RuntimeError(f"{what} cannot be called from inside a callback of run()")

    def _advance(self, t_end, budget) -> int:
        """Steps to ``t_end`` (landing on it), at most ``budget`` of them; their count."""
        solver, weights = self._solver, self._weights
        given = self.options.dt
        done = 0
        while self.t < t_end and done < budget:
            bound = self.dt_bound()
            dt = given if given is not None else self.options.cfl * bound
            if given is not None and dt > bound:
                raise ValueError(f"dt={given:g} is above the positivity bound {bound:.4g} for the "
                                 f"current state; lower dt or leave it adaptive (dt=None)")
            if not math.isfinite(dt):
                dt = t_end - self.t          # nothing moves: no water, no bed
            dt = min(dt, t_end - self.t)
            solver.save()
            if solver.predicted:
                self._predicted_step(dt, t_end, adaptive=given is None)
                done += 1
                continue
            sources = self._source_fields is not None
            if sources:
                self._fields.t[None], self._fields.dt[None] = self.t, dt
            for s, (a, clip) in enumerate(zip(weights, self._clip_weights)):
                if s:
                    if self._series:
                        self._side_values(self.t + self._stage_times[s] * dt)
                    solver.fill_ghosts()
                if sources:
                    solver.begin_sources(s)
                solver.rates()
                solver.stage(dt, a, clip)
                solver.book(dt, a)
                if sources:
                    solver.end_sources(s)
            solver.commit()
            if sources:
                solver.commit_sources()
            self.t = self.t + dt if self.t + dt < t_end else float(t_end)
            self.steps += 1
            done += 1
        return done
