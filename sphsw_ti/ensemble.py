"""Many scenes of one lattice size and scheme advanced together: an ``Ensemble`` of ``m``
members, each the same bits as the same scene run alone through ``Simulation``.

At n of a few hundred a scene is tiny and a kernel launch (~90 µs here) costs more than a step;
an ensemble runs every member's steps in one launch, parallel over members and serial inside
each. It reuses the solver's own code unchanged: an ``EnsembleLattice`` has the attributes of a
``Lattice`` (``h``, ``Z``, ``t``, ``bc_t``...), but each is a ``MemberView`` of a field with a
leading member axis. Inside the ensemble's kernels the loop ``for b in range(m)`` binds ``b``
(``bind``, at trace time) and every ``view[i]`` the stepper, sweep, boundary and source code
writes becomes ``field[b, i]`` (``view[None]``: ``field[b]``), so ``SSPStepper._one_step`` runs
per member with the single scene's arithmetic. Each member has its own adaptive ``dt``, ``t``,
step rejection, boundary tables, friction/rain/infiltration fields and wet/dry path.

The scheme's constants that come from a scene's data are per-member values here, so members may
differ in them: the depth thresholds (``shore_depth``, ``dry_eps2``) and the step floor
``lam_floor`` (``operator.SceneValue``s: the member's entry of a per-member table), and constant
boundary values (imposed as one-row tables, which the stepper reads as it reads a time series:
the same bits as the constant). What stays compile-time (``flat``, ``wet``, ``fixed_dt``, the
boundary kinds, the source laws) splits the members over several solvers on one lattice, each
kernel skipping the members it does not own (``owner``); a wet-only member that dries is
redone on the general path, as ``Simulation`` does.
"""
import dataclasses
import math
import time
import weakref

import numpy as np
import taichi as ti

from . import boundary, operator, runtime, sources
from .lattice import Lattice, LatticePool
from .options import Options, finite_number, integer, magnitude_limit, profile
from .simulation import GPU_BACKENDS, wet_everywhere
from .smoothing import lattice_gradient
from .solver import HybridSolver, Scheme, continues_ghosts, lam_floor, lattice_shape

# what may differ between the members of one ensemble (Simulation's keywords of a scene)
MEMBER_KEYS = ("topography", "h0", "hu0", "bc", "friction", "rain", "infiltration", "cfl",
               "max_retries")
# per-member values that are the Scheme's data-derived constants in a single Simulation
PER_MEMBER = ("shore_depth", "dry_eps2", "lam_floor")
POOL_KEEP = 1


@ti.data_oriented
class MemberView:
    """One attribute of a ``Lattice`` for the member bound by ``EnsembleLattice.bind``:
    ``view[i, ...]`` is ``field[b, i, ...]`` (``view[None]``: ``field[b]``); ``column`` picks
    the member's entry of a per-member table ``field[b, column]``."""

    def __init__(self, owner, field, column=None):
        self.owner, self.field, self.column = owner, field, column

    def __getitem__(self, index):
        b = self.owner.member
        if b is None:
            raise RuntimeError("an ensemble field is read outside an ensemble kernel's member loop")
        rest = () if index is None else (index if isinstance(index, tuple) else (index,))
        if self.column is not None:
            rest = (self.column,) + rest
        return ti.lang.impl.subscript(None, self.field, b, *rest)


