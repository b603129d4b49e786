"""Ghost particles: the boundary conditions as particles that continue the lattice beyond each
end (docs/scheme.md §4, docs/open_boundaries.md).

Each side of the domain gets ``G`` ghost particles with the lattice spacing, so every real
particle sees a full, symmetric neighbourhood and ``sum_j omega_j W'_ij = 0`` holds exactly.
Kinds, chosen per side:

- ``"wall"``: mirror image, ``h_g = h_m``, ``hu_g = -hu_m``, ``Z_g = Z_m`` (m the mirror particle).
- ``"periodic"``: copies from the other end (both sides must be periodic).
- open ends: ``"transmissive"``, ``{"discharge": q}``, ``{"height": h_b}`` and
  ``{"discharge": q, "height": h_b}`` (``q`` signed, +x direction; ``h_b`` the depth at the
  end, over the edge particle's bed at order 1 and over the continued bed there at order 2). ``q`` and ``h_b`` are numbers, or time series (``TimeSeries``): a
  table of ``(t, value)`` rows (a list of pairs, an ``(N, 2)`` array, or a CSV file path),
  linearly interpolated and held at its end values outside its time range, or a callable of
  ``t`` (sampled on a grid, see ``TimeSeries``). The ghost state of an open side is chosen at
  every stage from the characteristics of the edge particle ``e`` (below); at order 1 every
  ghost holds it over the edge particle's bed (``Z_g = Z_e``), at order 2 the ghosts continue
  it along the interior's limited slopes over the continued bed (``ghost_topography``,
  ``continue_ghost``), so a smooth steady profile is continued to second order. In the outward normal frame (``un = n u``,
  ``n = +1`` right, ``-1`` left, ``c = sqrt(g h)``) the outgoing invariant ``w_o = un_e + 2 c_e``
  is always taken from inside; what the outside supplies depends on the regime:

  * supercritical outflow (``un_e >= c_e``): nothing; the ghost copies the edge particle;
  * subcritical (``|un_e| < c_e``), one condition: ``transmissive`` sets the incoming invariant
    ``w_i = un - 2 c`` to that of the far field (``Simulation.far_field``: the edge state of the
    initial state, see there), ``height`` sets ``h_g = h_b``, ``discharge`` sets ``hu_g = q``
    (depth from ``w_o``, at least critical), ``discharge`` + ``height`` imposes ``q`` on an
    inflow and ``h_b`` on an outflow;
  * supercritical inflow: both; ``discharge`` + ``height`` imposes the state ``(h_b, q)`` while
    it is supercritical and its jump onto the edge state moves inward (this regime is decided
    from the imposed state, so a supercritical inflow can be started from rest); the
    transmissive far field is the imposed state there, a single ``h_b`` takes the velocity from
    the edge particle, a single ``q`` its depth, or where the edge carries less than ``|q|``
    inward the depth that keeps the edge's speed, at most the critical one (on a film edge
    ``q / h_e`` would be unbounded, and the step with it).

  The depth is formed as ``h_g = h_e + (c_g - c_e)(c_g + c_e)/g``, so ``c_g = c_e`` gives
  ``h_g = h_e`` to the bit: a lake at rest is kept exactly. A spec that cannot hold in the
  current regime is applied as the characteristics allow and flagged in the lattice's
  ``bc_events_left/right`` bit masks (``EVENTS``); ``Simulation.run`` warns once per event.
"""
import math

import numpy as np
import taichi as ti

from ..discretization.lattice import OUTWARD, SIDES
from ..runtime.fields import SceneValue
from ..runtime.shims import cast_like, like
from ..scheme import limiters
from ..scheme.fluxes import half
from .series import SLOT, SeriesReader
from .specs import (DISCHARGE, DISCHARGE_HEIGHT, HEIGHT, OPEN, PERIODIC, TRANSMISSIVE, WALL,
                    BoundarySpec)


