"""The stepper: the stage sequence of one time step, and the kernels that run steps.

Every stage is a forward-Euler step blended with the step's initial state ``u0 = (h, hu)``
(``integrators.py``), written in increment form,

    dst = u0 + (1 - a) (src + dt L(src) - u0),

positive while ``dt * lambda * bound_sum <= 1`` for the wave speed ``lambda`` of the stage's
input (``bound_sum = sum_k c_k``, doubled at order 2: MUSCL's midpoint values of a particle may
hold twice its content). A stage fills the ghosts (``boundaries.ghosts``), books the water
through the open ends (``boundaries.booking``), sweeps the pairs (``assembly``) into the stage
update (``update.py``); the step's size and its rejection are ``control.py``'s.
``advance_serial`` runs many steps in one launch (every loop serial: wins at small n, where a
parallel dispatch costs ~90 µs); ``step_parallel`` runs one step with parallel loops. Both
execute the same ``_one_step``.
"""
import taichi as ti

from ..assembly import ParticleAssembly
from ..boundaries.booking import Booking
from ..runtime.fields import SceneValue
from .control import StepControl
from .integrators import clip_weights, stage_times
from .update import StageUpdate


@ti.data_oriented
class Stepper:
    """The stages of the integrator of ``choices`` (``Choices``, ``run/solver.py``) over one scene's
    fields, the pair ``scheme``'s pairs swept by ``assembly_class``, the ends by ``ghosts``."""

    count = SceneValue()      # particles in use

    def __init__(self, fields, choices, scheme, assembly_class, ghosts, sources=None):
        reach, order = choices.reach, choices.order
        self.scene = self.fields = fields
        self.scheme = scheme
        self.real = fields.real
        self.sources = sources
        self.has_sources = sources is not None
        self.ghosts = ghosts
        self.update = StageUpdate(fields, scheme, sources)
        self.assembly = assembly_class(fields, scheme, self.update, reach, order)
        # one pair at a time, as every assembly evaluates it (the open ends' booking)
        self.booking = Booking(fields, ParticleAssembly(fields, scheme, self.update, reach, order),
                               tuple(ghosts.specs.values()), reach)
        self.stage_weights = tuple(choices.stage_weights)
        self.fixed_step = bool(choices.fixed_step)
        self.G = fields.G
        self.predicted = scheme.predicted
        # MUSCL–Hancock: the predictor's dt / (2 dx)
        self.control = StepControl(fields, ghosts, fixed_step=self.fixed_step,
                                   has_series=ghosts.has_series, predicted=self.predicted)
        # each stage's input time, as a fraction of dt
        self.stage_times = list(stage_times(self.stage_weights))
        # the share of stage s's state in the step's end state: the weight of its clip
        self.clip_weights = list(clip_weights(self.stage_weights))
        if self.predicted:
            # MUSCL–Hancock's pairs read states at t + dt/2: an open end's ghosts are its
            # boundary state then, not predicted (a wall's or a period's mirror the predicted
            # interior, so they are predicted like it)
            self.stage_times = [0.5]
            self.update.predict_open = (ghosts.specs["left"].is_open, ghosts.specs["right"].is_open)
        # Per stage: (source, destination, in place?, track the wave speed?). Stage s reads the
        # previous stage's output; the last writes the state, in place for forward Euler when
        # the assembly allows it, else through a buffer copied back.
        stages = len(self.stage_weights)
        state, bufs = (fields.h, fields.hu), fields.buffers
        # (a predicted stage in place backs the state up as it overwrites it: StageUpdate.backup)
        self.copy_back = stages == 1 and not self.assembly.in_place
        if self.predicted and self.assembly.in_place:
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
    def _copy_back(self, src_h: ti.template(), src_hu: ti.template()):
        """``(h, hu) = src`` and its wave speed: forward Euler through a buffer (an assembly
        that cannot update in place), or a rejected in-place MUSCL–Hancock attempt's state."""
        fld = self.fields
        for i in range(self.count):
            fld.h[i] = src_h[i]
            fld.hu[i] = src_hu[i]
            if ti.static(not self.fixed_step):
                ti.atomic_max(fld.lam[None], self.scheme.speed_at(i, src_h[i], src_hu[i], fld.Z[i]))

    @ti.func
    def _restore(self, dst_h: ti.template(), dst_hu: ti.template()):
        """``dst = (h, hu)``: the last stage of a rejected attempt then rewrites the initial state."""
        for i in range(self.count):
            dst_h[i] = self.fields.h[i]
            dst_hu[i] = self.fields.hu[i]

    @ti.func
    def _book_clip(self, weight: ti.template()):
        """After a stage: its clipped water into the attempt's, weighted by ``weight``
        (``clip_weights``); the attempt's is booked in ``clipped_mass`` when it is accepted."""
        fld = self.fields
        fld.clipped_attempt[None] += ti.static(weight) * fld.clipped_stage[None]
        fld.clipped_stage[None] = 0.0

    @ti.func
    def _one_step(self, t_end):
        """One attempt at a time step of at most ``t_end - t``; lands exactly on ``t_end``."""
        fld = self.fields
        t0 = fld.t[None]
        dt, lam, adaptive, finishing, stall = self.control.propose(t0, t_end)
        inflow = self.booking.start()    # the mass entering each end in this step, stage-weighted
        stages = ti.static(len(self.stage_weights))
        can_reject, f = self.control.arm(adaptive)
        fld.clipped_attempt[None] = 0.0
        for s in ti.static(range(stages)):
            src, dst, in_place, track = ti.static(self.stage_plan[s])
            if ti.static(stages > 1 and s == stages - 1 and not self.fixed_step):
                # the last stage tracks the new state's speed only
                fld.lam[None] = ti.cast(0.0, self.real)
                if fld.rejected[None] != 0:
                    self._restore(src[0], src[1])
            if ti.static(self.has_sources):     # before the booking: its predictor rains too
                self.sources.begin_stage(s)
            self.ghosts.fill(src[0], src[1], t0 + ti.static(self.stage_times[s]) * dt)
            if ti.static(self.ghosts.open):
                inflow = self.booking.stage(inflow, src[0], src[1], f,
                                            ti.static(1.0 - self.stage_weights[s]))
            if ti.static(in_place and self.assembly.n_chunks > 1):
                self.assembly.save_halos(src[0], src[1])
            self.assembly.stage(src[0], src[1], dst[0], dst[1], self.stage_weights[s], track,
                                in_place, f)
            if ti.static(self.has_sources):
                self.sources.end_stage(s)
            self._book_clip(self.clip_weights[s])
            if ti.static(s < stages - 1 and not self.fixed_step):
                self.control.check_stage(dt, lam, can_reject)
        if ti.static(self.predicted):
            if self.control.predicted_outcome(dt) == 1:
                if ti.static(self.update.has_backup):     # the state at t, and its speed
                    fld.lam[None] = ti.cast(0.0, self.real)
                    self._copy_back(self.update.backup[0], self.update.backup[1])
        if ti.static(self.copy_back):
            if fld.rejected[None] == 0:
                self._copy_back(fld.buffers[0][0], fld.buffers[0][1])
        if self.control.conclude(dt, finishing, stall, t_end) == 1:
            fld.clipped_mass[None] += fld.clipped_attempt[None]    # a rejected attempt's: undone
            if ti.static(self.has_sources):
                self.sources.commit()
            if ti.static(self.ghosts.open):
                self.booking.commit(inflow)

    # ---------------------------------------------------------------- kernels
    @ti.kernel
    def advance_serial(self, t_end: ti.f64, max_steps: ti.i32) -> ti.i32:
        """Up to ``max_steps`` step attempts (see _one_step) towards ``t_end`` in one launch,
        every loop serial."""
        done = 0
        ti.loop_config(serialize=True)
        for _ in range(max_steps):
            if self.fields.t[None] >= t_end:
                break
            self._one_step(t_end)
            done += 1
            if ti.static(self.ghosts.has_series):
                if self.fields.series_stall[None] != 0:
                    break
        return done

    @ti.kernel
    def step_parallel(self, t_end: ti.f64) -> ti.f64:
        """One step with parallel particle loops; returns the new time."""
        self._one_step(t_end)
        return self.fields.t[None]

    @ti.kernel
    def refresh_speed(self):
        """Recompute ``lambda_max`` after the state was set from outside."""
        self.reset_speed()

    @ti.func
    def reset_speed(self):
        """``refresh_speed``'s body (an ensemble calls it per member)."""
        fld = self.fields
        fld.lam[None] = ti.cast(0.0, self.real)
        fld.dt_retry[None] = 0.0
        fld.retries[None] = 0
        for i in range(self.count):
            ti.atomic_max(fld.lam[None], self.scheme.speed_at(i, fld.h[i], fld.hu[i], fld.Z[i]))

    @ti.kernel
    def save_state(self, h: ti.types.ndarray(), hu: ti.types.ndarray()):
        """``(h, hu)`` of particles ``-G .. n + G - 1`` into two device arrays (a run that
        may have to be redone: no host round trip)."""
        for i in range(-self.G, self.count + self.G):
            h[i + self.G] = self.fields.h[i]
            hu[i + self.G] = self.fields.hu[i]

    @ti.kernel
    def restore_state(self, h: ti.types.ndarray(), hu: ti.types.ndarray()):
        """The inverse of ``save_state``."""
        for i in range(-self.G, self.count + self.G):
            self.fields.h[i] = h[i + self.G]
            self.fields.hu[i] = hu[i + self.G]

    @ti.kernel
    def total_depth(self) -> ti.f64:
        """``sum_i h_i``: NaN or Inf if any particle is (a max-reduction would skip NaN)."""
        total = 0.0
        for i in range(self.count):
            total += ti.cast(self.fields.h[i], ti.f64)
        return total
