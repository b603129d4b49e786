"""Sweep schedules: how the pairs of a stage are visited. Both give the same bits.

- ``WindowSweep`` (the CPU default): each pair evaluated once. Particles are swept in chunks
  (the parallel loop); inside a chunk the pair ``(m - k, m)`` a particle needs on its left is
  the right pair ``(m', m' + k)`` computed ``k`` particles earlier, kept in a sliding window of
  registers, and order 2's limited slopes move along in registers too. Sums are formed in the
  same order as evaluating every pair from both sides. A particle's state is read once, ``G``
  particles ahead, so an in-place stage (forward Euler) is safe inside a chunk; reads across
  chunk boundaries come from the halos saved before the stage.
- ``ParticleSweep`` (the GPU default): one thread per particle sums its ``2K`` pairs, each
  pair evaluated from both of its members (twice the flux work, no serial dependence); it never
  updates in place.

``stage(src, dst, a, track, in_place, f)`` computes every particle's rates with the pair
operator (from states predicted with ``f = dt / 2dx`` when the scheme predicts) and hands them
to ``update`` (the stepper's per-particle stage update); it returns nothing and
reduces the stage's wave speed into ``lattice.lam`` when ``track`` is set.
"""

import numpy as np
import taichi as ti

from .operator import PAIR_SIZE, SLOPE_SIZE, STATE_SIZE

SWEEPS = ("window", "particle")


@ti.func
def _row(matrix: ti.template(), j: ti.template()):
    """Row ``j`` (compile-time) of a register matrix as a vector."""
    return ti.Vector([matrix[j, c] for c in ti.static(range(matrix.m))])


def _init_sweep(sweep, lattice, op, update, coefficients, order):
    """What every sweep holds: the lattice, the pair operator, the stage update, the pair
    coefficients ``c_k`` (``K`` of them) and the order."""
    sweep.lattice, sweep.op, sweep.update = lattice, op, update
    sweep.real = lattice.real
    sweep.coeffs = tuple(coefficients)
    sweep.K = len(sweep.coeffs)
    sweep.order = order


@ti.data_oriented
class ParticleSweep:
    """Every particle's pairs from that particle: parallel over particles, no carried state."""

    in_place = False
    n_chunks = 1

    def __init__(self, lattice, op, update, coefficients, order):
        _init_sweep(self, lattice, op, update, coefficients, order)

    @ti.func
    def _state(self, hb: ti.template(), hub: ti.template(), m):
        return self.op.state_of(hb[m], hub[m], self.lattice.Z[m])

    @ti.func
    def _member(self, hb: ti.template(), hub: ti.template(), m, f):
        """Particle ``m``'s state and (order 2) limited slopes; the state predicted to
        ``t + dt/2`` when the scheme predicts (``PairOperator.predict``, ``f = dt / 2dx``)."""
        st = self._state(hb, hub, m)
        sl = ti.Vector.zero(self.real, SLOPE_SIZE)
        if ti.static(self.order == 2):
            prev, nxt = self._state(hb, hub, m - 1), self._state(hb, hub, m + 1)
            sl = self.op.slope_of(prev, st, nxt)
            st = self.update.predict(m, st, sl, f)
        return st, sl

    @ti.func
    def _pair(self, hb: ti.template(), hub: ti.template(), L, k: ti.template(), f):
        st_L, sl_L = self._member(hb, hub, L, f)
        st_R, sl_R = self._member(hb, hub, L + k, f)
        return self.op.pair(k, st_L, st_R, sl_L, sl_R)

    @ti.func
    def rates(self, hb: ti.template(), hub: ti.template(), i, f):
        """``(dh/dt, dhu/dt)`` at particle ``i`` from the state in ``(hb, hub)``."""
        acc = ti.Vector.zero(self.real, PAIR_SIZE)
        x_lo = ti.cast(0.0, self.real)      # range of X_ij - 1 over the pairs of i
        x_hi = ti.cast(-1.0, self.real)
        for k in ti.static(range(1, self.K + 1)):
            right = self._pair(hb, hub, i, k, f)
            left = self._pair(hb, hub, i - k, k, f)
            acc += self.real(self.coeffs[k - 1]) * self.op.combine(right, left)
            x_lo = ti.min(x_lo, right[5], left[5])
            x_hi = ti.max(x_hi, right[5], left[5])
        return self.op.finish(i, self._member(hb, hub, i, f)[0], acc, x_lo, x_hi)

    @ti.func
    def stage(self, src_h: ti.template(), src_hu: ti.template(), dst_h: ti.template(),
              dst_hu: ti.template(), a: ti.template(), track: ti.template(),
              in_place: ti.template(), f):
        for i in range(self.lattice.n):
            rate_h, rate_hu = self.rates(src_h, src_hu, i, f)
            h_new, speed = self.update.apply(src_h, src_hu, dst_h, dst_hu, a, track, i,
                                             rate_h, rate_hu)
            if ti.static(track):
                ti.atomic_max(self.lattice.lam[None], speed)
            if ti.static(self.op.wet):
                if h_new <= self.real(self.op.shore_depth):
                    self.lattice.dried[None] = 1