def ghost_source(spec: BoundarySpec, side: int, m: int, n: int) -> int:
    """Interior index a ghost copies its topography from (``side`` -1 left, +1 right): the
    mirror particle at a wall, the other end when periodic, the edge particle at an open end."""
    if spec.kind == WALL:
        return m if side < 0 else n - 1 - m
    if spec.kind == PERIODIC:
        return n - 1 - m if side < 0 else m
    return 0 if side < 0 else n - 1


def bed_slopes(Z_internal, left: BoundarySpec, right: BoundarySpec, extend: bool):
    """Per-spacing slopes ``(s_left, s_right)`` of the bed continued beyond each open end
    (outward): ``minmod`` of the last two outward differences of ``Z`` (0 at a kink or a step,
    and for walls, periodic sides and ``extend=False``: the flat continuation of order 1)."""
    Z = np.asarray(Z_internal, dtype=np.float64)
    out = []
    for spec, (e, i1, i2) in ((left, (0, 1, 2)), (right, (-1, -2, -3))):
        s = 0.0
        if extend and spec.is_open and len(Z) >= 3:
            a, b = Z[e] - Z[i1], Z[i1] - Z[i2]
            s = float(a if abs(a) < abs(b) else b) if a * b > 0.0 else 0.0
        out.append(s)
    return tuple(out)


def ghost_topography(Z_internal, G: int, left: BoundarySpec, right: BoundarySpec, extend=False):
    """``Z`` over ``-G .. n + G - 1``: the interior and each side's ghosts (``ghost_source``),
    at an open end continued with ``bed_slopes``: ``Z_g = Z_e + (m + 1) s`` for ghost ``m``."""
    n = len(Z_internal)
    s_left, s_right = bed_slopes(Z_internal, left, right, extend)
    Z_all = np.empty(n + 2 * G)
    Z_all[G:G + n] = Z_internal
    for m in range(G):
        Z_all[G - 1 - m] = Z_internal[ghost_source(left, -1, m, n)] + (m + 1) * s_left
        Z_all[G + n + m] = Z_internal[ghost_source(right, +1, m, n)] + (m + 1) * s_right
    return Z_all


def datum(Z, G: int, left: BoundarySpec, right: BoundarySpec, extend=False) -> float:
    """The lowest bed, ghosts included: internal ``Z - datum >= 0`` keeps ``H > 0`` where wet."""
    return float(ghost_topography(np.asarray(Z, dtype=np.float64), G, left, right, extend).min())


def lam_floor(spec: BoundarySpec, Z_edge: float, g: float, q_peak=None, h_low=None) -> float:
    """A bound of the imposed ghost's wave speed, so ``dt`` stays bounded when the domain
    starts at rest or dry (``lambda = 0`` inside); a series gives its peak ``|q|`` (and lowest
    ``h``) or, for a callable, nothing (the stepper adds the ghosts' own speed each step)."""
    q = spec.q if q_peak is None else q_peak
    h = spec.h if h_low is None else h_low
    if spec.kind == DISCHARGE:      # at the critical depth (q^2/g)^(1/3): |u| + c <= 2 (g |q|)^(1/3)
        return 2.0 * (g * abs(q)) ** (1.0 / 3.0) + math.sqrt(g * Z_edge)
    if spec.kind == DISCHARGE_HEIGHT and h > 0.0:
        return abs(q) / h + math.sqrt(g * (h + Z_edge))
    return 0.0


@ti.func
def _depth(h_e, c_e, c_g, g):
    """``c_g^2 / g`` written as a correction to ``h_e = c_e^2 / g``: exact when ``c_g = c_e``."""
    return ti.max(h_e + (c_g - c_e) * (c_g + c_e) / g, 0)


