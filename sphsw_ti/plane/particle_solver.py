"""Fields and kernels of the plane on particles anywhere (``plane.particles.PlanePairs``): the
lattice's pair terms (``plane.solver``) along each pair's vector ``n`` (direction ``e = n /
|n|``, weight ``beta = |n|``):

    dh/dt   = -(1/omega_i) sum_pairs s beta X F^H
    dhu/dt  = (the rest balance's momentum rate of the sums weighted by s beta (R e)_x) / omega_i
              - (1/omega_i) sum_pairs s beta (R t)_x X F^H u_t,up        (and y alike)

``s = +1`` for a pair's first member ``a``, ``-1`` for its second ``b`` (which sees the pair's
image, directions reflected by ``R``, the identity unless the pair reaches ``b`` through a
wall's mirror), ``t = (-e_y, e_x)``, ``u_t,up`` the tangential velocity of the member the mass
leaves. Each pair is computed once for both members (``rates``' first loop, into
``pair_values``), so the mass is conserved to round-off; the lake at rest holds for any
vectors (``scheme.rest``'s source cancels the momentum flux at rest by linearity).

Order 2: each particle's gradients of ``H``, ``X``, ``u``, ``v`` by the vectors' own operator,
exact on linear fields, ``grad f_i = (1/(2 omega_i)) sum_j s n_ij (f_j - f_i)``
(``_gradients``), a pair member's slope the limiter of the pair's difference and the
gradient's along the pair (``_pair_slopes``): MUSCL along the pair, as the lattice's.
"""
import numpy as np
import taichi as ti

from ..runtime.fields import size_for
from ..runtime.pool import FieldPool
from ..scheme.rest import RestBalance
from .particles import WALL_FOR_A, WALL_FOR_B
from .solver import PlaneUpdate

# order 2 reconstructs no pair of a particle whose neighbourhood's depths differ by more than
# this ratio (a thin layer beside deep water): the pairs' own limited slopes do not average
# back to the particle's depth as one linear reconstruction does, and a film on a rained
# slope beside a lake lost more than it held through its pair towards the lake (a random bed,
# rain 0.05, t = 0.5: 12 % of the water clipped back in at order 2, none at order 1)
FILM_RATIO = 0.05
GRADIENT_TERMS = ("H_x", "H_y", "X_x", "X_y", "u_x", "u_y", "v_x", "v_y", "dry")


