"""The well-balanced SPH–FV hybrid scheme on Taichi fields (scheme.md §2).

For a pair of particles ``(L, R)`` (``x_L < x_R``) with free surfaces ``H = h + Z`` and
fractions ``X = h / H`` a two-point flux ``F`` of the flat system gives ``(F^H, F^Hu)``; the
upwind side of ``F^H`` gives ``X_LR`` and ``H_LR``. With the lattice pair coefficients
``c_k`` (``smoothing.py``) and ``A[f]_i = sum_k c_k (f_{i,i+k} - f_{i-k,i})`` the step is

    h_i'  = h_i  - dt A[X F^H]_i
    hu_i' = hu_i - dt A[X F^Hu]_i + dt s_i
    s_i   = g/2 A[X H^2 (1 - X)]_i - g Xbar_i H_i A[H (1 - X)]_i
    Xbar_i = A[X^2]_i / (2 A[X - 1]_i)     (X_i where A[X - 1]_i is at round-off level)

The poster's third source term carries ``sum_j omega_j W'_ij``, which is exactly zero on the
lattice with ghosts, so it is not computed. Time loops: ``advance_serial`` runs many steps in
one launch (every loop serial; wins at small n where a parallel dispatch costs ~90 µs) and
``step_parallel`` runs one step with parallel loops. Both execute the same ``_one_step``.
"""

import numpy as np
import taichi as ti

from . import boundary, limiters
from .fluxes import FLUXES
from .integrators import STAGE_WEIGHTS