@ti.func
def open_ghost(kind: ti.template(), n_s: ti.template(), h_e, hu_e, q, hb, h_ref, hu_ref, g, dry,
               dh_end):
    """``(h_g, hu_g, events, at_end)`` of an open side (``n_s`` its outward normal) from the edge
    state ``(h_e, hu_e)``; ``q``, ``hb`` the spec's values, ``(h_ref, hu_ref)`` the far field,
    ``dh_end`` the depth's change from the edge particle to the end, ``(minmod(dH, s_Z) - s_Z)
    / 2`` from the interior's surface slope ``dH`` and the bed's ``s_Z``: between ``-s_Z / 2``
    (a flat surface: a lake) and 0 (the surface parallel to the bed: uniform flow); 0 at order 1
    and with the moving balance (flat ghosts);
    ``at_end`` is 0 where ``h_g`` comes from the edge state, 1 where it is the imposed ``h_b``
    (the depth at the end itself, half a spacing beyond the edge particle), 2 where the whole
    state is imposed (a supercritical inflow) onto an edge that is not a supercritical inflow
    (the interior's slopes do not continue it: ``continue_ghost``)."""
    h_g = h_e
    hu_g = hu_e
    ev = 0
    at_end = 0
    zero = h_e * 0
    if h_e <= dry:                              # a dry (or film) edge: no characteristics
        if ti.static(kind == HEIGHT):
            h_g, hu_g, at_end = hb, zero, 1
        elif ti.static(kind == DISCHARGE):      # at least critical: water enters a dry channel
            h_g, hu_g = ti.max(h_e, ti.pow(q * q / g, like(g, 1.0 / 3.0))), q
        elif ti.static(kind == DISCHARGE_HEIGHT):
            h_g, hu_g, at_end = hb, q, 1
    else:
        c_e = ti.sqrt(g * h_e)
        un = n_s * hu_e / h_e
        w_o = un + 2 * c_e                      # outgoing invariant, always from inside
        sub = 1                                 # 1: impose one condition (below)
        imp_q = 0
        if ti.static(kind == DISCHARGE_HEIGHT):
            if n_s * q < 0.0:                   # an inflow imposes q, an outflow h_b
                imp_q = 1
            ub = -n_s * q / hb                  # inward speed of the imposed state
            cb = ti.sqrt(g * hb)
            if ub > cb and (h_e <= hb or ub > ti.sqrt(g * h_e * (h_e + hb) / (2 * hb))):
                sub = 0                         # supercritical inflow that holds: both
                h_g, hu_g, at_end = hb, q, 1
                if un > -c_e:
                    at_end = 2
        if sub == 1:
            if un >= c_e:                       # supercritical outflow: nothing imposed
                if ti.static(kind == HEIGHT):
                    ev |= 1
                elif ti.static(kind == DISCHARGE):
                    if q != 0.0:
                        ev |= 2
                elif ti.static(kind == DISCHARGE_HEIGHT):
                    ev |= 3
            elif un <= -c_e:                    # supercritical inflow: both needed
                if ti.static(kind == TRANSMISSIVE):
                    h_g, hu_g = h_ref, hu_ref
                elif ti.static(kind == HEIGHT):
                    h_g, hu_g, at_end = hb, hu_e / h_e * hb, 1
                    ev |= 16
                elif ti.static(kind == DISCHARGE):
                    # the depth from the edge where it carries |q| inward, else deepened so the
                    # ghost keeps the edge's speed -un, at most to the critical depth
                    h_g, hu_g = h_e, q
                    if -un * h_e < ti.abs(q):
                        h_c = ti.pow(q * q / g, like(g, 1.0 / 3.0))
                        h_g = ti.max(h_e, ti.min(ti.abs(q) / -un, h_c))
                    ev |= 16
                else:                           # the imposed state is not supercritical
                    h_g, hu_g, at_end = hb, q, 1
                    ev |= 16
            else:                               # subcritical: one condition
                if ti.static(kind == TRANSMISSIVE):
                    un_r = zero
                    if h_ref > dry:
                        un_r = n_s * hu_ref / h_ref
                    w_i = un_r - 2 * ti.sqrt(g * ti.max(h_ref, 0))
                    c_g = ti.max(like(g, 0.25) * (w_o - w_i), 0)
                    h_g = _depth(h_e, c_e, c_g, g)
                    hu_g = half(n_s * h_g) * (w_o + w_i)
                else:
                    use_h = 0
                    if ti.static(kind == HEIGHT):
                        use_h = 1
                    if ti.static(kind == DISCHARGE_HEIGHT):
                        use_h = 1 - imp_q
                        if imp_q == 1:
                            ev |= 4
                        else:
                            ev |= 8
                    if use_h == 1:
                        # h_b is the depth at the end: the outgoing invariant compares it with
                        # the edge's depth continued there (at rest c_x = c_b to round-off)
                        c_x = ti.sqrt(g * ti.max(h_e + dh_end, 0))
                        c_b = ti.sqrt(g * hb)
                        h_g = hb
                        hu_g = n_s * hb * (un + 2 * (c_x - c_b))
                        at_end = 1
                    else:                       # q with the depth from w_o = qn/h + 2 c
                        qn = n_s * q
                        c_c = ti.pow(ti.abs(qn) * g, like(g, 1.0 / 3.0))
                        c = ti.max(c_e, c_c)
                        for _ in range(40):
                            f = qn * g / (c * c) + 2 * c - w_o
                            df = 2 - 2 * qn * g / (c * c * c)
                            c_new = c
                            if df > 0.0:
                                c_new = ti.max(c - f / df, c_c)
                            if c_new == c:
                                break
                            c = c_new
                        if c == c_c and qn != 0.0 and qn * g / (c * c) + 2 * c != w_o:
                            ev |= 32
                        h_g = _depth(h_e, c_e, c, g)
                        hu_g = q
    return h_g, hu_g, ev, at_end


