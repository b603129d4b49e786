"""The kernel code of the sources: per-particle coefficients and the run's source volumes in a
field tree of their own (``SourceFields``), and the stage's rain, infiltration and implicit
friction (``SourceTerms``), compiled in only when a scene has them (docs/friction.md; the
formulas are in ``specs.py``'s docstring).

The volumes actually added and removed are summed in the kernel and carried through the
Runge–Kutta stages with the same convex weights as the state, so that
``mass = initial + rain - infiltration`` holds to round-off (``Simulation.source_volumes``).
"""
import weakref

import numpy as np
import taichi as ti

from .specs import LAWS


_FIELDS = weakref.WeakKeyDictionary()     # scene fields -> {rain_steps: SourceFields}


def fields_for(scene, rain_steps: int) -> "SourceFields":
    """The source fields of a scene's ``SceneFields`` (one set per rain-table length), built
    once and freed with them, so solvers compiled on them and cached there stay valid."""
    per = _FIELDS.setdefault(scene, {})
    if rain_steps not in per:
        per[rain_steps] = SourceFields(scene, rain_steps)
    return per[rain_steps]


@ti.data_oriented
class SourceFields:
    """Per-particle coefficients and the run's source volumes, in a tree of their own."""

    STAGES = 3

    def __init__(self, scene, rain_steps):
        n, real = scene.size, scene.real          # over the scene's allocated particles
        self.n, self.m = n, rain_steps
        fb = ti.FieldsBuilder()
        self.k = ti.field(real)                  # friction factor per particle
        self.infil = ti.field(real)              # infiltration rate (one value)
        self.rain = ti.field(real)               # rain table, rates (m, n)
        self.rain_t = ti.field(ti.f64)           # its times (m,)
        self.frac = ti.field(real)               # each row's fraction of a step that straddles
        self.row = ti.field(ti.i32)              # the table row at the step's start (-1: before)
        self.last = ti.field(ti.i32)             # the last row starting before the step's end
        self.vol = ti.field(ti.f64)              # committed depth sums: [0] rain, [1] infiltration
        self.stage_vol = ti.field(ti.f64)        # per stage and kind
        self.sums = ti.field(ti.f64)             # sums of the stage being swept, per kind
        fb.dense(ti.i, n).place(self.k)
        fb.dense(ti.ij, (rain_steps, n)).place(self.rain)
        fb.dense(ti.i, rain_steps).place(self.rain_t, self.frac)
        fb.dense(ti.i, 2).place(self.vol, self.sums)
        fb.dense(ti.ij, (self.STAGES, 2)).place(self.stage_vol)
        fb.place(self.infil, self.row, self.last)
        self._tree = fb.finalize()
        weakref.finalize(scene, self._tree.destroy)

    def write(self, k=None, rain=None, infiltration=None):
        real = np.float64 if self.k.dtype == ti.f64 else np.float32
        coef = np.zeros(self.n)
        if k is not None:
            coef[:len(k)] = k
        self.k.from_numpy(coef.astype(real))
        if rain is not None:
            times, rates = rain
            self.rain_t.from_numpy(np.asarray(times, dtype=np.float64))
            table = np.zeros((self.m, self.n))
            table[:, :rates.shape[1]] = rates
            self.rain.from_numpy(table.astype(real))
        self.infil[None] = 0.0 if infiltration is None else infiltration
        self.clear()

    def clear(self):
        for j in range(2):
            self.vol[j] = 0.0
            self.sums[j] = 0.0

    def volumes(self, dx) -> tuple:
        """``(rain, infiltration)`` volumes so far (depth sums times ``dx``)."""
        return float(self.vol[0]) * dx, float(self.vol[1]) * dx


