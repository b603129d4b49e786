"""One scene's inputs, validated once and shared by ``Simulation`` and ``Ensemble`` (an ensemble
member is a ``Scene`` on the ensemble's lattice): the lattice, the options, the bed, the initial
state, the boundaries and the sources, and what follows from them — the internal datum, the
depth scale, the integrator that runs and the compile-time ``Choices``.

Every check raises a ``ValueError`` that names the bad parameter and the allowed range before
anything is allocated.
"""
from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass

import numpy as np

from ..boundaries import ghosts
from ..boundaries.specs import parse_bc_series, tabled
from ..discretization.lattice import SIDES, UniformLattice
from ..scheme.base import depth_thresholds
from ..sources import specs as source_specs
from ..validation import magnitude_limit, profile, shown, within_limit
from .options import Options, check_cfl, unknown_option
from .solver import Choices, continues_ghosts

# A scene starts as "cannot dry" (no wet/dry branches) when its shallowest particle holds at least
# this fraction of the deepest; should one still fall to the shore depth, ``run`` redoes the call
# on the general path, so this threshold only decides how likely that costly switch is.
WET_FRACTION = 1e-3


def wet_everywhere(h, h_scale) -> bool:
    """A scene wet everywhere: every depth at least ``WET_FRACTION`` of its deepest ``h_scale``
    (it may compile the ``wet`` path, and ``integrator="auto"`` runs MUSCL–Hancock on it)."""
    return float(np.min(h)) >= WET_FRACTION * h_scale


def merge_options(options, option_values: dict) -> Options:
    """``options`` (default ``Options()``) with the keyword ``option_values`` replaced; an
    unknown name is a ``ValueError`` naming it (and its new name where it was renamed)."""
    options = Options() if options is None else options
    if not isinstance(options, Options):
        raise ValueError(f"options must be an Options, got {type(options).__name__}")
    if option_values:
        error = unknown_option(option_values)
        if error is not None:
            raise error
        options = dataclasses.replace(options, **option_values)
    return options


def check_bc_magnitudes(bc, series, limit, sides=SIDES):
    """Each end's discharge and height (constants and table values) within ``+-limit`` (the
    pair fluxes overflow beyond); a ``ValueError`` names the side and key. ``bc``: the specs
    of ``sides`` in order (the plane's: ``plane.lattice.SIDES_2D``)."""
    for side, spec in zip(sides, bc):
        for key, value in (("discharge", spec.q), ("height", spec.h)):
            s = series.get((side, key))
            peak = s.peak() if s is not None else abs(value)
            if peak is not None:
                within_limit(f"bc ({side}) {key}", peak, limit)


@dataclass(frozen=True)
class Sources:
    """A scene's friction, rain and infiltration, parsed: the compile-time ``spec`` (None
    without any) and the data written into the source fields."""
    spec: object                 # sources.specs.SourceSpec, or None
    friction: object             # per-particle k of -k |q| q / h^alpha (tau for linear), or None
    rain: object                 # (times, rates) table, or None
    infiltration: object         # a rate, or None

    @classmethod
    def parse(cls, x, g, *, friction=None, rain=None, infiltration=None,
              limit=None) -> "Sources":
        """``limit``: the largest coefficient or rate (``validation.magnitude_limit``)."""
        law, coef = source_specs.parse_friction(friction, x, limit)
        rain_table = source_specs.parse_rain(rain, x, limit)
        infiltration = source_specs.parse_infiltration(infiltration, limit)
        spec = source_specs.SourceSpec(friction=law, rain=rain_table is not None,
                                       rain_steps=1 if rain_table is None else len(rain_table[0]),
                                       infiltration=infiltration is not None)
        return cls(spec if spec.active else None,
                   None if law is None else source_specs.friction_factor(law, coef, g),
                   rain_table, infiltration)