@ti.func
def fill_side(h: ti.template(), hu: ti.template(), Z: ti.template(), n, G: ti.template(),
              spec: ti.template(), side: ti.template(), extend: ti.template(), q, hb, ref_h,
              ref_hu, events: ti.template(), g, dry):
    """Set the ``G`` ghosts of one side from the interior (see the module docstring);
    returns the ghost state (the edge's for walls and periodic sides; at an open end with
    ``extend`` the state the characteristics give, before ``continue_ghost``)."""
    edge = 0 if ti.static(side < 0) else n - 1
    h_o = h[edge]
    hu_o = hu[edge]
    at_end = 0
    s_Z = h_o * 0
    dH = h_o * 0
    dhu = h_o * 0
    if ti.static(spec.kind in OPEN and extend):
        s_Z = Z[-1 if ti.static(side < 0) else n] - Z[edge]
        dH, dhu = _interior_slopes(h, hu, Z, edge, -side, dry)
    if ti.static(spec.kind in OPEN):
        ev = 0
        h_o, hu_o, ev, at_end = open_ghost(spec.kind, side, h[edge], hu[edge], q, hb,
                                           ref_h, ref_hu, g, dry,
                                           half(limiters.minmod(dH, s_Z) - s_Z))
        if ev != 0:
            events[None] |= ev
    if ti.static(spec.kind in OPEN and extend):
        dH, dhu = _ghost_slopes(dH, dhu, h[edge], hu[edge], h_o, hu_o, at_end, s_Z)
    ti.loop_config(serialize=True)
    for m in range(G):
        ghost = -1 - m if ti.static(side < 0) else n + m
        if ti.static(spec.kind == WALL):
            src = m if ti.static(side < 0) else n - 1 - m
            h[ghost] = h[src]
            hu[ghost] = -hu[src]
        elif ti.static(spec.kind == PERIODIC):
            src = n - 1 - m if ti.static(side < 0) else m
            h[ghost] = h[src]
            hu[ghost] = hu[src]
        elif ti.static(extend):
            h[ghost], hu[ghost] = continue_ghost(h_o, hu_o, at_end, m, dH, dhu, s_Z, dry)
        else:
            h[ghost] = h_o
            hu[ghost] = hu_o
    return h_o, hu_o


