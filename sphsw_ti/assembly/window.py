"""``WindowAssembly`` (the CPU default): each pair evaluated once.

Particles are swept in chunks (the parallel loop); inside a chunk the pair ``(m - k, m)`` a
particle needs on its left is the right pair ``(m', m' + k)`` computed ``k`` particles
earlier, kept in a sliding window of registers, and order 2's limited slopes move along in
registers too. Sums are formed in the same order as evaluating every pair from both sides
(``ParticleAssembly``: the same bits). A particle's state is read once, ``G`` particles ahead,
so an in-place stage (forward Euler) is safe inside a chunk; reads across chunk boundaries come
from the halos saved before the stage.

The registers hold the scheme's records (states, slopes, pair values) as rows, moved with
``Record.pack`` / ``Record.row``: the window never reads what a slot means.
"""
import numpy as np
import taichi as ti

from .base import Assembly


@ti.data_oriented
class WindowAssembly(Assembly):
    """Each pair once, in chunks with a sliding register window (see the module docstring)."""

    in_place = True
    CHUNK = 8192      # particles a parallel task sweeps
    SPREAD = 256      # loop slots per chunk, see ``stage``

    def __init__(self, fields, scheme, update, reach, order):
        super().__init__(fields, scheme, update, reach, order)
        self.G = fields.G
        self.chunk, self.spread = self.CHUNK, self.SPREAD
        self.n_chunks = (fields.size + self.chunk - 1) // self.chunk   # of the tree's size

    @ti.func
    def save_halos(self, hb: ti.template(), hub: ti.template()):
        """Keep ``h, hu`` at ``b - G .. b + G`` of every inner chunk boundary ``b`` before an
        in-place stage overwrites them (a chunk reads ``G`` particles into each neighbour)."""
        for c, j in ti.ndrange((1, self.n_chunks), 2 * self.G + 1):
            m = c * self.chunk - self.G + j
            self.fields.halo_h[c, j] = hb[m]
            self.fields.halo_hu[c, j] = hub[m]

    @ti.func
    def _load(self, src_h: ti.template(), src_hu: ti.template(), in_place: ti.template(),
              m, start, end):
        """State of particle ``m`` as the chunk ``[start, end)`` must see it: from before this
        stage, i.e. from the halo copy where a neighbouring chunk may already have updated it."""
        h = src_h[m]
        hu = src_hu[m]
        if ti.static(in_place and self.n_chunks > 1):
            if m < start and m >= 0:
                h = self.fields.halo_h[start // self.chunk, m - start + self.G]
                hu = self.fields.halo_hu[start // self.chunk, m - start + self.G]
            elif m >= end and m < self.count:
                h = self.fields.halo_h[end // self.chunk, m - end + self.G]
                hu = self.fields.halo_hu[end // self.chunk, m - end + self.G]
        return self.scheme.state_of(h, hu, self.fields.Z[m])

    @ti.func
    def _member(self, states: ti.template(), preds: ti.template(), j: ti.template()):
        """The state of particle ``m + j`` the pairs use: predicted, or as read."""
        State = self.scheme.State
        out = State.row(states, self.G - self.K + j)
        if ti.static(self.scheme.predicted):
            out = State.row(preds, j)
        return out

    @ti.func
    def _store(self, matrix: ti.template(), row: ti.template(), record: ti.template(), value):
        """Row ``row`` of a register matrix = the record ``value`` of type ``record``."""
        packed = record.pack(value)
        for c in ti.static(range(record.size)):
            matrix[row, c] = packed[c]

    @ti.func
    def stage(self, src_h: ti.template(), src_hu: ti.template(), dst_h: ti.template(),
              dst_hu: ti.template(), a: ti.template(), track: ti.template(),
              in_place: ti.template(), f):
        sch = self.scheme
        State = sch.State
        Slopes = sch.Slopes
        Pair = sch.Pair
        K = ti.static(self.K)
        o = ti.static(self.G - self.K)                     # 1 at order 2: slope stencils
        W = ti.static(self.K + 1 + 2 * (self.G - self.K))  # states of m - o .. m + K + o
        S = ti.static(State.size)
        depth = ti.static([k * (k - 1) // 2 for k in range(1, K + 2)])  # window row offsets
        # Taichi's CPU backend runs a range-for of only a few hundred iterations on one thread
        # (even with block_dim=1), so the loop runs over `spread` slots per chunk and the first
        # slot sweeps it: both threads work, and 256 slots cost far less than one per particle.
        count = self.count
        for slot in range(self.n_chunks * self.spread):
            if slot % self.spread != 0 or (slot // self.spread) * self.chunk >= count:
                continue
            start = (slot // self.spread) * self.chunk
            end = ti.min(start + self.chunk, count)
            window = ti.Matrix.zero(self.real, depth[K], Pair.size)   # window[depth[k-1] + j]: R_k(m-1-j)
            chunk_speed = ti.cast(0.0, self.real)
            chunk_min_h = ti.cast(np.inf, self.real)
            states = ti.Matrix.zero(self.real, W, S)
            for j in ti.static(range(W)):
                self._store(states, j, State,
                            self._load(src_h, src_hu, in_place, start - K - o + j, start, end))
            slopes = ti.Matrix.zero(self.real, K + 1, Slopes.size)    # order 2: slopes of m .. m + K
            # the states of m .. m + K predicted to t + dt/2, if the scheme predicts; ``states``
            # keeps the raw ones for the slopes still to come
            preds = ti.Matrix.zero(self.real, K + 1 if ti.static(sch.predicted) else 1, S)
            if ti.static(self.order == 2):
                for j in ti.static(range(K + 1)):
                    sl = sch.slopes_of(start - K + j, State.row(states, j),
                                       State.row(states, j + 1), State.row(states, j + 2))
                    self._store(slopes, j, Slopes, sl)
                    if ti.static(sch.predicted):
                        self._store(preds, j, State,
                                    self.update.predict(start - K + j, State.row(states, j + 1),
                                                        sl, f))
            for m in range(start - K, end):
                own = self._member(states, preds, 0)
                own_slopes = Slopes.row(slopes, 0)
                rights = [sch.pair(k, m, own, self._member(states, preds, k), own_slopes,
                                   Slopes.row(slopes, k)) for k in ti.static(range(1, K + 1))]
                if m >= start:
                    sums = sch.start_sums()
                    for k in ti.static(range(1, K + 1)):
                        left = Pair.row(window, ti.static(depth[k - 1] + k - 1))
                        sums = sch.accumulate(sums, self.real(self.fields.coefficients[k - 1]), rights[k - 1],
                                              left)
                    rate_h, rate_hu = sch.rates(m, own, sums)
                    h_new, speed = self.update.apply(src_h, src_hu, dst_h, dst_hu, a, track, m,
                                                     rate_h, rate_hu)
                    chunk_speed = ti.max(chunk_speed, speed)
                    chunk_min_h = ti.min(chunk_min_h, h_new)
                for k in ti.static(range(1, K + 1)):
                    for j in ti.static(range(k - 1, 0, -1)):
                        for c in ti.static(range(Pair.size)):
                            window[depth[k - 1] + j, c] = window[depth[k - 1] + j - 1, c]
                    self._store(window, depth[k - 1], Pair, rights[k - 1])
                for j in ti.static(range(W - 1)):
                    for c in ti.static(range(S)):
                        states[j, c] = states[j + 1, c]
                if m + K + o + 1 < count + self.G:
                    self._store(states, W - 1, State,
                                self._load(src_h, src_hu, in_place, m + K + o + 1, start, end))
                if ti.static(self.order == 2):
                    for j in ti.static(range(K)):
                        for c in ti.static(range(Slopes.size)):
                            slopes[j, c] = slopes[j + 1, c]
                        if ti.static(sch.predicted):
                            for c in ti.static(range(S)):
                                preds[j, c] = preds[j + 1, c]
                    sl = sch.slopes_of(m + K + 1, State.row(states, K),
                                       State.row(states, K + 1), State.row(states, K + 2))
                    self._store(slopes, K, Slopes, sl)
                    if ti.static(sch.predicted):
                        self._store(preds, K, State,
                                    self.update.predict(m + K + 1, State.row(states, K + 1), sl, f))
            if ti.static(track):
                ti.atomic_max(self.fields.lam[None], chunk_speed)     # one atomic per chunk
            if ti.static(sch.wet):
                if chunk_min_h <= self.real(sch.shore_depth):
                    self.fields.dried[None] = 1
