"""Boundary specs, the language a user writes them in, per side of the domain:

- ``"wall"``: mirror image, ``h_g = h_m``, ``hu_g = -hu_m``, ``Z_g = Z_m`` (m the mirror particle).
- ``"periodic"``: copies from the other end (both sides must be periodic).
- open ends: ``"transmissive"``, ``{"discharge": q}``, ``{"height": h_b}`` and
  ``{"discharge": q, "height": h_b}`` (``q`` signed, +x direction; ``h_b`` the depth at the
  end). ``q`` and ``h_b`` are numbers or time series (``series.TimeSeries``: a table of
  ``(t, value)`` rows, a CSV file path or a callable of ``t``).

How each is imposed is ``ghosts.py`` (docs/open_boundaries.md). A spec that cannot hold in the
regime met is applied as the characteristics allow and flagged in the fields' ``bc_events``
bit masks (``EVENTS``); ``Simulation.run`` warns once per event.
"""
import warnings
from dataclasses import dataclass

from ..discretization.lattice import SIDES
from ..validation import shown
from .series import TimeSeries, parse_value

WALL, PERIODIC, TRANSMISSIVE, DISCHARGE, HEIGHT, DISCHARGE_HEIGHT = range(6)
OPEN = (TRANSMISSIVE, DISCHARGE, HEIGHT, DISCHARGE_HEIGHT)
_NAMES = {"wall": WALL, "periodic": PERIODIC, "transmissive": TRANSMISSIVE}
_VALUED = {"discharge": DISCHARGE, "height": HEIGHT}
ALLOWED = ("'wall', 'periodic', 'transmissive', {'discharge': q}, {'height': h} "
           "or {'discharge': q, 'height': h} (q, h a number, a table of (t, value) rows, "
           "a CSV file or a callable of t)")

# bits of bc_events_*: what a spec could not impose in the regime met (reported once)
EVENTS = {
    1: "the height was not imposed: the outflow is supercritical (nothing can be imposed)",
    2: "the discharge was not imposed: the outflow is supercritical (nothing can be imposed)",
    4: "the height of {'discharge', 'height'} was not imposed: the inflow is subcritical "
       "(only the discharge is)",
    8: "the discharge of {'discharge', 'height'} was not imposed: the flow leaves subcritically "
       "(only the height is)",
    16: "the inflow is supercritical and needs both a discharge and a height: the missing one "
        "was taken from the edge particle",
    32: "the discharge was imposed at the critical depth: no subcritical state matches the "
        "outgoing characteristic (the inflow is choked)",
}


def warn_new_events(events, reported, stacklevel):
    """Warn once about each ``(side, text)`` of ``events`` not in ``reported`` (updated):
    ``Simulation.run`` and ``Simulation2D.run`` report their sides' events so
    (``stacklevel``: the user's call, seen from here)."""
    for side, text in events:
        if (side, text) not in reported:
            reported.add((side, text))
            warnings.warn(f"bc ({side}): {text}", RuntimeWarning, stacklevel=stacklevel)


@dataclass(frozen=True)
class BoundarySpec:
    """One side's compile-time kind; ``q``/``h`` the constant values (0 where a series is
    given: ``q_series``/``h_series``, the values then come from the lattice's tables);
    ``segment``: in the plane, the ``(a, b)`` of the side's coordinate the valued side holds
    on (a wall elsewhere), ``None`` for the whole side (a 1D end is never a segment)."""
    kind: int
    q: float = 0.0
    h: float = 0.0
    q_series: bool = False
    h_series: bool = False
    segment: object = None

    @property
    def label(self):
        """The spec as a user writes it: a name, or ``{name: value}`` (``"series"`` for a
        time series: ``Simulation.bc_labels`` gives the series too)."""
        if self.kind == TRANSMISSIVE and self.segment is not None:
            return {"transmissive": True, "segment": list(self.segment)}
        if self.kind in (WALL, PERIODIC, TRANSMISSIVE):
            return {v: k for k, v in _NAMES.items()}[self.kind]
        out = {}
        if self.kind in (DISCHARGE, DISCHARGE_HEIGHT):
            out["discharge"] = "series" if self.q_series else self.q
        if self.kind in (HEIGHT, DISCHARGE_HEIGHT):
            out["height"] = "series" if self.h_series else self.h
        if self.segment is not None:
            out["segment"] = list(self.segment)
        return out

    @property
    def is_open(self):
        return self.kind in OPEN

    @property
    def has_series(self):
        return self.q_series or self.h_series


def _parse_side(spec, side: str, base=None):
    if isinstance(spec, str):
        if spec not in _NAMES:
            raise ValueError(f"bc ({side}) must be {ALLOWED}; got {shown(spec)}")
        return BoundarySpec(_NAMES[spec]), {}
    if isinstance(spec, dict) and 1 <= len(spec) <= 2:
        for key in spec:
            if key not in _VALUED:
                raise ValueError(f"bc ({side}) must be {ALLOWED}; got unknown key {shown(key)}")
        values = {key: parse_value(side, key, value, base=base) for key, value in spec.items()}
        series = {key: v for key, v in values.items() if isinstance(v, TimeSeries)}
        const = {key: (0.0 if key in series else v) for key, v in values.items()}
        kind = DISCHARGE_HEIGHT if len(values) == 2 else _VALUED[next(iter(values))]
        return BoundarySpec(kind, q=const.get("discharge", 0.0), h=const.get("height", 0.0),
                            q_series="discharge" in series, h_series="height" in series), series
    raise ValueError(f"bc ({side}) must be {ALLOWED}; got {shown(spec)}")


def parse_bc_series(bc, *, base=None):
    """``(left, right), series``: the specs and ``{(side, key): TimeSeries}``."""
    if isinstance(bc, (str, dict)):
        bc = (bc, bc)
    if not isinstance(bc, (tuple, list)) or len(bc) != 2:
        raise ValueError(f"bc must be one spec or a pair (left, right) of {ALLOWED}; got {shown(bc)}")
    parsed = [_parse_side(spec, side, base) for spec, side in zip(bc, SIDES)]
    (left, _), (right, _) = parsed
    if (left.kind == PERIODIC) != (right.kind == PERIODIC):
        raise ValueError("bc 'periodic' must be given on both sides")
    series = {(side, key): v for side, (_, s) in zip(SIDES, parsed) for key, v in s.items()}
    return (left, right), series


def parse_bc(bc) -> tuple[BoundarySpec, BoundarySpec]:
    """``bc`` is one spec for both sides or a pair ``(left, right)``."""
    return parse_bc_series(bc)[0]


def tabled(spec: BoundarySpec) -> BoundarySpec:
    """``spec`` with its constant values read from one-row tables instead of compiled in (an
    ensemble's members differ in them: per-member data)."""
    has_q = spec.kind in (DISCHARGE, DISCHARGE_HEIGHT)
    has_h = spec.kind in (HEIGHT, DISCHARGE_HEIGHT)
    return BoundarySpec(spec.kind, q_series=has_q, h_series=has_h)