@ti.data_oriented
class HybridSolver:
    """Fields and kernels for one scene. Scene options are compile-time (``ti.static``)."""

    def __init__(self, *, n, Z_internal, gradient, flux, integrator, bc, g, dtype,
                 h_scale, specialize=True, order=1, limiter="minmod", shore_walls=True,
                 pairs_once=True):
        self.n = int(n)
        self.K = gradient.reach
        self.order = int(order)
        self.shore_walls = bool(shore_walls)
        self.pairs_once = bool(pairs_once)
        self.chunk = 8192                                  # particles a parallel task sweeps
        self.n_chunks = (self.n + self.chunk - 1) // self.chunk
        self.limiter = limiter
        self.G = self.K + (1 if self.order == 2 else 0)   # slopes of the outermost pair members
        self.real = {"f64": ti.f64, "f32": ti.f32}[dtype]
        self.flux = FLUXES[flux]
        self.stage_weights = STAGE_WEIGHTS[integrator]
        self.left, self.right = bc
        self.coeffs = gradient.coefficients
        # dt = cfl / (lambda * abs_sum): cfl = 1 is the positivity bound of the first-order
        # scheme; MUSCL's bound is half of it (reconstructed midpoint values of a particle
        # may hold twice its content), so order 2 doubles the sum and cfl keeps its meaning.
        self.abs_sum = gradient.abs_sum * (2.0 if int(order) == 2 else 1.0)
        self.g_value = float(g)
        eps = float(np.finfo(np.float64 if dtype == "f64" else np.float32).eps)
        self.xbar_tol = 64.0 * eps * gradient.abs_sum
        self.dry_eps2 = (1e-10 * h_scale) ** 2 if dtype == "f64" else (1e-5 * h_scale) ** 2
        self.flat = bool(specialize and np.all(Z_internal == 0.0))   # no source, X == 1
        self.shore_depth = 1e-6 * h_scale
        # Upper bound of the inflow ghosts' wave speed at the critical depth h_c = (q^2/g)^(1/3),
        # |u| + sqrt(g (h_c + Z)) <= 2 (g |q|)^(1/3) + sqrt(g Z): the step stays bounded when the
        # domain starts dry and at rest (lambda = 0 inside).
        self.lam_floor = max([0.0] + [2.0 * (g * abs(spec.value)) ** (1.0 / 3.0)
                                      + float(np.sqrt(g * Z_internal[0 if side < 0 else -1]))
                                      for side, spec in ((-1, bc[0]), (1, bc[1]))
                                      if spec.kind == boundary.DISCHARGE])

        n_all, off = self.n + 2 * self.G, (-self.G,)
        real = self.real
        self.h = ti.field(real, n_all, offset=off)
        self.hu = ti.field(real, n_all, offset=off)
        self.Z = ti.field(real, n_all, offset=off)
        n_buffers = 1 if len(self.stage_weights) <= 2 else 2
        self.buffers = [(ti.field(real, n_all, offset=off), ti.field(real, n_all, offset=off))
                        for _ in range(n_buffers)]
        if self.order == 2:
            self.slope_H, self.slope_u, self.slope_X = (ti.field(real, n_all, offset=off)
                                                        for _ in range(3))
            self.near_shore = ti.field(ti.i8, n_all, offset=off)
        self.t = ti.field(ti.f64, ())
        self.dt = ti.field(ti.f64, ())
        self.lam = ti.field(real, ())
        self.cfl = ti.field(ti.f64, ())
        self.fixed_dt = ti.field(ti.f64, ())
        self.steps = ti.field(ti.i64, ())
        self.clipped_mass = ti.field(ti.f64, ())  # sum of -h clipped to 0 (times dx = mass added)
        # step rejection (_one_step): attempts thrown away, consecutive ones, next dt to try
        self.rejections = ti.field(ti.i64, ())
        self.retries = ti.field(ti.i32, ())
        self.rejected = ti.field(ti.i32, ())
        self.dt_retry = ti.field(ti.f64, ())
        self.max_retries = ti.field(ti.i32, ())   # 0 turns rejection off (tests compare)
        self.max_retries[None] = 16

        Z_all = np.empty(n_all)
        Z_all[self.G:self.G + self.n] = Z_internal
        for m in range(self.G):
            Z_all[self.G - 1 - m] = Z_internal[boundary.ghost_source(self.left, -1, m, self.n)]
            Z_all[self.G + self.n + m] = Z_internal[boundary.ghost_source(self.right, +1, m, self.n)]
        self.Z.from_numpy(Z_all.astype(np.float64 if dtype == "f64" else np.float32))

    # ---------------------------------------------------------------- pointwise pieces
    @ti.func
    def _velocity(self, h, hu):
        """``u = hu / h``, desingularized on thin films as ``2 h hu / (h^2 + max(h^2, eps^2))``."""
        u = ti.cast(0.0, self.real)
        if h * h >= ti.static(self.dry_eps2):
            u = hu / h
        elif h > 0.0:
            u = 2.0 * h * hu / (h * h + self.real(self.dry_eps2))
        return u

    @ti.func
    def _wave_speed(self, h, hu, Z):
        return ti.abs(self._velocity(h, hu)) + ti.sqrt(self.real(self.g_value) * (h + Z))

    @ti.func
    def _fraction(self, h, H):
        """Water fraction ``X = h / H``; 1 where ``H = 0`` (dry at the lowest point, so ``Z = 0``)."""
        return h / H if H > 0.0 else ti.cast(1.0, self.real)

    @ti.func
    def _primitives(self, hb: ti.template(), hub: ti.template(), m):
        """``(H, u, X)`` at particle ``m``; ``X = 1`` where ``H = 0`` (dry at the lowest point)."""
        h = hb[m]
        H = h + self.Z[m]
        X = ti.cast(1.0, self.real)
        if ti.static(not self.flat):
            X = self._fraction(h, H)
        return H, self._velocity(h, hub[m]), X

    @ti.func
    def _compute_slopes(self, hb: ti.template(), hub: ti.template()):
        """Limited per-cell slopes of ``(H, u, X)`` from the nearest neighbours, for every
        particle a pair can reach, and whether each stencil holds a (nearly) dry particle."""
        for m in range(-self.K, self.n + self.K):
            H0, u0, X0 = self._primitives(hb, hub, m - 1)
            H1, u1, X1 = self._primitives(hb, hub, m)
            H2, u2, X2 = self._primitives(hb, hub, m + 1)
            limit = ti.static(limiters.LIMITERS[self.limiter])
            self.slope_H[m] = limit(H2 - H1, H1 - H0)
            self.slope_u[m] = limit(u2 - u1, u1 - u0)
            self.slope_X[m] = limit(X2 - X1, X1 - X0)
            self.near_shore[m] = ti.cast(ti.min(hb[m - 1], hb[m], hb[m + 1])
                                         <= self.real(self.shore_depth), ti.i8)

    @ti.func
    def _pair(self, hb: ti.template(), hub: ti.template(), L, R, k: ti.template()):
        """Pair quantities ``(X F^H, X F^Hu, X H^2 (1-X), H (1-X), X^2, X - 1)`` for ``L = R - k``.

        Order 2: ``H``, ``u`` and ``X`` are extrapolated from both particles to the pair
        midpoint with limited slopes and kept within the pair's range (MUSCL along the pair);
        pairs whose slope stencils touch a (nearly) dry particle stay first order, which keeps
        ``h >= 0`` at moving shorelines.
        Dry banks (``shore_walls``): a pair whose dry member stands at or above the wet member's
        free surface is a bank for both: ``F^H = 0``, ``F^Hu = g H_w^2 / 2`` and ``X``, ``H`` of
        the wet member ``w`` (its hydrostatic pressure, no reflection), so the pair moves no mass
        and the lake at rest holds at a shoreline (docs/scheme_notes.md §2).
        """
        return self._pair_of(L, R, k, self._state(hb, hub, L), self._state(hb, hub, R))

    @ti.func
    def _state(self, hb: ti.template(), hub: ti.template(), m):
        """``(h, H, u, X)`` at particle ``m`` as a vector."""
        H, u, X = self._primitives(hb, hub, m)
        return ti.Vector([hb[m], H, u, X], dt=self.real)

    @ti.func
    def _pair_of(self, L, R, k: ti.template(), state_L, state_R):
        """``_pair`` from the particles' ``(h, H, u, X)`` vectors."""
        g = self.real(self.g_value)
        h_L, H_L, u_L, X_L = state_L[0], state_L[1], state_L[2], state_L[3]
        h_R, H_R, u_R, X_R = state_R[0], state_R[1], state_R[2], state_R[3]
        wall = 0
        if ti.static(self.shore_walls and not self.flat):
            if h_R <= 0.0 and h_L > 0.0 and self.Z[R] >= H_L:
                H_R, X_R = H_L, X_L
                wall = 1
            elif h_L <= 0.0 and h_R > 0.0 and self.Z[L] >= H_R:
                H_L, X_L = H_R, X_R
                wall = 1
        if ti.static(self.order == 2):
            if wall == 0 and self.near_shore[L] == 0 and self.near_shore[R] == 0:
                half = ti.static(0.5 * k)       # first order next to a shoreline
                H_L, H_R = (limiters.between(H_L + half * self.slope_H[L], H_L, H_R),
                            limiters.between(H_R - half * self.slope_H[R], H_L, H_R))
                u_L, u_R = (limiters.between(u_L + half * self.slope_u[L], u_L, u_R),
                            limiters.between(u_R - half * self.slope_u[R], u_L, u_R))
                if ti.static(not self.flat):
                    X_L, X_R = (limiters.between(X_L + half * self.slope_X[L], X_L, X_R),
                                limiters.between(X_R - half * self.slope_X[R], X_L, X_R))
        F_H, F_q = self.flux(H_L, u_L, H_R, u_R, g)
        if ti.static(self.shore_walls and not self.flat):
            if wall == 1:               # the bank: no mass, the wet side's hydrostatic pressure
                F_H = 0.0
                F_q = 0.5 * g * H_L * H_L
        out = ti.Vector([F_H, F_q, 0.0, 0.0, 0.0, 0.0], dt=self.real)
        if ti.static(not self.flat):
            X, H = X_L, H_L
            if F_H < 0.0:
                X, H = X_R, H_R
            out = ti.Vector([X * F_H, X * F_q, X * H * H * (1.0 - X), H * (1.0 - X), X * X, X - 1.0],
                            dt=self.real)
        return out

    @ti.func
    def _rates(self, hb: ti.template(), hub: ti.template(), i):
        """``(dh/dt, dhu/dt)`` at particle ``i`` from the state in ``(hb, hub)``.

        The source is the poster's, rearranged with ``Xbar A[X - 1] = A[X^2] / 2``:

            s = g/2 (A[X H^2 (1-X)] + H_i^2 A[X^2]) - g Xbar H_i (A[H (1-X)] + H_i A[X - 1])

        The balance with the momentum flux at rest no longer runs through ``Xbar``; it only
        multiplies the last bracket, which vanishes at rest. Where the ratio defining ``Xbar``
        is ill-conditioned (denominator at round-off, or mixed-sign offsets cancelling), it is
        clipped to the range of ``X`` around ``i``, so round-off is never amplified.
        """
        acc = ti.Vector.zero(self.real, 6)
        x_lo = ti.cast(0.0, self.real)      # range of X_ij - 1 over the pairs of i
        x_hi = ti.cast(-1.0, self.real)
        for k in ti.static(range(1, self.K + 1)):
            right = self._pair(hb, hub, i, i + k, k)
            left = self._pair(hb, hub, i - k, i, k)
            acc += self.real(self.coeffs[k - 1]) * (right - left)
            x_lo = ti.min(x_lo, right[5], left[5])
            x_hi = ti.max(x_hi, right[5], left[5])
        return self._finish(hb, i, acc, x_lo, x_hi)

    @ti.func
    def _finish(self, hb: ti.template(), i, acc, x_lo, x_hi):
        """Rates at ``i`` from the pair sums ``acc`` and the range of ``X_ij - 1`` (see _rates)."""
        rate_h = -acc[0]
        rate_hu = -acc[1]
        if ti.static(not self.flat):
            g = self.real(self.g_value)
            H_i = hb[i] + self.Z[i]
            X_i = self._fraction(hb[i], H_i)
            lo = ti.min(x_lo + 1.0, X_i)
            hi = ti.max(x_hi + 1.0, X_i)
            x_bar = X_i
            if ti.abs(acc[5]) > self.real(self.xbar_tol):
                x_bar = ti.min(ti.max(0.5 * acc[4] / acc[5], lo), hi)
            rate_hu = (-acc[1] + 0.5 * g * (acc[2] + H_i * H_i * acc[4])
                       - g * x_bar * H_i * (acc[3] + H_i * acc[5]))
        return rate_h, rate_hu

    # ---------------------------------------------------------------- loops
    @ti.func
    def _fill_ghosts(self, hb: ti.template(), hub: ti.template()):
        g = self.real(self.g_value)
        boundary.fill_side(hb, hub, self.n, self.G, self.left, -1,
                           self.real(self.left.value), g)
        boundary.fill_side(hb, hub, self.n, self.G, self.right, +1,
                           self.real(self.right.value), g)

    @ti.func
    def _stage(self, src_h: ti.template(), src_hu: ti.template(), dst_h: ti.template(),
               dst_hu: ti.template(), a: ti.template(), track_speed: ti.template()):
        """``dst = u0 + (1 - a)(src + dt L(src) - u0)`` with ``u0 = (h, hu)``.

        With ``pairs_once`` each pair is evaluated once: particles are swept in chunks (the
        parallel loop), and inside a chunk the pair ``(m - k, m)`` a particle needs on its left
        is the right pair ``(m', m' + k)`` computed ``k`` particles earlier, kept in a sliding
        window of registers. Sums are formed in the same order as evaluating every pair from
        both sides, so both give the same bits.
        """
        if ti.static(self.pairs_once):
            K = ti.static(self.K)
            depth = ti.static([k * (k - 1) // 2 for k in range(1, K + 2)])  # window row offsets
            # Taichi's CPU backend runs a range-for of only a few hundred iterations on one
            # thread, so the loop runs over particles and the first of each chunk sweeps it.
            for first in range(self.n):
                if first % self.chunk != 0:
                    continue
                start = first
                end = ti.min(start + self.chunk, self.n)
                window = ti.Matrix.zero(self.real, depth[K], 6)    # window[depth[k-1] + j]: R_k(m-1-j)
                chunk_speed = ti.cast(0.0, self.real)
                states = ti.Matrix.zero(self.real, K + 1, 4)      # (h, H, u, X) at m .. m + K
                for j in ti.static(range(K + 1)):
                    st = self._state(src_h, src_hu, start - K + j)
                    for c in ti.static(range(4)):
                        states[j, c] = st[c]
                for m in range(start - K, end):
                    rights = [self._pair_of(m, m + k, k,
                                            ti.Vector([states[0, c] for c in ti.static(range(4))]),
                                            ti.Vector([states[k, c] for c in ti.static(range(4))]))
                              for k in ti.static(range(1, K + 1))]
                    if m >= start:
                        acc = ti.Vector.zero(self.real, 6)
                        x_lo = ti.cast(0.0, self.real)
                        x_hi = ti.cast(-1.0, self.real)
                        for k in ti.static(range(1, K + 1)):
                            row = ti.static(depth[k - 1] + k - 1)
                            left = ti.Vector([window[row, c] for c in ti.static(range(6))])
                            acc += self.real(self.coeffs[k - 1]) * (rights[k - 1] - left)
                            x_lo = ti.min(x_lo, rights[k - 1][5], left[5])
                            x_hi = ti.max(x_hi, rights[k - 1][5], left[5])
                        rate_h, rate_hu = self._finish(src_h, m, acc, x_lo, x_hi)
                        chunk_speed = ti.max(chunk_speed, self._update(
                            src_h, src_hu, dst_h, dst_hu, a, track_speed, m, rate_h, rate_hu))
                    for k in ti.static(range(1, K + 1)):
                        for j in ti.static(range(k - 1, 0, -1)):
                            for c in ti.static(range(6)):
                                window[depth[k - 1] + j, c] = window[depth[k - 1] + j - 1, c]
                        for c in ti.static(range(6)):
                            window[depth[k - 1], c] = rights[k - 1][c]
                    for j in ti.static(range(K)):
                        for c in ti.static(range(4)):
                            states[j, c] = states[j + 1, c]
                    if m + K + 1 < self.n + self.G:
                        nxt = self._state(src_h, src_hu, m + K + 1)
                        for c in ti.static(range(4)):
                            states[K, c] = nxt[c]
                if ti.static(track_speed):
                    ti.atomic_max(self.lam[None], chunk_speed)     # one atomic per chunk
        else:
            for i in range(self.n):
                rate_h, rate_hu = self._rates(src_h, src_hu, i)
                speed = self._update(src_h, src_hu, dst_h, dst_hu, a, track_speed, i, rate_h, rate_hu)
                if ti.static(track_speed):
                    ti.atomic_max(self.lam[None], speed)

    @ti.func
    def _update(self, src_h: ti.template(), src_hu: ti.template(), dst_h: ti.template(),
                dst_hu: ti.template(), a: ti.template(), track_speed: ti.template(), i,
                rate_h, rate_hu):
        """The stage at one particle, in increment form (no systematic mass drift from
        ``a + (1 - a) != 1`` in floating point); ``clipped_mass`` sums what clipping ``h < 0``
        to zero added (a diagnostic). Returns the new wave speed (0 unless ``track_speed``)."""
        dt = ti.cast(self.dt[None], self.real)
        h_new = src_h[i] + dt * rate_h
        hu_new = src_hu[i] + dt * rate_hu
        if ti.static(a != 0.0):
            h_new = self.h[i] + self.real(1.0 - a) * (h_new - self.h[i])
            hu_new = self.hu[i] + self.real(1.0 - a) * (hu_new - self.hu[i])
        if h_new <= 0.0:  # below zero only by round-off under the CFL bound
            if h_new < 0.0:
                ti.atomic_add(self.clipped_mass[None], -h_new)
            h_new = 0.0
            hu_new = 0.0
        dst_h[i] = h_new
        dst_hu[i] = hu_new
        speed = ti.cast(0.0, self.real)
        if ti.static(track_speed):
            speed = self._wave_speed(h_new, hu_new, self.Z[i])
        return speed

    @ti.func
    def _copy_back(self, src_h: ti.template(), src_hu: ti.template()):
        for i in range(self.n):
            self.h[i] = src_h[i]
            self.hu[i] = src_hu[i]
            ti.atomic_max(self.lam[None], self._wave_speed(src_h[i], src_hu[i], self.Z[i]))

    @ti.func
    def _one_step(self, t_end):
        """One attempt at a time step of at most ``t_end - t``; lands exactly on ``t_end``.

        Step rejection (adaptive ``dt``, more than one stage): every stage of an SSP scheme is a
        forward-Euler step with the full ``dt``, positive while ``dt * lambda * abs_sum <= 1``
        for the wave speed ``lambda`` of *that stage's* input, but ``dt`` is chosen from the
        speed at the start of the step, and an intermediate state can be much faster (a
        particle wetted in the first stage). So each intermediate stage tracks its speed; if
        the next stage would break the bound, the remaining stages run with ``dt = 0`` and the
        last one writes the untouched initial state back (its source is reset to it), and the
        next attempt uses ``dt = cfl / (lambda_stage * abs_sum)``. Runs where no stage breaks
        the bound are the same bits as without rejection.
        """
        remaining = t_end - self.t[None]
        dt = self.fixed_dt[None]
        adaptive = dt <= 0.0
        lam = ti.max(ti.cast(self.lam[None], ti.f64), self.lam_floor)
        if adaptive:
            dt = remaining
            if lam > 0.0:
                dt = self.cfl[None] / (lam * self.abs_sum)
            if self.dt_retry[None] > 0.0:
                dt = ti.min(dt, self.dt_retry[None])
        finishing = dt >= remaining
        if finishing:
            dt = remaining
        self.dt[None] = dt
        self.lam[None] = 0.0
        weights = ti.static(self.stage_weights)
        stages = ti.static(len(weights))
        bufs = ti.static(self.buffers)
        can_reject = adaptive and self.retries[None] < self.max_retries[None]
        for s in ti.static(range(stages)):
            src = ti.static((self.h, self.hu) if s == 0 else bufs[(s - 1) % len(bufs)])
            dst = ti.static((self.h, self.hu) if (s == stages - 1 and stages > 1)
                            else bufs[s % len(bufs)])
            if ti.static(stages > 1 and s == stages - 1):
                self.lam[None] = 0.0          # the last stage tracks the new state's speed only
                if self.rejected[None] != 0:
                    self._restore(src[0], src[1])
            self._fill_ghosts(src[0], src[1])
            if ti.static(self.order == 2):
                self._compute_slopes(src[0], src[1])
            self._stage(src[0], src[1], dst[0], dst[1], weights[s], stages > 1)
            if ti.static(s < stages - 1):
                lam_s = ti.max(ti.cast(self.lam[None], ti.f64), lam)
                if (can_reject and self.rejected[None] == 0
                        and dt * lam_s * self.abs_sum > 1.0):
                    self.rejected[None] = 1
                    self.dt_retry[None] = self.cfl[None] / (lam_s * self.abs_sum)
                    self.dt[None] = 0.0       # the remaining stages are no-ops
        if ti.static(stages == 1):
            self._copy_back(bufs[0][0], bufs[0][1])
        if self.rejected[None] != 0:
            self.rejected[None] = 0
            self.retries[None] += 1
            self.rejections[None] += 1
            self.dt[None] = self.dt_retry[None]
        else:
            self.retries[None] = 0
            self.dt_retry[None] = 0.0
            if finishing:
                self.t[None] = t_end
            else:
                self.t[None] += dt
            self.steps[None] += 1

    @ti.func
    def _restore(self, dst_h: ti.template(), dst_hu: ti.template()):
        """``dst = (h, hu)``: the last stage of a rejected attempt then rewrites the initial state."""
        for i in range(self.n):
            dst_h[i] = self.h[i]
            dst_hu[i] = self.hu[i]

    # ---------------------------------------------------------------- kernels
    @ti.kernel
    def advance_serial(self, t_end: ti.f64, max_steps: ti.i32) -> ti.i32:
        """Up to ``max_steps`` step attempts (see _one_step) towards ``t_end`` in one launch,
        every loop serial."""
        done = 0
        ti.loop_config(serialize=True)
        for _ in range(max_steps):
            if self.t[None] >= t_end:
                break
            self._one_step(t_end)
            done += 1
        return done

    @ti.kernel
    def step_parallel(self, t_end: ti.f64) -> ti.f64:
        """One step with parallel particle loops; returns the new time."""
        self._one_step(t_end)
        return self.t[None]

    @ti.kernel
    def refresh_speed(self):
        """Recompute ``lambda_max`` after the state was set from outside."""
        self.lam[None] = 0.0
        self.dt_retry[None] = 0.0
        self.retries[None] = 0
        for i in range(self.n):
            ti.atomic_max(self.lam[None], self._wave_speed(self.h[i], self.hu[i], self.Z[i]))
