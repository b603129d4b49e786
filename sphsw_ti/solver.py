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

What a scene does not need is compiled away (``ti.static``), each giving the same bits as the
general path: ``flat`` (Z constant: no source, X = 1), ``wet`` (a scene that stays wet: no
wet/dry guards, no shoreline tests; ``dried`` flags a particle that falls to the shore depth so
the caller can switch to the general path) and ``fixed_dt`` (no wave-speed reduction).
"""

import numpy as np
import taichi as ti

from . import boundary, limiters
from .fluxes import FLUXES
from .integrators import STAGE_WEIGHTS


@ti.data_oriented
class HybridSolver:
    """Fields and kernels for one scene. Scene options are compile-time (``ti.static``)."""

    # the scalar fields that carry a run's progress, and the run's settings
    RUN_STATE = ("t", "dt", "lam", "steps", "clipped_mass", "rejections", "retries", "dt_retry")
    SETTINGS = ("cfl", "fixed_dt", "max_retries")

    def __init__(self, *, n, Z_internal, gradient, flux, integrator, bc, g, dtype,
                 h_scale, flat=False, wet=False, fixed_dt=False, order=1, limiter="minmod",
                 shore_walls=True, pairs_once=True, fields=None):
        self.n = int(n)
        self.K = gradient.reach
        self.order = int(order)
        self.shore_walls = bool(shore_walls)
        self.pairs_once = bool(pairs_once)
        self.chunk = 8192                                  # particles a parallel task sweeps
        self.n_chunks = (self.n + self.chunk - 1) // self.chunk
        self.spread = 256             # loop slots per chunk, see _stage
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
        self.flat = bool(flat)              # Z == 0 (the caller checked): no source, X == 1
        self.wet = bool(wet)                # no dry particle can occur (guarded by ``dried``)
        self.fixed_step = bool(fixed_dt)    # dt = fixed_dt: no wave-speed reduction
        self.banks = self.shore_walls and not self.flat and not self.wet   # shorelines can occur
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
        if fields is None:
            fields = tuple(ti.field(real, n_all, offset=off) for _ in range(3))
        self.h, self.hu, self.Z = fields            # given: reused from a solver being replaced
        # Forward Euler updates in place (``_stage``); the reference path needs a buffer.
        stages = len(self.stage_weights)
        n_buffers = stages - 1 if self.pairs_once else max(1, stages - 1)
        self.buffers = [(ti.field(real, n_all, offset=off), ti.field(real, n_all, offset=off))
                        for _ in range(n_buffers)]
        if self.pairs_once and stages == 1 and self.n_chunks > 1:
            # h, hu at b - G .. b + G of each chunk boundary b, saved before an in-place update
            self.halo_h, self.halo_hu = (ti.field(real, (self.n_chunks, 2 * self.G + 1))
                                         for _ in range(2))
        self.dried = ti.field(ti.i32, ())   # wet scenes: set when h fell to the shore depth
        # Per stage: (source, destination, in place?, track the wave speed?). Stage s reads the
        # previous stage's output; the last writes the state, in place for forward Euler.
        state, bufs = (self.h, self.hu), self.buffers
        self.copy_back = stages == 1 and not self.pairs_once
        self._stage_plan = []
        for s in range(stages):
            src = state if s == 0 else bufs[(s - 1) % len(bufs)]
            dst = bufs[0] if self.copy_back else (state if s == stages - 1 else bufs[s % len(bufs)])
            # every stage tracks its speed: the last for the next dt, the others for rejection
            self._stage_plan.append((src, dst, dst is src,
                                     not self.copy_back and not self.fixed_step))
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
        if ti.static(self.wet):
            u = hu / h
        elif h * h >= ti.static(self.dry_eps2):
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
        X = ti.cast(1.0, self.real)
        if ti.static(self.wet):
            X = h / H
        elif H > 0.0:
            X = h / H
        return X

    @ti.func
    def _state_of(self, h, hu, Z):
        """``(h, H, u, X, c)`` of one particle as a vector, ``c = sqrt(g H)`` (computed once
        per particle, not once per pair); ``X = 1`` where ``H = 0`` (dry at the lowest point)."""
        H = h + Z
        X = ti.cast(1.0, self.real)
        if ti.static(not self.flat):
            X = self._fraction(h, H)
        c = ti.sqrt(self.real(self.g_value) * H)
        return ti.Vector([h, H, self._velocity(h, hu), X, c], dt=self.real)

    @ti.func
    def _row(self, matrix: ti.template(), j: ti.template()):
        """Row ``j`` (compile-time) of a register matrix as a vector."""
        return ti.Vector([matrix[j, c] for c in ti.static(range(matrix.m))])

    @ti.func
    def _slope_of(self, st0, st1, st2):
        """Order 2: limited slopes of ``(H, u, X)`` at the middle of three consecutive particle
        states, and ``1`` in the last slot if the stencil holds a (nearly) dry particle."""
        out = ti.Vector.zero(self.real, 4)
        if ti.static(self.order == 2):
            limit = ti.static(limiters.LIMITERS[self.limiter])
            near = ti.cast(0.0, self.real)
            if ti.static(not self.wet):
                if ti.min(st0[0], st1[0], st2[0]) <= self.real(self.shore_depth):
                    near = 1.0
            out = ti.Vector([limit(st2[1] - st1[1], st1[1] - st0[1]),
                             limit(st2[2] - st1[2], st1[2] - st0[2]),
                             limit(st2[3] - st1[3], st1[3] - st0[3]), near], dt=self.real)
        return out

    @ti.func
    def _slope(self, hb: ti.template(), hub: ti.template(), m):
        return self._slope_of(self._state(hb, hub, m - 1), self._state(hb, hub, m),
                              self._state(hb, hub, m + 1))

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
        return self._pair_of(L, R, k, self._state(hb, hub, L), self._state(hb, hub, R),
                             self._slope(hb, hub, L), self._slope(hb, hub, R))

    @ti.func
    def _state(self, hb: ti.template(), hub: ti.template(), m):
        """``(h, H, u, X, c)`` at particle ``m``."""
        return self._state_of(hb[m], hub[m], self.Z[m])

    @ti.func
    def _pair_of(self, L, R, k: ti.template(), state_L, state_R, slope_L, slope_R):
        """``_pair`` from the particles' ``(h, H, u, X, c)`` vectors and (order 2) their
        ``_slope_of`` vectors."""
        g = self.real(self.g_value)
        h_L, H_L, u_L, X_L, c_L = state_L[0], state_L[1], state_L[2], state_L[3], state_L[4]
        h_R, H_R, u_R, X_R, c_R = state_R[0], state_R[1], state_R[2], state_R[3], state_R[4]
        wall = 0
        if ti.static(self.banks):
            if h_R <= 0.0 and h_L > 0.0 and self.Z[R] >= H_L:
                H_R, X_R, c_R = H_L, X_L, c_L
                wall = 1
            elif h_L <= 0.0 and h_R > 0.0 and self.Z[L] >= H_R:
                H_L, X_L, c_L = H_R, X_R, c_R
                wall = 1
        if ti.static(self.order == 2):
            smooth = wall == 0
            if ti.static(not self.wet):
                smooth = smooth and slope_L[3] == 0.0 and slope_R[3] == 0.0
            if smooth:
                half = ti.static(0.5 * k)       # first order next to a shoreline
                H_L, H_R = (limiters.between(H_L + half * slope_L[0], H_L, H_R),
                            limiters.between(H_R - half * slope_R[0], H_L, H_R))
                u_L, u_R = (limiters.between(u_L + half * slope_L[1], u_L, u_R),
                            limiters.between(u_R - half * slope_R[1], u_L, u_R))
                if ti.static(not self.flat):
                    X_L, X_R = (limiters.between(X_L + half * slope_L[2], X_L, X_R),
                                limiters.between(X_R - half * slope_R[2], X_L, X_R))
                c_L = ti.sqrt(g * H_L)
                c_R = ti.sqrt(g * H_R)
        F_H, F_q = self.flux(H_L, u_L, c_L, H_R, u_R, c_R, g)
        if ti.static(self.banks):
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
        return self._finish(self._state(hb, hub, i), acc, x_lo, x_hi)

    @ti.func
    def _finish(self, state_i, acc, x_lo, x_hi):
        """Rates at particle ``i`` (state ``(h, H, u, X, c)``) from the pair sums ``acc`` and
        the range of ``X_ij - 1`` over its pairs (see _rates)."""
        rate_h = -acc[0]
        rate_hu = -acc[1]
        if ti.static(not self.flat):
            g = self.real(self.g_value)
            H_i = state_i[1]
            X_i = state_i[3]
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
    def _save_halos(self, hb: ti.template(), hub: ti.template()):
        """Keep ``h, hu`` at ``b - G .. b + G`` of every inner chunk boundary ``b`` before an
        in-place stage overwrites them (a chunk reads ``G`` particles into each neighbour)."""
        for c, j in ti.ndrange((1, self.n_chunks), 2 * self.G + 1):
            m = c * self.chunk - self.G + j
            self.halo_h[c, j] = hb[m]
            self.halo_hu[c, j] = hub[m]

    @ti.func
    def _load(self, src_h: ti.template(), src_hu: ti.template(), in_place: ti.template(),
              m, start, end):
        """State of particle ``m`` as the chunk ``[start, end)`` must see it: from before this
        stage, i.e. from the halo copy where a neighbouring chunk may already have updated it."""
        h = src_h[m]
        hu = src_hu[m]
        if ti.static(in_place and self.n_chunks > 1):
            if m < start and m >= 0:
                h = self.halo_h[start // self.chunk, m - start + self.G]
                hu = self.halo_hu[start // self.chunk, m - start + self.G]
            elif m >= end and m < self.n:
                h = self.halo_h[end // self.chunk, m - end + self.G]
                hu = self.halo_hu[end // self.chunk, m - end + self.G]
        return self._state_of(h, hu, self.Z[m])

    @ti.func
    def _stage(self, src_h: ti.template(), src_hu: ti.template(), dst_h: ti.template(),
               dst_hu: ti.template(), a: ti.template(), track_speed: ti.template(),
               in_place: ti.template()):
        """``dst = u0 + (1 - a)(src + dt L(src) - u0)`` with ``u0 = (h, hu)``.

        With ``pairs_once`` each pair is evaluated once: particles are swept in chunks (the
        parallel loop), and inside a chunk the pair ``(m - k, m)`` a particle needs on its left
        is the right pair ``(m', m' + k)`` computed ``k`` particles earlier, kept in a sliding
        window of registers. Sums are formed in the same order as evaluating every pair from
        both sides, so both give the same bits. Order 2 keeps the states one particle wider and
        the limited slopes of ``m .. m + K`` in registers too, each computed once, as the window
        moves. A particle's state is read once, ``G`` particles ahead, so ``in_place`` (``dst``
        is ``src``: forward Euler) is safe inside a chunk; reads across chunk boundaries come
        from ``_save_halos``.
        """
        if ti.static(self.pairs_once):
            K = ti.static(self.K)
            o = ti.static(self.G - self.K)                     # 1 at order 2: slope stencils
            W = ti.static(self.K + 1 + 2 * (self.G - self.K))  # states of m - o .. m + K + o
            S = ti.static(5)                                   # (h, H, u, X, c)
            depth = ti.static([k * (k - 1) // 2 for k in range(1, K + 2)])  # window row offsets
            # Taichi's CPU backend runs a range-for of only a few hundred iterations on one
            # thread (even with block_dim=1), so the loop runs over `spread` slots per chunk
            # and the first slot sweeps it: both threads work, and 256 slots cost far less
            # than a slot per particle (measured 35 -> 40 M particle-steps/s on one core).
            for slot in range(self.n_chunks * self.spread):
                if slot % self.spread != 0:
                    continue
                start = (slot // self.spread) * self.chunk
                end = ti.min(start + self.chunk, self.n)
                window = ti.Matrix.zero(self.real, depth[K], 6)    # window[depth[k-1] + j]: R_k(m-1-j)
                chunk_speed = ti.cast(0.0, self.real)
                chunk_min_h = ti.cast(np.inf, self.real)
                states = ti.Matrix.zero(self.real, W, S)
                for j in ti.static(range(W)):
                    st = self._load(src_h, src_hu, in_place, start - K - o + j, start, end)
                    for c in ti.static(range(S)):
                        states[j, c] = st[c]
                slopes = ti.Matrix.zero(self.real, K + 1, 4)      # order 2: slopes of m .. m + K
                if ti.static(self.order == 2):
                    for j in ti.static(range(K + 1)):
                        sl = self._slope_of(self._row(states, j), self._row(states, j + 1),
                                            self._row(states, j + 2))
                        for c in ti.static(range(4)):
                            slopes[j, c] = sl[c]
                for m in range(start - K, end):
                    own = self._row(states, o)
                    own_slope = self._row(slopes, 0)
                    rights = [self._pair_of(m, m + k, k, own, self._row(states, o + k),
                                            own_slope, self._row(slopes, k))
                              for k in ti.static(range(1, K + 1))]
                    if m >= start:
                        acc = ti.Vector.zero(self.real, 6)
                        x_lo = ti.cast(0.0, self.real)
                        x_hi = ti.cast(-1.0, self.real)
                        for k in ti.static(range(1, K + 1)):
                            row = ti.static(depth[k - 1] + k - 1)
                            left = self._row(window, row)
                            acc += self.real(self.coeffs[k - 1]) * (rights[k - 1] - left)
                            x_lo = ti.min(x_lo, rights[k - 1][5], left[5])
                            x_hi = ti.max(x_hi, rights[k - 1][5], left[5])
                        rate_h, rate_hu = self._finish(own, acc, x_lo, x_hi)
                        h_new, speed = self._update(src_h, src_hu, dst_h, dst_hu, a, track_speed,
                                                    m, rate_h, rate_hu)
                        chunk_speed = ti.max(chunk_speed, speed)
                        chunk_min_h = ti.min(chunk_min_h, h_new)
                    for k in ti.static(range(1, K + 1)):
                        for j in ti.static(range(k - 1, 0, -1)):
                            for c in ti.static(range(6)):
                                window[depth[k - 1] + j, c] = window[depth[k - 1] + j - 1, c]
                        for c in ti.static(range(6)):
                            window[depth[k - 1], c] = rights[k - 1][c]
                    for j in ti.static(range(W - 1)):
                        for c in ti.static(range(S)):
                            states[j, c] = states[j + 1, c]
                    if m + K + o + 1 < self.n + self.G:
                        nxt = self._load(src_h, src_hu, in_place, m + K + o + 1, start, end)
                        for c in ti.static(range(S)):
                            states[W - 1, c] = nxt[c]
                    if ti.static(self.order == 2):
                        for j in ti.static(range(K)):
                            for c in ti.static(range(4)):
                                slopes[j, c] = slopes[j + 1, c]
                        sl = self._slope_of(self._row(states, K), self._row(states, K + 1),
                                            self._row(states, K + 2))
                        for c in ti.static(range(4)):
                            slopes[K, c] = sl[c]
                if ti.static(track_speed):
                    ti.atomic_max(self.lam[None], chunk_speed)     # one atomic per chunk
                if ti.static(self.wet):
                    if chunk_min_h <= self.real(self.shore_depth):
                        self.dried[None] = 1
        else:
            for i in range(self.n):
                rate_h, rate_hu = self._rates(src_h, src_hu, i)
                h_new, speed = self._update(src_h, src_hu, dst_h, dst_hu, a, track_speed, i,
                                            rate_h, rate_hu)
                if ti.static(track_speed):
                    ti.atomic_max(self.lam[None], speed)
                if ti.static(self.wet):
                    if h_new <= self.real(self.shore_depth):
                        self.dried[None] = 1

    @ti.func
    def _update(self, src_h: ti.template(), src_hu: ti.template(), dst_h: ti.template(),
                dst_hu: ti.template(), a: ti.template(), track_speed: ti.template(), i,
                rate_h, rate_hu):
        """The stage at one particle, in increment form (no systematic mass drift from
        ``a + (1 - a) != 1`` in floating point); ``clipped_mass`` sums what clipping ``h < 0``
        to zero added (a diagnostic). Returns the new depth and wave speed (0 unless
        ``track_speed``)."""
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
        return h_new, speed

    @ti.func
    def _copy_back(self, src_h: ti.template(), src_hu: ti.template()):
        """Forward Euler on the reference path (``pairs_once=False``): buffer to state."""
        for i in range(self.n):
            self.h[i] = src_h[i]
            self.hu[i] = src_hu[i]
            if ti.static(not self.fixed_step):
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
        if ti.static(not self.fixed_step):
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
        if ti.static(not self.fixed_step):
            self.lam[None] = 0.0
        stages = ti.static(len(self.stage_weights))
        can_reject = adaptive and self.retries[None] < self.max_retries[None]
        for s in ti.static(range(stages)):
            src, dst, in_place, track = ti.static(self._stage_plan[s])
            if ti.static(stages > 1 and s == stages - 1 and not self.fixed_step):
                self.lam[None] = 0.0          # the last stage tracks the new state's speed only
                if self.rejected[None] != 0:
                    self._restore(src[0], src[1])
            self._fill_ghosts(src[0], src[1])
            if ti.static(in_place and self.n_chunks > 1):
                self._save_halos(src[0], src[1])
            self._stage(src[0], src[1], dst[0], dst[1], self.stage_weights[s], track, in_place)
            if ti.static(s < stages - 1 and not self.fixed_step):
                lam_s = ti.max(ti.cast(self.lam[None], ti.f64), lam)
                if (can_reject and self.rejected[None] == 0
                        and dt * lam_s * self.abs_sum > 1.0):
                    self.rejected[None] = 1
                    self.dt_retry[None] = self.cfl[None] / (lam_s * self.abs_sum)
                    self.dt[None] = 0.0       # the remaining stages are no-ops
        if ti.static(self.copy_back):
            self._copy_back(self.buffers[0][0], self.buffers[0][1])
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

    @ti.kernel
    def total_depth(self) -> ti.f64:
        """``sum_i h_i``: NaN or Inf if any particle is (a max-reduction would skip NaN)."""
        total = 0.0
        for i in range(self.n):
            total += ti.cast(self.h[i], ti.f64)
        return total
