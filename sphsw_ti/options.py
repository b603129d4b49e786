"""The solver options: one frozen dataclass, validated once, used by the ``Simulation``
keywords, the ``[solver]`` table of a case file, the bench and the results JSON.

``flux``, ``kernel`` and ``limiter`` take a name or an object: a flux is a
``ti.func (H_L, u_L, c_L, H_R, u_R, c_R, g) -> (F^H, F^Hu)`` (``fluxes.py``), a kernel a
``smoothing.SmoothingKernel``, a limiter a ``ti.func (a, b) -> slope`` (``limiters.py``).
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field, fields

import numpy as np

from .fluxes import FLUXES
from .integrators import PREDICTED, STAGE_WEIGHTS
from .limiters import LIMITERS
from .smoothing import KERNELS, SmoothingKernel
from .sweep import SWEEPS

ARCHS = ("cpu", "cuda", "vulkan", "auto")
DTYPES = ("f64", "f32")
LOOPS = ("auto", "serial", "parallel")
BALANCES = ("rest", "moving")    # which steady states the scheme keeps exactly
# What a scene may have compiled away (``specialize``); each gives the same bits as the general path.
SPECIALIZATIONS = ("flat", "wet", "fixed_dt")


def _choice(name, value, allowed):
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name} must be one of {sorted(allowed)}, got {value!r}")
    return value


def finite_number(name, value, *, low=None, low_open=True, high=None):
    """``value`` as a float, or a ``ValueError`` naming ``name`` and the allowed range."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    value = float(value)
    if low is not None and (value <= low if low_open else value < low):
        raise ValueError(f"{name} must be {'>' if low_open else '>='} {low}, got {value!r}")
    if high is not None and value > high:
        raise ValueError(f"{name} must be <= {high}, got {value!r}")
    return value