@dataclass(frozen=True)
class Scene:
    """A validated scene (build it with ``Scene.build``)."""
    lattice: UniformLattice
    options: Options
    Z: np.ndarray                # the bed in the user's datum
    h: np.ndarray                # the initial state
    hu: np.ndarray
    bc: tuple                    # (left, right) BoundarySpec
    series: dict                 # {(side, key): TimeSeries}
    sources: Sources
    source: object               # the pointwise source hook, or None

    @classmethod
    def build(cls, lattice: UniformLattice, options: Options, *, topography=0.0, h0=1.0,
              hu0=0.0, bc="wall", source=None, friction=None, rain=None, infiltration=None,
              bc_base=None) -> "Scene":
        """Check every input on ``lattice``'s particles (``validation.profile``: a number, a
        callable of ``x`` or an array of length ``n``; magnitudes the fluxes cannot overflow
        on); a ``ValueError`` names the bad one."""
        (left, right), series = parse_bc_series(bc, base=bc_base)
        x = lattice.x
        limit = magnitude_limit(options.g, options.dtype)
        check_bc_magnitudes((left, right), series, limit)
        Z = profile("topography", topography, x, limit=limit)
        if Z.max() - Z.min() > limit:
            raise ValueError(f"topography must span at most {limit:g}, got {Z.max() - Z.min():.3g}")
        h = profile("h0", h0, x, nonnegative=True, limit=limit)
        hu = profile("hu0", hu0, x, limit=limit)
        sources = Sources.parse(x, options.g, friction=friction, rain=rain,
                                infiltration=infiltration, limit=limit)
        if source is not None and not callable(source):
            raise ValueError(f"source must be a ti.func (i, h, u, H) -> (dh/dt, dhu/dt), got {shown(source)}")
        scene = cls(lattice, options, Z, h, hu, (left, right), series, sources, source)
        check_cfl(options.cfl, scene.integrator)          # integrator="auto" decided here
        return scene

    # ------------------------------------------------------------------ what follows
    @property
    def h_scale(self) -> float:
        """The deepest initial water (1 on a dry scene): the scale of the depth thresholds."""
        return float(self.h.max()) if self.h.max() > 0 else 1.0

    @property
    def starts_wet(self) -> bool:
        return wet_everywhere(self.h, self.h_scale)

    @property
    def integrator(self) -> str:
        """The integrator that runs (``Options.integrator_for``: ``"auto"`` picks by the
        initial state)."""
        return self.options.integrator_for(self.starts_wet)

    def emerged(self) -> bool:
        """A dry particle whose bed stands at or above a wet neighbour's free surface."""
        H = self.Z + self.h
        dry, wet = self.h <= 0.0, self.h > 0.0
        return bool(np.any(dry[1:] & wet[:-1] & (self.Z[1:] >= H[:-1]))
                    or np.any(dry[:-1] & wet[1:] & (self.Z[:-1] >= H[1:])))

    def warn_unstable(self, stacklevel=3):
        """A warning where the options are known to be unstable on every scene, or (``banks=False``)
        not to keep this one's lake at rest."""
        if not self.options.banks and self.emerged():
            warnings.warn("banks=False on a scene with emerged bed: without dry banks the "
                          "shoreline pairs move a lake at rest (by 0.29 in h next to an emerged "
                          "bump); use banks=True", RuntimeWarning, stacklevel=stacklevel)
        if self.options.order == 2 and self.integrator == "euler":
            warnings.warn("order=2 with integrator='euler' is linearly unstable: on a lake at "
                          "rest 1e-10 noise grows to |hu| ~ 1 in 3000 steps at cfl 0.9 (5e-2 at "
                          "cfl 0.5); use integrator='ssprk2' or 'ssprk3', or order=1",
                          RuntimeWarning, stacklevel=stacklevel)

    @property
    def extends_ghosts(self) -> bool:
        return continues_ghosts(self.options.order, self.options.balance)

    def datum(self, Z=None) -> float:
        """The lowest bed, the ghosts' continued bed at open ends included (``ghosts.datum``):
        internal ``Z - datum >= 0`` keeps ``H > 0`` where wet."""
        return ghosts.datum(self.Z if Z is None else Z, self.lattice.ghost_width(self.options.order),
                            *self.bc, extend=self.extends_ghosts)

    def ghost_bed(self, Z, z_datum, G) -> np.ndarray:
        """The internal bed over the particles and their ghosts (``ghosts.ghost_topography``)."""
        return ghosts.ghost_topography(Z - z_datum, G, *self.bc, extend=self.extends_ghosts)

    def thresholds(self, real) -> dict:
        return depth_thresholds(self.h_scale, real)

    def lam_floor(self, Z=None, z_datum=None) -> float:
        """The step floor (``ghosts.step_floor``) of the bed and boundaries."""
        Z = self.Z if Z is None else Z
        z_datum = self.datum(Z) if z_datum is None else z_datum
        rain = self.sources.spec is not None and self.sources.spec.rain
        return ghosts.step_floor(self.bc, Z - z_datum, self.options.g, self.series,
                                 rain_depth=self.h_scale if rain else None)

    def flags(self, real) -> dict:
        """The specializations this scene may compile (``Options.specialize``)."""
        allowed = set(self.options.specialize)
        wet = "wet" in allowed and self.starts_wet
        if wet and float(self.h.min()) <= self.thresholds(real)["shore_depth"]:
            wet = False
        # the moving balance's order 2 reconstructs (q, E) along the pair, not the rest
        # balance's (H, u): its flat beds have no compiled-away path of the same bits (the
        # auto balance takes the rest pair everywhere on them)
        flat = (bool(np.all(self.Z == self.Z[0]))
                and not (self.options.balance == "moving" and self.options.order == 2))
        return {"flat": "flat" in allowed and flat, "wet": wet,
                "fixed_step": "fixed_dt" in allowed and self.options.dt is not None}

    def choices(self, assembly: str, real, *, per_member=False, **flags) -> Choices:
        """The compile-time choices of this scene (``Choices.of``: the one plumbing point);
        ``per_member``: the boundary values as per-member tables (an ensemble); ``flags``
        override the specializations of ``flags(real)``."""
        chosen = {**self.flags(real), **flags}
        bc = tuple(tabled(spec) for spec in self.bc) if per_member else self.bc
        return Choices.of(self.options, integrator=self.integrator, assembly=assembly,
                          reach=self.lattice.reach, bc=bc, source=self.source,
                          irregular=self.lattice.irregular,
                          sources=self.sources.spec, **chosen)
