"""The water that crosses the open ends, booked in the kernels so the mass balance closes to
round-off (docs/open_boundaries.md).

Every pair between two real particles moves mass from one to the other; only the pairs between
real particles and ghosts change ``sum_i h_i``. In a stage ``dst = u0 + (1 - a)(src + dt L(src)
- u0)`` the booked inflow follows the same blend, so ``sum h`` of the new state equals ``sum h``
of ``u0`` plus the booked inflow; an accepted step adds it to the ends' totals (in and out
apart, each with a Kahan compensation).
"""
import taichi as ti

from ..discretization.lattice import SIDES
from ..runtime.fields import SceneValue


@ti.data_oriented
class Booking:
    """Inflow rates of the open ends from single pairs (``pairs``: an assembly's ``pair``), and
    the totals in the fields' ``bc_in_*``, ``bc_out_*``."""

    count = SceneValue()      # particles in use

    def __init__(self, fields, pairs, bc, reach):
        self.scene = self.fields = fields
        self.pairs = pairs
        self.K = int(reach)             # their c_k are fields.coefficients
        self.open = {side: spec.is_open for side, spec in zip(SIDES, bc)}
        # per end: the totals in and out and their Kahan compensations
        self.totals = {side: tuple(getattr(fields, f"bc_{d}_{side}{c}")
                                   for d in ("in", "out") for c in ("", "_c")) for side in SIDES}

    @ti.func
    def start(self):
        """The step's booked inflow per end (inward positive), before its first stage."""
        return ti.Vector([0.0 for _ in ti.static(SIDES)], dt=ti.f64)

    @ti.func
    def rates(self, hb: ti.template(), hub: ti.template(), f):
        """``d/dt sum_i h_i`` through each end (inward positive), from the pairs between real
        particles and ghosts: ``sum_k c_k sum_{L=-k}^{-1} X F^H(L, L+k)`` on the left,
        ``-sum_k c_k sum_{L=n-k}^{n-1} X F^H(L, L+k)`` on the right."""
        rate_l = 0.0
        rate_r = 0.0
        for k in ti.static(range(1, self.K + 1)):
            c = self.fields.coefficients[k - 1]
            ti.loop_config(serialize=True)      # one pair inlined per k, not k of them
            for j in range(k):
                if ti.static(self.open["left"]):
                    rate_l += c * ti.cast(self.pairs.pair(hb, hub, -k + j, k, f).mass, ti.f64)
                if ti.static(self.open["right"]):
                    rate_r -= c * ti.cast(self.pairs.pair(hb, hub, self.count - k + j, k, f).mass,
                                          ti.f64)
        return ti.Vector([rate_l, rate_r], dt=ti.f64)

    @ti.func
    def stage(self, inflow, hb: ti.template(), hub: ti.template(), f, keep: ti.template()):
        """The booked inflow after a stage with blend weight ``1 - keep`` on the step's start."""
        step = ti.cast(self.fields.dt[None], ti.f64)
        return keep * (inflow + step * self.rates(hb, hub, f))

    @ti.func
    def _kahan(self, total: ti.template(), comp: ti.template(), value):
        y = value - comp[None]
        s = total[None] + y
        comp[None] = (s - total[None]) - y
        total[None] = s

    @ti.func
    def commit(self, inflow):
        """An accepted step: its booked inflow into the ends' totals (in, or out if negative)."""
        for s in ti.static(range(len(SIDES))):
            if ti.static(self.open[SIDES[s]]):
                amount = inflow[s]
                if amount >= 0.0:
                    self._kahan(self.totals[SIDES[s]][0], self.totals[SIDES[s]][1], amount)
                else:
                    self._kahan(self.totals[SIDES[s]][2], self.totals[SIDES[s]][3], -amount)