@ti.data_oriented
class EnsembleLattice:
    """The fields of ``capacity`` members, with a ``Lattice``'s attribute names (as
    ``MemberView``\\ s). The scalars of a run are columns of one table per dtype (``tables``),
    so the host reads and writes them in a few transfers."""

    def __init__(self, capacity, n, G, real, n_buffers, n_chunks, halos, table_rows,
                 rain_steps):
        self.capacity, self.n, self.G, self.real = capacity, n, G, real
        self.n_buffers, self.n_chunks, self.has_halos = n_buffers, n_chunks, halos
        self.table_rows, self.rain_steps = table_rows, rain_steps
        self.key = None          # the pool's
        self.member = None
        m, fb = capacity, ti.FieldsBuilder()

        def block(shape, dtype=real, offset=None):
            f = ti.field(dtype)
            fb.dense((ti.i, ti.ij, ti.ijk, ti.ijkl)[len(shape) - 1], shape).place(f, offset=offset)
            return f
        width = n + 2 * G
        self.fields = {name: block((m, width), offset=(0, -G)) for name in ("h", "hu", "Z")}
        self.fields["buffers"] = [tuple(block((m, width), offset=(0, -G)) for _ in range(2))
                                  for _ in range(n_buffers)]
        for name in ("h", "hu", "Z"):
            setattr(self, name, MemberView(self, self.fields[name]))
        self.buffers = [tuple(MemberView(self, f) for f in pair) for pair in self.fields["buffers"]]
        if halos:
            for name in ("halo_h", "halo_hu"):
                self.fields[name] = block((m, n_chunks, 2 * G + 1))
                setattr(self, name, MemberView(self, self.fields[name]))
        if table_rows:
            for name, dtype, shape in (("bc_t", ti.f64, (m, 4, table_rows)),
                                       ("bc_v", ti.f64, (m, 4, table_rows)),
                                       ("bc_rows", ti.i32, (m, 4))):
                self.fields[name] = block(shape, dtype)
                setattr(self, name, MemberView(self, self.fields[name]))
        # the run's scalars: Lattice's, plus this ensemble's per-member values
        kinds = {"t": "f64", "dt": "f64", "lam": "real", "cfl": "f64", "dt_given": "f64",
                 "dt_retry": "f64", "clipped_mass": "f64", "steps": "i64", "rejections": "i64",
                 "retries": "i32", "rejected": "i32", "max_retries": "i32", "dried": "i32",
                 "series_end": "f64", "series_stall": "i32", "t_end": "f64", "owner": "i32"}
        kinds.update({f"bc_far_{q}_{s}": "real" for q in ("h", "hu") for s in ("left", "right")})
        kinds.update({f"bc_events_{s}": "i32" for s in ("left", "right")})
        kinds.update({name: "f64" for name in Lattice.BC_FLUX})
        kinds.update({name: "f64" for name in PER_MEMBER})
        if real == ti.f64:
            kinds = {k: ("f64" if v == "real" else v) for k, v in kinds.items()}
        dtypes = {"f64": ti.f64, "real": real, "i64": ti.i64, "i32": ti.i32}
        self.columns = {}
        for kind in dict.fromkeys(kinds.values()):
            names = [k for k, v in kinds.items() if v == kind]
            self.fields[kind] = block((m, len(names)), dtypes[kind])
            for col, name in enumerate(names):
                self.columns[name] = (kind, col)
        self.kinds = list(dict.fromkeys(kinds.values()))
        self.views = {name: MemberView(self, self.fields[kind], col)
                      for name, (kind, col) in self.columns.items()}
        for name, view in self.views.items():
            setattr(self, name, view)
        self.sources = EnsembleSourceFields(self, block, rain_steps) if rain_steps else None
        self.common_dt = ti.field(ti.f64)       # shared_dt: the members' smallest step
        fb.place(self.common_dt)
        self._tree = fb.finalize()
        self.solvers = {}

    # ------------------------------------------------------------ kernel-side binding
    def bind(self, b):
        """Called inside an ensemble kernel as ``ti.static(lattice.bind(b))`` (a Python call
        run while Taichi traces the kernel): the views read member ``b`` until ``bind(None)``."""
        self.member = b
        return True

    # ------------------------------------------------------------ host side
    def read(self) -> dict:
        """The per-member scalar tables as numpy arrays, by dtype kind."""
        return {kind: self.fields[kind].to_numpy() for kind in self.kinds}

    def write(self, tables: dict):
        for kind, arr in tables.items():
            self.fields[kind].from_numpy(arr)

    def column(self, tables, name):
        kind, col = self.columns[name]
        return tables[kind][:, col]

    def set_column(self, tables, name, values):
        kind, col = self.columns[name]
        tables[kind][:, col] = values

    def destroy(self):
        self.solvers.clear()
        self._tree.destroy()


@ti.data_oriented
class EnsembleSourceFields:
    """``sources.SourceFields`` of every member (a leading member axis, the same names)."""

    def __init__(self, lattice, block, rain_steps):
        m, n, stages = lattice.capacity, lattice.n, sources.SourceFields.STAGES
        self.n, self.m = n, rain_steps
        self.fields = {"k": block((m, n)), "infil": block((m,)),
                       "rain": block((m, rain_steps, n)), "rain_t": block((m, rain_steps), ti.f64),
                       "row": block((m,), ti.i32), "vol": block((m, 2), ti.f64),
                       "sums": block((m, 2), ti.f64), "stage_vol": block((m, stages, 2), ti.f64)}
        for name, f in self.fields.items():
            setattr(self, name, MemberView(lattice, f))


