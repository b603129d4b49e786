"""The time stepper: SSP Runge–Kutta stages, adaptive ``dt``, step rejection, landing on
``t_end``, and the kernels that run many steps per launch.

Every stage is a forward-Euler step blended with the step's initial state ``u0 = (h, hu)``
(``integrators.py``), written in increment form,

    dst = u0 + (1 - a) (src + dt L(src) - u0),

positive while ``dt * lambda * abs_sum <= 1`` for the wave speed ``lambda`` of the stage's
input (``abs_sum = sum_k c_k``, doubled at order 2: MUSCL's midpoint values of a particle may
hold twice its content). ``dt = cfl / (lambda * abs_sum)`` from the speed at the start of the
step; a stage whose input is faster than that allows rejects the attempt (docs/scheme_notes.md
§2b). MUSCL–Hancock (``integrators.PREDICTED``) is one stage from predicted states at the
first-order bound: an attempt that would leave a depth below round-off is rejected (the state
at ``t`` kept in a buffer) and redone without the predictor at half the step
(docs/scheme_notes.md §2d). ``advance_serial`` runs many steps in one launch (every loop serial: wins at small n,
where a parallel dispatch costs ~90 µs); ``step_parallel`` runs one step with parallel loops.
Both execute the same ``_one_step``.
"""

import taichi as ti

from . import boundary
from .operator import SceneValue
from .sweep import ParticleSweep


@ti.data_oriented
class StageUpdate:
    """The stage at one particle: blend, clip ``h < 0`` (a diagnostic sum), new wave speed."""

    def __init__(self, lattice, op, sources=None):
        self.lattice, self.op = lattice, op
        self.real = lattice.real
        self.predicted = op.predicted     # an armed attempt rejects a depth below round-off
        self.backup = None      # in-place MUSCL–Hancock: the buffer that keeps the state at t
        self.has_backup = False
        # the particles it predicts: not an open end's ghosts (they are the boundary's state at
        # t + dt/2, filled then), set by the stepper
        self.predict_lo, self.predict_hi = -lattice.G, lattice.n + lattice.G
        self.sources = sources         # sources.SourceTerms or None (compiled away)
        self.has_sources = sources is not None

    @ti.func
    def predict(self, m, state, slope, f):
        """Particle ``m``'s state at ``t + dt/2`` for MUSCL–Hancock: the pair operator's
        predictor (``PairOperator.predict``, ``f = dt / 2dx``), then, where it predicted an
        particle, the sources over ``dt/2`` (``SourceTerms.local``; a ghost with its edge
        particle's coefficients): friction balances the flux terms on a steady flow, and the
        predicted state must keep that balance, at the open ends too."""
        out = state
        if m >= self.predict_lo and m < self.predict_hi:
            out = self.op.predict(state, slope, f)
            if ti.static(self.has_sources and self.op.predicted):
                if f != 0.0 and slope[3] == 0.0:
                    half = ti.cast(0.5 * self.lattice.dt[None], self.real)
                    edge = ti.min(ti.max(m, 0), self.lattice.n - 1)
                    hu0 = out[0] * out[2]
                    h, hu, _, _ = self.sources.local(edge, half, out[0], hu0)
                    if h != out[0] or hu != hu0:        # (no source: the same bits)
                        H = out[1] + (h - out[0])
                        X = out[3]
                        if ti.static(not self.op.moving):
                            X = self.op.fraction(h, H)
                        out = ti.Vector([h, H, self.op.velocity(h, hu), X,
                                         ti.sqrt(self.real(self.op.g_value) * H)], dt=self.real)
        return out

    @ti.func
    def apply(self, src_h: ti.template(), src_hu: ti.template(), dst_h: ti.template(),
              dst_hu: ti.template(), a: ti.template(), track: ti.template(), i, rate_h, rate_hu):
        """Writes particle ``i`` of ``dst``; returns its new depth and wave speed (0 unless
        ``track``). Increment form: no systematic mass drift from ``a + (1 - a) != 1``."""
        dt = ti.cast(self.lattice.dt[None], self.real)
        if ti.static(self.has_backup):            # a rejected attempt restores from it
            self.backup[0][i] = src_h[i]
            self.backup[1][i] = src_hu[i]
        h_new = src_h[i] + dt * rate_h
        hu_new = src_hu[i] + dt * rate_hu
        if ti.static(self.has_sources):   # rain, infiltration, implicit friction
            h_new, hu_new = self.sources.apply(i, dt, h_new, hu_new)
        if ti.static(a != 0.0):
            h_new = self.lattice.h[i] + self.real(1.0 - a) * (h_new - self.lattice.h[i])
            hu_new = self.lattice.hu[i] + self.real(1.0 - a) * (hu_new - self.lattice.hu[i])
        if h_new <= 0.0:  # below zero only by round-off under the CFL bound
            if ti.static(self.predicted):
                # an armed predicted attempt (rejected = -1) is rejected instead (stepper)
                if (h_new < -self.real(self.op.negative_ratio * self.op.shore_depth)
                        and self.lattice.rejected[None] != 0):
                    self.lattice.rejected[None] = 1
                elif h_new < 0.0:
                    ti.atomic_add(self.lattice.clipped_mass[None], -h_new)
            elif h_new < 0.0:
                ti.atomic_add(self.lattice.clipped_mass[None], -h_new)
            h_new = ti.cast(0.0, self.real)
            hu_new = ti.cast(0.0, self.real)
        dst_h[i] = h_new
        dst_hu[i] = hu_new
        speed = ti.cast(0.0, self.real)
        if ti.static(track):
            speed = self.op.wave_speed(h_new, hu_new, self.lattice.Z[i])
        return h_new, speed


