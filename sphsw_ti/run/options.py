"""The solver options: one frozen dataclass, validated once, used by the ``Simulation`` and
``Ensemble`` keywords, the ``[solver]`` table of a case file, the bench and the results JSON.

Options hold names (or the user's own objects): ``flux``, ``kernel``, ``limiter`` and
``bore_limiter`` take a name from the vocabularies below or an object — a flux is a
``ti.func (H_L, u_L, c_L, H_R, u_R, c_R, g) -> (F^H, F^Hu)`` (``scheme/fluxes.py``), a kernel a
``discretization.kernels.SmoothingKernel``, a limiter a ``ti.func (a, b) -> slope``
(``scheme/limiters.py``). The one place names become implementations is
``Choices`` in ``run/solver.py`` (its ``*_impl`` properties); this module imports none of them.
"""
from __future__ import annotations

import dataclasses
import itertools
import numbers
from dataclasses import dataclass, field, fields

from ..discretization.kernels import SmoothingKernel
from ..runtime.backend import ARCHS
from ..validation import choice, finite_number, integer, magnitude_limit, shown

# The vocabularies of the named choices (tests/test_architecture.py checks each against its
# implementation's registry).
FLUXES = ("hll", "rusanov")                          # scheme.fluxes.FLUXES
KERNELS = ("bell", "wendland_c2", "cubic_spline")    # discretization.kernels.KERNELS
LIMITERS = ("minmod", "mc", "van_albada")            # scheme.limiters.LIMITERS
INTEGRATORS = ("euler", "ssprk2", "ssprk3", "hancock")   # stepping.integrators.STAGE_WEIGHTS
PREDICTED = ("hancock",)                             # stepping.integrators.PREDICTED
ASSEMBLIES = ("window", "particle")                  # assembly.ASSEMBLIES
BALANCES = ("rest", "moving", "auto")                      # scheme.BALANCES
DTYPES = ("f64", "f32")
LOOPS = ("auto", "serial", "parallel")
# What a scene may have compiled away (``specialize``); each gives the same bits as the general path.
SPECIALIZATIONS = ("flat", "wet", "fixed_dt")
# The largest cfl an integrator keeps a lake at rest over a bump with (1e4 steps): MUSCL–Hancock
# at cfl 1.0 grows |H - H0| to 2.2e-3, at 0.99 it stays at round-off; the others run to 1.
CFL_MAX = {"hancock": 0.99}


def check_cfl(cfl, integrator: str) -> float:
    """``cfl`` in ``(0, CFL_MAX[integrator]]`` (1 where not listed), else a ``ValueError``."""
    cfl = finite_number("cfl", cfl, low=0.0, high=1.0)
    high = CFL_MAX.get(integrator, 1.0)
    if cfl > high:
        raise ValueError(f"cfl = {cfl:g} is above {high:g}, the largest {integrator!r} keeps a "
                         f"lake at rest with (cfl must be in (0, {high:g}] for it)")
    return cfl


# Options renamed since they were first released: the old name is refused with the new one.
RENAMED = {"shore_walls": "banks", "sweep": "assembly"}


def _named_or_object(name, value, names, *, check):
    """A name from ``names``, or an object that ``check`` accepts (the user's own)."""
    if isinstance(value, str):
        return choice(name, value, names)
    if check(value):
        return value
    raise ValueError(f"{name} must be one of {sorted(names)} or your own object, got {shown(value)}")


def _is_kernel(value) -> bool:
    return isinstance(value, SmoothingKernel)


def label(value) -> str:
    """The name to record for an option given as a name or an object."""
    if isinstance(value, str):
        return value
    return getattr(value, "name", None) or getattr(value, "__name__", None) or repr(value)


def _specializations(specialize):
    """``True`` (all), ``False`` (none) or a collection of names from ``SPECIALIZATIONS``."""
    if specialize is True or specialize is False:
        return tuple(SPECIALIZATIONS) if specialize else ()
    if isinstance(specialize, str) or not hasattr(specialize, "__iter__"):
        raise ValueError(f"specialize must be True, False or a collection of {list(SPECIALIZATIONS)}, "
                         f"got {shown(specialize)}")
    if hasattr(specialize, "__len__"):
        names = list(specialize)
    else:       # an iterator: one more name than exist is taken, so an endless one is refused
        names = list(itertools.islice(specialize, len(SPECIALIZATIONS) + 1))
        if len(names) > len(SPECIALIZATIONS):
            raise ValueError(f"specialize must name at most the {len(SPECIALIZATIONS)} of "
                             f"{list(SPECIALIZATIONS)}, got an iterator of more")
    if not all(isinstance(s, str) for s in names):        # set() of a dict raises TypeError
        raise ValueError(f"specialize must name only {list(SPECIALIZATIONS)}, got {shown(specialize)}")
    unknown = set(names) - set(SPECIALIZATIONS)
    if unknown:
        raise ValueError(f"specialize must name only {list(SPECIALIZATIONS)}, got {sorted(unknown)}")
    return tuple(s for s in SPECIALIZATIONS if s in names)