class EnsembleSolver(HybridSolver):
    """``HybridSolver`` on an ``EnsembleLattice``: the same parts; the scene values
    (``operator.SceneValue``) read the bound member's entry of the lattice's tables."""

    @staticmethod
    def source_fields_for(lattice, rain_steps):
        return lattice.sources

    def __init__(self, lattice, scheme, index):
        super().__init__(lattice, scheme)
        self.index = index
        self.runner = _Runner(lattice, self.stepper, index)


@ti.data_oriented
class _Runner:
    """The ensemble's kernels for one solver: its members (``owner == index``) in parallel,
    each member's steps serial, as ``SSPStepper.advance_serial`` runs them."""

    def __init__(self, lattice, stepper, index):
        self.lattice, self.stepper, self.index = lattice, stepper, index
        self.m = lattice.capacity
        self.table, self.col = lattice.fields["i32"], lattice.columns["owner"][1]

    @ti.kernel
    def advance(self, max_steps: ti.i32):
        """Up to ``max_steps`` step attempts of each member towards its ``t_end``."""
        for b in range(self.m):
            if self.table[b, self.col] == self.index:
                ti.static(self.lattice.bind(b))
                for _ in range(max_steps):
                    if self.lattice.t[None] >= self.lattice.t_end[None]:
                        break
                    self.stepper._one_step(self.lattice.t_end[None])
                ti.static(self.lattice.bind(None))

    @ti.kernel
    def propose(self):
        """``shared_dt``: the step each member would take (``SSPStepper._one_step``'s adaptive
        rule), reduced to the smallest into ``common_dt``."""
        for b in range(self.m):
            if self.table[b, self.col] == self.index:
                ti.static(self.lattice.bind(b))
                t0 = self.lattice.t[None]
                dt = self.lattice.t_end[None] - t0
                lam = self.stepper.step_speed(t0)
                if lam > 0.0:
                    dt = ti.min(dt, self.lattice.cfl[None] / (lam * self.stepper.abs_sum))
                if dt > 0.0:
                    ti.atomic_min(self.lattice.common_dt[None], dt)
                ti.static(self.lattice.bind(None))

    @ti.kernel
    def step_common(self):
        """``shared_dt``: one step of every member with ``dt = common_dt`` (as a given dt)."""
        for b in range(self.m):
            if self.table[b, self.col] == self.index:
                ti.static(self.lattice.bind(b))
                if self.lattice.t[None] < self.lattice.t_end[None]:
                    self.lattice.dt_given[None] = self.lattice.common_dt[None]
                    self.stepper._one_step(self.lattice.t_end[None])
                ti.static(self.lattice.bind(None))

    @ti.kernel
    def refresh(self):
        """``lambda_max`` of each member's state (``SSPStepper.refresh_speed``)."""
        for b in range(self.m):
            if self.table[b, self.col] == self.index:
                ti.static(self.lattice.bind(b))
                self.stepper.reset_speed()
                ti.static(self.lattice.bind(None))


class _Pool(LatticePool):
    """Free ensemble lattices by shape (their compiled solvers kept): ``lattice.POOL``'s
    release, with ``EnsembleLattice`` shapes."""

    def __init__(self):
        super().__init__(POOL_KEEP)

    def acquire(self, **shape):
        key = tuple(sorted(shape.items(), key=lambda kv: kv[0]))
        with self.lock:
            free = self.free.get(key)
            if free:
                return free.pop()
        self.built += 1
        lattice = EnsembleLattice(**shape)
        lattice.key = key
        return lattice


POOL = _Pool()


def _tabled(spec):
    """``spec`` with its constant values read from one-row tables (per-member data)."""
    has_q = spec.kind in (boundary.DISCHARGE, boundary.DISCHARGE_HEIGHT)
    has_h = spec.kind in (boundary.HEIGHT, boundary.DISCHARGE_HEIGHT)
    return boundary.BoundarySpec(spec.kind, q_series=has_q, h_series=has_h)


@dataclasses.dataclass
class _Member:
    """One member's validated inputs and what ``Simulation`` derives from them."""
    Z: np.ndarray            # user datum
    z_datum: float           # the internal datum (boundary.datum, as Simulation's)
    h: np.ndarray
    hu: np.ndarray
    bc: tuple
    tables: dict             # slot -> (times, values)
    scheme: Scheme           # compile-time key (data constants replaced)
    constants: dict          # PER_MEMBER values
    cfl: float
    max_retries: int
    friction: object         # per-particle factor or None
    rain: object
    infiltration: object