@ti.data_oriented
class SSPStepper:
    """Stages of one SSP scheme over one lattice, swept by ``sweep_class``. The step floor
    ``lam_floor`` (``solver.lam_floor``) is the lattice's field of that name."""

    lam_floor = SceneValue()

    def __init__(self, lattice, op, sweep_class, *, coefficients, order, stage_weights, bc,
                 abs_sum, fixed_step, continue_ghosts=False, sources=None):
        self.lattice, self.op = lattice, op
        self.continue_ghosts = bool(continue_ghosts)     # Scheme.continues_ghosts
        self.scene = lattice
        self.real = lattice.real
        self.sources = sources
        self.has_sources = sources is not None
        self.update = StageUpdate(lattice, op, sources)
        self.sweep = sweep_class(lattice, op, self.update, coefficients, order)
        # one pair at a time, as every sweep evaluates it (the open ends' mass booking)
        self.pairs = ParticleSweep(lattice, op, self.update, coefficients, order)
        self.stage_weights = tuple(stage_weights)
        self.left, self.right = bc
        self.abs_sum = float(abs_sum)
        self.fixed_step = bool(fixed_step)
        self.n, self.G = lattice.n, lattice.G
        self.coeffs = tuple(coefficients)
        self.order = order
        # MUSCL–Hancock (the operator predicts): the predictor's dt / (2 dx), with
        # 1 / dx = sum_k k c_k (the renormalized gradient's first moment, smoothing.py)
        self.predicted = op.predicted
        self.half_inv_dx = 0.5 * sum(k * c for k, c in enumerate(self.coeffs, start=1))
        # open ends: ghosts from the characteristics, the mass crossing each end, time series
        self.open = self.left.is_open or self.right.is_open
        self.has_series = self.left.has_series or self.right.has_series
        # each stage's input time, as a fraction of dt: c_0 = 0, c_{s+1} = (1 - a_s)(c_s + 1)
        self.stage_times = [0.0]
        for a in self.stage_weights[:-1]:
            self.stage_times.append((1.0 - a) * (self.stage_times[-1] + 1.0))
        if self.predicted:
            # MUSCL–Hancock's pairs read states at t + dt/2: an open end's ghosts are its
            # boundary state then, not predicted (a wall's or a period's mirror the predicted
            # interior, so they are predicted like it)
            self.stage_times = [0.5]
            self.update.predict_lo = 0 if self.left.is_open else -self.G
            self.update.predict_hi = self.n if self.right.is_open else self.n + self.G
        # Per stage: (source, destination, in place?, track the wave speed?). Stage s reads the
        # previous stage's output; the last writes the state, in place for forward Euler when
        # the sweep allows it, else through a buffer copied back.
        stages = len(self.stage_weights)
        state, bufs = (lattice.h, lattice.hu), lattice.buffers
        # (a predicted stage in place backs the state up as it overwrites it: StageUpdate.backup)
        self.copy_back = stages == 1 and not self.sweep.in_place
        if self.predicted and self.sweep.in_place:
            self.update.backup, self.update.has_backup = bufs[0], True
        self.stage_plan = []
        for s in range(stages):
            src = state if s == 0 else bufs[(s - 1) % len(bufs)]
            dst = bufs[0] if self.copy_back else (state if s == stages - 1 else bufs[s % len(bufs)])
            # every stage tracks its speed: the last for the next dt, the others for rejection
            self.stage_plan.append((src, dst, dst is src,
                                    not self.copy_back and not self.fixed_step))

    @staticmethod
    def buffers_needed(stages: int, in_place: bool, predicted: bool = False) -> int:
        """Stage buffers: one per intermediate stage; one for a stage that cannot update in
        place, or that is predicted (its copy of the state at ``t``)."""
        return max(1, stages - 1) if predicted or not in_place else stages - 1

    # ---------------------------------------------------------------- pieces of a step
    @ti.func
    def _series(self, slot: ti.template(), t):
        """The boundary time series ``slot`` at time ``t``: linear between table rows, held at
        the end values outside them (binary search over the rows)."""
        lat = self.lattice
        last = lat.bc_rows[slot] - 1
        v = lat.bc_v[slot, 0]
        if t >= lat.bc_t[slot, last]:
            v = lat.bc_v[slot, last]
        elif t > lat.bc_t[slot, 0]:
            lo, hi = 0, last
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if lat.bc_t[slot, mid] <= t:
                    lo = mid
                else:
                    hi = mid
            t0, t1 = lat.bc_t[slot, lo], lat.bc_t[slot, hi]
            v = lat.bc_v[slot, lo] + (lat.bc_v[slot, hi] - lat.bc_v[slot, lo]) * ((t - t0) / (t1 - t0))
        return ti.cast(v, self.real)

    @ti.func
    def _side_values(self, spec: ti.template(), side: ti.template(), t):
        """``(q, h_b)`` of one side at time ``t``: compile-time constants, or the series."""
        q = self.real(spec.q)
        hb = self.real(spec.h)
        if ti.static(spec.q_series):
            q = self._series(0 if side < 0 else 2, t)
        if ti.static(spec.h_series):
            hb = self._series(1 if side < 0 else 3, t)
        return q, hb

    @ti.func
    def fill_ghosts(self, hb: ti.template(), hub: ti.template(), t):
        """The ghosts of both sides for the state ``(hb, hub)`` at time ``t`` (with
        ``continue_ghosts`` an open end's ghosts continue the interior's slopes:
        ``boundary.continue_ghost``); returns
        the largest wave speed of an open side's ghost state (0 without open sides)."""
        g = self.real(self.op.g_value)
        lat = self.lattice
        dry = self.real(self.op.shore_depth)
        speed = ti.cast(0.0, self.real)
        q, h_b = self._side_values(self.left, -1, t)
        h_g, hu_g = boundary.fill_side(hb, hub, lat.Z, self.n, self.G, self.left, -1,
                                       self.continue_ghosts, q, h_b,
                                       lat.bc_far_h_left[None], lat.bc_far_hu_left[None],
                                       lat.bc_events_left, g, dry)
        if ti.static(self.left.is_open):
            speed = ti.max(speed, self.op.wave_speed(h_g, hu_g, lat.Z[-1]))
        q, h_b = self._side_values(self.right, +1, t)
        h_g, hu_g = boundary.fill_side(hb, hub, lat.Z, self.n, self.G, self.right, +1,
                                       self.continue_ghosts, q, h_b,
                                       lat.bc_far_h_right[None], lat.bc_far_hu_right[None],
                                       lat.bc_events_right, g, dry)
        if ti.static(self.right.is_open):
            speed = ti.max(speed, self.op.wave_speed(h_g, hu_g, lat.Z[self.n]))
        return speed

    @ti.func
    def _pair_mass(self, hb: ti.template(), hub: ti.template(), L, k: ti.template(), f):
        """``X F^H`` of the pair ``(L, L + k)``, as the sweeps evaluate it."""
        return self.pairs._pair(hb, hub, L, k, f)[0]

    @ti.func
    def _inflow_rates(self, hb: ti.template(), hub: ti.template(), f):
        """``d/dt sum_i h_i`` through each open end (inward positive), from the pairs between
        real particles and ghosts: ``sum_k c_k sum_{L=-k}^{-1} X F^H(L, L+k)`` on the left,
        ``-sum_k c_k sum_{L=n-k}^{n-1} X F^H(L, L+k)`` on the right (every other pair cancels
        between its two members)."""
        rate_l = 0.0
        rate_r = 0.0
        for k in ti.static(range(1, len(self.coeffs) + 1)):
            c = ti.static(self.coeffs[k - 1])
            for j in ti.static(range(k)):
                if ti.static(self.left.is_open):
                    rate_l += c * ti.cast(self._pair_mass(hb, hub, -k + j, k, f), ti.f64)
                if ti.static(self.right.is_open):
                    rate_r -= c * ti.cast(self._pair_mass(hb, hub, self.n - k + j, k, f), ti.f64)
        return rate_l, rate_r

    @ti.func
    def _kahan(self, total: ti.template(), comp: ti.template(), value):
        y = value - comp[None]
        s = total[None] + y
        comp[None] = (s - total[None]) - y
        total[None] = s

    @ti.func
    def _book(self, inflow: ti.template(), inflow_c: ti.template(), outflow: ti.template(),
              outflow_c: ti.template(), amount):
        if amount >= 0.0:
            self._kahan(inflow, inflow_c, amount)
        else:
            self._kahan(outflow, outflow_c, -amount)

    @ti.func
    def _copy_back(self, src_h: ti.template(), src_hu: ti.template()):
        """``(h, hu) = src`` and its wave speed: forward Euler through a buffer (a sweep that
        cannot update in place), or a rejected in-place MUSCL–Hancock attempt's state at ``t``."""
        for i in range(self.n):
            self.lattice.h[i] = src_h[i]
            self.lattice.hu[i] = src_hu[i]
            if ti.static(not self.fixed_step):
                ti.atomic_max(self.lattice.lam[None], self.op.wave_speed(src_h[i], src_hu[i], self.lattice.Z[i]))

    @ti.func
    def _restore(self, dst_h: ti.template(), dst_hu: ti.template()):
        """``dst = (h, hu)``: the last stage of a rejected attempt then rewrites the initial state."""
        for i in range(self.n):
            dst_h[i] = self.lattice.h[i]
            dst_hu[i] = self.lattice.hu[i]

    @ti.func
    def step_speed(self, t0):
        """The wave speed that bounds the step from ``t0`` (``dt = cfl / (lambda abs_sum)``):
        the last stage's, at least ``lam_floor``, and with open ends (adaptive) the speed of
        their ghost states at ``t0`` (an inflow into a still domain)."""
        lam = ti.max(ti.cast(self.lattice.lam[None], ti.f64), self.lam_floor)
        if ti.static(self.open and not self.fixed_step):
            lam = ti.max(lam, ti.cast(self.fill_ghosts(self.lattice.h, self.lattice.hu, t0), ti.f64))
        return lam

    @ti.func
    def _one_step(self, t_end):
        """One attempt at a time step of at most ``t_end - t``; lands exactly on ``t_end``.

        Step rejection (adaptive ``dt``, more than one stage): each intermediate stage tracks
        its speed; if the next stage would break the bound, the remaining stages run with
        ``dt = 0`` and the last one writes the untouched initial state back (its source is reset
        to it), and the next attempt uses ``dt = cfl / (lambda_stage * abs_sum)``. Runs where no
        stage breaks the bound are the same bits as without rejection.
        """
        t0 = self.lattice.t[None]
        remaining = t_end - t0
        dt = self.lattice.dt_given[None]
        adaptive = dt <= 0.0
        lam = self.step_speed(t0)
        if ti.static(not self.fixed_step):
            if adaptive:
                dt = remaining
                if lam > 0.0:
                    dt = self.lattice.cfl[None] / (lam * self.abs_sum)
                if self.lattice.dt_retry[None] > 0.0:
                    dt = ti.min(dt, self.lattice.dt_retry[None])
        finishing = dt >= remaining
        if finishing:
            dt = remaining
        stall = 0
        if ti.static(self.has_series):
            # a callable boundary value is sampled up to series_end: a step past it waits for
            # the host to sample further (this attempt runs with dt = 0, changes nothing)
            if t0 + dt > self.lattice.series_end[None]:
                stall = 1
                dt = 0.0
        self.lattice.dt[None] = dt
        inflow_l = 0.0          # the mass entering each end in this step, stage-weighted
        inflow_r = 0.0
        if ti.static(not self.fixed_step):
            self.lattice.lam[None] = ti.cast(0.0, self.real)
        stages = ti.static(len(self.stage_weights))
        can_reject = adaptive and self.lattice.retries[None] < self.lattice.max_retries[None]
        # MUSCL–Hancock: the predictor's f = dt / 2dx on a first attempt (armed to reject a
        # negative depth); a redone attempt runs without it at half the step
        f = ti.cast(0.0, self.real)
        if ti.static(self.predicted):
            if self.lattice.retries[None] == 0:
                f = ti.cast(self.half_inv_dx * self.lattice.dt[None], self.real)
                if can_reject:
                    self.lattice.rejected[None] = -1
        for s in ti.static(range(stages)):
            src, dst, in_place, track = ti.static(self.stage_plan[s])
            if ti.static(stages > 1 and s == stages - 1 and not self.fixed_step):
                # the last stage tracks the new state's speed only
                self.lattice.lam[None] = ti.cast(0.0, self.real)
                if self.lattice.rejected[None] != 0:
                    self._restore(src[0], src[1])
            self.fill_ghosts(src[0], src[1], t0 + ti.static(self.stage_times[s]) * dt)
            if ti.static(self.open):
                # dst = u0 + (1 - a)(src + dt L(src) - u0): the booked mass follows the same
                # blend, so sum h of the new state = sum h of u0 + the booked inflow
                rate_l, rate_r = self._inflow_rates(src[0], src[1], f)
                step = ti.cast(self.lattice.dt[None], ti.f64)
                keep = ti.static(1.0 - self.stage_weights[s])
                inflow_l = keep * (inflow_l + step * rate_l)
                inflow_r = keep * (inflow_r + step * rate_r)
            if ti.static(in_place and self.sweep.n_chunks > 1):
                self.sweep.save_halos(src[0], src[1])
            if ti.static(self.has_sources):
                self.sources.begin_stage(s)
            self.sweep.stage(src[0], src[1], dst[0], dst[1], self.stage_weights[s], track, in_place,
                             f)
            if ti.static(self.has_sources):
                self.sources.end_stage(s)
            if ti.static(s < stages - 1 and not self.fixed_step):
                lam_s = ti.max(ti.cast(self.lattice.lam[None], ti.f64), lam)
                if (can_reject and self.lattice.rejected[None] == 0
                        and dt * lam_s * self.abs_sum > 1.0):
                    self.lattice.rejected[None] = 1
                    self.lattice.dt_retry[None] = self.lattice.cfl[None] / (lam_s * self.abs_sum)
                    self.lattice.dt[None] = 0.0       # the remaining stages are no-ops
        if ti.static(self.predicted):
            if self.lattice.rejected[None] == 1:        # a depth fell below round-off
                self.lattice.dt_retry[None] = 0.5 * dt
                self.lattice.dt[None] = 0.0
                if ti.static(self.update.has_backup):     # the state at t, and its speed
                    self.lattice.lam[None] = ti.cast(0.0, self.real)
                    self._copy_back(self.update.backup[0], self.update.backup[1])
            else:
                self.lattice.rejected[None] = 0
        if ti.static(self.copy_back):
            if self.lattice.rejected[None] == 0:
                self._copy_back(self.lattice.buffers[0][0], self.lattice.buffers[0][1])
        if stall != 0:
            self.lattice.series_stall[None] = 1
        elif self.lattice.rejected[None] != 0:
            self.lattice.rejected[None] = 0
            self.lattice.retries[None] += 1
            self.lattice.rejections[None] += 1
            self.lattice.dt[None] = self.lattice.dt_retry[None]
        else:
            if ti.static(self.has_sources):
                self.sources.commit()
            if ti.static(self.left.is_open):
                self._book(self.lattice.bc_in_left, self.lattice.bc_in_left_c,
                           self.lattice.bc_out_left, self.lattice.bc_out_left_c, inflow_l)
            if ti.static(self.right.is_open):
                self._book(self.lattice.bc_in_right, self.lattice.bc_in_right_c,
                           self.lattice.bc_out_right, self.lattice.bc_out_right_c, inflow_r)
            self.lattice.retries[None] = 0
            self.lattice.dt_retry[None] = 0.0
            if finishing:
                self.lattice.t[None] = t_end
            else:
                self.lattice.t[None] += dt
            self.lattice.steps[None] += 1

    # ---------------------------------------------------------------- kernels
    @ti.kernel
    def advance_serial(self, t_end: ti.f64, max_steps: ti.i32) -> ti.i32:
        """Up to ``max_steps`` step attempts (see _one_step) towards ``t_end`` in one launch,
        every loop serial."""
        done = 0
        ti.loop_config(serialize=True)
        for _ in range(max_steps):
            if self.lattice.t[None] >= t_end:
                break
            self._one_step(t_end)
            done += 1
            if ti.static(self.has_series):
                if self.lattice.series_stall[None] != 0:
                    break
        return done

    @ti.kernel
    def step_parallel(self, t_end: ti.f64) -> ti.f64:
        """One step with parallel particle loops; returns the new time."""
        self._one_step(t_end)
        return self.lattice.t[None]

    @ti.kernel
    def refresh_speed(self):
        """Recompute ``lambda_max`` after the state was set from outside."""
        self.reset_speed()

    @ti.func
    def reset_speed(self):
        """``refresh_speed``'s body (an ensemble calls it per member)."""
        self.lattice.lam[None] = ti.cast(0.0, self.real)
        self.lattice.dt_retry[None] = 0.0
        self.lattice.retries[None] = 0
        for i in range(self.n):
            ti.atomic_max(self.lattice.lam[None], self.op.wave_speed(self.lattice.h[i], self.lattice.hu[i], self.lattice.Z[i]))

    @ti.kernel
    def save_state(self, h: ti.types.ndarray(), hu: ti.types.ndarray()):
        """``(h, hu)`` of particles ``-G .. n + G - 1`` into two device arrays (a run that
        may have to be redone: no host round trip)."""
        for i in range(-self.G, self.n + self.G):
            h[i + self.G] = self.lattice.h[i]
            hu[i + self.G] = self.lattice.hu[i]

    @ti.kernel
    def restore_state(self, h: ti.types.ndarray(), hu: ti.types.ndarray()):
        """The inverse of ``save_state``."""
        for i in range(-self.G, self.n + self.G):
            self.lattice.h[i] = h[i + self.G]
            self.lattice.hu[i] = hu[i + self.G]

    @ti.kernel
    def total_depth(self) -> ti.f64:
        """``sum_i h_i``: NaN or Inf if any particle is (a max-reduction would skip NaN)."""
        total = 0.0
        for i in range(self.n):
            total += ti.cast(self.lattice.h[i], ti.f64)
        return total
