"""Fields and kernels of the plane's lattice: every particle sums its pairs along x and along
y, each pair's values from the 1D balance (``scheme.rest.RestBalance``: the same flux, limiter,
MUSCL along the pair, dry banks and source), with the discharge normal to the pair as the 1D
discharge, and the tangential momentum carried upwind by the pair's mass flux:

    dh/dt  = -A_x[X F^H] - A_y[X F^H]
    dhu/dt = (the 1D momentum rate along x from (h, hu)) - A_y[X F^H v_up]
    dhv/dt = (the 1D momentum rate along y from (h, hv)) - A_x[X F^H u_up]

(``A_x[f]_{ij} = sum_k c^x_k (f_{i,i+k} - f_{i-k,i})`` at row ``j``, ``u_up`` the tangential
velocity of the upwind member by the sign of the mass flux). Each axis's terms are the 1D
scheme's, so the lake at rest holds along each axis by the 1D proof, term by term, and every
pair term is the same for both members, so the mass is conserved to round-off
(docs/plane.md). Stages are the 1D integrators' (``stepping.integrators.STAGE_WEIGHTS``);
MUSCL–Hancock's one stage reads members predicted to ``t + dt/2`` (``_predicted_members``).
"""
import taichi as ti

from ..boundaries.ghosts import open_ghost
from ..runtime.pool import FieldPool
from ..boundaries.specs import OPEN, PERIODIC, WALL
from ..scheme.rest import RestBalance

AXIS_X = (1, 0, 1, 1.0, 0.0)      # (di, dj, k, n_x, n_y): the first pair along x
AXIS_Y = (0, 1, 1, 0.0, 1.0)


PAIR_TERMS = 7        # a pair's record off flat beds (RestBalance.Pair) and its tangential flux
MEMBER_TERMS = 9      # a particle's state (h, H, u, X, c) and slopes (H, u, X, dry)


def cached_reals(order, directions, steps, predicted=False) -> int:
    """Reals per particle that ``PlaneSolver`` keeps for one stage: each direction's pair
    values, at order 2 each lattice step's member states and slopes, and MUSCL–Hancock's
    predicted velocity."""
    return (PAIR_TERMS * directions + (MEMBER_TERMS * steps if order == 2 else 0)
            + (2 if predicted else 0))


@ti.data_oriented
class PlaneFields:
    """``h``, ``hu``, ``hv``, ``Z`` over ``(-G .. nx + G - 1) x (-G .. ny + G - 1)``, the step's
    start (``h0``, ``hu0``, ``hv0``), the rates, the pair coefficients per direction and the scalars
    the 1D scheme reads by name (``shore_depth``, ``dry_eps2``, ``xbar_tol``)."""

    STATE = ("h", "hu", "hv")
    irregular = False          # what the sources' kernel code asks (``sources.terms``)

    def __init__(self, shape, G, dtype, directions):
        real = {"f64": ti.f64, "f32": ti.f32}[dtype]
        self.real, self.G, self.shape = real, G, tuple(shape)
        nx, ny = shape
        self.size = nx * ny        # the sources' per-particle fields, flat: (i, j) at i ny + j
        self.solvers = {}          # solver key -> PlaneSolver compiled on these fields
        item = 8 if dtype == "f64" else 4
        self.bytes = (nx + 2 * G) * (ny + 2 * G) * (10 * item + 1) + 4 * 4 * max(nx, ny) * item
        fb = ti.FieldsBuilder()
        for name in ("h", "hu", "hv", "Z", "h0", "hu0", "hv0", "rh", "rhu", "rhv"):
            f = ti.field(real)
            fb.dense(ti.ij, (nx + 2 * G, ny + 2 * G)).place(f, offset=(-G, -G))
            setattr(self, name, f)
        self.solid = ti.field(ti.u8)             # 1 at obstacles (walls: ``PlaneSolver``)
        fb.dense(ti.ij, (nx + 2 * G, ny + 2 * G)).place(self.solid, offset=(-G, -G))
        self.coef = ti.field(ti.f64)             # per pair direction (PlaneSolver.directions)
        fb.dense(ti.i, directions).place(self.coef)
        # per side (left, right, bottom, top): the far field of a transmissive side along it
        # (its initial edge state: depth, normal discharge) and the booked water through it
        self.far_h, self.far_q = ti.field(real), ti.field(real)
        fb.dense(ti.ij, (4, max(nx, ny))).place(self.far_h, self.far_q)
        self.inflow_rate, self.inflow_step, self.inflow_total = (ti.field(ti.f64) for _ in range(3))
        fb.dense(ti.i, 4).place(self.inflow_rate, self.inflow_step, self.inflow_total)
        # per side the bits of what its rule could not impose (``boundaries.specs.EVENTS``)
        self.bc_events = ti.field(ti.i32)
        fb.dense(ti.i, 4).place(self.bc_events)
        # per side the discharge and height of its values in time, at the stage being filled,
        # and per side particle those of values along it (``SideProfile``)
        self.side_q, self.side_h = ti.field(real), ti.field(real)
        fb.dense(ti.i, 4).place(self.side_q, self.side_h)
        self.side_q_along, self.side_h_along = ti.field(real), ti.field(real)
        fb.dense(ti.ij, (4, max(nx, ny))).place(self.side_q_along, self.side_h_along)
        for name, kind in (("shore_depth", real), ("dry_eps2", real), ("xbar_tol", real),
                           ("lam", real), ("clipped", ti.f64), ("t", ti.f64), ("dt", ti.f64),
                           ("film_speed", ti.f64), ("thin_depth", real),
                           ("predict_x", ti.f64), ("predict_y", ti.f64)):
            setattr(self, name, ti.field(kind))
            fb.place(getattr(self, name))
        self._tree = fb.finalize()

    def clear_run_state(self):
        """Nothing of a previous scene survives what ``Simulation2D`` writes (``reset``
        rewrites the state, the far fields, the booking and the clipped volume; the build
        the coefficients, thresholds and obstacles)."""

    def destroy(self):
        for solver in self.solvers.values():
            solver.destroy()
        self.solvers.clear()
        self._tree.destroy()