@dataclasses.dataclass(frozen=True)
class Layout:
    """What the members of one ensemble share: the lattice and the options."""
    domain: tuple
    n: int
    dx: float
    x: np.ndarray
    options: Options
    gradient: object
    sweep: str

    @property
    def real(self):
        return ti.f64 if self.options.dtype == "f64" else ti.f32


def layout(domain, n, options=None, **option_values) -> Layout:
    """The validated shared part of an ensemble (``Simulation``'s checks of ``domain``, ``n``
    and the options; a ``ValueError`` names the bad one)."""
    options = Options() if options is None else options
    if not isinstance(options, Options):
        raise ValueError(f"options must be an Options, got {type(options).__name__}")
    if option_values:
        options = options.replace(**option_values)
    try:
        a, b = domain
    except (TypeError, ValueError):
        raise ValueError(f"domain must be a pair (a, b), got {domain!r}") from None
    a, b = finite_number("domain[0]", a), finite_number("domain[1]", b)
    if not b > a or not math.isfinite(b - a):
        raise ValueError(f"domain must have a < b and a finite length, got ({a}, {b})")
    n = integer("n", n, low=1)
    dx = (b - a) / n
    gradient = lattice_gradient(options.kernel, options.kappa, dx)
    n_min = 2 * (gradient.reach + (options.order == 2)) + 2
    if not n_min <= n:
        raise ValueError(f"n must be >= {n_min} for kernel={options.kernel!r}, "
                         f"kappa={options.kappa}, got {n}")
    sweep = "window" if options.sweep == "auto" else options.sweep
    return Layout((a, b), n, dx, a + (np.arange(n) + 0.5) * dx, options, gradient, sweep)


def prepare_member(lay, k, spec, bc_base=None) -> _Member:
    """Validate member ``k`` (a dict of ``MEMBER_KEYS``) on the layout ``lay`` as
    ``Simulation`` does; a ``ValueError`` names the member."""
    o = lay.options
    if not isinstance(spec, dict):
        raise ValueError(f"member {k}: must be a dict of {list(MEMBER_KEYS)}, got {spec!r}")
    unknown = sorted(set(spec) - set(MEMBER_KEYS))
    if unknown:
        raise ValueError(f"member {k}: unknown key {unknown[0]!r}; allowed: {list(MEMBER_KEYS)}")
    x = lay.x
    try:
        (left, right), series = boundary.parse_bc_series(spec.get("bc", "wall"), base=bc_base)
        if any(s.is_callable for s in series.values()):
            raise ValueError("a callable boundary value is not supported in an Ensemble; "
                             "sample it into a table of (t, value) rows")
        limit = magnitude_limit(o.g, o.dtype)
        Z = profile("topography", spec.get("topography", 0.0), x, limit=limit)
        if Z.max() - Z.min() > limit:
            raise ValueError(f"topography must span at most {limit:g}, got {Z.max() - Z.min():.3g}")
        h = profile("h0", spec.get("h0", 1.0), x, nonnegative=True, limit=limit)
        hu = profile("hu0", spec.get("hu0", 0.0), x, limit=limit)
        law, coef = sources.parse_friction(spec.get("friction"), x)
        rain = sources.parse_rain(spec.get("rain"), x)
        infiltration = sources.parse_infiltration(spec.get("infiltration"))
        member_options = o.replace(cfl=spec.get("cfl", o.cfl),
                                   max_retries=spec.get("max_retries", o.max_retries))
    except ValueError as exc:
        raise ValueError(f"member {k}: {exc}") from None
    src = sources.SourceSpec(friction=law, rain=rain is not None,
                             rain_steps=1 if rain is None else len(rain[0]),
                             infiltration=infiltration is not None)
    src = src if src.active else None
    ghost_width = len(lay.gradient.coefficients) + (1 if o.order == 2 else 0)
    z_datum = boundary.datum(Z, ghost_width, left, right,
                             extend=continues_ghosts(o.order, o.balance))
    Z_internal = Z - z_datum
    h_scale = float(h.max()) if h.max() > 0 else 1.0
    allowed = set(o.specialize)
    floor = lam_floor((left, right), Z_internal, o.g, series,
                      rain_depth=h_scale if src is not None and src.rain else None)
    thresholds = operator.depth_thresholds(h_scale, lay.real)
    starts_wet = wet_everywhere(h, h_scale)
    wet = "wet" in allowed and starts_wet
    if wet and float(h.min()) <= thresholds["shore_depth"]:     # as Simulation.set_state
        wet = False
    integrator = o.integrator_for(starts_wet)
    scheme = Scheme(flux=o.flux, limiter=o.limiter, order=o.order, integrator=integrator,
                    banks=o.banks, g=o.g, sweep=lay.sweep,
                    coefficients=tuple(lay.gradient.coefficients),
                    bc=(_tabled(left), _tabled(right)),
                    flat="flat" in allowed and bool(np.all(Z == Z[0])), wet=wet,
                    fixed_step="fixed_dt" in allowed and o.dt is not None,
                    source=None, sources=src, x_ratio=operator.X_RATIO, balance=o.balance,
                    bore_limiter=o.bore_limiter)
    tables = {}
    for side, spec_side in (("left", left), ("right", right)):
        for key, const in (("discharge", spec_side.q), ("height", spec_side.h)):
            if not getattr(_tabled(spec_side), "q_series" if key == "discharge" else "h_series"):
                continue
            s = series.get((side, key))
            tables[boundary.SLOT[(side, key)]] = ((s.times, s.values) if s is not None
                                                  else (np.zeros(1), np.array([const])))
    return _Member(Z=Z, z_datum=z_datum, h=h, hu=hu, bc=(left, right), tables=tables, scheme=scheme,
                   constants={**thresholds, "lam_floor": floor},
                   cfl=member_options.cfl, max_retries=member_options.max_retries,
                   friction=None if law is None else sources.friction_factor(law, coef, o.g),
                   rain=rain, infiltration=infiltration)