@ti.data_oriented
class SourceTerms:
    """The kernel code of one ``specs.SourceSpec`` over one scene's ``SourceFields``."""

    def __init__(self, scene, spec, fields: SourceFields, stage_weights):
        self.scene, self.spec, self.f = scene, spec, fields
        self.real = scene.real
        self.law = spec.friction
        self.alpha = LAWS[self.law][0] if self.law else None
        self.has_law = self.law is not None
        self.linear = self.law == "linear"
        self.weights = tuple(stage_weights)
        f64 = self.real == ti.f64
        # below this h^alpha (underflow territory) the quadratic friction stops the flow
        self.tiny = 1e-300 if f64 else 1e-37

    @ti.func
    def begin_stage(self, s: ti.template()):
        """Zero the stage sums; before the first stage, the rain table's rows over the step
        (``table_rows``: every stage rains at the same rate, so the step's rain is its integral)."""
        if ti.static(self.spec.rain):
            self.f.sums[0] = 0.0
            if ti.static(self.spec.rain_steps > 1 and s == 0):
                self.table_rows()
        if ti.static(self.spec.infiltration):
            self.f.sums[1] = 0.0

    @ti.func
    def table_rows(self):
        """The rows of the rain table that rain over the step ``[t, t + dt]``: ``row``, the one
        at ``t`` (-1 before the table), to ``last``, the last one starting before ``t + dt``.
        Where they differ (a switch inside the step), ``frac[k]`` is the fraction of the step row
        ``k`` holds, ``(min(t + dt, t_{k+1}) - max(t, t_k)) / dt``, so ``dt sum_k frac[k] R_k``
        is the exact integral of the piecewise-constant table over the step."""
        m = ti.static(self.spec.rain_steps)
        t0 = self.scene.t[None]
        dt = self.scene.dt[None]
        t1 = t0 + dt
        row = -1
        last = -1
        for k in range(m):
            if self.f.rain_t[k] <= t0:
                row = k
            if self.f.rain_t[k] < t1:
                last = k
        last = ti.max(last, row)
        if last > row:
            for k in range(ti.max(row, 0), last + 1):
                end = t1
                if k + 1 < m:
                    end = ti.min(t1, self.f.rain_t[k + 1])
                self.f.frac[k] = ti.cast((end - ti.max(t0, self.f.rain_t[k])) / dt, self.real)
        self.f.row[None] = row
        self.f.last[None] = last

    @ti.func
    def end_stage(self, s: ti.template()):
        """Carry the volumes through the stage as the state is carried:
        ``V_s = V_0 + (1 - a_s)(V_{s-1} + sum_s - V_0)``."""
        a = ti.static(self.weights[s])
        for j in ti.static(range(2)):
            if ti.static((j == 0 and self.spec.rain) or (j == 1 and self.spec.infiltration)):
                prev = self.f.vol[j]
                if ti.static(s > 0):
                    prev = self.f.stage_vol[s - 1, j]
                self.f.stage_vol[s, j] = self.f.vol[j] + (1.0 - a) * (
                    prev + self.f.sums[j] - self.f.vol[j])

    @ti.func
    def commit(self):
        """An accepted step: its last stage's volumes become the run's."""
        last = ti.static(len(self.weights) - 1)
        for j in ti.static(range(2)):
            if ti.static((j == 0 and self.spec.rain) or (j == 1 and self.spec.infiltration)):
                self.f.vol[j] = self.f.stage_vol[last, j]

    @ti.func
    def apply(self, i, dt, h, hu):
        """Rain, infiltration and implicit friction on the forward-Euler values ``(h, hu)`` of
        particle ``i``; returns the new pair (see the module docstring) and books the volumes
        rained and infiltrated in the stage sums."""
        h, hu, rained, removed = self.local(i, dt, h, hu)
        self._book(i, rained, removed)
        return h, hu

    @ti.func
    def apply_plane(self, i, dt, h, hu, hv):
        """``apply`` in the plane (particle ``i`` flat, ``i ny + j``): the friction of the
        discharge vector, ``q = 2 q* / (1 + sqrt(1 + 4 D |q*|))`` per component with the
        vector's ``|q*| = sqrt(hu*^2 + hv*^2)`` (the root of ``q + dt k |q| q / h^alpha = q*``:
        the same direction, a shorter vector; along an axis, the 1D bits)."""
        h, hu, hv, rained, removed = self.local_plane(i, dt, h, hu, hv)
        self._book(i, rained, removed)
        return h, hu, hv

    @ti.func
    def local_plane(self, i, dt, h, hu, hv):
        """``apply_plane`` without the booking: ``(h, hu, hv, rained, infiltrated)`` (the
        plane's MUSCL–Hancock predictor uses it for its half step, as ``local`` in 1D)."""
        h, rained, removed = self.water(i, dt, h)
        norm = ti.sqrt(hu * hu + hv * hv)
        return (h, self.friction(i, dt, h, hu, norm), self.friction(i, dt, h, hv, norm),
                rained, removed)

    @ti.func
    def _book(self, i, rained, removed):
        """The stage sums of the volumes rained and infiltrated (``omega_i`` times the depth
        on irregular particles)."""
        if ti.static(self.scene.irregular):
            rained = rained * self.scene.weight[i]
            removed = removed * self.scene.weight[i]
        if ti.static(self.spec.rain):
            ti.atomic_add(self.f.sums[0], ti.cast(rained, ti.f64))
        if ti.static(self.spec.infiltration):
            ti.atomic_add(self.f.sums[1], ti.cast(removed, ti.f64))

    @ti.func
    def local(self, i, dt, h, hu):
        """``apply`` without the booking: ``(h, hu, rained, infiltrated)`` after ``dt`` of the
        sources alone (MUSCL–Hancock's predictor uses it for its half step)."""
        h, rained, removed = self.water(i, dt, h)
        return h, self.friction(i, dt, h, hu, ti.abs(hu)), rained, removed

    @ti.func
    def water(self, i, dt, h):
        """Rain then infiltration on depth ``h`` over ``dt``: ``(h, rained, infiltrated)``."""
        rained = ti.cast(0.0, self.real)
        removed = ti.cast(0.0, self.real)
        if ti.static(self.spec.rain):
            rate = ti.cast(0.0, self.real)
            if ti.static(self.spec.rain_steps > 1):
                row = self.f.row[None]
                last = self.f.last[None]
                if last > row:        # a switch inside the step: the table's mean over it
                    for k in range(ti.max(row, 0), last + 1):
                        rate += self.f.frac[k] * self.f.rain[k, i]
                elif row >= 0:
                    rate = self.f.rain[row, i]
            else:
                rate = self.f.rain[0, i]
            before = h
            h = h + dt * rate
            rained = h - before
        if ti.static(self.spec.infiltration):
            removed = ti.min(dt * self.f.infil[None], ti.max(h, 0.0))
            h = h - removed
        return h, rained, removed

    @ti.func
    def friction(self, i, dt, h, q, q_abs):
        """The backward-Euler friction on discharge ``q`` at depth ``h`` (``q_abs`` the
        discharge's magnitude: ``|q|`` on a line, the vector's in the plane); ``q`` itself
        without a law."""
        if ti.static(self.has_law):
            if h <= 0.0:
                q = 0.0
            elif ti.static(self.linear):
                q = q / (1.0 + dt * self.f.k[i])
            else:
                h_a = ti.pow(h, self.real(self.alpha))
                if h_a <= self.real(self.tiny):
                    q = 0.0
                elif q != 0.0:       # (0 * inf would be NaN where dt k / h^alpha overflows)
                    d4 = 4.0 * dt * self.f.k[i] / h_a * q_abs
                    q = 2.0 * q / (1.0 + ti.sqrt(1.0 + d4))
        return q