PLANE_POOL = FieldPool(make=PlaneFields)     # free plane trees, with their solvers, by shape


@ti.data_oriented
class PlaneUpdate:
    """What the plane's solvers share after the rates: a stage's update of one particle
    (``updated``), the booking of the water through open sides (``book``, ``commit``,
    ``discard``), a wall's mirror state (``_mirror``, ``_mirror_slopes``) and the sources'
    stage sums. Needs ``self.fields`` (with ``clipped``,
    ``thin_depth``, ``film_speed`` and the per-side ``inflow_*``), ``self.real``,
    ``self.has_sources`` and ``self.sources``."""

    @ti.func
    def updated(self, m, rains, dt, a, clip_weight, state, rate, start):
        """Particle ``m``'s ``(h, hu, hv)`` after a stage: ``u = u0 + (1 - a)(u + dt L(u) -
        u0)`` (``a = 0``: ``u + dt L(u)``); a negative depth is clipped to 0 with its
        discharges and booked in ``clipped`` times ``clip_weight``, the stage's share of the
        step's end state (``integrators.clip_weights``; a volume: times ``weight`` on
        particles anywhere). The sources act on the forward-Euler
        values before the blend, as in 1D (``SourceTerms.apply_plane``, where ``rains``). A
        thin layer (``h <= thin_depth``) faster than ``film_speed`` has its discharge vector
        shortened to that speed (its direction kept, its depth untouched: docs/plane.md §1)."""
        f = self.fields
        step = self.real(dt)
        keep = self.real(1.0 - a)
        h = state[0] + step * rate[0]
        hu = state[1] + step * rate[1]
        hv = state[2] + step * rate[2]
        if ti.static(self.has_sources):    # rain, infiltration, implicit friction
            if rains:
                h, hu, hv = self.sources.apply_plane(m, step, h, hu, hv)
        if a != 0.0:
            h = start[0] + keep * (h - start[0])
            hu = start[1] + keep * (hu - start[1])
            hv = start[2] + keep * (hv - start[2])
        if h <= 0.0:
            if h < 0.0:
                volume = ti.cast(h, ti.f64)
                if ti.static(f.irregular):      # particles anywhere: a depth times omega_m
                    volume *= ti.cast(f.weight[m], ti.f64)
                ti.atomic_add(f.clipped[None], -clip_weight * volume)
            h, hu, hv = self.real(0.0), self.real(0.0), self.real(0.0)
        elif h <= f.thin_depth[None]:       # a thin layer: no faster than ``film_speed``
            q2 = hu * hu + hv * hv
            cap = self.real(f.film_speed[None]) * h
            if q2 > cap * cap:
                shrink = cap / ti.sqrt(q2)
                hu, hv = hu * shrink, hv * shrink
        return h, hu, hv

    @ti.func
    def _mirror(self, st):
        """A state's mirror image across a wall normal to the pair: ``u`` reversed."""
        out = st
        out.u = -st.u
        return out

    @ti.func
    def _mirror_slopes(self, sl):
        """Slopes of the mirror image: ``H`` and ``X`` reversed, ``u`` (odd, reversed twice)
        and the dry flag kept."""
        out = sl
        out.H = -sl.H
        out.X = -sl.X
        return out

    @ti.kernel
    def discard(self):
        """A rejected attempt's booked crossings cleared (its rates are recomputed)."""
        for s in range(4):
            self.fields.inflow_rate[s] = 0.0

    @ti.kernel
    def book(self, dt: ti.f64, a: ti.f64):
        """After a stage: the step's booked inflow per side ``B = (1 - a)(B + dt R)`` (the
        stage's blend, so ``sum h`` moves by ``B``), and the rates cleared for the next."""
        f = self.fields
        for s in range(4):
            f.inflow_step[s] = (1.0 - a) * (f.inflow_step[s] + dt * f.inflow_rate[s])
            f.inflow_rate[s] = 0.0

    @ti.kernel
    def commit(self):
        """An accepted step: its booked inflow into the sides' totals."""
        f = self.fields
        for s in range(4):
            f.inflow_total[s] += f.inflow_step[s]
            f.inflow_step[s] = 0.0

    @ti.kernel
    def begin_sources(self, s: ti.template()):
        """Before stage ``s``: the sources' stage sums cleared (and the rain table's rows over
        the step, ``SourceTerms.begin_stage``)."""
        self.sources.begin_stage(s)

    @ti.kernel
    def end_sources(self, s: ti.template()):
        """After stage ``s``: its rained and infiltrated volumes blended as the state is."""
        self.sources.end_stage(s)

    @ti.kernel
    def commit_sources(self):
        self.sources.commit()


