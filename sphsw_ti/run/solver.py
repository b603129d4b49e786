"""The solver of one scene, built from named parts over the scene's fields:

- the pair scheme (``scheme``: the balance's records, pair and source terms);
- the assembly (``assembly``: how a stage visits the pairs, ``window`` or ``particle``);
- the ghosts and the open ends' booking (``boundaries``);
- the sources (``sources.terms``), compiled in only when a scene has them;
- the stepper (``stepping``: stages, step control, the kernels).

``Choices`` is the one place where ``Options`` and the scene's facts meet: every part reads
what it needs from it (never a copy), its ``*_impl`` properties are the one place a name
becomes an implementation, and it keys the solvers compiled on a scene's fields (``build``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import taichi as ti

from ..assembly import ASSEMBLIES
from ..assembly.window import WindowAssembly
from ..boundaries.ghosts import Ghosts
from ..runtime.fields import size_for
from ..scheme import pair_scheme
from ..scheme.fluxes import FLUXES
from ..scheme.limiters import LIMITERS
from ..sources.terms import SourceTerms, fields_for
from ..stepping.integrators import PREDICTED, STAGE_WEIGHTS
from ..stepping.stepper import Stepper

REAL = {"f64": ti.f64, "f32": ti.f32}


def _impl(table, value):
    """A name from ``table``, or the user's own object as it is."""
    return table[value] if isinstance(value, str) else value


@dataclass(frozen=True)
class Choices:
    """The compile-time choices of one solver (what its kernels are specialized on)."""
    flux: object
    limiter: object
    bore_limiter: object            # order 2: the limiter at moving bores, or None
    order: int
    integrator: str                 # the one that runs (never "auto")
    balance: str                    # "rest" | "moving" | "auto"
    banks: bool
    fraction_cap: object            # the tall-bottom fraction bound, or None
    g: float
    assembly: str                   # "window" | "particle"
    reach: int                      # the lattice's neighbour offsets K (c_k are data)
    bc: tuple                       # (left, right) boundaries.specs.BoundarySpec
    flat: bool                      # specializations: a constant bed ...
    wet: bool                       # ... no dry particle ...
    fixed_step: bool                # ... a given dt
    source: object = None           # the pointwise source hook (a ti.func) or None
    sources: object = None          # sources.specs.SourceSpec (friction, rain, infiltration) or None
    irregular: bool = False         # particles anywhere (discretization/particles.py), not the lattice

    @classmethod
    def of(cls, options, *, integrator, assembly, reach, bc, flat, wet, fixed_step,
           source=None, sources=None, irregular=False) -> "Choices":
        """The choices of ``options`` (``run.options.Options``) for a scene with these facts."""
        return cls(flux=options.flux, limiter=options.limiter,
                   bore_limiter=options.bore_limiter_for(integrator),
                   order=options.order, integrator=integrator, balance=options.balance,
                   banks=options.banks, fraction_cap=options.fraction_cap, g=options.g,
                   assembly=assembly, reach=int(reach), bc=tuple(bc),
                   flat=flat, wet=wet, fixed_step=fixed_step, source=source,
                   sources=sources if sources is not None and sources.active else None,
                   irregular=bool(irregular))

    @property
    def flux_impl(self):
        return _impl(FLUXES, self.flux)

    @property
    def limiter_impl(self):
        return _impl(LIMITERS, self.limiter)

    @property
    def bore_limiter_impl(self):
        return None if self.bore_limiter is None else _impl(LIMITERS, self.bore_limiter)

    @property
    def stage_weights(self) -> tuple:
        return STAGE_WEIGHTS[self.integrator]

    @property
    def predicted(self) -> bool:
        """A one-stage update from predicted states (``integrators.PREDICTED``)."""
        return self.integrator in PREDICTED

    @property
    def ghost_width(self) -> int:
        """Ghosts per side: the kernel's reach, plus one for order 2's slope stencils."""
        return self.reach + (1 if self.order == 2 else 0)

    @property
    def continues_ghosts(self) -> bool:
        return continues_ghosts(self.order, self.balance)

    def bound_sum(self, coefficients) -> float:
        """``sum_k c_k``, doubled at order 2 (MUSCL's midpoint values may hold twice a
        particle's content) except for a predicted update, which runs at the first-order bound
        and checks positivity: ``dt = cfl / (lambda * bound_sum)`` (stepping.control)."""
        doubled = self.order == 2 and not self.predicted
        return float(sum(coefficients)) * (2.0 if doubled else 1.0)


def lattice_constants(choices: Choices, coefficients, real) -> dict:
    """What the kernels read from a scene's fields that follows from its lattice's pair
    coefficients (data, not compile-time: scenes of other spacings share kernels):
    ``bound_sum`` (the positivity bound's, ``Choices.bound_sum``), ``half_inv_dx``
    (``sum_k k c_k / 2``: MUSCL–Hancock's ``dt / 2dx``), ``xbar_tol`` (``64 eps sum_k c_k``: below
    it ``Xbar``'s denominator is round-off, scheme_notes §1)."""
    eps = float(np.finfo(np.float64 if real == ti.f64 else np.float32).eps)
    return {"bound_sum": choices.bound_sum(coefficients),
            "half_inv_dx": 0.5 * sum(k * c for k, c in enumerate(coefficients, start=1)),
            "xbar_tol": 64.0 * eps * float(sum(coefficients))}