@ti.func
def _interior_slopes(h: ti.template(), hu: ti.template(), Z: ti.template(), e,
                     inward: ti.template(), dry):
    """Per-spacing outward slopes ``(dH, dhu)`` of the surface ``H = h + Z`` and of ``hu`` over
    the last three particles: ``minmod`` of ``e - e1`` and ``e1 - e2`` (``e1 = e + inward``);
    0 where one of the three is at most ``dry``."""
    e1 = e + inward
    e2 = e1 + inward
    dH = h[e] * 0
    dhu = h[e] * 0
    if h[e] > dry and h[e1] > dry and h[e2] > dry:
        H_1 = h[e1] + Z[e1]
        dH = limiters.minmod((h[e] + Z[e]) - H_1, H_1 - (h[e2] + Z[e2]))
        dhu = limiters.minmod(hu[e] - hu[e1], hu[e1] - hu[e2])
    return dH, dhu


@ti.func
def _ghost_slopes(dH, dhu, h_e, hu_e, h_b, hu_b, at_end, s_Z):
    """The slopes that continue the ghosts: the interior's (``_interior_slopes``), where ``h_b``
    is imposed at the end (``at_end = 1``) also ``minmod``-ed with the difference between that
    end state and the edge particle (``2 (H_b - H_e)``, ``H_b = h_b + Z_e + s_Z / 2``), so an
    imposed value that disagrees with the interior's trend (a transient) gets flat ghosts; 0 for
    a supercritical inflow imposed onto a non-supercritical edge (``at_end = 2``)."""
    out_H = dH
    out_hu = dhu
    if at_end == 2:
        out_H = dH * 0
        out_hu = dhu * 0
    elif at_end == 1:
        out_H = limiters.minmod(dH, 2 * (h_b - h_e) + s_Z)
        out_hu = limiters.minmod(dhu, 2 * (hu_b - hu_e))
    return out_H, out_hu


@ti.func
def continue_ghost(h_b, hu_b, at_end, m, dH, dhu, s_Z, dry):
    """Ghost ``m`` of an open end at order 2: the state ``(h_b, hu_b)`` of the characteristics
    continued along the interior's slopes, ``H_g = H_b + d dH``, ``hu_g = hu_b + d dhu``, over
    the continued bed ``Z_g = Z_e + (m + 1) s_Z`` (``ghost_topography``), so
    ``h_g = h_b + d (dH - s_Z)``; ``d = m + 1`` spacings from the edge particle, ``m + 1/2`` from
    the end where ``h_b`` is the imposed depth there (``at_end`` 1 or 2). A smooth steady profile is
    continued to second order; at rest ``dH = 0`` and the ghost surface is the edge's. A dry
    state is kept as it is; a depth that falls to ``dry`` or below carries no discharge."""
    d = cast_like(m + 1, h_b)
    if at_end != 0:
        d -= like(h_b, 0.5)
    h_g = h_b
    hu_g = hu_b
    if h_b > dry:
        h_g = ti.max(h_b + d * (dH - s_Z), 0)
        hu_g = hu_b + d * dhu
        if h_g <= dry:
            hu_g = h_g * 0
    return h_g, hu_g


def step_floor(bc, Z_internal, g, series=None, rain_depth=None) -> float:
    """A bound of the imposed ghosts' wave speed (``lam_floor`` per side: at the critical depth
    for a discharge, the imposed state for discharge + height), so the step stays bounded when
    the domain starts dry and at rest (``lambda = 0`` inside); a table series counts with its
    peak ``|q|`` and lowest ``h``. The stepper also adds the ghosts' own speed each step.
    ``rain_depth`` (a scene with rain: its depth scale): rain on a dry, still domain bounds
    ``dt`` by a wave as deep as the relief, ``sqrt(g max(max Z, rain_depth))``."""
    series = series or {}
    out = 0.0
    for side, spec, edge in zip(SIDES, bc, (0, -1)):
        q_s, h_s = series.get((side, "discharge")), series.get((side, "height"))
        if (q_s is not None and q_s.is_callable) or (h_s is not None and h_s.is_callable):
            continue
        q_peak = None if q_s is None else q_s.peak()
        h_low = None if h_s is None else float(h_s.values.min())
        out = max(out, lam_floor(spec, float(Z_internal[edge]), g, q_peak, h_low))
    if rain_depth is not None:
        out = max(out, float(np.sqrt(g * max(Z_internal.max(), rain_depth))))
    return out