@ti.data_oriented
class ParticleFields:
    """The particles' ``h``, ``hu``, ``hv``, ``Z``, step start, rates and volumes ``weight``,
    the pairs (members ``pair_a``, ``pair_b``, the flux's direction ``pair_e`` and weight
    ``pair_beta`` (``n / |n|``, ``|n|``), the displacement ``pair_delta``, ``b``'s reflection
    ``pair_r``, whose wall it is ``pair_wall`` and the wall's normal ``pair_normal``),
    ``solid`` (1 at obstacles), each particle's
    pairs (``member_start`` .. into
    ``member_pair``, ``member_sign``), sized in size classes (``runtime.fields.size_for``) with
    the counts in use as data, and the scalars the scheme and the update read by name."""

    STATE = ("h", "hu", "hv")
    irregular = True           # the sources book rain and infiltration times ``weight``

    def __init__(self, particles, pairs, dtype):
        real = {"f64": ti.f64, "f32": ti.f32}[dtype]
        self.real, self.G = real, 0
        self.size, self.pairs = particles, pairs
        self.solvers = {}
        item = 8 if dtype == "f64" else 4
        self.bytes = particles * (12 * item + 8) + pairs * (8 * item + 12 + 8 * item) + \
            2 * pairs * 5
        fb = ti.FieldsBuilder()
        for name in ("h", "hu", "hv", "Z", "h0", "hu0", "hv0", "rh", "rhu", "rhv", "weight"):
            setattr(self, name, ti.field(real))
            fb.dense(ti.i, particles).place(getattr(self, name))
        self.member_start, self.solid = ti.field(ti.i32), ti.field(ti.i32)
        fb.dense(ti.i, particles + 1).place(self.member_start)
        fb.dense(ti.i, particles).place(self.solid)
        self.pair_a, self.pair_b, self.pair_wall = (ti.field(ti.i32) for _ in range(3))
        self.pair_beta = ti.field(real)
        self.pair_e, self.pair_delta = ti.Vector.field(2, real), ti.Vector.field(2, real)
        self.pair_r, self.pair_normal = ti.Vector.field(2, real), ti.Vector.field(2, real)
        # one type a block (a Vulkan buffer of i32 and f64 members misaligned them)
        fb.dense(ti.i, pairs).place(self.pair_a, self.pair_b, self.pair_wall)
        fb.dense(ti.i, pairs).place(self.pair_beta, self.pair_e, self.pair_delta, self.pair_r,
                                    self.pair_normal)
        self.member_pair, self.member_sign = ti.field(ti.i32), ti.field(ti.i32)
        fb.dense(ti.i, 2 * pairs).place(self.member_pair, self.member_sign)
        self.inflow_rate, self.inflow_step, self.inflow_total = (ti.field(ti.f64) for _ in range(3))
        fb.dense(ti.i, 4).place(self.inflow_rate, self.inflow_step, self.inflow_total)
        self.bc_events = ti.field(ti.i32)
        fb.dense(ti.i, 4).place(self.bc_events)
        for name, kind in (("shore_depth", real), ("dry_eps2", real), ("xbar_tol", real),
                           ("clipped", ti.f64), ("t", ti.f64), ("dt", ti.f64),
                           ("film_speed", ti.f64), ("thin_depth", real),
                           ("count", ti.i32), ("pair_count", ti.i32)):
            setattr(self, name, ti.field(kind))
            fb.place(getattr(self, name))
        self._tree = fb.finalize()

    def write_pairs(self, pairs, count, solid=None):
        """The pairs of ``plane.particles.PlanePairs`` and each particle's list of them (its
        pairs as first member, then as second, each in the pairs' order; a wall pair in its
        fluid member's list alone), and ``solid`` (an ``(N,)`` boolean array, or none)."""
        P, N = pairs.count, count
        np_real = np.float64 if self.real == ti.f64 else np.float32

        def padded(arr, size, dtype):
            out = np.zeros((size,) + arr.shape[1:], dtype=dtype)
            out[:arr.shape[0]] = arr
            return out

        self.count[None], self.pair_count[None] = N, P
        self.pair_a.from_numpy(padded(pairs.a, self.pairs, np.int32))
        self.pair_b.from_numpy(padded(pairs.b, self.pairs, np.int32))
        size = np.hypot(pairs.n[:, 0], pairs.n[:, 1])
        self.pair_beta.from_numpy(padded(size, self.pairs, np_real))
        self.pair_e.from_numpy(padded(pairs.n / size[:, None], self.pairs, np_real))
        self.pair_delta.from_numpy(padded(pairs.delta, self.pairs, np_real))
        self.pair_r.from_numpy(padded(pairs.reflect.astype(np.float64), self.pairs, np_real))
        self.pair_wall.from_numpy(padded(pairs.wall, self.pairs, np.int32))
        self.pair_normal.from_numpy(padded(pairs.wall_normal, self.pairs, np_real))
        self.weight.from_numpy(padded(pairs.omega, self.size, np_real))
        solid = np.zeros(N, dtype=bool) if solid is None else solid
        self.solid.from_numpy(padded(solid, self.size, np.int32))
        listed = np.concatenate([pairs.wall != WALL_FOR_B, pairs.wall != WALL_FOR_A])
        member = np.concatenate([pairs.a, pairs.b])[listed]
        index = np.concatenate([np.arange(P), np.arange(P)])[listed]
        sign = np.concatenate([np.ones(P), -np.ones(P)]).astype(np.int32)[listed]
        order = np.lexsort((index, -sign, member))
        start = np.concatenate([[0], np.cumsum(np.bincount(member, minlength=N))])
        self.member_start.from_numpy(padded(start.astype(np.int32), self.size + 1, np.int32))
        self.member_pair.from_numpy(padded(index[order].astype(np.int32), 2 * self.pairs, np.int32))
        self.member_sign.from_numpy(padded(sign[order], 2 * self.pairs, np.int32))

    def clear_run_state(self):
        """Nothing of a previous scene survives what ``Simulation2D`` writes (the pairs, the
        volumes, the state, the thresholds, the booking)."""

    def destroy(self):
        for solver in self.solvers.values():
            solver.destroy()
        self.solvers.clear()
        self._tree.destroy()