def integer(name, value, *, low=None, high=None):
    """``value`` as an int (not a bool, not a float), within ``[low, high]``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        bound = (f"in [{low}, {high}]" if low is not None and high is not None else
                 f">= {low}" if low is not None else f"<= {high}")
        raise ValueError(f"{name} must be an integer {bound}, got {value}")
    return value


def magnitude_limit(g: float, dtype: str = "f64") -> float:
    """The largest depth, discharge or length a problem parameter (or profile value) may have:
    ``(max float / 1e6)^(1/3) / g``. The solver's pair fluxes multiply a wave speed
    ``sqrt(g h)`` by ``g h^2`` (about ``g^1.5 h^2.5``); beyond this bound they overflow."""
    big = float(np.finfo(np.float64 if dtype == "f64" else np.float32).max)
    return (big / 1e6) ** (1.0 / 3.0) / max(float(g), 1.0)


def profile(name, value, x, *, nonnegative=False, limit=None):
    """A number, a callable of x, or an array of length n, as a finite float64 array."""
    if callable(value):
        try:
            arr = value(x.copy())
        except Exception as exc:  # a user callable failing is a bad parameter
            raise ValueError(f"{name}: calling it on the particle positions failed: {exc}") from exc
    else:
        arr = value
    if np.iscomplexobj(arr):
        raise ValueError(f"{name} must be real, got complex values")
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
    if limit is not None and arr.size and np.abs(arr).max() > limit:
        raise ValueError(f"{name} must be within +-{limit:.3g} (the fluxes overflow beyond), "
                         f"got {np.abs(arr).max():.3g}")
    return arr


def _named_or_object(name, value, table, *, check):
    """A name from ``table``, or an object that ``check`` accepts (the user's own)."""
    if isinstance(value, str):
        return _choice(name, value, table)
    if check(value):
        return value
    raise ValueError(f"{name} must be one of {sorted(table)} or your own object, got {value!r}")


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
                         f"got {specialize!r}")
    names = set(specialize)
    unknown = names - set(SPECIALIZATIONS)
    if unknown:
        raise ValueError(f"specialize must name only {list(SPECIALIZATIONS)}, got {sorted(unknown)}")
    return tuple(s for s in SPECIALIZATIONS if s in names)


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
      ``"auto"``; ``sweep``: ``"window"`` (each pair once, the CPU default) | ``"particle"``
      (every particle its own pairs, the GPU default) | ``"auto"``. Every choice of loop and
      sweep gives the same bits.
    - ``balance``: ``"rest"`` (the poster's source: the lake at rest is kept to round-off) |
      ``"moving"`` (a fully well-balanced hydrodynamic reconstruction along each pair: moving
      steady states ``hu = q``, ``u^2/2 + g (h + Z) = B`` are kept too, at both orders;
      ``docs/fully_well_balanced.md``).
    - ``bore_limiter``: order 2's limiter where three particles straddle a moving bore (steep,
      wet on both sides, compressive, not stationary: ``PairOperator._moving_bore``), a name
      as for ``limiter`` or ``None`` / ``"none"`` (``limiter`` everywhere). The default ``"minmod"``
      removes MC's post-shock oscillation behind moving bores (docs/fully_well_balanced.md §8).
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
    balance: str = "rest"
    bore_limiter: object = "minmod"
    specialize: tuple = field(default=True)
    loop: str = "auto"
    sweep: str = "auto"
    arch: str = "cpu"
    dtype: str = "f64"
    g: float = 9.81

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        put("flux", _named_or_object("flux", self.flux, FLUXES, check=callable))
        put("kernel", _named_or_object("kernel", self.kernel, KERNELS,
                                       check=lambda k: isinstance(k, SmoothingKernel)))
        put("limiter", _named_or_object("limiter", self.limiter, LIMITERS, check=callable))
        if isinstance(self.kappa, bool) or not isinstance(self.kappa, numbers.Real):
            raise ValueError(f"kappa must be a number in (1, 16], got {self.kappa!r}")
        put("kappa", float(self.kappa))
        if isinstance(self.order, bool) or self.order not in (1, 2):
            raise ValueError(f"order must be 1 (the poster's scheme) or 2 (MUSCL along pairs), "
                             f"got {self.order!r}")
        put("order", int(self.order))
        _choice("integrator", self.integrator, ("auto",) + tuple(STAGE_WEIGHTS))
        if self.integrator in PREDICTED and self.order != 2:
            raise ValueError(f"integrator={self.integrator!r} needs order=2 (its predictor uses "
                             f"the limited slopes), got order={self.order}")
        put("cfl", finite_number("cfl", self.cfl, low=0.0, high=1.0))
        if self.dt is not None:
            put("dt", finite_number("dt", self.dt, low=0.0))
        put("max_retries", integer("max_retries", self.max_retries, low=0, high=1 << 20))
        if not isinstance(self.banks, bool):
            raise ValueError(f"banks must be True or False, got {self.banks!r}")
        _choice("balance", self.balance, BALANCES)
        if self.bore_limiter in (None, "none"):
            put("bore_limiter", None)
        elif isinstance(self.bore_limiter, str) and self.bore_limiter not in LIMITERS:
            raise ValueError(f"bore_limiter must be one of {sorted(LIMITERS)}, 'none' (None) or "
                             f"your own ti.func, got {self.bore_limiter!r}")
        else:
            put("bore_limiter", _named_or_object("bore_limiter", self.bore_limiter, LIMITERS,
                                                 check=callable))
        put("specialize", _specializations(self.specialize))
        _choice("loop", self.loop, LOOPS)
        _choice("sweep", self.sweep, ("auto",) + SWEEPS)
        _choice("arch", self.arch, ARCHS)
        _choice("dtype", self.dtype, DTYPES)
        put("g", finite_number("g", self.g, low=0.0))

    def integrator_for(self, starts_wet: bool) -> str:
        """The integrator that runs: ``integrator``, or for ``"auto"`` MUSCL–Hancock at order 2
        on a scene that starts wet everywhere, else SSP-RK2 (at dam-break fronts onto a dry bed
        Hancock's first-order Euler front is less accurate: docs/scheme_notes.md §2d)."""
        if self.integrator != "auto":
            return self.integrator
        return "hancock" if self.order == 2 and starts_wet else "ssprk2"

    @classmethod
    def names(cls) -> tuple:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, table: dict, where: str = "options") -> "Options":
        """From a mapping such as a case file's ``[solver]`` table; unknown keys are errors."""
        unknown = sorted(set(table) - set(cls.names()))
        if unknown:
            hint = " (renamed to 'banks')" if unknown[0] == "shore_walls" else ""
            raise ValueError(f"unknown key {unknown[0]!r} in {where}{hint}; allowed: {sorted(cls.names())}")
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
