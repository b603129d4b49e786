"""Step-size control: the step a time step attempts, its landing on ``t_end``, and the rejection
of an attempt whose stages break the positivity bound (docs/scheme_notes.md §2b, §2d).

``dt = cfl / (lambda * bound_sum)`` from the speed at the start of the step (at least the scene's
``lam_floor``, and with open ends the speed of their ghost states: an inflow into a still
domain), shortened to land exactly on ``t_end``. An intermediate stage whose input is faster
than the step allows rejects the attempt: the remaining stages run with ``dt = 0``, the last one
writes the untouched initial state back, and the next attempt uses the stage's speed. A
predicted (MUSCL–Hancock) attempt that would leave a depth below round-off is rejected and
redone without the predictor at half the step. Runs where nothing is rejected are the same bits
as without rejection; ``max_retries`` rejections in a row at most.
"""
import taichi as ti

from ..runtime.fields import SceneValue


@ti.data_oriented
class StepControl:
    """The step-size rules over the fields' run scalars (``dt``, ``lam``, ``rejected``,
    ``retries``, ``dt_retry``...); ``lam_floor``, ``bound_sum`` and ``half_inv_dx`` are the
    scene's fields of those names."""

    lam_floor = SceneValue()
    bound_sum = SceneValue()
    half_inv_dx = SceneValue()

    def __init__(self, fields, ghosts, *, fixed_step, has_series, predicted):
        self.scene = self.fields = fields
        self.real = fields.real
        self.ghosts = ghosts
        self.fixed_step = bool(fixed_step)
        self.has_series = bool(has_series)
        self.predicted = bool(predicted)

    @ti.func
    def speed(self, t0):
        """The wave speed that bounds the step from ``t0``: the last stage's, at least
        ``lam_floor``, and with open ends (adaptive) the speed of their ghost states at ``t0``."""
        fld = self.fields
        lam = ti.max(ti.cast(fld.lam[None], ti.f64), self.lam_floor)
        if ti.static(self.ghosts.open and not self.fixed_step):
            lam = ti.max(lam, ti.cast(self.ghosts.fill(fld.h, fld.hu, t0), ti.f64))
        return lam

    @ti.func
    def propose(self, t0, t_end):
        """``(dt, lam, adaptive, finishing, stall)`` of the attempt from ``t0``: the adaptive
        (or given) step, landing on ``t_end``; ``stall`` where a callable boundary value is
        sampled only up to ``series_end`` and the step would pass it (the attempt then runs
        with ``dt = 0`` and the host samples further)."""
        fld = self.fields
        remaining = t_end - t0
        dt = fld.dt_given[None]
        adaptive = dt <= 0.0
        lam = self.speed(t0)
        if ti.static(not self.fixed_step):
            if adaptive:
                dt = remaining
                if lam > 0.0:
                    dt = fld.cfl[None] / (lam * self.bound_sum)
                if fld.dt_retry[None] > 0.0:
                    dt = ti.min(dt, fld.dt_retry[None])
        finishing = dt >= remaining
        if finishing:
            dt = remaining
        stall = 0
        if ti.static(self.has_series):
            if t0 + dt > fld.series_end[None]:
                stall = 1
                dt = 0.0
        fld.dt[None] = dt
        if ti.static(not self.fixed_step):
            fld.lam[None] = ti.cast(0.0, self.real)
        return dt, lam, adaptive, finishing, stall

    @ti.func
    def arm(self, adaptive):
        """``(can_reject, f)``: whether this attempt may be rejected, and MUSCL–Hancock's
        predictor factor ``f = dt / 2dx`` (a first attempt, armed to reject a negative depth;
        a redone attempt runs without the predictor, ``f = 0``)."""
        fld = self.fields
        can_reject = adaptive and fld.retries[None] < fld.max_retries[None]
        f = ti.cast(0.0, self.real)
        if ti.static(self.predicted):
            if fld.retries[None] == 0:
                f = ti.cast(self.half_inv_dx * fld.dt[None], self.real)
                if can_reject:
                    fld.rejected[None] = -1
        return can_reject, f

    @ti.func
    def check_stage(self, dt, lam, can_reject):
        """After an intermediate stage: reject the attempt if the stage's speed breaks the
        step's bound (the remaining stages become no-ops, ``dt = 0``)."""
        fld = self.fields
        lam_s = ti.max(ti.cast(fld.lam[None], ti.f64), lam)
        if can_reject and fld.rejected[None] == 0 and dt * lam_s * self.bound_sum > 1.0:
            fld.rejected[None] = 1
            fld.dt_retry[None] = fld.cfl[None] / (lam_s * self.bound_sum)
            fld.dt[None] = 0.0

    @ti.func
    def predicted_outcome(self, dt):
        """After a predicted stage: 1 where a depth fell below round-off (the attempt is redone
        at half the step: the caller restores the state at ``t``), else 0 (disarmed)."""
        fld = self.fields
        out = 0
        if fld.rejected[None] == 1:
            fld.dt_retry[None] = 0.5 * dt
            fld.dt[None] = 0.0
            out = 1
        else:
            fld.rejected[None] = 0
        return out

    @ti.func
    def conclude(self, dt, finishing, stall, t_end):
        """The end of an attempt: a stall waits for the host; a rejection counts and sets the
        next step; otherwise the step is accepted (returns 1) and time advances."""
        fld = self.fields
        accepted = 0
        if stall != 0:
            fld.series_stall[None] = 1
        elif fld.rejected[None] != 0:
            fld.rejected[None] = 0
            fld.retries[None] += 1
            fld.rejections[None] += 1
            fld.dt[None] = fld.dt_retry[None]
        else:
            accepted = 1
            fld.retries[None] = 0
            fld.dt_retry[None] = 0.0
            if finishing:
                fld.t[None] = t_end
            else:
                fld.t[None] += dt
            fld.steps[None] += 1
        return accepted