def unknown_option(names, where=None) -> ValueError | None:
    """The error for the first name in ``names`` that is not an option (``None`` if all are):
    ``unknown option 'x'`` (keywords) or ``unknown key 'x' in <where>`` (a table)."""
    unknown = sorted(set(names) - set(Options.names()))
    if not unknown:
        return None
    hint = f" (renamed to {RENAMED[unknown[0]]!r})" if unknown[0] in RENAMED else ""
    what = f"option {unknown[0]!r}" if where is None else f"key {unknown[0]!r} in {where}"
    return ValueError(f"unknown {what}{hint}; allowed: {sorted(Options.names())}")


@dataclass(frozen=True)
class Options:
    """How to solve: every choice of the scheme, the time loop and the backend.

    - ``order``: 1 (the poster's scheme; its prototype is ``kappa=3, integrator="euler"``) or
      2 (MUSCL reconstruction of ``H, u, X`` along each pair with ``limiter``).
    - ``flux``: ``"hll"`` | ``"rusanov"`` | a flux ``ti.func``; ``kernel``: ``"bell"`` |
      ``"wendland_c2"`` | ``"cubic_spline"`` | a ``SmoothingKernel``, smoothing length
      ``kappa * dx``; ``limiter``: ``"mc"`` | ``"minmod"`` | ``"van_albada"`` | a ``ti.func``.
    - ``integrator``: ``"euler"`` | ``"ssprk2"`` | ``"ssprk3"`` | ``"hancock"`` (order 2:
      MUSCL–Hancock, one stage from states predicted to ``t + dt/2``, at the first-order bound)
      | ``"auto"`` (``integrator_for``: ``"hancock"`` at order 2 on a scene that starts wet
      everywhere, else ``"ssprk2"``).
    - ``cfl``: fraction of each order's positivity bound; ``dt``: ``None`` (adaptive) or a
      fixed step; ``max_retries``: rejected attempts allowed in a row (0: no rejection).
    - ``banks``: a pair whose dry member stands at or above the wet member's free surface is a
      dry bank for both (no mass flux, the wet member's hydrostatic pressure); ``False`` is the
      poster's scheme at shorelines.
    - ``specialize``: compile away what a scene does not need (``True``, ``False`` or names
      from ``SPECIALIZATIONS``), each giving the general path's bits.
    - ``loop``: ``"serial"`` (many steps per launch) | ``"parallel"`` (a launch a step) |
      ``"auto"``; ``assembly``: ``"window"`` (each pair once, the CPU default) | ``"particle"``
      (every particle its own pairs, the GPU default) | ``"auto"``. Every choice of loop and
      assembly gives the same bits.
    - ``balance``: ``"auto"``, the default (per pair: the moving balance's pair at bed jumps
      and steady flows between deep members, the hydrostatic pair across shocks over a raised
      bed, the rest balance's elsewhere; ``scheme/auto.py``: it keeps the lake at rest and the
      moving steady states, and converges at bed steps) | ``"rest"`` (the poster's source: the
      lake at rest is kept to round-off) | ``"moving"`` (a fully well-balanced hydrodynamic
      reconstruction along each pair: moving steady states ``hu = q``, ``u^2/2 + g (h + Z) =
      B`` are kept too, at both orders; ``docs/fully_well_balanced.md``).
    - ``bore_limiter``: order 2's limiter, for every reconstructed variable, where three
      particles straddle a moving bore (steep, wet on both sides, a jump of the surface,
      compressive, not stationary: ``PairScheme.moving_bore``), a name as for ``limiter``,
      ``None`` / ``"none"`` (``limiter`` everywhere) or ``"auto"`` (``bore_limiter_for``:
      none with MUSCL–Hancock and the rest or auto balance, whose unclipped
      midpoint values leave no post-shock oscillation; else ``"minmod"``, which removes MC's
      post-shock oscillation behind moving bores, docs/fully_well_balanced.md §8).
    - ``fraction_cap``: the bound of a pair's fraction over tall bottoms, as a multiple of the
      upwind member's fraction above the pair's higher bottom (docs/tall_topography.md);
      ``None``: no bound (the scheme before it, for comparisons).
    - ``arch``: ``"cpu"`` | ``"cuda"`` | ``"vulkan"`` | ``"auto"`` (a real GPU if there is one,
      else the CPU); ``dtype``: ``"f64"`` | ``"f32"``; ``g``: gravity.
    """

    flux: object = "hll"
    kernel: object = "bell"
    kappa: float = 2.0
    order: int = 2
    limiter: object = "mc"
    integrator: str = "auto"
    cfl: float = 0.9
    dt: float | None = None
    max_retries: int = 16
    banks: bool = True
    balance: str = "auto"
    bore_limiter: object = "auto"
    fraction_cap: float | None = 1.5
    specialize: tuple = field(default=True)
    loop: str = "auto"
    assembly: str = "auto"
    arch: str = "cpu"
    dtype: str = "f64"
    g: float = 9.81

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        put("flux", _named_or_object("flux", self.flux, FLUXES, check=callable))
        put("kernel", _named_or_object("kernel", self.kernel, KERNELS, check=_is_kernel))
        put("limiter", _named_or_object("limiter", self.limiter, LIMITERS, check=callable))
        if isinstance(self.kappa, bool) or not isinstance(self.kappa, numbers.Real):
            raise ValueError(f"kappa must be a number in (1, 16], got {shown(self.kappa)}")
        put("kappa", float(self.kappa))
        # a type check first: ``array in (1, 2)`` raises numpy's "truth value is ambiguous"
        if (isinstance(self.order, bool) or not isinstance(self.order, numbers.Real)
                or self.order not in (1, 2)):
            raise ValueError(f"order must be 1 (the poster's scheme) or 2 (MUSCL along pairs), "
                             f"got {shown(self.order)}")
        put("order", int(self.order))
        choice("integrator", self.integrator, ("auto",) + INTEGRATORS)
        if self.integrator in PREDICTED and self.order != 2:
            raise ValueError(f"integrator={self.integrator!r} needs order=2 (its predictor uses "
                             f"the limited slopes), got order={self.order}")
        put("cfl", check_cfl(self.cfl, self.integrator))
        if self.dt is not None:
            put("dt", finite_number("dt", self.dt, low=0.0))
        put("max_retries", integer("max_retries", self.max_retries, low=0, high=1 << 20))
        if not isinstance(self.banks, bool):
            raise ValueError(f"banks must be True or False, got {shown(self.banks)}")
        choice("balance", self.balance, BALANCES)
        if self.bore_limiter is None or (isinstance(self.bore_limiter, str)
                                         and self.bore_limiter == "none"):
            put("bore_limiter", None)
        elif isinstance(self.bore_limiter, str) and self.bore_limiter == "auto":
            pass
        elif isinstance(self.bore_limiter, str) and self.bore_limiter not in LIMITERS:
            raise ValueError(f"bore_limiter must be one of {sorted(LIMITERS)}, 'auto', 'none' "
                             f"(None) or your own ti.func, got {shown(self.bore_limiter)}")
        else:
            put("bore_limiter", _named_or_object("bore_limiter", self.bore_limiter, LIMITERS,
                                                 check=callable))
        if self.fraction_cap is not None:
            put("fraction_cap", finite_number("fraction_cap", self.fraction_cap, low=1.0,
                                              low_open=False, high=1e6))
        put("specialize", _specializations(self.specialize))
        choice("loop", self.loop, LOOPS)
        choice("assembly", self.assembly, ("auto",) + ASSEMBLIES)
        choice("arch", self.arch, ARCHS)
        choice("dtype", self.dtype, DTYPES)
        # beyond (max float / 1e6)^(1/3) no depth of 1 stays under validation.magnitude_limit
        g_max = float(f"{magnitude_limit(1.0, self.dtype):.3g}")
        put("g", finite_number("g", self.g, low=0.0, high=g_max))

    def integrator_for(self, starts_wet: bool) -> str:
        """The integrator that runs: ``integrator``, or for ``"auto"`` MUSCL–Hancock at order 2
        on a scene that starts wet everywhere, else SSP-RK2 (at dam-break fronts onto a dry bed
        Hancock's first-order Euler front is less accurate, and on bowls from n = 1600 on; a
        per-step choice from the fronts was measured and does not pay: docs/scheme_notes.md
        §2d)."""
        if self.integrator != "auto":
            return self.integrator
        return "hancock" if self.order == 2 and starts_wet else "ssprk2"

    def bore_limiter_for(self, integrator: str):
        """The limiter at moving bores that runs with ``integrator``: ``bore_limiter``, or for
        ``"auto"`` none with MUSCL–Hancock and the rest or auto balance (the rest pairs'
        midpoint values are not clipped to the pair's predicted range and leave no post-shock
        oscillation with MC: wall bores within 3 % of the exact jump's variation,
        docs/scheme_notes.md §2e), else
        ``"minmod"`` (SSP-RK stages, and the moving balance's reconstruction in ``(q, E)``:
        MC oscillates behind moving bores there, docs/fully_well_balanced.md §8)."""
        if not (isinstance(self.bore_limiter, str) and self.bore_limiter == "auto"):
            return self.bore_limiter
        return None if integrator in PREDICTED and self.balance in ("rest", "auto") else "minmod"

    @classmethod
    def names(cls) -> tuple:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, table: dict, where: str = "options") -> "Options":
        """From a mapping such as a case file's ``[solver]`` table; unknown keys are errors."""
        error = unknown_option(table, where)
        if error is not None:
            raise error
        return cls(**table)

    def replace(self, **changes) -> "Options":
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict:
        """Every option, objects by name: what a run's results record to reproduce it."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "bore_limiter" and value is None:
                value = "none"
            out[f.name] = label(value) if f.name in ("flux", "kernel", "limiter", "bore_limiter") else (
                list(value) if isinstance(value, tuple) else value)
        return out