@ti.data_oriented
class PlaneSolver(PlaneUpdate):
    """The kernels of one scene: ``fill_ghosts``, ``rates``, ``stage(dt, a)`` (``u = u0 + (1 - a)
    (u + dt L(u) - u0)``), ``save`` (``u0 = u``), ``book`` and ``commit`` (the water through
    open sides) and ``speed`` (the step bound's ``lambda``). ``specs``: the sides' 1D
    ``BoundarySpec`` (left, right, bottom, top): walls (mirror ghosts, normal discharge
    reversed), periodic, or open (the 1D characteristic rule ``boundaries.ghosts.open_ghost``
    on the edge particle's normal state, the tangential velocity kept, flat ghosts)."""

    def __init__(self, fields, choices, specs, directions, bound_factor, sources=None,
                 obstacles=False, far_is_edge=False, segments=None, along=None):
        self.fields = fields
        # per side the edge particles [lo, hi) its open rule holds on (a wall beyond), or
        # None where it holds on the whole side
        lengths = (self.fields.shape[1],) * 2 + (self.fields.shape[0],) * 2
        ranges = tuple((0, n) if seg is None else tuple(int(v) for v in seg)
                       for seg, n in zip(segments or (None,) * 4, lengths))
        self.whole_side = tuple(r == (0, n) for r, n in zip(ranges, lengths))
        self.segment_range = ranges
        # transmissive sides open onto their edge particles' current state (no far field)
        self.far_is_edge = bool(far_is_edge)
        self.obstacles = bool(obstacles)       # solid particles (``fields.solid``) compiled in
        self.sources = sources           # sources.terms.SourceTerms, or None (compiled away)
        self.has_sources = sources is not None
        self.scheme = RestBalance(choices, fields)
        self.real = fields.real
        self.order = int(choices.order)
        self.G = fields.G
        self.nx, self.ny = fields.shape
        self.kinds = tuple(int(spec.kind) for spec in specs)
        self.values = tuple((float(spec.q), float(spec.h)) for spec in specs)
        self.in_time = tuple((bool(spec.q_series), bool(spec.h_series)) for spec in specs)
        # per side whether its discharge, its height vary along it (``side_q_along``...)
        along = ((False, False),) * 4 if along is None else along
        self.along = tuple((bool(q), bool(h)) for q, h in along)
        self.open = tuple(kind in OPEN for kind in self.kinds)
        self.any_open = any(self.open)
        # corners between two whole open sides, (x end, y end): their ghosts take both orders
        # of the two sides' rules (``_fill_open_corner``)
        self.open_corners = tuple((xe, ye) for xe in range(2) for ye in range(2)
                                  if all(self.open[s] and self.whole_side[s]
                                         for s in (xe, 2 + ye)))
        # the pairs (i, j) -> (i + k di, j + k dj): (di, dj, k, n_x, n_y), their c in fields.coef
        self.directions = tuple(directions)
        self.bound_factor = float(bound_factor)        # order 2 (not predicted): 2
        # each pair's values, computed once per step stage for both members (``rates``):
        # per direction the fields of the pair record's members and of the tangential flux
        # (``pair_terms``), at the pair's first member over the padded lattice
        self.pair_terms = self.scheme.Pair.names + ("tangent",)
        # each particle's 1D state and slopes along each lattice step (di, dj) the pairs
        # take, computed once per stage (``_member``) for all the pairs it belongs to
        self.member_terms = self.scheme.State.names + self.scheme.Slopes.names
        self.caches_members = self.order == 2    # at order 1 a member is only its state
        # MUSCL–Hancock: the members' states predicted to t + dt/2 (``_predicted_members``)
        self.predicted = bool(self.scheme.predicted)
        firsts = {}
        for d in self.directions:            # one per step: the direction's n is the same
            firsts.setdefault((d[0], d[1]), d)
        self.steps_along, self.member_directions = tuple(firsts), tuple(firsts.values())
        self.reach = max(d[2] for d in self.directions)
        G, nx, ny = self.G, self.nx, self.ny
        fb = ti.FieldsBuilder()
        self.pair_values, self.member_values = [], []
        # MUSCL–Hancock: each particle's predicted velocity (u, v), for the tangential fluxes
        self.predicted_velocity = []
        for cache, terms, count in ((self.pair_values, self.pair_terms, len(self.directions)),
                                    (self.member_values, self.member_terms,
                                     len(self.steps_along) if self.caches_members else 0),
                                    (self.predicted_velocity, ("u", "v"),
                                     1 if self.predicted else 0)):
            for _ in range(count):
                row = tuple(ti.field(self.real) for _ in terms)
                fb.dense(ti.ij, (nx + 2 * G, ny + 2 * G)).place(*row, offset=(-G, -G))
                cache.append(row)
        self._cache_tree = fb.finalize()
        assert len(self.pair_terms) == PAIR_TERMS and len(self.member_terms) == MEMBER_TERMS

    def destroy(self):
        self._cache_tree.destroy()

    # ------------------------------------------------------------ one pair along a direction
    @ti.func
    def _normal(self, d: ti.template(), hu, hv):
        """The discharge along direction ``d``'s unit vector ``n`` (on an axis: ``hu`` or
        ``hv`` itself, the 1D discharge to the bit)."""
        di, dj, _, n_x, n_y = ti.static(d)
        out = hu
        if ti.static(dj == 0):
            out = hu
        elif ti.static(di == 0):
            out = hv
        else:
            out = hu * self.real(n_x) + hv * self.real(n_y)
        return out

    @ti.func
    def _along_tangent(self, d: ti.template(), hu, hv):
        """The discharge along ``t = (-n_y, n_x)``."""
        di, dj, _, n_x, n_y = ti.static(d)
        out = hv
        if ti.static(dj == 0):
            out = hv
        elif ti.static(di == 0):
            out = -hu
        else:
            out = hv * self.real(n_x) - hu * self.real(n_y)
        return out

    @ti.func
    def _state(self, d: ti.template(), i, j):
        f = self.fields
        return self.scheme.state_of(f.h[i, j], self._normal(d, f.hu[i, j], f.hv[i, j]), f.Z[i, j])

    @ti.func
    def _member(self, d: ti.template(), i, j):
        """Particle ``(i, j)``'s 1D state along ``d`` and its limited slopes along it
        (order 2: from its neighbours one lattice step ``(di, dj)`` either way; a solid
        neighbour is the particle's mirror image, as a wall's ghost is)."""
        di, dj = ti.static(d[0], d[1])
        st = self._state(d, i, j)
        sl = self.scheme.Slopes.zero()
        if ti.static(self.order == 2):
            sl = self.scheme.slopes_of(i, self._seen(d, i - di, j - dj, st), st,
                                       self._seen(d, i + di, j + dj, st))
        return st, sl

    @ti.func
    def _seen(self, d: ti.template(), a, b, st):
        """The state of neighbour ``(a, b)`` as particle state ``st`` sees it: its own, or
        the mirror of ``st`` where the neighbour is solid."""
        out = self._state(d, a, b)
        if ti.static(self.obstacles):
            if self.fields.solid[a, b] != 0:
                out = self._mirror(st)
        return out

    @ti.func
    def _wall_pair(self, d: ti.template(), i, j, ahead: ti.template()):
        """The pair of fluid particle ``(i, j)`` with its mirror image across the face to a
        solid neighbour (``ahead``: the neighbour at ``+d``, else at ``-d``), as a wall's
        ghost gives it: no mass flux (exactly 0 whatever the flux's round-off), the wall's
        pressure; no tangential flux."""
        k = ti.static(d[2])
        st, sl = self._stored_member(d, i, j)
        mst, msl = self._mirror(st), self._mirror_slopes(sl)
        p = self.scheme.Pair.zero()
        if ti.static(ahead):
            p = self.scheme.pair(k, i, st, mst, sl, msl)
        else:
            p = self.scheme.pair(k, i, mst, st, msl, sl)
        p.mass = 0.0
        return p

    @ti.func
    def _stored_member(self, d: ti.template(), i, j):
        """``_member(d, i, j)`` as ``rates`` stored it (at order 2; at order 1 computed)."""
        st, sl = self.scheme.State.zero(), self.scheme.Slopes.zero()
        if ti.static(self.caches_members):
            row = ti.static(self.steps_along.index((d[0], d[1])))
            names, n_state = ti.static(self.member_terms, len(self.scheme.State.names))
            st = self.scheme.State.type(**{names[m]: self.member_values[row][m][i, j]
                                           for m in ti.static(range(n_state))})
            sl = self.scheme.Slopes.type(**{names[m]: self.member_values[row][m][i, j]
                                            for m in ti.static(range(n_state, len(names)))})
        else:
            st, sl = self._member(d, i, j)
        return st, sl

    @ti.func
    def _pair(self, d: ti.template(), i, j):
        """The pair from ``(i, j)`` to ``(i + k di, j + k dj)``: the 1D pair values along ``n``
        and the tangential momentum flux ``X F^H u_t`` of the member the mass leaves."""
        di, dj, k = ti.static(d[0] * d[2], d[1] * d[2], d[2])
        st_L, sl_L = self._stored_member(d, i, j)
        st_R, sl_R = self._stored_member(d, i + di, j + dj)
        p = self.scheme.pair(k, i, st_L, st_R, sl_L, sl_R)
        f = self.fields
        side_i, side_j = i + di, j + dj
        if p.mass > 0.0:
            side_i, side_j = i, j
        u_t = ti.cast(0.0, self.real)
        if ti.static(self.predicted):       # the member's velocity at t + dt/2
            u, v = ti.static(self.predicted_velocity[0])
            u_t = self._along_tangent(d, u[side_i, side_j], v[side_i, side_j])
        else:
            u_t = self.scheme.velocity(f.h[side_i, side_j], self._along_tangent(
                d, f.hu[side_i, side_j], f.hv[side_i, side_j]))
        return p, p.mass * u_t

    # ------------------------------------------------------------ kernels
    def _pair_starts(self, d):
        """The first members of direction ``d``'s pairs that the particles use: ``i`` from
        ``-k di``, ``j`` over ``[min(0, -k dj), ny + max(0, -k dj))``."""
        di, dj, k = d[0], d[1], d[2]
        return -k * di, min(0, -k * dj), self.ny + max(0, -k * dj)

    @ti.func
    def _store(self, s: ti.template(), i, j, p, tangent):
        for m, name in ti.static(enumerate(self.scheme.Pair.names)):
            self.pair_values[s][m][i, j] = p.entries[name]
        self.pair_values[s][-1][i, j] = tangent

    @ti.func
    def _stored(self, s: ti.template(), i, j):
        """Direction ``s``'s pair from ``(i, j)``: its record and tangential flux."""
        p = self.scheme.Pair.type(**{name: self.pair_values[s][m][i, j]
                                     for m, name in ti.static(enumerate(self.scheme.Pair.names))})
        return p, self.pair_values[s][-1][i, j]

    @ti.kernel
    def rates(self):
        """Every particle's state and slopes along each lattice step once (``_member``, into
        ``member_values``), every pair once (``_pair``, into ``pair_values``: the same values
        for both members), then ``dh/dt = -sum_d c_d (m_{i,i+d} - m_{i-d,i})`` (the pair mass
        fluxes), and per component ``x``, ``y`` the 1D momentum rate of the pair sums
        weighted by ``c_d n_x`` (``c_d n_y``), less the tangential fluxes weighted by
        ``c_d t_x`` (``c_d t_y``)."""
        f = self.fields
        K = ti.static(self.reach)
        if ti.static(self.predicted):
            self._predicted_members()
        for row in ti.static(range(len(self.steps_along) if self.caches_members
                                   and not self.predicted else 0)):
            for i, j in ti.ndrange((-K, self.nx + K), (-K, self.ny + K)):
                st, sl = self._member(ti.static(self.member_directions[row]), i, j)
                self._keep_member(row, i, j, st, sl)
        for s in ti.static(range(len(self.directions))):
            # the pairs of the particles: from (i - k di, j - k dj) on (dj may be -1)
            lo_i, lo_j, hi_j = ti.static(self._pair_starts(self.directions[s]))
            for i, j in ti.ndrange((lo_i, self.nx), (lo_j, hi_j)):
                p, tangent = self._pair(ti.static(self.directions[s]), i, j)
                self._store(s, i, j, p, tangent)
        for i, j in ti.ndrange(self.nx, self.ny):
            solid = False                    # a solid particle: no rates, nothing booked
            if ti.static(self.obstacles):
                solid = f.solid[i, j] != 0
            # Each group of directions summed on its own, then the groups: the x and y pairs
            # of each reach k together, the two diagonals together, so that a mirror or the
            # exchange of x and y, which permutes the directions within a group, gives the
            # same sums to the bit (a scene symmetric under them stays so)
            rate_h = ti.cast(0.0, self.real)
            sums_x = self.scheme.start_sums()
            sums_y = self.scheme.start_sums()
            tan_x = ti.cast(0.0, self.real)      # the tangential fluxes' x and y components
            tan_y = ti.cast(0.0, self.real)
            held = ti.cast(0.0, self.real)       # an x pair's mass rate, until its y pair's
            diagonal_h = ti.cast(0.0, self.real)
            diagonal_x = self.scheme.start_sums()
            diagonal_y = self.scheme.start_sums()
            diagonal_tx = ti.cast(0.0, self.real)
            diagonal_ty = ti.cast(0.0, self.real)
            for s in ti.static(range(len(self.directions))):
                d = ti.static(self.directions[s])
                di, dj, k, n_x, n_y = ti.static(d)
                c = self.real(f.coef[s])
                ahead, t_ahead = self._stored(s, i, j)
                behind, t_behind = self._stored(s, i - di * k, j - dj * k)
                if ti.static(self.obstacles):         # walls at the faces to solid neighbours
                    if f.solid[i + di * k, j + dj * k] != 0:
                        ahead, t_ahead = self._wall_pair(d, i, j, True), 0.0
                    if f.solid[i - di * k, j - dj * k] != 0:
                        behind, t_behind = self._wall_pair(d, i, j, False), 0.0
                mass = -(c * (ahead.mass - behind.mass))
                if ti.static(dj == 0):
                    held = mass
                elif ti.static(di == 0):
                    rate_h += held + mass
                else:
                    diagonal_h += mass
                if ti.static(self.any_open):
                    if not solid:
                        self._book_crossing(d, i, j, c, ahead, behind)
                if ti.static(di != 0 and dj != 0):    # t = (-n_y, n_x)
                    diagonal_x = self.scheme.accumulate(diagonal_x, self._times(c, n_x), ahead,
                                                        behind)
                    diagonal_ty += self._times(c, n_x) * (t_ahead - t_behind)
                    diagonal_y = self.scheme.accumulate(diagonal_y, self._times(c, n_y), ahead,
                                                        behind)
                    diagonal_tx += self._times(c, -n_y) * (t_ahead - t_behind)
                elif ti.static(n_x != 0.0):
                    sums_x = self.scheme.accumulate(sums_x, self._times(c, n_x), ahead, behind)
                    tan_y += self._times(c, n_x) * (t_ahead - t_behind)
                else:
                    sums_y = self.scheme.accumulate(sums_y, self._times(c, n_y), ahead, behind)
                    tan_x += self._times(c, -n_y) * (t_ahead - t_behind)
            if ti.static(len(self.directions) > 2 * self.reach):    # the diagonals' group
                rate_h += diagonal_h
                sums_x = self.scheme.merge_sums(sums_x, diagonal_x)
                sums_y = self.scheme.merge_sums(sums_y, diagonal_y)
                tan_x += diagonal_tx
                tan_y += diagonal_ty
            own_x, own_y = self._state(AXIS_X, i, j), self._state(AXIS_Y, i, j)
            if ti.static(self.predicted):        # the source at the predicted state, as in 1D
                own_x = self._stored_member(AXIS_X, i, j)[0]
                own_y = self._stored_member(AXIS_Y, i, j)[0]
            _, rate_hu = self.scheme.balance_rates(own_x, sums_x)
            _, rate_hv = self.scheme.balance_rates(own_y, sums_y)
            rate_hu, rate_hv = rate_hu - tan_x, rate_hv - tan_y
            if solid:                                # a solid particle holds no water
                rate_h, rate_hu, rate_hv = 0.0, 0.0, 0.0
            f.rh[i, j] = rate_h
            f.rhu[i, j] = rate_hu
            f.rhv[i, j] = rate_hv

    @ti.func
    def _keep_member(self, row: ti.template(), i, j, st, sl):
        """Particle ``(i, j)``'s state and slopes along lattice step ``row`` into
        ``member_values``."""
        for m, name in ti.static(enumerate(self.scheme.State.names)):
            self.member_values[row][m][i, j] = st.entries[name]
        n_state = ti.static(len(self.scheme.State.names))
        for m, name in ti.static(enumerate(self.scheme.Slopes.names)):
            self.member_values[row][n_state + m][i, j] = sl.entries[name]

    @ti.func
    def _predicted_members(self):
        """MUSCL–Hancock (van Leer 1984; Toro 2009 §14.4): every member's state at ``t + dt/2``
        from its limited slopes along x and y (per spacing; ``predict_x = dt / 2dx``,
        ``predict_y = dt / 2dy``) by the quasi-linear system in ``(H, u, v, X)``:

            H_t = -(u h_x + h u_x) - (v h_y + h v_y),   h_x = X H_x + H X_x
            u_t = -(u u_x + g H_x) - v u_y
            v_t = -u v_x - (v v_y + g H_y)

        (the 1D ``RestBalance.predict`` along each axis plus the cross terms, which vanish on a
        y-invariant scene: then the 1D predictor's bits). The lake at rest (``H_x = H_y = 0``,
        ``u = v = 0``) is kept exactly. The state itself where a stencil is (nearly) dry, where
        the predicted depth would not be positive and on a redone attempt (``predict_x = 0``).
        A ghost is the image of the interior's prediction (``_image``: a wall's mirror, a
        period's copy, so its pairs keep the wall's zero mass flux and the period's
        conservation to the bit), or, beyond an open side, its state (the side's values at
        ``t + dt/2`` already). Slopes stay those at ``t``; each step's member record gets the
        predicted state, the predicted velocity goes to the tangential fluxes."""
        K = ti.static(self.reach)
        g = self.real(self.scheme.g_value)
        u_field, v_field = ti.static(self.predicted_velocity[0])
        for i, j in ti.ndrange((-K, self.nx + K), (-K, self.ny + K)):
            a, b, sx, sy, given = self._image(i, j)
            h, H, X, u, v, sl_x, sl_y = self._predicted_at(a, b, given)
            own = a == i and b == j        # the axis slopes at (i, j) are those just computed
            u, v = sx * u, sy * v
            c = ti.sqrt(g * H)
            u_field[i, j], v_field[i, j] = u, v
            for row in ti.static(range(len(self.steps_along))):
                d = ti.static(self.member_directions[row])
                di, dj, _, n_x, n_y = ti.static(d)
                st = self.scheme.State.type(h=h, H=H, u=u, X=X, c=c)
                if ti.static(di == 0):
                    st.u = v
                elif ti.static(dj != 0):              # a diagonal: its normal velocity
                    st.u = u * self.real(n_x) + v * self.real(n_y)
                sl = sl_x
                if ti.static(dj == 0):
                    if not own:
                        sl = self._member(d, i, j)[1]
                elif ti.static(di == 0):
                    sl = sl_y
                    if not own:
                        sl = self._member(d, i, j)[1]
                else:
                    sl = self._member(d, i, j)[1]
                self._keep_member(row, i, j, st, sl)

    @ti.func
    def _predicted_at(self, i, j, given):
        """``(h, H, X, u, v)`` of particle ``(i, j)`` at ``t + dt/2`` (``_predicted_members``;
        its state at ``t`` where ``given``) and its slopes at ``t`` along x and y."""
        f = self.fields
        g = self.real(self.scheme.g_value)
        fx, fy = self.real(f.predict_x[None]), self.real(f.predict_y[None])
        st_x, sl_x = self._member(AXIS_X, i, j)
        st_y, sl_y = self._member(AXIS_Y, i, j)
        h, H, X, u, v = st_x.h, st_x.H, st_x.X, st_x.u, st_y.u
        if sl_x.dry == 0.0 and sl_y.dry == 0.0 and fx != 0.0 and given == 0:
            limit = ti.static(self.scheme.limiter)
            one = ti.Vector([1.0, 1.0], dt=self.real)
            v_x = self.scheme.slope(limit, self._across(AXIS_X, i - 1, j, v), v,
                                    self._across(AXIS_X, i + 1, j, v), one)
            u_y = self.scheme.slope(limit, self._across(AXIS_Y, i, j - 1, u), u,
                                    self._across(AXIS_Y, i, j + 1, u), one)
            h_x = X * sl_x.H + H * sl_x.X
            h_y = X * sl_y.H + H * sl_y.X
            # the x and y terms added before they leave the state: the same sum with x and y
            # exchanged (a scene symmetric under the exchange stays so, to the bit)
            H_p = H - (fx * (u * h_x + h * sl_x.u) + fy * (v * h_y + h * sl_y.u))
            u_p = u - (fx * (u * sl_x.u + g * sl_x.H) + fy * (v * u_y))
            v_p = v - (fx * (u * v_x) + fy * (v * sl_y.u + g * sl_y.H))
            dh = H_p - H
            if h + dh > 0.0:
                h, H, u, v = h + dh, H + dh, u_p, v_p
                X = self.scheme.fraction(h, H)
            if ti.static(self.has_sources):
                h, H, X, u, v = self._sources_half_step(i, j, h, H, X, u, v)
        return h, H, X, u, v, sl_x, sl_y

    @ti.func
    def _sources_half_step(self, i, j, h, H, X, u, v):
        """The predicted state after the sources over ``dt/2`` (``SourceTerms.local_plane``, as
        the 1D predictor's ``StageUpdate.predict``): friction balances the flux terms on a
        steady flow, and the predicted state must keep that balance. Nothing on an obstacle
        (it is not in the domain)."""
        rains = True
        if ti.static(self.obstacles):
            rains = self.fields.solid[i, j] == 0
        if rains:
            half = self.real(0.5 * self.fields.dt[None])
            hu0, hv0 = h * u, h * v
            h_s, hu_s, hv_s, _, _ = self.sources.local_plane(i * self.ny + j, half, h, hu0, hv0)
            if h_s != h or hu_s != hu0 or hv_s != hv0:        # (no source: the same bits)
                H = H + (h_s - h)
                h, X = h_s, self.scheme.fraction(h_s, H)
                u, v = self.scheme.velocity(h_s, hu_s), self.scheme.velocity(h_s, hv_s)
        return h, H, X, u, v

    @ti.func
    def _across(self, d: ti.template(), a, b, own):
        """The velocity component across axis ``d`` (``v`` for x, ``u`` for y) at neighbour
        ``(a, b)``; ``own``, the particle's, where the neighbour is solid (a wall normal to
        ``d`` keeps it)."""
        f = self.fields
        out = self.scheme.velocity(f.h[a, b], f.hv[a, b])
        if ti.static(d[0] == 0):
            out = self.scheme.velocity(f.h[a, b], f.hu[a, b])
        if ti.static(self.obstacles):
            if f.solid[a, b] != 0:
                out = own
        return out

    @ti.func
    def _image(self, i, j):
        """``(a, b, s_x, s_y, given)``: the particle whose state ghost ``(i, j)`` is, as
        ``fill_ghosts`` makes it (the y sides last, from the x sides' ghosts at the
        corners): ``(a, b)`` inside with the velocity signs ``s_x``, ``s_y`` (-1 across a wall;
        a period's copy keeps them); ``given = 1`` beyond an open side where its rule holds
        (then ``(a, b) = (i, j)``). An inside particle is its own image."""
        a, b = i, j
        sx, sy = self.real(1.0), self.real(1.0)
        given = 0
        for axis in ti.static((1, 0)):
            n = ti.static(self.nx if axis == 0 else self.ny)
            at = b if ti.static(axis == 1) else a
            along = self._line_image(1, a) if ti.static(axis == 1) else b
            for end in ti.static(range(2)):
                side = ti.static(2 * axis + end)
                kind = ti.static(self.kinds[side])
                lo, hi = ti.static(self.segment_range[side])
                beyond = at < 0 if ti.static(end == 0) else at >= n
                if beyond and given == 0:
                    open_here = False
                    if ti.static(self.open[side]):
                        open_here = True
                        if ti.static(not self.whole_side[side]):
                            open_here = lo <= along and along < hi
                    if open_here:
                        given = 1
                    elif ti.static(kind == PERIODIC):
                        at = at + n if ti.static(end == 0) else at - n
                    else:                           # a wall, or beyond a segment
                        at = -1 - at if ti.static(end == 0) else 2 * n - 1 - at
                        if ti.static(axis == 0):
                            sx = -sx
                        else:
                            sy = -sy
            if ti.static(axis == 1):
                b = at
            else:
                a = at
        if given != 0:
            a, b = i, j
        return a, b, sx, sy, given

    @ti.func
    def _book_crossing(self, d: ti.template(), i, j, c, ahead, behind):
        """Into ``inflow_rate``: ``c`` times the mass flux of a pair of particle ``(i, j)``
        whose other member lies beyond an open side (inward positive), the same values the
        rates use: the sum of the particles' mass rates telescopes to these pairs."""
        di, dj = ti.static(d[0] * d[2], d[1] * d[2])
        self._book_beyond(i - di, j - dj, c * behind.mass)
        self._book_beyond(i + di, j + dj, -(c * ahead.mass))

    @ti.func
    def _book_beyond(self, a, b, amount):
        """``amount`` into the open side that particle ``(a, b)`` lies beyond (half into each
        at a corner between two open sides); nothing for a particle inside or beyond walls."""
        x_side, y_side = -1, -1
        if a < 0 and ti.static(self.open[0]):
            x_side = 0
        elif a >= self.nx and ti.static(self.open[1]):
            x_side = 1
        if b < 0 and ti.static(self.open[2]):
            y_side = 2
        elif b >= self.ny and ti.static(self.open[3]):
            y_side = 3
        share = ti.cast(amount, ti.f64)
        if x_side >= 0 and y_side >= 0:
            share *= 0.5
        if x_side >= 0:
            ti.atomic_add(self.fields.inflow_rate[x_side], share)
        if y_side >= 0:
            ti.atomic_add(self.fields.inflow_rate[y_side], share)

    @ti.func
    def _times(self, c, factor: ti.template()):
        """``c * factor``; ``c`` itself for a factor of 1 (an axis: the 1D bits)."""
        out = c
        if ti.static(factor != 1.0):
            out = c * self.real(factor)
        return out

    @ti.kernel
    def fill_ghosts(self):
        """Walls: the mirror image (normal discharge reversed, the bed mirrored once at the
        start); periodic: the other side's particles; open sides: their rule (corners
        between two open sides: ``_fill_open_corner``)."""
        for axis in ti.static((0, 1)):
            self._fill_axis(axis)
        for corner in ti.static(self.open_corners):
            self._fill_open_corner(*corner)

    @ti.func
    def _fill_open_corner(self, x_end: ti.template(), y_end: ti.template()):
        """The ``G x G`` ghosts beyond an x side and a y side that are both open: the mean of
        the y side's rule on the x side's ghost (what ``_fill_axis`` left there) and the x
        side's rule on the y side's ghost, so a scene symmetric under the exchange of x and y
        keeps its corners so (one order alone does not: the two rules, each with its own far
        field and values, do not commute). The second rule's events are not reported: it
        imposes nothing on the interior."""
        f, G = self.fields, self.G
        half = self.real(0.5)
        for mx, my in ti.ndrange(G, G):
            i = -1 - mx if ti.static(x_end == 0) else self.nx + mx
            j = -1 - my if ti.static(y_end == 0) else self.ny + my
            h_g, q_g, t_g, _ = self._open_state(0, x_end, j)
            f.h[i, j] = half * (f.h[i, j] + h_g)
            f.hu[i, j] = half * (f.hu[i, j] + q_g)
            f.hv[i, j] = half * (f.hv[i, j] + t_g)

    @ti.func
    def _fill_axis(self, axis: ti.template()):
        """The ``G`` ghosts at both ends of every line along ``axis``."""
        f, G = self.fields, self.G
        n = ti.static(self.nx if axis == 0 else self.ny)
        # the lines along y run over the x ghosts too: the corners, mirrored twice
        across = ti.static((0, self.ny) if axis == 0 else (-G, self.nx + G))
        normal, tangent = ti.static((f.hu, f.hv) if axis == 0 else (f.hv, f.hu))
        for c, m in ti.ndrange(across, G):
            for end in ti.static(range(2)):
                kind = ti.static(self.kinds[2 * axis + end])
                whole = ti.static(self.whole_side[2 * axis + end])
                lo, hi = ti.static(self.segment_range[2 * axis + end])
                ghost = self._index(axis, -1 - m if end == 0 else n + m, c)
                if ti.static(kind == WALL or kind == PERIODIC):
                    self._copy_ghost(axis, end, ghost, c, m, kind == PERIODIC)
                elif ti.static(whole):
                    self._open_ghost(axis, end, ghost, c)
                elif lo <= self._line_image(axis, c) < hi:
                    self._open_ghost(axis, end, ghost, c)
                else:                          # beyond the open segment: a wall
                    self._copy_ghost(axis, end, ghost, c, m, False)

    @ti.func
    def _copy_ghost(self, axis: ti.template(), end: ti.template(), ghost, c, m,
                    periodic: ti.template()):
        """A wall's ghost (the mirror particle, normal discharge reversed) or a period's (the
        other side's particle)."""
        f = self.fields
        n = ti.static(self.nx if axis == 0 else self.ny)
        normal, tangent = ti.static((f.hu, f.hv) if axis == 0 else (f.hv, f.hu))
        src_at = m if end == 0 else n - 1 - m
        sign = self.real(-1.0)
        if ti.static(periodic):
            src_at, sign = (n - 1 - m if end == 0 else m), self.real(1.0)
        src = self._index(axis, src_at, c)
        f.h[ghost] = f.h[src]
        normal[ghost] = sign * normal[src]
        tangent[ghost] = tangent[src]

    @ti.func
    def _open_ghost(self, axis: ti.template(), end: ti.template(), ghost, c):
        """A ghost of an open side (``_open_state``); what the rule could not impose into
        ``bc_events``."""
        f = self.fields
        normal, tangent = ti.static((f.hu, f.hv) if axis == 0 else (f.hv, f.hu))
        h_g, q_g, t_g, events = self._open_state(axis, end, c)
        if events != 0:
            ti.atomic_or(f.bc_events[ti.static(2 * axis + end)], events)
        f.h[ghost] = h_g
        normal[ghost] = q_g
        tangent[ghost] = t_g

    @ti.func
    def _open_state(self, axis: ti.template(), end: ti.template(), c):
        """``(h, normal discharge, tangential discharge, events)`` of the ghosts of line ``c``
        beyond an open side: the 1D rule on the edge particle's depth and normal discharge
        (``open_ghost``; far field ``far_h``, ``far_q``), the edge's tangential velocity
        times the ghost's depth."""
        f = self.fields
        n = ti.static(self.nx if axis == 0 else self.ny)
        normal, tangent = ti.static((f.hu, f.hv) if axis == 0 else (f.hv, f.hu))
        side = ti.static(2 * axis + end)
        along = ti.min(ti.max(self._line_image(axis, c), 0),
                       ti.static((self.ny if axis == 0 else self.nx) - 1))
        # the edge on the line itself: at a corner the other side's ghost (filled first), so
        # a corner is the rule on a wall's mirror or a period's copy, as its neighbours are
        # (MUSCL–Hancock's cross slopes read it); far fields and values at the side's end
        edge = self._index(axis, 0 if end == 0 else n - 1, c)
        h_e = f.h[edge]
        g = self.real(self.scheme.g_value)
        zero = h_e * 0
        kind, q_in_time, h_in_time = ti.static(self.kinds[side], *self.in_time[side])
        q, h_b = self.real(self.values[side][0]), self.real(self.values[side][1])
        q_along, h_along = ti.static(self.along[side])
        if ti.static(q_along):                  # the stage's value here (the host's)
            q = f.side_q_along[side, along]
        elif ti.static(q_in_time):              # the stage's value (``side_q``, the host's)
            q = f.side_q[side]
        if ti.static(h_along):
            h_b = f.side_h_along[side, along]
        elif ti.static(h_in_time):
            h_b = f.side_h[side]
        far_h, far_q = f.far_h[side, along], f.far_q[side, along]
        if ti.static(self.far_is_edge):        # zero-gradient: the edge's own state
            far_h, far_q = h_e, normal[edge]
        h_g, q_g, events, _ = open_ghost(kind, ti.static(-1 if end == 0 else 1), h_e,
                                         normal[edge], q, h_b, far_h, far_q, g,
                                         self.real(self.scheme.shore_depth), zero)
        return h_g, q_g, h_g * self.scheme.velocity(h_e, tangent[edge]), events

    @ti.func
    def _line_image(self, axis: ti.template(), c):
        """The position along a side of line ``c`` of ``axis`` (its far field, its values
        along the side, its segment): ``c`` itself, or for a corner line beyond the other
        axis's sides (only the y sides' lines run over the x ghosts) the line it images there,
        ``c + nx`` (``c - nx``) across a period, ``-1 - c`` (``2 nx - 1 - c``) across a wall, so a
        corner ghost is its image's ghost to the bit; beyond an open side, ``c``."""
        out = c
        if ti.static(axis == 1):
            nx = ti.static(self.nx)
            left, right = ti.static(self.kinds[0], self.kinds[1])
            if c < 0:
                if ti.static(left == PERIODIC):
                    out = c + nx
                elif ti.static(left == WALL):
                    out = -1 - c
            elif c >= nx:
                if ti.static(right == PERIODIC):
                    out = c - nx
                elif ti.static(right == WALL):
                    out = 2 * nx - 1 - c
        return out

    @ti.func
    def _index(self, axis: ti.template(), along, across):
        """The lattice index of position ``along`` on the line ``across`` of ``axis``."""
        out = ti.Vector([along, across])
        if ti.static(axis == 1):
            out = ti.Vector([across, along])
        return out

    @ti.kernel
    def lowest_depth(self, dt: ti.f64) -> ti.f64:
        """``min (h + dt dh/dt)`` over the fluid particles: a predicted attempt whose depth
        falls below round-off is redone (``Simulation2D``)."""
        f = self.fields
        low = ti.cast(0.0, ti.f64)
        for i, j in ti.ndrange(self.nx, self.ny):
            ti.atomic_min(low, ti.cast(f.h[i, j] + self.real(dt) * f.rh[i, j], ti.f64))
        return low

    @ti.kernel
    def save(self):
        f = self.fields
        for i, j in ti.ndrange(self.nx, self.ny):
            f.h0[i, j], f.hu0[i, j], f.hv0[i, j] = f.h[i, j], f.hu[i, j], f.hv[i, j]

    @ti.kernel
    def stage(self, dt: ti.f64, a: ti.f64, clip_weight: ti.f64):
        """``u = u0 + (1 - a)(u + dt L(u) - u0)`` at every particle (``PlaneUpdate.updated``)."""
        f = self.fields
        for i, j in ti.ndrange(self.nx, self.ny):
            rains = True
            if ti.static(self.obstacles):  # no sources on obstacles: they are not in the domain
                rains = f.solid[i, j] == 0
            f.h[i, j], f.hu[i, j], f.hv[i, j] = self.updated(
                i * self.ny + j, rains, dt, a, clip_weight,
                (f.h[i, j], f.hu[i, j], f.hv[i, j]), (f.rh[i, j], f.rhu[i, j], f.rhv[i, j]),
                (f.h0[i, j], f.hu0[i, j], f.hv0[i, j]))

    @ti.kernel
    def speed(self) -> ti.f64:
        """``max_ij sum_d b c_d (|u . n_d| + c)``, ``c = sqrt(g H)``, ``b`` 2 at order 2 (else 1):
        the first-order update is positive for ``dt`` up to its inverse (the 1D bound, summed
        over the pair directions)."""
        f = self.fields
        lam = ti.cast(0.0, ti.f64)
        for i, j in ti.ndrange((-1, self.nx + 1), (-1, self.ny + 1)):
            h = f.h[i, j]
            c = ti.sqrt(self.real(self.scheme.g_value) * (h + f.Z[i, j]))
            total = ti.cast(0.0, ti.f64)
            for s in ti.static(range(len(self.directions))):
                d = ti.static(self.directions[s])
                u_n = ti.abs(self.scheme.velocity(h, self._normal(d, f.hu[i, j], f.hv[i, j])))
                total += ti.cast((u_n + c) * self.real(self.bound_factor * f.coef[s]), ti.f64)
            if ti.static(self.obstacles):       # an obstacle's bed bounds no wave
                if f.solid[i, j] != 0:
                    total = 0.0
            ti.atomic_max(lam, total)
        return lam
