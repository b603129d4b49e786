"""Many scenes of one lattice and options advanced together: an ``Ensemble`` of ``m`` members,
each a ``Scene`` as a ``Simulation`` would validate it, each the same bits as that scene run
alone.

At n of a few hundred a scene is tiny and a kernel launch (~90 µs here) costs more than a step;
an ensemble runs every member's steps in one launch, parallel over members and serial inside
each. It reuses the solver's own code unchanged: an ``EnsembleFields`` has the attributes of a
``SceneFields`` (``h``, ``Z``, ``t``, ``bc_t``...), but each is a ``MemberView`` of a field with
a leading member axis. Inside the ensemble's kernels the loop ``for b in range(m)`` binds ``b``
(``bind``, at trace time) and every ``view[i]`` the stepper, assembly, boundary and source code
writes becomes ``field[b, i]`` (``view[None]``: ``field[b]``), so ``Stepper._one_step`` runs
per member with the single scene's arithmetic. Each member has its own adaptive ``dt``, ``t``,
step rejection, boundary tables, friction/rain/infiltration fields and wet/dry path.

The scheme's constants that come from a scene's data are per-member values here, so members may
differ in them: the depth thresholds (``shore_depth``, ``dry_eps2``) and the step floor
``lam_floor`` (``scheme.base.SceneValue``: the member's entry of a per-member table), and
constant boundary values (imposed as one-row tables, which the stepper reads as it reads a time
series: the same bits as the constant). What stays compile-time (``flat``, ``wet``,
``fixed_dt``, the boundary kinds, the source laws) splits the members over several solvers on
one fields tree, each kernel skipping the members it does not own (``owner``); a wet-only
member that dries is redone on the general path, as ``Simulation`` does.
"""
import dataclasses
import itertools
import math
import time
import weakref

import numpy as np
import taichi as ti

from ..boundaries.series import SLOT
from ..boundaries.specs import EVENTS
from ..boundaries.specs import PERIODIC
from ..discretization.lattice import MAX_PARTICLES, MAX_PARTICLES_TEXT, SIDES
from ..discretization.particles import IrregularParticles, particles_for
from ..runtime import backend, memory, shims
from ..runtime.fields import RUN_SCALARS, RUN_STATE, scalar_type
from ..runtime.pool import FieldPool
from ..sources.terms import SourceFields
from ..validation import finite_number, integer, shown
from . import mass as mass_book
from .callbacks import stops_of
from .scene import Scene, merge_options
from .solver import Solver, fields_shape, lattice_constants

# what may differ between the members of one ensemble (Simulation's keywords of a scene)
MEMBER_KEYS = ("topography", "h0", "hu0", "bc", "friction", "rain", "infiltration", "cfl",
               "max_retries", "positions")
# the ensemble's own per-member scalars: each member's target time and the solver that owns it
EXTRA = {"t_end": "f64", "owner": "i32"}
POOL_KEEP = 1


