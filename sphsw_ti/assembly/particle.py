"""``ParticleAssembly`` (the GPU default): one thread per particle sums its ``2K`` pairs, each
pair evaluated from both of its members (twice the flux work, no serial dependence); it never
updates in place. It also evaluates single pairs for the open ends' booking."""
import taichi as ti

from .base import Assembly


@ti.data_oriented
class ParticleAssembly(Assembly):
    """Every particle's pairs from that particle: parallel over particles, no carried state.

    ``stage(src, dst, a, track, in_place, f)`` computes every particle's rates with the pair
    scheme (from states predicted with ``f = dt / 2dx`` when the scheme predicts) and hands
    them to ``update`` (the stepper's per-particle stage update); it reduces the stage's wave
    speed into ``fields.lam`` when ``track`` is set."""

    in_place = False
    n_chunks = 1

    @ti.func
    def _state(self, hb: ti.template(), hub: ti.template(), m):
        return self.scheme.state_of(hb[m], hub[m], self.fields.Z[m])

    @ti.func
    def member(self, hb: ti.template(), hub: ti.template(), m, f):
        """Particle ``m``'s state and (order 2) limited slopes; the state predicted to
        ``t + dt/2`` when the scheme predicts (``f = dt / 2dx``)."""
        st = self._state(hb, hub, m)
        sl = self.scheme.Slopes.zero()
        if ti.static(self.order == 2):
            prev, nxt = self._state(hb, hub, m - 1), self._state(hb, hub, m + 1)
            sl = self.scheme.slopes_of(m, prev, st, nxt)
            st = self.update.predict(m, st, sl, f)
        return st, sl

    @ti.func
    def pair(self, hb: ti.template(), hub: ti.template(), L, k: ti.template(), f):
        """The pair ``(L, L + k)``'s values, as every assembly evaluates them."""
        st_L, sl_L = self.member(hb, hub, L, f)
        st_R, sl_R = self.member(hb, hub, L + k, f)
        return self.scheme.pair(k, L, st_L, st_R, sl_L, sl_R)

    @ti.func
    def rates(self, hb: ti.template(), hub: ti.template(), i, f):
        """``(dh/dt, dhu/dt)`` at particle ``i`` from the state in ``(hb, hub)``."""
        sums = self.scheme.start_sums()
        for k in ti.static(range(1, self.K + 1)):
            right = self.pair(hb, hub, i, k, f)
            left = self.pair(hb, hub, i - k, k, f)
            sums = self.scheme.accumulate(sums, self.real(self.fields.coefficients[k - 1]), right, left)
        return self.scheme.rates(i, self.member(hb, hub, i, f)[0], sums)

    @ti.func
    def stage(self, src_h: ti.template(), src_hu: ti.template(), dst_h: ti.template(),
              dst_hu: ti.template(), a: ti.template(), track: ti.template(),
              in_place: ti.template(), f):
        for i in range(self.count):
            rate_h, rate_hu = self.rates(src_h, src_hu, i, f)
            h_new, speed = self.update.apply(src_h, src_hu, dst_h, dst_hu, a, track, i,
                                             rate_h, rate_hu)
            if ti.static(track):
                ti.atomic_max(self.fields.lam[None], speed)
            if ti.static(self.scheme.wet):
                if h_new <= self.real(self.scheme.shore_depth):
                    self.fields.dried[None] = 1