class Ensemble:
    """``m`` scenes on one lattice (``domain``, ``n``, ``options``) advanced together.

    ``members``: a list of dicts of the ``Simulation`` keywords that may differ between
    scenes (``MEMBER_KEYS``: ``topography``, ``h0``, ``hu0``, ``bc``, ``friction``, ``rain``,
    ``infiltration``, ``cfl``, ``max_retries``). Each member gives the bits of
    ``Simulation(domain, n, options=options, **member)`` run through the same ``run`` times
    (callable boundary values and a ``source`` hook are not supported). ``capacity``: the
    member slots of the lattice (>= m; the pool reuses a lattice and its compiled kernels for
    another ensemble of the same capacity and shape). Results have a leading member axis.

    ``shared_dt=True``: every step of every member takes one ``dt``, the smallest of the
    members' adaptive steps, so the members run in lockstep on one time grid (each then no
    longer gives its single run's bits, and no step is rejected: a member's own bound is never
    exceeded). It needs an adaptive ``dt`` and one ``t_end`` for all.
    """

    def __init__(self, members, *, domain=(0.0, 1.0), n=400, options=None, bc_base=None,
                 capacity=None, shared_dt=False, **option_values):
        members = list(members)
        if not members:
            raise ValueError("an Ensemble needs at least one member, got an empty list")
        m = len(members)
        capacity = m if capacity is None else integer("capacity", capacity, low=m)
        lay = layout(domain, n, options, **option_values)     # validated before Taichi starts
        if shared_dt not in (True, False):
            raise ValueError(f"shared_dt must be True or False, got {shared_dt!r}")
        if shared_dt and lay.options.dt is not None:
            raise ValueError(f"shared_dt needs an adaptive dt (dt=None), got dt={lay.options.dt}")
        self.shared_dt = shared_dt
        prepared = [prepare_member(lay, k, spec, bc_base) for k, spec in enumerate(members)]
        self.backend = runtime.init(lay.options.arch)
        if self.backend in GPU_BACKENDS and lay.options.sweep == "auto":
            lay = dataclasses.replace(lay, sweep="particle")
            prepared = [dataclasses.replace(p, scheme=dataclasses.replace(p.scheme, sweep="particle"))
                        for p in prepared]
        self.layout, self.members, self.m = lay, prepared, m
        self.domain, self.n, self.dx, self.g, self.x = lay.domain, lay.n, lay.dx, lay.options.g, lay.x
        self.options = lay.options
        self._np_real = np.float64 if self.options.dtype == "f64" else np.float32
        rows = max([1] + [len(t) for mem in self.members for t, _ in mem.tables.values()])
        table_rows = (1 << max(4, (rows - 1).bit_length())) if any(
            mem.tables for mem in self.members) else 0
        rain_steps = max([0] + [1 if mem.rain is None else len(mem.rain[0])
                                for mem in self.members if mem.scheme.sources is not None])
        shape = lattice_shape(self.members[0].scheme, lay.n, self.options.dtype, table_rows)
        self._ensemble_lattice = POOL.acquire(capacity=capacity, rain_steps=rain_steps, **shape)
        weakref.finalize(self, POOL.release, self._ensemble_lattice)
        self.failures = {}
        self.reset()

    def _solver(self, scheme) -> EnsembleSolver:
        lat = self._ensemble_lattice
        solver = lat.solvers.get(scheme)
        if solver is None:
            solver = lat.solvers[scheme] = EnsembleSolver(lat, scheme, len(lat.solvers))
        return solver

    # ------------------------------------------------------------ state
    def reset(self):
        """Every member back to its initial state at ``t = 0`` (as ``Simulation.reset``)."""
        lat = self._ensemble_lattice
        G, n, cap = lat.G, self.n, lat.capacity
        real = self._np_real
        Z = np.zeros((cap, n + 2 * G), dtype=real)
        h = np.zeros((cap, n + 2 * G), dtype=real)
        hu = np.zeros((cap, n + 2 * G), dtype=real)
        tables = {kind: np.zeros_like(arr) for kind, arr in lat.read().items()}
        self._solvers = [self._solver(mem.scheme) for mem in self.members]
        owner = np.full(cap, -1)
        for k, mem in enumerate(self.members):
            Z[k] = boundary.ghost_topography(mem.Z - mem.z_datum, G, *mem.bc,
                                             extend=mem.scheme.continues_ghosts).astype(real)
            h[k, G:G + n] = mem.h
            hu[k, G:G + n] = np.where(mem.h > 0.0, mem.hu, 0.0)
            owner[k] = self._solvers[k].index
        lat.set_column(tables, "owner", owner)
        for k, mem in enumerate(self.members):
            for name, value in mem.constants.items():
                lat.column(tables, name)[k] = value
            lat.column(tables, "cfl")[k] = mem.cfl
            lat.column(tables, "max_retries")[k] = mem.max_retries
            lat.column(tables, "dt_given")[k] = 0.0 if self.options.dt is None else self.options.dt
        lat.set_column(tables, "series_end", math.inf)
        for side, edge in (("left", G), ("right", G + n - 1)):   # the far field: the edge state
            lat.set_column(tables, f"bc_far_h_{side}", h[:, edge])
            lat.set_column(tables, f"bc_far_hu_{side}", hu[:, edge])
        lat.fields["Z"].from_numpy(Z)
        lat.fields["h"].from_numpy(h)
        lat.fields["hu"].from_numpy(hu)
        lat.write(tables)
        if lat.table_rows:
            T = np.zeros((cap, 4, lat.table_rows))
            V = np.zeros((cap, 4, lat.table_rows))
            rows = np.ones((cap, 4), dtype=np.int32)
            for k, mem in enumerate(self.members):
                for slot, (t, v) in mem.tables.items():
                    T[k, slot, :len(t)], V[k, slot, :len(t)], rows[k, slot] = t, v, len(t)
            lat.fields["bc_t"].from_numpy(T)
            lat.fields["bc_v"].from_numpy(V)
            lat.fields["bc_rows"].from_numpy(rows)
        if lat.sources is not None:
            self._write_sources()
        for solver in set(self._solvers):
            solver.runner.refresh()
        self.failures = {}
        self.initial_mass = self.mass()

    def _write_sources(self):
        f, cap, n = self._ensemble_lattice.sources.fields, self._ensemble_lattice.capacity, self.n
        real = self._np_real
        k_all = np.zeros((cap, n), dtype=real)
        rain = np.zeros(f["rain"].shape, dtype=real)
        rain_t = np.zeros(f["rain_t"].shape)
        infil = np.zeros(cap, dtype=real)
        for k, mem in enumerate(self.members):
            if mem.friction is not None:
                k_all[k] = mem.friction
            if mem.rain is not None:
                times, rates = mem.rain
                rain_t[k, :len(times)] = times
                rain[k, :len(times)] = rates
            infil[k] = 0.0 if mem.infiltration is None else mem.infiltration
        f["k"].from_numpy(k_all)
        f["rain"].from_numpy(rain)
        f["rain_t"].from_numpy(rain_t)
        f["infil"].from_numpy(infil)
        for name in ("vol", "sums", "stage_vol", "row"):
            f[name].from_numpy(np.zeros(f[name].shape, dtype=f[name].to_numpy().dtype))

    def _rows(self, name):
        G, n = self._ensemble_lattice.G, self.n
        return self._ensemble_lattice.fields[name].to_numpy()[:self.m, G:G + n].astype(np.float64)

    def state(self) -> dict:
        """``x`` (n,), ``Z``, ``h``, ``hu`` (m, n; Z in each member's datum), ``t``, ``steps``
        (m,)."""
        tables = self._ensemble_lattice.read()
        return {"x": self.x.copy(), "Z": np.stack([mem.Z for mem in self.members]),
                "h": self._rows("h"), "hu": self._rows("hu"),
                "t": self._column(tables, "t"), "steps": self._column(tables, "steps")}

    def _column(self, tables, name):
        return self._ensemble_lattice.column(tables, name)[:self.m].copy()

    @property
    def t(self):
        return self._column(self._ensemble_lattice.read(), "t")

    def scalars(self, *names) -> dict:
        """Per-member run scalars (``steps``, ``rejections``, ``clipped_mass``, ``dt``...)."""
        tables = self._ensemble_lattice.read()
        return {name: self._column(tables, name) for name in names}

    def mass(self) -> np.ndarray:
        """``sum_i omega_i h_i`` of each member (``Simulation.mass``)."""
        return np.array([math.fsum(row) for row in self._rows("h")]) * self.dx

    def mass_drift(self) -> np.ndarray:
        """``|mass - initial| / initial`` per member (absolute where the initial mass is 0)."""
        m0 = self.initial_mass
        return np.abs(self.mass() - m0) / np.where(m0 > 0, m0, 1.0)

    # ------------------------------------------------------------ time loop
    def run(self, t_end, *, progress=None, errors="raise") -> "Ensemble":
        """Advance every member to exactly its ``t_end`` (a number, or one per member).

        A member whose solution stops being finite or advancing (or whose fixed ``dt`` breaks
        the positivity bound) stops there: ``errors="raise"`` raises ``FloatingPointError``
        naming it, ``"mark"`` records it in ``failures`` ({member: message}) and goes on.
        ``progress(fraction)`` is called between launches."""
        if errors not in ("raise", "mark"):
            raise ValueError(f"errors must be 'raise' or 'mark', got {errors!r}")
        lat, m = self._ensemble_lattice, self.m
        tables = lat.read()
        t_now = lat.column(tables, "t")[:m].copy()
        t_end = np.broadcast_to(np.asarray(t_end, dtype=np.float64), (m,)).copy()
        for k in range(m):
            finite_number(f"t_end (member {k})", float(t_end[k]))
            if t_end[k] < t_now[k]:
                raise ValueError(f"t_end (member {k}) must be >= its time {t_now[k]}, got {t_end[k]}")
        self._check_fixed_dt(tables, before=True, t_end=t_end)
        if self.shared_dt and (np.any(t_end != t_end[0]) or np.any(t_now != t_now[0])):
            raise ValueError("shared_dt: the members run in lockstep, so t_end must be one "
                             "number for all")
        lat.column(tables, "t_end")[:m] = t_end
        lat.write(tables)
        saved = None
        if any(s.scheme.wet for s in self._solvers):   # to redo a member that dries
            saved = (lat.fields["h"].to_numpy(), lat.fields["hu"].to_numpy(), lat.read(),
                     lat.sources.fields["vol"].to_numpy() if lat.sources else None)
        start = t_now.copy()
        span = np.maximum(t_end - start, 1e-300)
        chunk = 64
        while True:
            tables = lat.read()
            t = lat.column(tables, "t")[:m]
            owner = lat.column(tables, "owner")[:m]
            running = (owner >= 0) & (t < t_end)
            if not running.any():
                break
            before_t = t.copy()
            before_rej = lat.column(tables, "rejections")[:m].copy()
            t0 = time.perf_counter()
            runners = [s.runner for s in {self._solvers[k] for k in np.flatnonzero(running)}]
            if self.shared_dt:
                self._shared_steps(runners, chunk)
            else:
                for runner in runners:
                    runner.advance(chunk)
            if time.perf_counter() - t0 < 0.1:
                chunk = min(chunk * 2, 1 << 20)
            tables = lat.read()
            redo = self._redo_dried(tables, saved)
            self._check_fixed_dt(tables, before=False, t_end=t_end)
            h = lat.fields["h"].to_numpy()[:m]
            lam = lat.column(tables, "lam")[:m]
            t = lat.column(tables, "t")[:m]
            rej = lat.column(tables, "rejections")[:m]
            for k in np.flatnonzero(running):
                if k in redo:
                    continue
                stalled = t[k] <= before_t[k] and rej[k] == before_rej[k]
                if not (math.isfinite(lam[k]) and math.isfinite(float(h[k].sum()))) or stalled:
                    self._fail(k, f"the solution stopped being finite or advancing near "
                                  f"t={t[k]:.6g} (lambda_max={lam[k]}); lower cfl or check the "
                                  f"initial state")
            if progress is not None:
                progress(float(np.mean(np.clip((t - start) / span, 0.0, 1.0))))
        if self.shared_dt:          # the members' own settings again (0: adaptive)
            tables = lat.read()
            lat.set_column(tables, "dt_given", 0.0)
            lat.write(tables)
        if errors == "raise" and self.failures:
            k, text = next(iter(sorted(self.failures.items())))
            raise FloatingPointError(f"member {k}: {text}")
        return self

    def _shared_steps(self, runners, count):
        """``count`` lockstep steps: the smallest proposed ``dt``, then a step of all."""
        lat = self._ensemble_lattice
        for _ in range(count):
            lat.common_dt[None] = math.inf
            for runner in runners:
                runner.propose()
            if not math.isfinite(lat.common_dt[None]):
                return                          # every member is at its t_end
            for runner in runners:
                runner.step_common()

    def _fail(self, k, text):
        self.failures.setdefault(int(k), text)
        lat = self._ensemble_lattice
        tables = lat.read()
        lat.column(tables, "owner")[k] = -1
        lat.write(tables)

    def _redo_dried(self, tables, saved) -> set:
        """Members of a wet-only solver that dried: back to the state at the start of this
        ``run`` call, onto the general path (``Simulation._advance`` does the same)."""
        lat, m = self._ensemble_lattice, self.m
        dried = lat.column(tables, "dried")[:m]
        switch = {k for k in np.flatnonzero(dried) if self._solvers[k].scheme.wet}
        if not switch:
            return switch
        # shared_dt: every member goes back, so they stay in lockstep
        redo = set(range(m)) if self.shared_dt else switch
        h, hu = lat.fields["h"].to_numpy(), lat.fields["hu"].to_numpy()
        vol = lat.sources.fields["vol"].to_numpy() if lat.sources else None
        for k in redo:
            h[k], hu[k] = saved[0][k], saved[1][k]
            for name in Lattice.RUN_STATE:
                kind, col = lat.columns[name]
                tables[kind][k, col] = saved[2][kind][k, col]
            if vol is not None:
                vol[k] = saved[3][k]
            lat.column(tables, "dried")[k] = 0
            if k in switch:
                self._solvers[k] = self._solver(dataclasses.replace(self._solvers[k].scheme,
                                                                    wet=False))
            if k not in self.failures:
                lat.column(tables, "owner")[k] = self._solvers[k].index
        lat.fields["h"].from_numpy(h)
        lat.fields["hu"].from_numpy(hu)
        if vol is not None:
            lat.sources.fields["vol"].from_numpy(vol)
        lat.write(tables)
        return redo

    def _check_fixed_dt(self, tables, *, before, t_end):
        """A fixed ``dt`` must stay within the positivity bound (``Simulation._advance``)."""
        dt = self.options.dt
        if dt is None:
            return
        lat, m = self._ensemble_lattice, self.m
        if not before:
            for solver in {s for s in self._solvers if s.scheme.fixed_step}:
                solver.runner.refresh()
            tables.update(lat.read())
        lam = lat.column(tables, "lam")[:m]
        t = lat.column(tables, "t")[:m]
        owner = lat.column(tables, "owner")[:m]
        for k in range(m):
            abs_sum = self._solvers[k].scheme.abs_sum
            if owner[k] < 0 or dt * lam[k] * abs_sum <= 1.0 or (before and t[k] >= t_end[k]):
                continue
            bound = 1.0 / (lam[k] * abs_sum)
            if before:
                raise ValueError(f"member {k}: dt={dt:g} is above the positivity bound "
                                 f"{bound:.4g} for its current state; lower dt or leave it "
                                 f"adaptive (dt=None)")
            self._fail(k, f"near t={t[k]:.6g} the fixed dt={dt:g} broke the positivity bound "
                          f"{bound:.4g}; lower dt or leave it adaptive (dt=None)")