PARTICLE_POOL = FieldPool(make=ParticleFields)


def acquire_fields(count, pair_count, dtype) -> ParticleFields:
    """A tree for ``count`` particles and ``pair_count`` pairs (their size classes), from the
    pool where a dropped scene left one."""
    return PARTICLE_POOL.acquire(particles=size_for(count), pairs=size_for(pair_count),
                                 dtype=dtype)


@ti.data_oriented
class ParticleSolver(PlaneUpdate):
    """The kernels of one scene on particles: ``rates``, ``stage``, ``save``, ``speed``,
    ``lowest_depth`` and the shared booking (``PlaneUpdate``); sides are walls or periodic,
    whose images the pairs hold (``fill_ghosts`` has nothing to fill); obstacles are the
    solid particles (``fields.solid``: no rates, no rain) and the wall pairs around them."""

    def __init__(self, fields, choices, bound_factor, sources=None):
        self.fields = fields
        self.scheme = RestBalance(choices, fields)
        self.real = fields.real
        self.order = int(choices.order)
        self.bound_factor = float(bound_factor)
        self.sources = sources
        self.has_sources = sources is not None
        self.predicted = False
        self.pair_terms = self.scheme.Pair.names + ("tangent",)
        fb = ti.FieldsBuilder()
        self.pair_values = tuple(ti.field(self.real) for _ in self.pair_terms)
        fb.dense(ti.i, fields.pairs).place(*self.pair_values)
        self.gradients = ()
        if self.order == 2:
            self.gradients = tuple(ti.field(self.real) for _ in GRADIENT_TERMS)
            fb.dense(ti.i, fields.size).place(*self.gradients)
        self._tree = fb.finalize()

    def destroy(self):
        self._tree.destroy()

    def fill_ghosts(self):
        """Nothing: walls and periods are the pairs' images."""

    # ------------------------------------------------------------ a pair
    @ti.func
    def _image_velocity(self, p, b):
        """``(hu, hv)`` of member ``b``'s image in pair ``p`` (reflected per axis)."""
        f = self.fields
        r = f.pair_r[p]
        return r[0] * f.hu[b], r[1] * f.hv[b]

    @ti.func
    def _pair_slopes(self, p, a, b, st_a, st_b):
        """Order 2: the members' slopes of ``(H, u, X)`` per pair (the lattice's per spacing:
        the pair's midpoint at half of it), each the limiter of the pair's difference and the
        member's gradient along the displacement ``delta`` (``u`` the velocity along ``e``:
        ``e^T J delta``); ``b``'s gradient is its image's (``R delta``, ``R e``). ``dry``
        where a member's stencil is (nearly) dry."""
        sl_a, sl_b = self.scheme.Slopes.zero(), self.scheme.Slopes.zero()
        if ti.static(self.order == 2):
            f = self.fields
            limit = ti.static(self.scheme.limiter)
            g = ti.static(self.gradients)
            e, r, d_a = f.pair_e[p], f.pair_r[p], f.pair_delta[p]
            d_b = ti.Vector([r[0] * d_a[0], r[1] * d_a[1]])
            e_b = ti.Vector([r[0] * e[0], r[1] * e[1]])
            sl_a.H = limit(st_b.H - st_a.H, g[0][a] * d_a[0] + g[1][a] * d_a[1])
            sl_b.H = limit(st_b.H - st_a.H, g[0][b] * d_b[0] + g[1][b] * d_b[1])
            sl_a.X = limit(st_b.X - st_a.X, g[2][a] * d_a[0] + g[3][a] * d_a[1])
            sl_b.X = limit(st_b.X - st_a.X, g[2][b] * d_b[0] + g[3][b] * d_b[1])
            du_a = (g[4][a] * d_a[0] + g[5][a] * d_a[1]) * e[0] + \
                (g[6][a] * d_a[0] + g[7][a] * d_a[1]) * e[1]
            du_b = (g[4][b] * d_b[0] + g[5][b] * d_b[1]) * e_b[0] + \
                (g[6][b] * d_b[0] + g[7][b] * d_b[1]) * e_b[1]
            sl_a.u = limit(st_b.u - st_a.u, du_a)
            sl_b.u = limit(st_b.u - st_a.u, du_b)
            sl_a.dry = g[8][a]
            sl_b.dry = g[8][b]
        return sl_a, sl_b

    @ti.func
    def _wall_state(self, p, h, hu, hv, Z):
        """A fluid member's 1D state along wall pair ``p``'s ``e`` as its wall sees it: the
        velocity's part normal to the wall, ``(u . nu)(nu . e)`` (``nu = pair_normal``), whose
        mirror across the wall (``u - 2 (u . nu) nu``) differs from it along ``e`` by twice that
        (a flow along the wall feels its pressure alone)."""
        f = self.fields
        nu, e = f.pair_normal[p], f.pair_e[p]
        return self.scheme.state_of(h, (hu * nu[0] + hv * nu[1]) * (nu[0] * e[0] + nu[1] * e[1]),
                                    Z)

    @ti.func
    def _pair(self, p):
        """Pair ``p``'s 1D record along ``e`` (members ``a`` and ``b``'s image) and its
        tangential flux ``X F^H u_t`` of the member the mass leaves; a wall pair's
        (``pair_wall``) between its fluid member and that member's mirror across the wall
        (``_wall_state``), first order: no mass, no tangential flux, the wall's pressure."""
        f = self.fields
        a, b = f.pair_a[p], f.pair_b[p]
        e = f.pair_e[p]
        hu_b, hv_b = self._image_velocity(p, b)
        st_a = self.scheme.state_of(f.h[a], f.hu[a] * e[0] + f.hv[a] * e[1], f.Z[a])
        st_b = self.scheme.state_of(f.h[b], hu_b * e[0] + hv_b * e[1], f.Z[b])
        wall = f.pair_wall[p]
        sl_a, sl_b = self.scheme.Slopes.zero(), self.scheme.Slopes.zero()
        if wall == 0:
            sl_a, sl_b = self._pair_slopes(p, a, b, st_a, st_b)
        elif wall == WALL_FOR_A:
            st_a = self._wall_state(p, f.h[a], f.hu[a], f.hv[a], f.Z[a])
            st_b = self._mirror(st_a)
        else:
            st_b = self._wall_state(p, f.h[b], hu_b, hv_b, f.Z[b])
            st_a = self._mirror(st_b)
        pr = self.scheme.pair(1, a, st_a, st_b, sl_a, sl_b)
        h_up, q_t = f.h[a], f.hv[a] * e[0] - f.hu[a] * e[1]
        if pr.mass < 0.0:
            h_up, q_t = f.h[b], hv_b * e[0] - hu_b * e[1]
        tangent = pr.mass * self.scheme.velocity(h_up, q_t)
        if wall != 0:                  # a wall: no mass through it (exactly), its pressure
            pr.mass, tangent = self.real(0.0), self.real(0.0)
        return pr, tangent

    @ti.func
    def _gradients(self):
        """Order 2: every particle's gradients of ``H``, ``X``, ``u``, ``v`` (``grad f_i =
        (1/(2 omega_i)) sum_j s n_ij (f_j - f_i)``, over the pairs' images; across a wall
        ``f_j`` is ``i``'s mirror's), and ``dry`` = 1
        where it or a neighbour is at most the shore depth or the shallowest of them below
        ``FILM_RATIO`` of the deepest (no reconstruction there)."""
        if ti.static(self.order == 2):
            f = self.fields
            g = ti.static(self.gradients)
            for i in range(f.count[None]):
                st_i = self.scheme.state_of(f.h[i], f.hu[i], f.Z[i])
                v_i = self.scheme.velocity(f.h[i], f.hv[i])
                sums = ti.Vector.zero(self.real, 8)
                low, high = f.h[i], f.h[i]
                for k in range(f.member_start[i], f.member_start[i + 1]):
                    p = f.member_pair[k]
                    a, b = f.pair_a[p], f.pair_b[p]
                    e = f.pair_e[p]
                    r = f.pair_r[p]
                    other = b
                    vec = e * f.pair_beta[p]          # n_ij from i to its neighbour
                    hu_o, hv_o = self._image_velocity(p, b)
                    if f.member_sign[k] < 0:          # i = b: its neighbour is a's image
                        other = a
                        vec = -ti.Vector([r[0] * e[0], r[1] * e[1]]) * f.pair_beta[p]
                        hu_o, hv_o = r[0] * f.hu[a], r[1] * f.hv[a]
                    st_o = self.scheme.state_of(f.h[other], hu_o, f.Z[other])
                    u_o, v_o = st_o.u, self.scheme.velocity(f.h[other], hv_o)
                    dH, dX, du, dv = st_o.H - st_i.H, st_o.X - st_i.X, u_o - st_i.u, v_o - v_i
                    if f.pair_wall[p] != 0:     # i's mirror across the wall: u - 2 (u . nu) nu
                        nu = f.pair_normal[p]
                        if f.member_sign[k] < 0:
                            nu = ti.Vector([r[0] * nu[0], r[1] * nu[1]])
                        normal = st_i.u * nu[0] + v_i * nu[1]
                        dH, dX = self.real(0.0), self.real(0.0)
                        du, dv = -2.0 * normal * nu[0], -2.0 * normal * nu[1]
                    else:
                        low = ti.min(low, f.h[other])
                        high = ti.max(high, f.h[other])
                    sums += ti.Vector([dH * vec[0], dH * vec[1], dX * vec[0], dX * vec[1],
                                       du * vec[0], du * vec[1], dv * vec[0], dv * vec[1]])
                scale = self.real(0.5) / f.weight[i]
                for m in ti.static(range(8)):
                    g[m][i] = sums[m] * scale
                near = low <= self.real(self.scheme.shore_depth)
                near = near or low < self.real(FILM_RATIO) * high
                g[8][i] = self.real(1.0) if near else self.real(0.0)

    # ------------------------------------------------------------ kernels
    @ti.kernel
    def rates(self):
        """Gradients (order 2), every pair once (``_pair``, into ``pair_values``), then each
        particle's sums over its pairs (its list ``member_*``) into the rest balance's rates
        per component, less the tangential fluxes, over ``omega_i``."""
        f = self.fields
        self._gradients()
        for p in range(f.pair_count[None]):
            pr, tangent = self._pair(p)
            for m, name in ti.static(enumerate(self.scheme.Pair.names)):
                self.pair_values[m][p] = pr.entries[name]
            ti.static(self.pair_values[-1])[p] = tangent
        for i in range(f.count[None]):
            rate_h = ti.cast(0.0, self.real)
            sums_x = self.scheme.start_sums()
            sums_y = self.scheme.start_sums()
            tan_x = ti.cast(0.0, self.real)
            tan_y = ti.cast(0.0, self.real)
            for k in range(f.member_start[i], f.member_start[i + 1]):
                p = f.member_pair[k]
                pr = self.scheme.Pair.type(**{name: self.pair_values[m][p] for m, name
                                              in ti.static(enumerate(self.scheme.Pair.names))})
                tangent = ti.static(self.pair_values[-1])[p]
                beta = f.pair_beta[p]
                e = f.pair_e[p]
                w = e * beta                        # a: the pair's direction
                t = ti.Vector([-e[1], e[0]]) * beta
                mass = beta
                if f.member_sign[k] < 0:            # b: the image's, reflected, reversed
                    r = f.pair_r[p]
                    w = -ti.Vector([r[0] * w[0], r[1] * w[1]])
                    t = -ti.Vector([r[0] * t[0], r[1] * t[1]])
                    mass = -beta
                rate_h -= mass * pr.mass
                sums_x = self.scheme.add_pair(sums_x, w[0], pr)
                sums_y = self.scheme.add_pair(sums_y, w[1], pr)
                tan_x += t[0] * tangent
                tan_y += t[1] * tangent
            own_x = self.scheme.state_of(f.h[i], f.hu[i], f.Z[i])
            own_y = self.scheme.state_of(f.h[i], f.hv[i], f.Z[i])
            _, rate_hu = self.scheme.balance_rates(own_x, sums_x)
            _, rate_hv = self.scheme.balance_rates(own_y, sums_y)
            inv = self.real(1.0) / f.weight[i]
            if f.solid[i] != 0:                     # an obstacle holds no water
                inv = self.real(0.0)
            f.rh[i] = rate_h * inv
            f.rhu[i] = (rate_hu - tan_x) * inv
            f.rhv[i] = (rate_hv - tan_y) * inv

    @ti.kernel
    def stage(self, dt: ti.f64, a: ti.f64, clip_weight: ti.f64):
        """``u = u0 + (1 - a)(u + dt L(u) - u0)`` at every particle (``PlaneUpdate.updated``)."""
        f = self.fields
        for i in range(f.count[None]):
            f.h[i], f.hu[i], f.hv[i] = self.updated(
                i, f.solid[i] == 0, dt, a, clip_weight, (f.h[i], f.hu[i], f.hv[i]),
                (f.rh[i], f.rhu[i], f.rhv[i]), (f.h0[i], f.hu0[i], f.hv0[i]))

    @ti.kernel
    def save(self):
        f = self.fields
        for i in range(f.count[None]):
            f.h0[i], f.hu0[i], f.hv0[i] = f.h[i], f.hu[i], f.hv[i]

    @ti.kernel
    def lowest_depth(self, dt: ti.f64) -> ti.f64:
        f = self.fields
        low = ti.cast(0.0, ti.f64)
        for i in range(f.count[None]):
            ti.atomic_min(low, ti.cast(f.h[i] + self.real(dt) * f.rh[i], ti.f64))
        return low

    @ti.kernel
    def speed(self) -> ti.f64:
        """``max_i b sum_pairs |n| (max of the members' |u . e| + c) / omega_i``, ``c =
        sqrt(g H)``, ``b`` 2 at order 2: with the closure ``sum_j n_ij = 0`` each pair's flux
        less the particle's own takes at most ``|n| lambda h_i`` from it, so the first-order
        update keeps ``h >= 0`` for ``dt`` up to the inverse (on a lattice's positions the
        lattice's ``PlaneSolver.speed``)."""
        f = self.fields
        g = self.real(self.scheme.g_value)
        lam = ti.cast(0.0, ti.f64)
        for i in range(f.count[None]):
            total = ti.cast(0.0, self.real)
            for k in range(f.member_start[i], f.member_start[i + 1]):
                p = f.member_pair[k]
                a, b = f.pair_a[p], f.pair_b[p]
                e = f.pair_e[p]
                hu_b, hv_b = self._image_velocity(p, b)
                s_a = ti.abs(self.scheme.velocity(f.h[a], f.hu[a] * e[0] + f.hv[a] * e[1])) + \
                    ti.sqrt(g * (f.h[a] + f.Z[a]))
                s_b = ti.abs(self.scheme.velocity(f.h[b], hu_b * e[0] + hv_b * e[1])) + \
                    ti.sqrt(g * (f.h[b] + f.Z[b]))
                wall = f.pair_wall[p]          # a wall pair: its fluid member's |u| + c
                if wall == WALL_FOR_A:
                    s_a = self.scheme.velocity(f.h[a], ti.sqrt(f.hu[a] ** 2 + f.hv[a] ** 2)) + \
                        ti.sqrt(g * (f.h[a] + f.Z[a]))
                    s_b = s_a
                elif wall == WALL_FOR_B:
                    s_b = self.scheme.velocity(f.h[b], ti.sqrt(hu_b ** 2 + hv_b ** 2)) + \
                        ti.sqrt(g * (f.h[b] + f.Z[b]))
                    s_a = s_b
                total += f.pair_beta[p] * ti.max(s_a, s_b)
            if f.solid[i] == 0:
                ti.atomic_max(lam, ti.cast(self.real(self.bound_factor) * total / f.weight[i],
                                           ti.f64))
        return lam