@ti.data_oriented
class MemberView:
    """One attribute of a ``SceneFields`` for the member bound by ``EnsembleFields.bind``:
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
        return shims.subscript(self.field, b, *rest)


@ti.data_oriented
class EnsembleFields:
    """The fields of ``capacity`` members, with a ``SceneFields``'s attribute names (as
    ``MemberView``\\ s). The scalars of a run are columns of one table per dtype (``tables``),
    so the host reads and writes them in a few transfers."""

    def __init__(self, capacity, size, G, real, n_buffers, n_chunks, halos, table_rows,
                 rain_steps, reach=1, irregular=False):
        self.irregular = bool(irregular)
        self.capacity, self.size, self.G, self.real = capacity, size, G, real
        n = size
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
        self.coefficients = block((reach,), ti.f64)    # the lattice's c_k: one for all members
        self.fields = {name: block((m, width), offset=(0, -G)) for name in ("h", "hu", "Z")}
        self.fields["buffers"] = [tuple(block((m, width), offset=(0, -G)) for _ in range(2))
                                  for _ in range(n_buffers)]
        if irregular:      # each member's particles: positions, omega_i, step-bound scales
            self.fields["x"] = block((m, width), ti.f64, offset=(0, -G))
            for name in ("weight", "speed_scale"):
                self.fields[name] = block((m, width), offset=(0, -G))
        for name in ("h", "hu", "Z") + (("x", "weight", "speed_scale") if irregular else ()):
            setattr(self, name, MemberView(self, self.fields[name]))
        self.buffers = [tuple(MemberView(self, f) for f in pair) for pair in self.fields["buffers"]]
        if halos:
            for name in ("halo_h", "halo_hu"):
                self.fields[name] = block((m, n_chunks, 2 * G + 1))
                setattr(self, name, MemberView(self, self.fields[name]))
        if table_rows:
            for name, dtype, shape in (("bc_t", ti.f64, (m, len(SLOT), table_rows)),
                                       ("bc_v", ti.f64, (m, len(SLOT), table_rows)),
                                       ("bc_rows", ti.i32, (m, len(SLOT)))):
                self.fields[name] = block(shape, dtype)
                setattr(self, name, MemberView(self, self.fields[name]))
        # the run's scalars (runtime.fields.RUN_SCALARS) and the ensemble's own, one table a kind
        kinds = {**RUN_SCALARS, **EXTRA}
        if real == ti.f64:
            kinds = {k: ("f64" if v == "real" else v) for k, v in kinds.items()}
        self.columns = {}
        for kind in dict.fromkeys(kinds.values()):
            names = [k for k, v in kinds.items() if v == kind]
            self.fields[kind] = block((m, len(names)), scalar_type(kind, real))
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
        item = 8 if real == ti.f64 else 4
        self.bytes = m * ((3 + 2 * n_buffers + 3 * self.irregular) * width + (2 * n_chunks * (2 * G + 1) if halos else 0)) * item

    def side(self, name: str, side: str):
        return getattr(self, f"{name}_{side}")

    def clear_run_state(self):
        """Nothing: ``Ensemble.reset`` writes every member's tables."""

    # ------------------------------------------------------------ kernel-side binding
    def bind(self, b):
        """Called inside an ensemble kernel as ``ti.static(fields.bind(b))`` (a Python call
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
    """``sources.terms.SourceFields`` of every member (a leading member axis, the same names)."""

    def __init__(self, fields, block, rain_steps):
        m, n, stages = fields.capacity, fields.size, SourceFields.STAGES
        self.n, self.m = n, rain_steps
        self.fields = {"k": block((m, n)), "infil": block((m,)),
                       "rain": block((m, rain_steps, n)), "rain_t": block((m, rain_steps), ti.f64),
                       "frac": block((m, rain_steps)), "row": block((m,), ti.i32),
                       "last": block((m,), ti.i32), "vol": block((m, 2), ti.f64),
                       "sums": block((m, 2), ti.f64), "stage_vol": block((m, stages, 2), ti.f64)}
        for name, f in self.fields.items():
            setattr(self, name, MemberView(fields, f))


class EnsembleSolver(Solver):
    """``Solver`` on an ``EnsembleFields``: the same parts; the scene values
    (``scheme.base.SceneValue``) read the bound member's entry of the fields' tables."""

    @staticmethod
    def source_fields_for(fields, rain_steps):
        return fields.sources

    def __init__(self, fields, choices, index):
        super().__init__(fields, choices)
        self.index = index
        self.runner = _Runner(fields, self.stepper, index)


@ti.data_oriented
class _Runner:
    """The ensemble's kernels for one solver: its members (``owner == index``) in parallel,
    each member's steps serial, as ``Stepper.advance_serial`` runs them."""

    def __init__(self, fields, stepper, index):
        self.fields, self.stepper, self.index = fields, stepper, index
        self.m = fields.capacity
        self.table, self.col = fields.fields["i32"], fields.columns["owner"][1]

    @ti.kernel
    def advance(self, max_steps: ti.i32):
        """Up to ``max_steps`` step attempts of each member towards its ``t_end``."""
        for b in range(self.m):
            if self.table[b, self.col] == self.index:
                ti.static(self.fields.bind(b))
                for _ in range(max_steps):
                    if self.fields.t[None] >= self.fields.t_end[None]:
                        break
                    self.stepper._one_step(self.fields.t_end[None])
                ti.static(self.fields.bind(None))

    @ti.kernel
    def propose(self):
        """``shared_dt``: the step each member would take (the adaptive rule of
        ``stepping.control``), reduced to the smallest into ``common_dt``."""
        for b in range(self.m):
            if self.table[b, self.col] == self.index:
                ti.static(self.fields.bind(b))
                t0 = self.fields.t[None]
                dt = self.fields.t_end[None] - t0
                lam = self.stepper.control.speed(t0)
                if lam > 0.0:
                    dt = ti.min(dt, self.fields.cfl[None] / (lam * self.stepper.control.bound_sum))
                if dt > 0.0:
                    ti.atomic_min(self.fields.common_dt[None], dt)
                ti.static(self.fields.bind(None))

    @ti.kernel
    def step_common(self):
        """``shared_dt``: one step of every member with ``dt = common_dt`` (as a given dt)."""
        for b in range(self.m):
            if self.table[b, self.col] == self.index:
                ti.static(self.fields.bind(b))
                if self.fields.t[None] < self.fields.t_end[None]:
                    self.fields.dt_given[None] = self.fields.common_dt[None]
                    self.stepper._one_step(self.fields.t_end[None])
                ti.static(self.fields.bind(None))

    @ti.kernel
    def refresh(self):
        """``lambda_max`` of each member's state (``Stepper.refresh_speed``)."""
        for b in range(self.m):
            if self.table[b, self.col] == self.index:
                ti.static(self.fields.bind(b))
                self.stepper.reset_speed()
                ti.static(self.fields.bind(None))


