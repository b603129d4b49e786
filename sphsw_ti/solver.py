"""The solver of one scene: a pair operator, a sweep schedule and a time stepper, built on a
lattice of fields, each module readable alone:

- ``operator.py``: what a pair contributes and a particle's rates (the scheme's formulas);
- ``sweep.py``: how the pairs of a stage are visited (``window`` on CPUs, ``particle`` on GPUs);
- ``stepper.py``: SSP stages, adaptive ``dt``, step rejection, the many-steps-per-launch loop;
- ``lattice.py``: the fields, freed or reused when a scene is dropped;
- ``boundary.py``: the ghost particles.

``build`` returns a solver compiled for the lattice, reusing one the lattice already holds for
the same compile-time choices (its kernels are compiled once per lattice and choice).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import taichi as ti

from . import boundary
from .fluxes import FLUXES
from .integrators import PREDICTED, STAGE_WEIGHTS
from .limiters import LIMITERS
from .operator import PairOperator
from .stepper import SSPStepper
from .sweep import ParticleSweep, WindowSweep

SWEEP_CLASSES = {"window": WindowSweep, "particle": ParticleSweep}
REAL = {"f64": ti.f64, "f32": ti.f32}


@dataclass(frozen=True)
class Scheme:
    """The compile-time choices of one solver (what its kernels are specialized on)."""
    flux: object
    limiter: object
    order: int
    integrator: str
    banks: bool
    g: float
    sweep: str
    coefficients: tuple
    bc: tuple
    flat: bool
    wet: bool
    fixed_step: bool
    source: object = None
    sources: object = None          # sources.SourceSpec (friction, rain, infiltration) or None
    x_ratio: object = None          # operator.X_RATIO when built (the tall-bottom fraction bound)
    balance: str = "rest"           # "rest" | "moving" (operator.py, docs/fully_well_balanced.md)
    bore_limiter: object = None     # order 2: the limiter at moving bores (operator._moving_bore)

    @property
    def ghost_width(self) -> int:
        """Ghosts per side: the kernel's reach, plus one for order 2's slope stencils."""
        return len(self.coefficients) + (1 if self.order == 2 else 0)

    @property
    def continues_ghosts(self) -> bool:
        return continues_ghosts(self.order, self.balance)

    @property
    def predicted(self) -> bool:
        """A one-stage update from predicted states (``integrators.PREDICTED``)."""
        return self.integrator in PREDICTED

    @property
    def abs_sum(self) -> float:
        """``sum_k c_k``, doubled at order 2 (MUSCL's midpoint values may hold twice a
        particle's content) except for a predicted update, which runs at the first-order bound
        and checks positivity: ``dt = cfl / (lambda * abs_sum)`` (stepper.py)."""
        doubled = self.order == 2 and not self.predicted
        return float(sum(self.coefficients)) * (2.0 if doubled else 1.0)


def continues_ghosts(order: int, balance: str) -> bool:
    """Whether open ends continue the bed and the state along the interior's limited slopes
    (``boundary.continue_ghost``): at order 2 with the rest balance, where flat ghosts made the
    open ends first order. The moving balance keeps flat ghosts: the edge state copied over the
    edge's bed lies on the edge's steady state, which that balance then keeps exactly."""
    return order == 2 and balance == "rest"


def lam_floor(bc, Z_internal, g, series=None, rain_depth=None) -> float:
    """A bound of the imposed ghosts' wave speed (``boundary.lam_floor``: at the critical depth
    for a discharge, the imposed state for discharge + height), so the step stays bounded when
    the domain starts dry and at rest (``lambda = 0`` inside); a table series counts with its
    peak ``|q|`` and lowest ``h``. The stepper also adds the ghosts' own speed each step.
    ``rain_depth`` (a scene with rain: its depth scale): rain on a dry, still domain bounds
    ``dt`` by a wave as deep as the relief, ``sqrt(g max(max Z, rain_depth))``."""
    series = series or {}
    out = 0.0
    for side, name, spec in ((-1, "left", bc[0]), (1, "right", bc[1])):
        q_s, h_s = series.get((name, "discharge")), series.get((name, "height"))
        if (q_s is not None and q_s.is_callable) or (h_s is not None and h_s.is_callable):
            continue
        q_peak = None if q_s is None else q_s.peak()
        h_low = None if h_s is None else float(h_s.values.min())
        out = max(out, boundary.lam_floor(spec, float(Z_internal[0 if side < 0 else -1]), g,
                                          q_peak, h_low))
    if rain_depth is not None:
        out = max(out, float(np.sqrt(g * max(Z_internal.max(), rain_depth))))
    return out


def lattice_shape(scheme: Scheme, n: int, dtype: str, table_rows: int = 0) -> dict:
    """What ``lattice.POOL.acquire`` needs for ``scheme`` at ``n`` particles (``table_rows``:
    rows of the boundary time series, 0 without)."""
    in_place = SWEEP_CLASSES[scheme.sweep].in_place
    stages = len(STAGE_WEIGHTS[scheme.integrator])
    n_chunks = (n + WindowSweep.CHUNK - 1) // WindowSweep.CHUNK
    return dict(n=n, G=scheme.ghost_width, real=REAL[dtype],
                n_buffers=SSPStepper.buffers_needed(stages, in_place, scheme.predicted),
                n_chunks=n_chunks, halos=in_place and stages == 1 and n_chunks > 1,
                table_rows=table_rows)


class HybridSolver:
    """The operator and the stepper of one scheme over one lattice; the kernels are the
    stepper's: ``advance_serial``, ``step_parallel``, ``refresh_speed``, ``total_depth``.
    ``source_fields_for``: what an ensemble (``ensemble.py``) replaces to run the same code
    over many scenes."""

    @staticmethod
    def source_fields_for(lattice, rain_steps):
        from .sources import fields_for
        return fields_for(lattice, rain_steps)

    def __init__(self, lattice, scheme: Scheme):
        self.lattice, self.scheme = lattice, scheme

        def named(table, value):            # a name from Options, or the user's own object
            return table[value] if isinstance(value, str) else value
        self.op = PairOperator(real=lattice.real, g=scheme.g, flux=named(FLUXES, scheme.flux),
                               limiter=named(LIMITERS, scheme.limiter),
                               order=scheme.order, flat=scheme.flat, wet=scheme.wet,
                               banks=scheme.banks, abs_sum=float(sum(scheme.coefficients)),
                               scene=lattice, source=scheme.source,
                               x_ratio=scheme.x_ratio, balance=scheme.balance,
                               predicted=scheme.predicted,
                               bore_limiter=named(LIMITERS, scheme.bore_limiter))
        self.sources = None
        if scheme.sources is not None and scheme.sources.active:
            from .sources import SourceTerms
            self.source_fields = self.source_fields_for(lattice, scheme.sources.rain_steps)
            self.sources = SourceTerms(lattice, scheme.sources, self.source_fields,
                                       STAGE_WEIGHTS[scheme.integrator])
        self.stepper = SSPStepper(lattice, self.op, SWEEP_CLASSES[scheme.sweep],
                                  coefficients=scheme.coefficients, order=scheme.order,
                                  stage_weights=STAGE_WEIGHTS[scheme.integrator], bc=scheme.bc,
                                  abs_sum=scheme.abs_sum, fixed_step=scheme.fixed_step,
                                  continue_ghosts=scheme.continues_ghosts, sources=self.sources)
        self.advance_serial = self.stepper.advance_serial
        self.step_parallel = self.stepper.step_parallel
        self.refresh_speed = self.stepper.refresh_speed
        self.total_depth = self.stepper.total_depth


def build(lattice, scheme: Scheme) -> HybridSolver:
    """The solver for ``scheme`` on ``lattice``, compiled once per lattice and scheme."""
    solver = lattice.solvers.get(scheme)
    if solver is None:
        solver = lattice.solvers[scheme] = HybridSolver(lattice, scheme)
    return solver
