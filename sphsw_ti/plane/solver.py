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
(docs/plane.md). Stages are the 1D integrators' (``stepping.integrators.STAGE_WEIGHTS``).
"""
import taichi as ti

from ..scheme.rest import RestBalance


@ti.data_oriented
class PlaneFields:
    """``h``, ``hu``, ``hv``, ``Z`` over ``(-G .. nx + G - 1) x (-G .. ny + G - 1)``, the step's
    start (``h0``, ``hu0``, ``hv0``), the rates, the pair coefficients per axis and the scalars
    the 1D scheme reads by name (``shore_depth``, ``dry_eps2``, ``xbar_tol``)."""

    STATE = ("h", "hu", "hv")

    def __init__(self, shape, G, real, reach):
        self.real, self.G, self.shape = real, G, tuple(shape)
        nx, ny = shape
        fb = ti.FieldsBuilder()
        for name in ("h", "hu", "hv", "Z", "h0", "hu0", "hv0", "rh", "rhu", "rhv"):
            f = ti.field(real)
            fb.dense(ti.ij, (nx + 2 * G, ny + 2 * G)).place(f, offset=(-G, -G))
            setattr(self, name, f)
        self.coef_x, self.coef_y = ti.field(ti.f64), ti.field(ti.f64)
        fb.dense(ti.i, reach).place(self.coef_x, self.coef_y)
        for name, dtype in (("shore_depth", real), ("dry_eps2", real), ("xbar_tol", real),
                            ("lam", real), ("clipped", ti.f64)):
            setattr(self, name, ti.field(dtype))
            fb.place(getattr(self, name))
        self._tree = fb.finalize()


@ti.data_oriented
class PlaneSolver:
    """The kernels of one scene: ``fill_ghosts``, ``rates``, ``stage(dt, a)`` (``u = u0 + (1 - a)
    (u + dt L(u) - u0)``), ``save`` (``u0 = u``) and ``speed`` (the step bound's ``lambda``).
    ``periodic = (along x, along y)``; the other sides are walls (mirror ghosts, normal
    discharge reversed)."""

    def __init__(self, fields, choices, periodic, bound):
        self.fields = fields
        self.scheme = RestBalance(choices, fields)
        self.real = fields.real
        self.order = int(choices.order)
        self.K = int(choices.reach)
        self.G = fields.G
        self.nx, self.ny = fields.shape
        self.periodic = tuple(bool(p) for p in periodic)
        self.bound = tuple(float(b) for b in bound)      # sum_k c_k per axis (order 2: doubled)

    # ------------------------------------------------------------ one pair along an axis
    @ti.func
    def _member(self, axis: ti.template(), i, j):
        """Particle ``(i, j)``'s 1D state along ``axis`` (the discharge normal to it) and its
        limited slopes along it (order 2)."""
        st = self._state(axis, i, j)
        sl = self.scheme.Slopes.zero()
        if ti.static(self.order == 2):
            di, dj = ti.static((1, 0) if axis == 0 else (0, 1))
            sl = self.scheme.slopes_of(i, self._state(axis, i - di, j - dj), st,
                                       self._state(axis, i + di, j + dj))
        return st, sl

    @ti.func
    def _state(self, axis: ti.template(), i, j):
        f = self.fields
        q = f.hu[i, j] if ti.static(axis == 0) else f.hv[i, j]
        return self.scheme.state_of(f.h[i, j], q, f.Z[i, j])

    @ti.func
    def _tangential(self, axis: ti.template(), i, j):
        f = self.fields
        q = f.hv[i, j] if ti.static(axis == 0) else f.hu[i, j]
        return self.scheme.velocity(f.h[i, j], q)

    @ti.func
    def _pair(self, axis: ti.template(), k: ti.template(), i, j):
        """The pair from ``(i, j)`` to ``k`` further along ``axis``: the 1D pair values and the
        tangential momentum flux ``X F^H t_up``."""
        di, dj = ti.static((k, 0) if axis == 0 else (0, k))
        st_L, sl_L = self._member(axis, i, j)
        st_R, sl_R = self._member(axis, i + di, j + dj)
        p = self.scheme.pair(k, i, st_L, st_R, sl_L, sl_R)
        t_up = self._tangential(axis, i + di, j + dj)
        if p.mass > 0.0:
            t_up = self._tangential(axis, i, j)
        return p, p.mass * t_up

    # ------------------------------------------------------------ kernels
    @ti.kernel
    def rates(self):
        f = self.fields
        for i, j in ti.ndrange(self.nx, self.ny):
            sx = self.scheme.start_sums()
            sy = self.scheme.start_sums()
            tx = ti.cast(0.0, self.real)        # A_x[X F^H v_up]: into hv
            ty = ti.cast(0.0, self.real)        # A_y[X F^H u_up]: into hu
            for k in ti.static(range(1, self.K + 1)):
                cx = self.real(f.coef_x[k - 1])
                cy = self.real(f.coef_y[k - 1])
                right, t_right = self._pair(0, k, i, j)
                left, t_left = self._pair(0, k, i - k, j)
                sx = self.scheme.accumulate(sx, cx, right, left)
                tx += cx * (t_right - t_left)
                up, t_up = self._pair(1, k, i, j)
                down, t_down = self._pair(1, k, i, j - k)
                sy = self.scheme.accumulate(sy, cy, up, down)
                ty += cy * (t_up - t_down)
            rh_x, rq_x = self.scheme.balance_rates(self._state(0, i, j), sx)
            rh_y, rq_y = self.scheme.balance_rates(self._state(1, i, j), sy)
            f.rh[i, j] = rh_x + rh_y
            f.rhu[i, j] = rq_x - ty
            f.rhv[i, j] = rq_y - tx

    @ti.kernel
    def fill_ghosts(self):
        """Walls: the mirror image (normal discharge reversed, the bed mirrored once at the
        start); periodic: the other side's particles."""
        for axis in ti.static((0, 1)):
            self._fill_axis(axis)

    @ti.func
    def _fill_axis(self, axis: ti.template()):
        """The ``G`` ghosts at both ends of every line along ``axis``."""
        f, G = self.fields, self.G
        n, across = ti.static((self.nx, self.ny) if axis == 0 else (self.ny, self.nx))
        normal, tangent = ti.static((f.hu, f.hv) if axis == 0 else (f.hv, f.hu))
        for c, m in ti.ndrange(across, G):
            src_lo, src_hi, sign = m, n - 1 - m, -1.0
            if ti.static(self.periodic[axis]):
                src_lo, src_hi, sign = n - 1 - m, m, 1.0
            for end in ti.static(range(2)):
                ghost = self._index(axis, -1 - m if end == 0 else n + m, c)
                src = self._index(axis, src_lo if end == 0 else src_hi, c)
                f.h[ghost] = f.h[src]
                normal[ghost] = sign * normal[src]
                tangent[ghost] = tangent[src]

    @ti.func
    def _index(self, axis: ti.template(), along, across):
        """The lattice index of position ``along`` on the line ``across`` of ``axis``."""
        out = ti.Vector([along, across])
        if ti.static(axis == 1):
            out = ti.Vector([across, along])
        return out

    @ti.kernel
    def save(self):
        f = self.fields
        for i, j in ti.ndrange(self.nx, self.ny):
            f.h0[i, j], f.hu0[i, j], f.hv0[i, j] = f.h[i, j], f.hu[i, j], f.hv[i, j]

    @ti.kernel
    def stage(self, dt: ti.f64, a: ti.f64):
        """``u = u0 + (1 - a)(u + dt L(u) - u0)`` (``a = 0``: ``u + dt L(u)``); a negative depth
        (round-off) is clipped to 0 with its discharges and booked in ``clipped``."""
        f = self.fields
        step = self.real(dt)
        keep = self.real(1.0 - a)
        for i, j in ti.ndrange(self.nx, self.ny):
            h = f.h[i, j] + step * f.rh[i, j]
            hu = f.hu[i, j] + step * f.rhu[i, j]
            hv = f.hv[i, j] + step * f.rhv[i, j]
            if a != 0.0:
                h = f.h0[i, j] + keep * (h - f.h0[i, j])
                hu = f.hu0[i, j] + keep * (hu - f.hu0[i, j])
                hv = f.hv0[i, j] + keep * (hv - f.hv0[i, j])
            if h <= 0.0:
                if h < 0.0:
                    ti.atomic_add(f.clipped[None], -ti.cast(h, ti.f64))
                h, hu, hv = self.real(0.0), self.real(0.0), self.real(0.0)
            f.h[i, j], f.hu[i, j], f.hv[i, j] = h, hu, hv

    @ti.kernel
    def speed(self) -> ti.f64:
        """``max_ij (|u| + c) sum c^x + (|v| + c) sum c^y``, ``c = sqrt(g H)``: the first-order
        update is positive for ``dt`` up to its inverse (the 1D bound, per axis)."""
        f = self.fields
        lam = ti.cast(0.0, ti.f64)
        for i, j in ti.ndrange(self.nx, self.ny):
            h = f.h[i, j]
            c = ti.sqrt(self.real(self.scheme.g_value) * (h + f.Z[i, j]))
            u = ti.abs(self.scheme.velocity(h, f.hu[i, j]))
            v = ti.abs(self.scheme.velocity(h, f.hv[i, j]))
            ti.atomic_max(lam, ti.cast((u + c) * self.bound[0] + (v + c) * self.bound[1], ti.f64))
        return lam