POOL = FieldPool(POOL_KEEP, make=EnsembleFields)


@dataclasses.dataclass
class Member:
    """One member: its validated ``Scene`` and what ``Simulation`` derives from it."""
    scene: Scene
    z_datum: float           # the internal datum (Scene.datum)
    tables: dict             # slot -> (times, values): series, and constants as one-row tables
    choices: object          # the compile-time key (data constants replaced)
    constants: dict          # per-member scene values: depth thresholds, step floor


def member_scene(lattice, options, k, spec, bc_base=None) -> Scene:
    """Validate member ``k`` (a dict of ``MEMBER_KEYS``) as ``Simulation`` would
    (``Scene.build``: the same checks and messages); a ``ValueError`` names the member."""
    if not isinstance(spec, dict):
        raise ValueError(f"member {k}: must be a dict of {list(MEMBER_KEYS)}, got {shown(spec)}")
    unknown = sorted(set(spec) - set(MEMBER_KEYS), key=str)    # keys of any type
    if unknown:
        raise ValueError(f"member {k}: unknown key {unknown[0]!r}; allowed: {list(MEMBER_KEYS)}")
    scene_keys = {key: spec[key] for key in MEMBER_KEYS[:7] if key in spec}
    if "positions" in spec:
        try:
            lattice = IrregularParticles.build(lattice.domain, options.kernel, options.kappa,
                                               options.order, positions=spec["positions"])
        except ValueError as exc:
            raise ValueError(f"member {k}: {exc}") from None
    try:
        member_options = options.replace(**{key: spec[key] for key in ("cfl", "max_retries")
                                            if key in spec})
        scene = Scene.build(lattice, member_options, bc_base=bc_base, **scene_keys)
        if any(s.is_callable for s in scene.series.values()):
            raise ValueError("a callable boundary value is not supported in an Ensemble; "
                             "sample it into a table of (t, value) rows")
    except ValueError as exc:
        raise ValueError(f"member {k}: {exc}") from None
    return scene


def prepare_member(scene, real, assembly) -> Member:
    """What the ensemble needs of a member's ``scene``: its datum, boundary tables (constants
    as one-row tables), compile-time choices and per-member constants."""
    z_datum = scene.datum()
    choices = scene.choices(assembly, real, per_member=True)
    tables = {}
    for side, spec_side, tabled_side in zip(SIDES, scene.bc, choices.bc):
        for key, const, is_table in (("discharge", spec_side.q, tabled_side.q_series),
                                     ("height", spec_side.h, tabled_side.h_series)):
            if not is_table:
                continue
            s = scene.series.get((side, key))
            tables[SLOT[(side, key)]] = ((s.times, s.values) if s is not None
                                         else (np.zeros(1), np.array([const])))
    return Member(scene, z_datum, tables, choices,
                  {**scene.thresholds(real), "lam_floor": scene.lam_floor(scene.Z, z_datum)})