def continues_ghosts(order: int, balance: str) -> bool:
    """Whether open ends continue the bed and the state along the interior's limited slopes
    (``boundaries.ghosts.continue_ghost``): at order 2 with the rest and the auto balance, where
    flat ghosts made the open ends first order (the auto balance puts them on the end's steady
    state where the end lies on one, ``AutoBalance.steady_ghost``). The moving balance keeps
    flat ghosts: the edge state copied over the edge's bed lies on the edge's steady state,
    which that balance then keeps exactly."""
    return order == 2 and balance in ("rest", "auto")


def fields_shape(choices: Choices, n: int, dtype: str, table_rows: int = 0) -> dict:
    """What ``runtime.pool.POOL.acquire`` needs for ``choices`` at ``n`` particles: a tree of
    ``size_for(n)`` particles (``table_rows``: rows of the boundary time series, 0 without)."""
    in_place = ASSEMBLIES[choices.assembly].in_place
    stages = len(choices.stage_weights)
    size = size_for(n)
    n_chunks = (size + WindowAssembly.CHUNK - 1) // WindowAssembly.CHUNK
    return dict(size=size, G=choices.ghost_width, real=REAL[dtype],
                n_buffers=Stepper.buffers_needed(stages, in_place, choices.predicted),
                n_chunks=n_chunks, halos=in_place and stages == 1 and n_chunks > 1,
                table_rows=table_rows, reach=choices.reach, irregular=choices.irregular)


@dataclass(frozen=True)
class SolverParts:
    """The scene's compiled parts, for tools that build their own kernels from the solver's
    ``ti.func`` functions (``bench.profile``'s phase loops): the ``fields`` (and run scalars),
    the pair ``scheme``, the ``stepper`` (its kernels ``advance_serial``, ``step_parallel``).
    Read only: writing them bypasses ``set_state`` and the run's checks. ``owner`` keeps the
    simulation alive while the parts are held."""
    fields: object
    scheme: object
    stepper: object
    owner: object


class Solver:
    """The parts of one ``Choices`` over one scene's fields; its kernels are the stepper's
    (``advance_serial``, ``step_parallel``, ``refresh_speed``, ``total_depth``).
    ``source_fields_for``: what an ensemble replaces to run the same code over many scenes."""

    @staticmethod
    def source_fields_for(fields, rain_steps):
        return fields_for(fields, rain_steps)

    def __init__(self, fields, choices: Choices):
        self.fields, self.choices = fields, choices
        self.scheme = pair_scheme(choices, fields)
        self.sources = self.source_fields = None
        if choices.sources is not None:
            self.source_fields = self.source_fields_for(fields, choices.sources.rain_steps)
            self.sources = SourceTerms(fields, choices.sources, self.source_fields,
                                       choices.stage_weights)
        self.ghosts = Ghosts(fields, self.scheme, choices.bc, choices.continues_ghosts)
        self.stepper = Stepper(fields, choices, self.scheme, ASSEMBLIES[choices.assembly],
                               self.ghosts, self.sources)
        self.advance_serial = self.stepper.advance_serial
        self.step_parallel = self.stepper.step_parallel
        self.refresh_speed = self.stepper.refresh_speed
        self.total_depth = self.stepper.total_depth

    def parts(self, owner) -> SolverParts:
        """The fields, pair scheme and stepper this solver runs (``Simulation.parts``);
        ``owner`` the simulation that keeps them alive."""
        return SolverParts(self.fields, self.scheme, self.stepper, owner)

    def write_sources(self, friction, rain, infiltration):
        """The scene's source coefficients and rain table into the source fields (none
        without sources)."""
        if self.source_fields is not None:
            self.source_fields.write(friction, rain, infiltration)

    def clear_sources(self):
        """The booked rain and infiltration back to 0."""
        if self.source_fields is not None:
            self.source_fields.clear()

    def save_state(self, h, hu):
        """The state into the device arrays ``h``, ``hu`` (``Stepper.save_state``); returns
        the booked source volumes with it (None without sources), for ``restore_state``."""
        self.stepper.save_state(h, hu)
        return None if self.source_fields is None else self.source_fields.vol.to_numpy()

    def restore_state(self, h, hu, volumes):
        """Back to what ``save_state`` saved."""
        self.stepper.restore_state(h, hu)
        if volumes is not None:
            self.source_fields.vol.from_numpy(volumes)

    def source_volumes(self, unit: float) -> tuple:
        """``(rain, infiltration)`` booked since the sources were cleared, times ``unit``
        (``SourceFields.volumes``); ``(0, 0)`` without sources."""
        if self.source_fields is None:
            return 0.0, 0.0
        return self.source_fields.volumes(unit)


def build(fields, choices: Choices) -> Solver:
    """The solver for ``choices`` on ``fields``, compiled once per fields tree and choices."""
    solver = fields.solvers.get(choices)
    if solver is None:
        solver = fields.solvers[choices] = Solver(fields, choices)
    return solver
