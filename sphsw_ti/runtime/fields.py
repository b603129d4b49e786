"""The Taichi fields of one scene, in one ``FieldsBuilder`` tree that can be freed.

A plain ``ti.field`` is never freed, and a kernel taking fields as ``ti.template()`` compiles
anew for every new field object (1–2 s for this project's assembly, and about 10 MB of compiled
code that Taichi never releases): the fields of a scene live in one tree, which ``pool.POOL``
hands to the next scene of the same shape (with the solvers compiled on it) when a
``Simulation`` is dropped. The particles are allocated in size classes (``size_for``: four a
doubling) and the number in use, ``count``, is data, so scenes of nearby ``n`` share one tree and
its compiled kernels, and the compiled code a process holds stays bounded.

``RUN_SCALARS`` is the one table of a run's scalars (name -> kind: ``f64``, ``real`` (the
scene's float type), ``i64``, ``i32``); ``SceneFields`` holds each as a 0-d field and an
ensemble as a column of a per-member table (``run/ensemble.py``), under the same name.
"""
from __future__ import annotations

import math

import numpy as np
import taichi as ti

from ..discretization.lattice import SIDES
from . import shims

SMALLEST_SIZE = 64


def size_for(n: int) -> int:
    """The allocated particles for ``n`` in use: the smallest ``m 2^e >= n`` with ``m`` in
    4..7 (at most 25% unused), at least ``SMALLEST_SIZE``."""
    if n <= SMALLEST_SIZE:
        return SMALLEST_SIZE
    e = max(0, math.ceil(math.log2(n)) - 3)
    return next(m << e for m in (4, 5, 6, 7, 8) if m << e >= n)


class SceneValue:
    """A value a scene's data sets, not a compile-time choice: read from the scene's field of
    the same name (``obj.scene``), so scenes that differ in it share their compiled kernels;
    without a scene it is the number it was set to."""

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        scene = obj.__dict__.get("scene")
        if scene is None:
            return obj.__dict__[self.name]
        field = getattr(scene, self.name)
        if shims.inside_kernel():
            return shims.subscript(field)
        return field[None]

    def __set__(self, obj, value):
        obj.__dict__[self.name] = value


def _per_side(*names):
    return {f"{name}_{side}": kind for side in SIDES for name, kind in names}


# The open ends' booking (docs/open_boundaries.md): the mass that crossed each end, in and out
# (sums of h: times the spacing), each with its Kahan compensation ``*_c``.
BC_FLUX = tuple(f"bc_{d}_{side}{c}" for side in SIDES for d in ("in", "out") for c in ("", "_c"))

# What a run changes; zeroed by ``clear_run_state``, saved and restored around a redone call.
RUN_STATE = {
    "t": "f64", "dt": "f64",            # time, and the step being taken
    "lam": "real",                      # largest wave speed seen by the last stage
    "steps": "i64", "clipped_mass": "f64",   # accepted steps; -h clipped to 0 (booked exactly)
    "rejections": "i64", "retries": "i32",   # attempts thrown away; consecutive ones
    "dt_retry": "f64",                  # the next dt to try after a rejection
    # the far field of a transmissive end (Simulation.far_field); what a spec could not impose
    **_per_side(("bc_far_h", "real"), ("bc_far_hu", "real"), ("bc_events", "i32")),
    **{name: "f64" for name in BC_FLUX},
}
# Flags of the step in progress, zeroed with the run state but not saved.
FLAGS = {"rejected": "i32",             # the attempt in progress is rejected (-1: armed)
         "dried": "i32",                # a wet-only scene's particle fell to the shore depth
         "series_stall": "i32",         # a step would leave a callable series' sampled window
         # -h clipped to 0 by the stage in progress, and by the attempt so far weighted by the
         # share of each stage's state that reaches the step's end (Stepper._book_clip)
         "clipped_stage": "f64", "clipped_attempt": "f64"}
# The scene's settings and data-derived constants (SceneValue reads them in kernels).
SETTINGS = {"count": "i32",             # particles in use (of the tree's size)
            # what follows from the pair coefficients (lattice_constants in run/solver.py)
            "bound_sum": "f64", "half_inv_dx": "f64", "xbar_tol": "f64",
            "cfl": "f64", "dt_given": "f64", "max_retries": "i32",
            "series_end": "f64",        # a callable series: the end of its sampled window
            "shore_depth": "f64", "dry_eps2": "f64", "lam_floor": "f64"}