@ti.data_oriented
class WindowSweep:
    """Each pair once, in chunks with a sliding register window (see the module docstring)."""

    in_place = True
    CHUNK = 8192      # particles a parallel task sweeps
    SPREAD = 256      # loop slots per chunk, see ``stage``

    def __init__(self, lattice, op, update, coefficients, order):
        _init_sweep(self, lattice, op, update, coefficients, order)
        self.G = lattice.G
        self.chunk, self.spread = self.CHUNK, self.SPREAD
        self.n_chunks = (lattice.n + self.chunk - 1) // self.chunk

    @ti.func
    def save_halos(self, hb: ti.template(), hub: ti.template()):
        """Keep ``h, hu`` at ``b - G .. b + G`` of every inner chunk boundary ``b`` before an
        in-place stage overwrites them (a chunk reads ``G`` particles into each neighbour)."""
        for c, j in ti.ndrange((1, self.n_chunks), 2 * self.G + 1):
            m = c * self.chunk - self.G + j
            self.lattice.halo_h[c, j] = hb[m]
            self.lattice.halo_hu[c, j] = hub[m]

    @ti.func
    def _load(self, src_h: ti.template(), src_hu: ti.template(), in_place: ti.template(),
              m, start, end):
        """State of particle ``m`` as the chunk ``[start, end)`` must see it: from before this
        stage, i.e. from the halo copy where a neighbouring chunk may already have updated it."""
        h = src_h[m]
        hu = src_hu[m]
        if ti.static(in_place and self.n_chunks > 1):
            if m < start and m >= 0:
                h = self.lattice.halo_h[start // self.chunk, m - start + self.G]
                hu = self.lattice.halo_hu[start // self.chunk, m - start + self.G]
            elif m >= end and m < self.lattice.n:
                h = self.lattice.halo_h[end // self.chunk, m - end + self.G]
                hu = self.lattice.halo_hu[end // self.chunk, m - end + self.G]
        return self.op.state_of(h, hu, self.lattice.Z[m])

    @ti.func
    def _member(self, states: ti.template(), preds: ti.template(), j: ti.template()):
        """The state of particle ``m + j`` the pairs use: predicted, or as read."""
        out = _row(states, self.G - self.K + j)
        if ti.static(self.op.predicted):
            out = _row(preds, j)
        return out

    @ti.func
    def stage(self, src_h: ti.template(), src_hu: ti.template(), dst_h: ti.template(),
              dst_hu: ti.template(), a: ti.template(), track: ti.template(),
              in_place: ti.template(), f):
        K = ti.static(self.K)
        o = ti.static(self.G - self.K)                     # 1 at order 2: slope stencils
        W = ti.static(self.K + 1 + 2 * (self.G - self.K))  # states of m - o .. m + K + o
        S = ti.static(STATE_SIZE)
        depth = ti.static([k * (k - 1) // 2 for k in range(1, K + 2)])  # window row offsets
        # Taichi's CPU backend runs a range-for of only a few hundred iterations on one thread
        # (even with block_dim=1), so the loop runs over `spread` slots per chunk and the first
        # slot sweeps it: both threads work, and 256 slots cost far less than one per particle.
        for slot in range(self.n_chunks * self.spread):
            if slot % self.spread != 0:
                continue
            start = (slot // self.spread) * self.chunk
            end = ti.min(start + self.chunk, self.lattice.n)
            window = ti.Matrix.zero(self.real, depth[K], PAIR_SIZE)   # window[depth[k-1] + j]: R_k(m-1-j)
            chunk_speed = ti.cast(0.0, self.real)
            chunk_min_h = ti.cast(np.inf, self.real)
            states = ti.Matrix.zero(self.real, W, S)
            for j in ti.static(range(W)):
                st = self._load(src_h, src_hu, in_place, start - K - o + j, start, end)
                for c in ti.static(range(S)):
                    states[j, c] = st[c]
            slopes = ti.Matrix.zero(self.real, K + 1, SLOPE_SIZE)      # order 2: slopes of m .. m + K
            # the states of m .. m + K predicted to t + dt/2 (PairOperator.predict), if the
            # scheme predicts; ``states`` keeps the raw ones for the slopes still to come
            preds = ti.Matrix.zero(self.real, K + 1 if ti.static(self.op.predicted) else 1, S)
            if ti.static(self.order == 2):
                for j in ti.static(range(K + 1)):
                    sl = self.op.slope_of(_row(states, j), _row(states, j + 1), _row(states, j + 2))
                    for c in ti.static(range(SLOPE_SIZE)):
                        slopes[j, c] = sl[c]
                    if ti.static(self.op.predicted):
                        pr = self.update.predict(start - K + j, _row(states, j + 1), sl, f)
                        for c in ti.static(range(S)):
                            preds[j, c] = pr[c]
            for m in range(start - K, end):
                own = self._member(states, preds, 0)
                own_slope = _row(slopes, 0)
                rights = [self.op.pair(k, own, self._member(states, preds, k), own_slope,
                                       _row(slopes, k)) for k in ti.static(range(1, K + 1))]
                if m >= start:
                    acc = ti.Vector.zero(self.real, PAIR_SIZE)
                    x_lo = ti.cast(0.0, self.real)
                    x_hi = ti.cast(-1.0, self.real)
                    for k in ti.static(range(1, K + 1)):
                        row = ti.static(depth[k - 1] + k - 1)
                        left = _row(window, row)
                        acc += self.real(self.coeffs[k - 1]) * self.op.combine(rights[k - 1], left)
                        x_lo = ti.min(x_lo, rights[k - 1][5], left[5])
                        x_hi = ti.max(x_hi, rights[k - 1][5], left[5])
                    rate_h, rate_hu = self.op.finish(m, own, acc, x_lo, x_hi)
                    h_new, speed = self.update.apply(src_h, src_hu, dst_h, dst_hu, a, track, m,
                                                     rate_h, rate_hu)
                    chunk_speed = ti.max(chunk_speed, speed)
                    chunk_min_h = ti.min(chunk_min_h, h_new)
                for k in ti.static(range(1, K + 1)):
                    for j in ti.static(range(k - 1, 0, -1)):
                        for c in ti.static(range(PAIR_SIZE)):
                            window[depth[k - 1] + j, c] = window[depth[k - 1] + j - 1, c]
                    for c in ti.static(range(PAIR_SIZE)):
                        window[depth[k - 1], c] = rights[k - 1][c]
                for j in ti.static(range(W - 1)):
                    for c in ti.static(range(S)):
                        states[j, c] = states[j + 1, c]
                if m + K + o + 1 < self.lattice.n + self.G:
                    nxt = self._load(src_h, src_hu, in_place, m + K + o + 1, start, end)
                    for c in ti.static(range(S)):
                        states[W - 1, c] = nxt[c]
                if ti.static(self.order == 2):
                    for j in ti.static(range(K)):
                        for c in ti.static(range(SLOPE_SIZE)):
                            slopes[j, c] = slopes[j + 1, c]
                        if ti.static(self.op.predicted):
                            for c in ti.static(range(S)):
                                preds[j, c] = preds[j + 1, c]
                    sl = self.op.slope_of(_row(states, K), _row(states, K + 1), _row(states, K + 2))
                    for c in ti.static(range(SLOPE_SIZE)):
                        slopes[K, c] = sl[c]
                    if ti.static(self.op.predicted):
                        pr = self.update.predict(m + K + 1, _row(states, K + 1), sl, f)
                        for c in ti.static(range(S)):
                            preds[K, c] = pr[c]
            if ti.static(track):
                ti.atomic_max(self.lattice.lam[None], chunk_speed)     # one atomic per chunk
            if ti.static(self.op.wet):
                if chunk_min_h <= self.real(self.op.shore_depth):
                    self.lattice.dried[None] = 1