@ti.data_oriented
class Ghosts:
    """The kernels' side of the boundaries: the ghosts of both ends for a state at time ``t``
    (``fill``), each end's spec (``specs``, compile-time) with its values compiled in or read
    from the series tables. ``extend``: open ends continue the interior's slopes (order 2 with
    the rest balance, ``continue_ghost``)."""

    count = SceneValue()      # particles in use

    def __init__(self, fields, scheme, bc, extend: bool):
        self.scene = self.fields = fields
        self.scheme = scheme
        self.real = fields.real
        self.G = fields.G
        self.specs = dict(zip(SIDES, bc))
        self.extend = bool(extend)
        self.open = any(spec.is_open for spec in bc)
        self.has_series = any(spec.has_series for spec in bc)
        self.series = SeriesReader(fields) if self.has_series else None
        # per end: the far field (h, hu) of a transmissive end and the events' bit mask
        self.far = {side: (fields.side("bc_far_h", side), fields.side("bc_far_hu", side),
                           fields.side("bc_events", side)) for side in SIDES}

    @ti.func
    def side_values(self, side: ti.template(), t):
        """``(q, h_b)`` of one end at time ``t``: compile-time constants, or the series."""
        q = self.real(self.specs[side].q)
        hb = self.real(self.specs[side].h)
        if ti.static(self.specs[side].q_series):
            q = self.series.value(SLOT[side, "discharge"], t)
        if ti.static(self.specs[side].h_series):
            hb = self.series.value(SLOT[side, "height"], t)
        return q, hb

    @ti.func
    def _steady_ghosts(self, hb: ti.template(), hub: ti.template(), n, side: ti.template(), h_o,
                       hu_o):
        """An open end's continued ghosts moved onto the steady state the end lies on, where it
        lies on one (``scheme.steady_ghost``)."""
        edge = 0 if ti.static(side < 0) else n - 1
        ti.loop_config(serialize=True)      # one steady solve inlined, not G of them
        for m in range(self.G):
            ghost = -1 - m if ti.static(side < 0) else n + m
            h_g, hu_g, ok = self.scheme.steady_ghost(hb, hub, self.fields.Z, edge, -side, h_o,
                                                     hu_o, ghost)
            if ok == 1:
                hb[ghost], hub[ghost] = h_g, hu_g

    @ti.func
    def fill(self, hb: ti.template(), hub: ti.template(), t):
        """The ghosts of both ends for the state ``(hb, hub)`` at time ``t``; returns the
        largest wave speed of an open end's ghost state (0 without open ends). On the ``wet``
        path an open end's ghost at or below the shore depth sets ``dried`` (the call is redone
        on the general path, as for a dried particle)."""
        g = self.real(self.scheme.g_value)
        f = self.fields
        dry = self.real(self.scheme.shore_depth)
        speed = ti.cast(0.0, self.real)
        n = self.count
        for side in ti.static(SIDES):
            q, h_b = self.side_values(side, t)
            h_g, hu_g = fill_side(hb, hub, f.Z, n, self.G, self.specs[side], OUTWARD[side],
                                  self.extend, q, h_b, self.far[side][0][None],
                                  self.far[side][1][None], self.far[side][2], g, dry)
            if ti.static(self.specs[side].is_open and self.extend and self.scheme.steady_ghosts):
                self._steady_ghosts(hb, hub, n, OUTWARD[side], h_g, hu_g)
            if ti.static(self.specs[side].is_open):
                edge_ghost = -1 if ti.static(OUTWARD[side] < 0) else n
                speed = ti.max(speed, self.scheme.speed_at(edge_ghost, h_g, hu_g, f.Z[edge_ghost]))
                if ti.static(self.scheme.wet):      # (nearly) dry ghosts need the general path
                    for m in ti.static(range(self.G)):
                        if hb[-1 - m if ti.static(OUTWARD[side] < 0) else n + m] <= dry:
                            f.dried[None] = 1
        return speed