class Ensemble:
    """``m`` scenes on one set of particles (``domain`` and ``n``, or ``positions`` /
    ``resolution`` as for a ``Simulation``; ``options``) advanced together.

    ``members``: a list of dicts of the ``Simulation`` keywords that may differ between
    scenes (``MEMBER_KEYS``: ``topography``, ``h0``, ``hu0``, ``bc``, ``friction``, ``rain``,
    ``infiltration``, ``cfl``, ``max_retries``, and ``positions``: the member's own particles,
    as many as the others'), each validated as ``Simulation`` validates it
    (the same errors, prefixed with the member). Each member gives the bits of
    ``Simulation(domain, n, options=options, **member)`` run through the same ``run`` times
    (callable boundary values and a ``source`` hook are not supported). ``capacity``: the
    member slots of the fields (>= m; the pool reuses fields and their compiled kernels for
    another ensemble of the same capacity and shape). Results have a leading member axis.

    ``shared_dt=True``: every step of every member takes one ``dt``, the smallest of the
    members' adaptive steps, so the members run in lockstep on one time grid (each then no
    longer gives its single run's bits, and no step is rejected: a member's own bound is never
    exceeded). It needs an adaptive ``dt`` and one ``t_end`` for all.
    """

    def __init__(self, members, *, domain=(0.0, 1.0), n=None, positions=None, resolution=None,
                 options=None, bc_base=None, capacity=None, shared_dt=False, **option_values):
        if isinstance(members, dict) or not hasattr(members, "__iter__"):
            raise ValueError(f"members must be a list of dicts of {list(MEMBER_KEYS)}, got {shown(members)}")
        options = merge_options(options, option_values)         # validated before Taichi starts
        lattice = particles_for(domain, n, positions, resolution, options.kernel, options.kappa,
                                options.order)
        # at most MAX_PARTICLES / n members, counted (or taken up to one more) before a list of
        # them is made: range(10**12) or an endless generator is refused, not materialized
        most = MAX_PARTICLES // lattice.n
        sized = hasattr(members, "__len__")
        if not sized:
            members = list(itertools.islice(members, most + 1))
        if len(members) > most:
            raise ValueError(f"members must be at most {most} at n={lattice.n} (members times "
                             f"particles <= {MAX_PARTICLES_TEXT}), got "
                             f"{len(members) if sized else f'more than {most}'}")
        members = list(members)
        if not members:
            raise ValueError("an Ensemble needs at least one member, got an empty list")
        m = len(members)
        capacity = m if capacity is None else integer("capacity", capacity, low=m)
        if capacity * lattice.n > MAX_PARTICLES:
            raise ValueError(f"capacity * n must be <= {MAX_PARTICLES_TEXT} (members times "
                             f"particles), got {capacity} * {lattice.n}")
        memory.check_fits(f"capacity={capacity} at n={lattice.n}",
                          lattice.n * (memory.PARTICLE_BYTES + capacity * memory.MEMBER_PARTICLE_BYTES),
                          hint="the members (or their capacity) or n")
        if not isinstance(shared_dt, (bool, np.bool_)):
            raise ValueError(f"shared_dt must be True or False, got {shown(shared_dt)}")
        if shared_dt and options.dt is not None:
            raise ValueError(f"shared_dt needs an adaptive dt (dt=None), got dt={options.dt}")
        self.shared_dt = bool(shared_dt)
        self.lattice, self.options = lattice, options
        self.domain, self.n, self.dx, self.g, self.x = (lattice.domain, lattice.n, lattice.dx,
                                                       options.g, lattice.x)
        real = {"f64": ti.f64, "f32": ti.f32}[options.dtype]
        if not lattice.irregular and any(isinstance(spec, dict) and "positions" in spec
                                         for spec in members):
            # members of their own positions: the others on the lattice's, as particles
            lattice = IrregularParticles.build(lattice.domain, options.kernel, options.kappa,
                                               options.order, positions=lattice.x)
        scenes = [member_scene(lattice, options, k, spec, bc_base) for k, spec in enumerate(members)]
        for k, scene in enumerate(scenes):
            if scene.lattice.n != lattice.n:
                raise ValueError(f"member {k}: positions must hold n={lattice.n} particles, as "
                                 f"every member's, got {scene.lattice.n}")
        # every input is checked; now Taichi starts, and its backend decides the assembly
        self.backend = backend.init(options.arch)
        gpu = backend.is_gpu(self.backend)
        self.assembly = ("particle" if gpu else "window") if options.assembly == "auto" else options.assembly
        self.members = [prepare_member(scene, real, self.assembly) for scene in scenes]
        self._particles = None     # irregular: per member (x, omega, scale) over the ghosts
        for mem in self.members:
            mem.scene.warn_unstable()
        self.m = m
        self._np_real = np.float64 if options.dtype == "f64" else np.float32
        rows = max([1] + [len(t) for mem in self.members for t, _ in mem.tables.values()])
        table_rows = (1 << max(4, (rows - 1).bit_length())) if any(
            mem.tables for mem in self.members) else 0
        rain_steps = max([0] + [1 if mem.scene.sources.rain is None else len(mem.scene.sources.rain[0])
                                for mem in self.members if mem.choices.sources is not None])
        shape = fields_shape(self.members[0].choices, lattice.n, options.dtype, table_rows)
        self._fields = POOL.acquire(capacity=capacity, rain_steps=rain_steps, **shape)
        weakref.finalize(self, POOL.release, self._fields)
        self.failures = {}
        self._running = False
        self.reset()

    def _solver(self, choices) -> EnsembleSolver:
        fld = self._fields
        solver = fld.solvers.get(choices)
        if solver is None:
            solver = fld.solvers[choices] = EnsembleSolver(fld, choices, len(fld.solvers))
        return solver

    # ------------------------------------------------------------ what differs per member
    @property
    def integrator(self) -> list:
        """The integrator each member runs (``Options.integrator_for`` of its initial state)."""
        return [mem.scene.integrator for mem in self.members]

    @property
    def specialized(self) -> list:
        """Per member, the specializations its current solver has compiled in."""
        out = []
        for solver in self._solvers:
            c = solver.choices
            out.append([name for name, on in (("flat", c.flat), ("wet", c.wet),
                                              ("fixed_dt", c.fixed_step)) if on]
                       + (c.sources.labels() if c.sources is not None else []))
        return out

    # ------------------------------------------------------------ state
    def _not_running(self, what):
        if self._running:
            raise RuntimeError(f"{what} cannot be called while run() is running (from a callback)")

    def reset(self):
        """Every member back to its initial state at ``t = 0`` (as ``Simulation.reset``)."""
        self._not_running("reset()")
        fld = self._fields
        G, n, cap = fld.G, self.n, fld.capacity
        real = self._np_real
        width = fld.size + 2 * G
        Z = np.zeros((cap, width), dtype=real)
        h = np.zeros((cap, width), dtype=real)
        hu = np.zeros((cap, width), dtype=real)
        tables = {kind: np.zeros_like(arr) for kind, arr in fld.read().items()}
        self._solvers = [self._solver(mem.choices) for mem in self.members]
        owner = np.full(cap, -1)
        for k, mem in enumerate(self.members):
            sc = mem.scene
            Z[k, :n + 2 * G] = sc.ghost_bed(sc.Z, mem.z_datum, G).astype(real)
            h[k, G:G + n] = sc.h
            hu[k, G:G + n] = np.where(sc.h > 0.0, sc.hu, 0.0)
            owner[k] = self._solvers[k].index
        fld.set_column(tables, "owner", owner)
        fld.set_column(tables, "count", n)
        if self.lattice.irregular:
            self._write_particles(width)
        fld.coefficients.from_numpy(np.array(self.lattice.coefficients, dtype=np.float64))
        for k, mem in enumerate(self.members):
            for name, value in lattice_constants(mem.choices, self.lattice.coefficients,
                                                 fld.real).items():
                fld.column(tables, name)[k] = value
        for k, mem in enumerate(self.members):
            for name, value in mem.constants.items():
                fld.column(tables, name)[k] = value
            if self.lattice.irregular:     # the step floor scaled as the tracked speeds are
                fld.column(tables, "lam_floor")[k] *= float(self._particles[k][2].max())
            fld.column(tables, "cfl")[k] = mem.scene.options.cfl
            fld.column(tables, "max_retries")[k] = mem.scene.options.max_retries
            fld.column(tables, "dt_given")[k] = 0.0 if self.options.dt is None else self.options.dt
        fld.set_column(tables, "series_end", math.inf)
        for side, edge in zip(SIDES, (G, G + n - 1)):   # the far field: the edge state
            fld.set_column(tables, f"bc_far_h_{side}", h[:, edge])
            fld.set_column(tables, f"bc_far_hu_{side}", hu[:, edge])
        fld.fields["Z"].from_numpy(Z)
        fld.fields["h"].from_numpy(h)
        fld.fields["hu"].from_numpy(hu)
        fld.write(tables)
        if fld.table_rows:
            T = np.zeros((cap, len(SLOT), fld.table_rows))
            V = np.zeros((cap, len(SLOT), fld.table_rows))
            rows = np.ones((cap, len(SLOT)), dtype=np.int32)
            for k, mem in enumerate(self.members):
                for slot, (t, v) in mem.tables.items():
                    T[k, slot, :len(t)], V[k, slot, :len(t)], rows[k, slot] = t, v, len(t)
            fld.fields["bc_t"].from_numpy(T)
            fld.fields["bc_v"].from_numpy(V)
            fld.fields["bc_rows"].from_numpy(rows)
        if fld.sources is not None:
            self._write_sources()
        for solver in set(self._solvers):
            solver.runner.refresh()
        self.failures = {}
        self.initial_mass = self.mass()

    def _write_particles(self, width):
        """Irregular particles: each member's positions, ``omega_i`` and step-bound scales
        (``IrregularParticles.kernel_arrays``, ghosts mirrored or periodic by its bc)."""
        fld, cap, G = self._fields, self._fields.capacity, self._fields.G
        self._particles = [mem.scene.lattice.kernel_arrays(G, mem.scene.bc[0].kind == PERIODIC)
                           for mem in self.members]
        arrays = {name: np.zeros((cap, width), dtype=np.float64 if name == "x" else self._np_real)
                  for name in ("x", "weight", "speed_scale")}
        for k, parts in enumerate(self._particles):
            for name, values in zip(arrays, parts):
                arrays[name][k, :len(values)] = values
        for name, values in arrays.items():
            fld.fields[name].from_numpy(values)
        self._weights = np.stack([w[G:G + self.n] for _, w, _ in self._particles])

    @property
    def weights(self) -> np.ndarray:
        """``omega_i`` of each member's particles, ``(m, n)`` (``dx`` each on the lattice)."""
        if not self.lattice.irregular:
            return np.full((self.m, self.n), self.dx)
        return self._weights.copy()

    @property
    def _volume_unit(self) -> float:
        """What the kernels' booked depths are multiplied by (``Simulation._volume_unit``)."""
        return 1.0 if self.lattice.irregular else self.dx

    def _write_sources(self):
        f, cap, n = self._fields.sources.fields, self._fields.capacity, self.n
        real = self._np_real
        k_all = np.zeros((cap, self._fields.size), dtype=real)
        rain = np.zeros(f["rain"].shape, dtype=real)
        rain_t = np.zeros(f["rain_t"].shape)
        infil = np.zeros(cap, dtype=real)
        for k, mem in enumerate(self.members):
            src = mem.scene.sources
            if src.friction is not None:
                k_all[k, :n] = src.friction
            if src.rain is not None:
                times, rates = src.rain
                rain_t[k, :len(times)] = times
                rain[k, :len(times), :n] = rates
            infil[k] = 0.0 if src.infiltration is None else src.infiltration
        f["k"].from_numpy(k_all)
        f["rain"].from_numpy(rain)
        f["rain_t"].from_numpy(rain_t)
        f["infil"].from_numpy(infil)
        for name in ("vol", "sums", "stage_vol", "row", "last", "frac"):
            f[name].from_numpy(np.zeros(f[name].shape, dtype=f[name].to_numpy().dtype))

    def _rows(self, name):
        G, n = self._fields.G, self.n
        return self._fields.fields[name].to_numpy()[:self.m, G:G + n].astype(np.float64)

    def state(self) -> dict:
        """``x`` (n,; (m, n) where members have their own positions), ``Z``, ``h``, ``hu``
        (m, n; Z in each member's datum), ``t``, ``steps`` (m,)."""
        tables = self._fields.read()
        xs = [mem.scene.lattice.x for mem in self.members]
        same = all(x is xs[0] or np.array_equal(x, xs[0]) for x in xs)
        return {"x": xs[0].copy() if same else np.stack(xs), "Z": np.stack([mem.scene.Z for mem in self.members]),
                "h": self._rows("h"), "hu": self._rows("hu"),
                "t": self._column(tables, "t"), "steps": self._column(tables, "steps")}

    def _column(self, tables, name):
        return self._fields.column(tables, name)[:self.m].copy()

    @property
    def t(self):
        return self._column(self._fields.read(), "t")

    SCALARS = ("t", "dt", "steps", "rejections", "clipped_mass", "lam", "retries", "cfl",
               "max_retries", "lam_floor", "shore_depth")

    def scalars(self, *names) -> dict:
        """Per-member run scalars by name (``SCALARS``: ``steps``, ``rejections``,
        ``clipped_mass`` (a sum of ``-h``: times ``dx``), ``dt``...)."""
        for name in names:
            if name not in self._fields.columns:
                raise ValueError(f"scalars: unknown name {name!r}; allowed: {list(self.SCALARS)}")
        tables = self._fields.read()
        return {name: self._column(tables, name) for name in names}

    def mass(self) -> np.ndarray:
        """``sum_i omega_i h_i`` of each member (``Simulation.mass``)."""
        if self.lattice.irregular:
            return np.array([math.fsum(w * row) for w, row in zip(self._weights, self._rows("h"))])
        return np.array([self.lattice.mass(row) for row in self._rows("h")])

    def mass_drift(self) -> np.ndarray:
        """``|mass - initial| / initial`` per member (absolute where the initial mass is 0)."""
        m0 = self.initial_mass
        return np.abs(self.mass() - m0) / np.where(m0 > 0, m0, 1.0)

    def source_volumes(self) -> list:
        """Per member, the rain and infiltration volumes since ``reset`` (``Simulation``'s)."""
        vol = (self._fields.sources.fields["vol"].to_numpy()[:self.m] if self._fields.sources
               else np.zeros((self.m, 2)))
        unit = self._volume_unit
        return [{"rain": float(v[0]) * unit, "infiltration": float(v[1]) * unit} for v in vol]

    def mass_balance(self) -> list:
        """Per member, ``Simulation.mass_balance()``'s dict (``run.mass.balance``)."""
        tables = self._fields.read()
        now, volumes = self.mass(), self.source_volumes()
        out = []
        for k in range(self.m):
            def scalar(name, k=k):
                return self._fields.column(tables, name)[k]
            terms = mass_book.terms_of(scalar, self._volume_unit, added=0.0,
                                       clipped=float(scalar("clipped_mass")) * self._volume_unit,
                                       volumes=volumes[k])
            out.append(mass_book.balance(float(self.initial_mass[k]), float(now[k]), terms))
        return out

    @property
    def bc_events(self) -> list:
        """Per member, ``(side, text)`` of every boundary event since ``reset``."""
        tables = self._fields.read()
        out = []
        for k in range(self.m):
            events = []
            for side in SIDES:
                bits = int(self._fields.column(tables, f"bc_events_{side}")[k])
                events += [(side, text) for bit, text in EVENTS.items() if bits & bit]
            out.append(events)
        return out

    # ------------------------------------------------------------ time loop
    def run(self, t_end, *, progress=None, errors="raise", callback=None, at=(), every=None,
            callbacks=()) -> "Ensemble":
        """Advance every member to exactly its ``t_end`` (a number, or one per member).

        A member whose solution stops being finite or advancing (or whose fixed ``dt`` breaks
        the positivity bound) stops there: ``errors="raise"`` raises ``FloatingPointError``
        naming it, ``"mark"`` records it in ``failures`` ({member: message}) and goes on.
        ``progress(fraction)`` is called between launches. ``callback``/``at``/``every`` and
        ``callbacks`` as ``Simulation.run`` (with one ``t_end`` for all): the members land on
        each time, ``cb(ensemble)`` is called there."""
        self._not_running("run()")
        if not isinstance(errors, str) or errors not in ("raise", "mark"):
            raise ValueError(f"errors must be 'raise' or 'mark', got {shown(errors)}")
        t_end = self._targets(t_end)
        t_now = self.t
        one = bool(np.all(t_end == t_end[0]) and np.all(t_now == t_now[0]))
        calls = stops_of(float(t_now[0]), float(t_end[0]), callback=callback, at=at, every=every,
                         callbacks=callbacks) if one else None
        if calls is None and (callback is not None or callbacks):
            raise ValueError("callbacks need one t_end for all members, all at one time")
        self._running = True
        try:
            if not calls:
                return self._advance(t_end, progress, errors)
            for t, due in calls:
                self._advance(np.full(self.m, t), progress, errors)
                for cb in due:
                    cb(self)
        finally:
            self._running = False
        return self

    def _targets(self, t_end) -> np.ndarray:
        """``t_end`` as one finite target per member, none before the member's time."""
        m = self.m
        if isinstance(t_end, (bool, str, bytes)):
            raise ValueError(f"t_end must be a number or one number per member, got {shown(t_end)}")
        values = np.asarray(t_end, dtype=object)
        if values.ndim > 1 or (values.ndim == 1 and values.shape[0] != m):
            raise ValueError(f"t_end must be a number or one per member ({m}), got "
                             f"{values.shape[0] if values.ndim == 1 else values.shape} values")
        values = np.broadcast_to(values, (m,))
        t_now = self.t
        out = np.empty(m)
        for k in range(m):
            out[k] = finite_number(f"t_end (member {k})", values[k])
            if out[k] < t_now[k]:
                raise ValueError(f"t_end (member {k}) must be >= its time {t_now[k]}, got {out[k]}")
        return out

    def _advance(self, t_end, progress, errors) -> "Ensemble":
        fld, m = self._fields, self.m
        tables = fld.read()
        t_now = fld.column(tables, "t")[:m].copy()
        self._check_fixed_dt(tables, before=True, t_end=t_end)
        if self.shared_dt and (np.any(t_end != t_end[0]) or np.any(t_now != t_now[0])):
            raise ValueError("shared_dt: the members run in lockstep, so t_end must be one "
                             "number for all")
        fld.column(tables, "t_end")[:m] = t_end
        fld.write(tables)
        saved = None
        if any(s.choices.wet for s in self._solvers):   # to redo a member that dries
            saved = (fld.fields["h"].to_numpy(), fld.fields["hu"].to_numpy(), fld.read(),
                     fld.sources.fields["vol"].to_numpy() if fld.sources else None)
        start = t_now.copy()
        span = np.maximum(t_end - start, 1e-300)
        chunk = 64
        while True:
            tables = fld.read()
            t = fld.column(tables, "t")[:m]
            owner = fld.column(tables, "owner")[:m]
            running = (owner >= 0) & (t < t_end)
            if not running.any():
                break
            before_t = t.copy()
            before_rej = fld.column(tables, "rejections")[:m].copy()
            t0 = time.perf_counter()
            runners = [s.runner for s in {self._solvers[k] for k in np.flatnonzero(running)}]
            if self.shared_dt:
                self._shared_steps(runners, chunk)
            else:
                for runner in runners:
                    runner.advance(chunk)
            if time.perf_counter() - t0 < 0.1:
                chunk = min(chunk * 2, 1 << 20)
            tables = fld.read()
            redo = self._redo_dried(tables, saved)
            self._check_fixed_dt(tables, before=False, t_end=t_end)
            h = fld.fields["h"].to_numpy()[:m]
            lam = fld.column(tables, "lam")[:m]
            t = fld.column(tables, "t")[:m]
            rej = fld.column(tables, "rejections")[:m]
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
            tables = fld.read()
            fld.set_column(tables, "dt_given", 0.0)
            fld.write(tables)
        if errors == "raise" and self.failures:
            k, text = next(iter(sorted(self.failures.items())))
            raise FloatingPointError(f"member {k}: {text}")
        return self

    def _shared_steps(self, runners, count):
        """``count`` lockstep steps: the smallest proposed ``dt``, then a step of all."""
        fld = self._fields
        for _ in range(count):
            fld.common_dt[None] = math.inf
            for runner in runners:
                runner.propose()
            if not math.isfinite(fld.common_dt[None]):
                return                          # every member is at its t_end
            for runner in runners:
                runner.step_common()

    def _fail(self, k, text):
        self.failures.setdefault(int(k), text)
        fld = self._fields
        tables = fld.read()
        fld.column(tables, "owner")[k] = -1
        fld.write(tables)

    def _redo_dried(self, tables, saved) -> set:
        """Members of a wet-only solver that dried: back to the state at the start of this
        ``run`` call, onto the general path (``Simulation._advance`` does the same)."""
        fld, m = self._fields, self.m
        dried = fld.column(tables, "dried")[:m]
        switch = {k for k in np.flatnonzero(dried) if self._solvers[k].choices.wet}
        if not switch:
            return switch
        # shared_dt: every member goes back, so they stay in lockstep
        redo = set(range(m)) if self.shared_dt else switch
        h, hu = fld.fields["h"].to_numpy(), fld.fields["hu"].to_numpy()
        vol = fld.sources.fields["vol"].to_numpy() if fld.sources else None
        for k in redo:
            h[k], hu[k] = saved[0][k], saved[1][k]
            for name in RUN_STATE:
                kind, col = fld.columns[name]
                tables[kind][k, col] = saved[2][kind][k, col]
            if vol is not None:
                vol[k] = saved[3][k]
            fld.column(tables, "dried")[k] = 0
            if k in switch:
                self._solvers[k] = self._solver(dataclasses.replace(self._solvers[k].choices,
                                                                    wet=False))
            if k not in self.failures:
                fld.column(tables, "owner")[k] = self._solvers[k].index
        fld.fields["h"].from_numpy(h)
        fld.fields["hu"].from_numpy(hu)
        if vol is not None:
            fld.sources.fields["vol"].from_numpy(vol)
        fld.write(tables)
        return redo

    def _check_fixed_dt(self, tables, *, before, t_end):
        """A fixed ``dt`` must stay within the positivity bound (``Simulation._advance``)."""
        dt = self.options.dt
        if dt is None:
            return
        fld, m = self._fields, self.m
        if not before:
            for solver in {s for s in self._solvers if s.choices.fixed_step}:
                solver.runner.refresh()
            tables.update(fld.read())
        lam = fld.column(tables, "lam")[:m]
        t = fld.column(tables, "t")[:m]
        owner = fld.column(tables, "owner")[:m]
        for k in range(m):
            abs_sum = self._solvers[k].choices.bound_sum(self.lattice.coefficients)
            if owner[k] < 0 or dt * lam[k] * abs_sum <= 1.0 or (before and t[k] >= t_end[k]):
                continue
            bound = 1.0 / (lam[k] * abs_sum)
            if before:
                raise ValueError(f"member {k}: dt={dt:g} is above the positivity bound "
                                 f"{bound:.4g} for its current state; lower dt or leave it "
                                 f"adaptive (dt=None)")
            self._fail(k, f"near t={t[k]:.6g} the fixed dt={dt:g} broke the positivity bound "
                          f"{bound:.4g}; lower dt or leave it adaptive (dt=None)")
