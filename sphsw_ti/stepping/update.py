"""The stage update at one particle: the forward-Euler part, the sources, the blend with the
step's initial state, the clip of round-off negative depths, the new wave speed; and
MUSCL–Hancock's per-particle prediction (the scheme's predictor, then the sources over half a
step)."""
import taichi as ti

from ..runtime.fields import SceneValue


@ti.data_oriented
class StageUpdate:
    """The stage at one particle: blend, clip ``h < 0`` (summed in ``clipped_stage``, booked by
    the stepper), new wave speed."""

    count = SceneValue()      # particles in use

    def __init__(self, fields, scheme, sources=None):
        self.scene = self.fields = fields
        self.scheme = scheme
        self.real = fields.real
        self.predicted = scheme.predicted     # an armed attempt rejects a depth below round-off
        self.backup = None      # in-place MUSCL–Hancock: the buffer that keeps the state at t
        self.has_backup = False
        # the particles it predicts: not an open end's ghosts (they are the boundary's state at
        # t + dt/2, filled then), set by the stepper
        self.predict_open = (False, False)
        self.sources = sources         # sources.terms.SourceTerms or None (compiled away)
        self.has_sources = sources is not None

    @ti.func
    def predict(self, m, state, slopes, f):
        """Particle ``m``'s state at ``t + dt/2`` for MUSCL–Hancock: the pair scheme's
        predictor (``f = dt / 2dx``), then, where it predicted a particle, the sources over
        ``dt/2`` (``SourceTerms.local``; a ghost with its edge particle's coefficients):
        friction balances the flux terms on a steady flow, and the predicted state must keep
        that balance, at the open ends too."""
        out = state
        lo = 0 if ti.static(self.predict_open[0]) else -self.fields.G
        hi = self.count if ti.static(self.predict_open[1]) else self.count + self.fields.G
        if m >= lo and m < hi:
            out = self.scheme.predict(state, slopes, f)
            if ti.static(self.has_sources and self.scheme.predicted):
                if f != 0.0 and slopes.dry == 0.0:
                    half = ti.cast(0.5 * self.fields.dt[None], self.real)
                    edge = ti.min(ti.max(m, 0), self.count - 1)
                    hu0 = out.h * out.u
                    h, hu, _, _ = self.sources.local(edge, half, out.h, hu0)
                    if ti.static(self.scheme.wet):
                        # infiltration drained it: the wet-only path would divide by h, so
                        # the call is redone on the general path (as a stage that dries)
                        if h <= self.real(self.scheme.shore_depth):
                            self.fields.dried[None] = 1
                    if h != out.h or hu != hu0:        # (no source: the same bits)
                        out = self.scheme.with_depth(out, h, hu)
        return out

    @ti.func
    def _volume(self, i, depth):
        """A depth at particle ``i`` as what the mass balance books: times ``omega_i`` on
        irregular particles (times ``dx`` later, on the host, on the lattice)."""
        out = depth
        if ti.static(self.fields.irregular):
            out = depth * self.fields.weight[i]
        return out

    @ti.func
    def apply(self, src_h: ti.template(), src_hu: ti.template(), dst_h: ti.template(),
              dst_hu: ti.template(), a: ti.template(), track: ti.template(), i, rate_h, rate_hu):
        """Writes particle ``i`` of ``dst``; returns its new depth and wave speed (0 unless
        ``track``). Increment form: no systematic mass drift from ``a + (1 - a) != 1``."""
        fld = self.fields
        dt = ti.cast(fld.dt[None], self.real)
        if ti.static(self.has_backup):            # a rejected attempt restores from it
            self.backup[0][i] = src_h[i]
            self.backup[1][i] = src_hu[i]
        h_new = src_h[i] + dt * rate_h
        hu_new = src_hu[i] + dt * rate_hu
        if ti.static(self.has_sources):   # rain, infiltration, implicit friction
            h_new, hu_new = self.sources.apply(i, dt, h_new, hu_new)
        if ti.static(a != 0.0):
            h_new = fld.h[i] + self.real(1.0 - a) * (h_new - fld.h[i])
            hu_new = fld.hu[i] + self.real(1.0 - a) * (hu_new - fld.hu[i])
        if h_new <= 0.0:  # below zero only by round-off under the CFL bound
            if ti.static(self.predicted):
                # an armed predicted attempt (rejected = -1) is rejected instead (stepper)
                if (h_new < -self.real(self.scheme.negative_ratio * self.scheme.shore_depth)
                        and fld.rejected[None] != 0):
                    fld.rejected[None] = 1
                elif h_new < 0.0:
                    ti.atomic_add(fld.clipped_stage[None], self._volume(i, -h_new))
            elif h_new < 0.0:
                ti.atomic_add(fld.clipped_stage[None], self._volume(i, -h_new))
            h_new = ti.cast(0.0, self.real)
            hu_new = ti.cast(0.0, self.real)
        dst_h[i] = h_new
        dst_hu[i] = hu_new
        speed = ti.cast(0.0, self.real)
        if ti.static(track):
            speed = self.scheme.speed_at(i, h_new, hu_new, fld.Z[i])
        return h_new, speed