RUN_SCALARS = {**RUN_STATE, **FLAGS, **SETTINGS}
KINDS = {"f64": ti.f64, "i64": ti.i64, "i32": ti.i32}


def scalar_type(kind: str, real):
    return real if kind == "real" else KINDS[kind]


@ti.data_oriented
class SceneFields:
    """``h, hu, Z`` over ``size + 2 G`` particles, ``-G .. size + G - 1`` (a scene of ``count``
    particles uses ``-G .. count + G - 1``: its ghosts follow its last particle), stage
    buffers, the chunk halos of the in-place window assembly, the run's scalars
    (``RUN_SCALARS``, each an attribute of its name) and, with ``table_rows > 0``, the boundary
    time series ``bc_t[slot, k]``, ``bc_v[slot, k]``, ``bc_rows[slot]``
    (``boundaries.series.SLOT``)."""

    def __init__(self, size: int, G: int, real, n_buffers: int, n_chunks: int, halos: bool,
                 table_rows: int = 0, reach: int = 1, irregular: bool = False):
        self.size, self.G, self.real = size, G, real
        n = size
        self.n_buffers, self.n_chunks, self.has_halos = n_buffers, n_chunks, halos
        self.table_rows = table_rows
        self.key = (size, G, real, n_buffers, n_chunks, halos, table_rows, reach, irregular)
        self.irregular = irregular
        fb = ti.FieldsBuilder()
        self.coefficients = ti.field(ti.f64)      # the lattice's pair coefficients c_1 .. c_K
        fb.dense(ti.i, reach).place(self.coefficients)
        self.h, self.hu, self.Z = ti.field(real), ti.field(real), ti.field(real)
        self.buffers = [(ti.field(real), ti.field(real)) for _ in range(n_buffers)]
        flat = [self.h, self.hu, self.Z] + [f for pair in self.buffers for f in pair]
        if irregular:
            # irregular particles (discretization/particles.py): positions, omega_i, and
            # the largest 1 / omega_j within the reach (the step bound's per-particle scale)
            self.x, self.weight, self.speed_scale = ti.field(ti.f64), ti.field(real), ti.field(real)
            flat += [self.x, self.weight, self.speed_scale]
        for f in flat:   # one dense array each (structure of arrays, as the assembly reads them)
            fb.dense(ti.i, n + 2 * G).place(f, offset=(-G,))
        if halos:  # h, hu at b - G .. b + G of each chunk boundary b (assembly.window)
            self.halo_h, self.halo_hu = ti.field(real), ti.field(real)
            for f in (self.halo_h, self.halo_hu):
                fb.dense(ti.ij, (n_chunks, 2 * G + 1)).place(f)
        for name, kind in RUN_SCALARS.items():
            setattr(self, name, ti.field(scalar_type(kind, real)))
            fb.place(getattr(self, name))
        if table_rows:
            self.bc_t, self.bc_v = ti.field(ti.f64), ti.field(ti.f64)
            fb.dense(ti.ij, (2 * len(SIDES), table_rows)).place(self.bc_t, self.bc_v)
            self.bc_rows = ti.field(ti.i32)
            fb.dense(ti.i, 2 * len(SIDES)).place(self.bc_rows)
        self._tree = fb.finalize()
        self.solvers = {}          # solver key -> solver compiled on these fields
        item = 8 if real == ti.f64 else 4
        self.bytes = ((3 + 2 * n_buffers + 3 * irregular) * (n + 2 * G)
                      + (2 * n_chunks * (2 * G + 1) if halos else 0)) * item + 64 * table_rows

    def side(self, name: str, side: str):
        """The scalar ``name`` of one end, e.g. ``side("bc_far_h", "left")``."""
        return getattr(self, f"{name}_{side}")

    def clear_run_state(self):
        """Zero the run state and flags (a reused tree must not carry a previous scene's)."""
        for name in (*RUN_STATE, *FLAGS):
            getattr(self, name)[None] = 0

    def padded(self, values, dtype):
        """``values`` over ``-G .. count + G - 1`` as an array over the whole tree (zeros after)."""
        out = np.zeros(self.size + 2 * self.G, dtype=dtype)
        out[:len(values)] = values
        return out

    def save_run_state(self) -> dict:
        return {name: getattr(self, name)[None] for name in RUN_STATE}

    def restore_run_state(self, saved: dict):
        for name, value in saved.items():
            getattr(self, name)[None] = value

    def destroy(self):
        self.solvers.clear()
        self._tree.destroy()
