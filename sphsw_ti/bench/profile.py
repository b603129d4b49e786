"""Where a step of the default scheme spends its time, phase by phase.

    PYTHONPATH=. python tools/profile_step.py [n ...]        (default n = 1e3 1e4 1e6)

(``sphsw bench`` prints the same table.)
The scene is the bench's throughput scene (``scenes.throughput_simulation``: a wet dam
break over a bump with walls, so the bottom source runs) with the package defaults (order 2,
MUSCL–Hancock on this wet scene, HLL, MC, window assembly) and its automatic loop (serial
below ``runtime.crossover.serial_below()``).

The real stage fuses every phase into one pass with the states in registers; to split it, each
phase runs here as its own loop over the particles reading its inputs from scratch fields and
writing its outputs to scratch fields (``phase`` kernels), using the solver's own ``ti.func``s:

- ``state``: ``state_of`` (``u = hu/h``, ``X = h/H``, ``c = sqrt(g H)``) of every particle;
- ``slopes``: ``slopes_of`` (three limiter calls) from three states;
- ``predict``: MUSCL–Hancock's predictor (``StageUpdate.predict``; 0 for an SSP integrator);
- ``pair first order``: ``pair`` of the order-1 scheme (HLL, upwind X, tall-bottom bound);
- ``pair reconstruction``: the order-2 ``pair`` minus the order-1 one (MUSCL midpoint values,
  clipping, two more ``sqrt``);
- ``finish``: ``accumulate`` and ``rates`` (the source with the bounded X̄);
- ``update``: the stage update (blend, clip test) and the new wave speed;
- ``ghosts``: ``Ghosts.fill`` of one stage.

Per step each phase counts once per stage (one for MUSCL–Hancock, two for SSP-RK2). ``step`` is the solver's own step; ``host`` is
``Simulation.run`` minus the kernels it launches (the wet scene's host copy, the NaN pass,
Python). Serial sizes run the phase loops serialized with the repetitions inside one launch,
parallel sizes one launch per repetition, as the solver itself does.
"""
import dataclasses
import time

import numpy as np
import taichi as ti

from ..scheme import pair_scheme
from .scenes import throughput_simulation


@ti.data_oriented
class Phases:
    """The phase loops over one simulation's fields and pair scheme (the scheme's records,
    packed, in scratch fields between the phases)."""

    def __init__(self, sim):
        parts = sim.parts
        self.sim, self.fld, self.scheme, self.stepper = sim, parts.fields, parts.scheme, parts.stepper
        # the order-1 pair of the same scheme: "pair reconstruction" is the order-2 pair minus it
        self.scheme1 = pair_scheme(dataclasses.replace(sim.choices, order=1), self.fld)
        n, real = sim.n, self.fld.real
        sch = self.scheme
        self.n = n
        fb = ti.FieldsBuilder()        # freed by destroy() (plain fields never are)
        self.states = ti.Vector.field(sch.State.size, real)
        self.preds = ti.Vector.field(sch.State.size, real)
        self.slopes = ti.Vector.field(sch.Slopes.size, real)
        self.pairs = ti.Vector.field(sch.Pair.size, real)
        self.rates = ti.Vector.field(2, real)
        self.out_h, self.out_hu = ti.field(real), ti.field(real)
        for f in (self.states, self.preds, self.slopes, self.pairs, self.rates, self.out_h,
                  self.out_hu):
            fb.dense(ti.i, n + 2).place(f)
        self._tree = fb.finalize()
        self.serial = sim.loop == "serial"
        self.stages = len(self.stepper.stage_weights)
        self.weight = self.stepper.stage_weights[-1]      # the update phase's blend

    @ti.func
    def _phase(self, which: ti.template(), i):
        fld, sch = self.fld, self.scheme
        State = sch.State
        Slopes = sch.Slopes
        Pair = sch.Pair
        if ti.static(which == 0):
            self.states[i + 1] = State.pack(sch.state_of(fld.h[i], fld.hu[i], fld.Z[i]))
        elif ti.static(which == 1):
            self.slopes[i + 1] = Slopes.pack(sch.slopes_of(i, State.unpack(self.states[i]),
                                                           State.unpack(self.states[i + 1]),
                                                           State.unpack(self.states[i + 2])))
        elif ti.static(which == 2):
            self.pairs[i] = Pair.pack(self.scheme1.pair(
                1, i, State.unpack(self.states[i]), State.unpack(self.states[i + 1]),
                Slopes.unpack(self.slopes[i]), Slopes.unpack(self.slopes[i + 1])))
        elif ti.static(which == 3):
            self.pairs[i] = Pair.pack(sch.pair(
                1, i, State.unpack(self.states[i]), State.unpack(self.states[i + 1]),
                Slopes.unpack(self.slopes[i]), Slopes.unpack(self.slopes[i + 1])))
        elif ti.static(which == 4):
            sums = sch.accumulate(sch.start_sums(), self.fld.real(1.0),
                                  Pair.unpack(self.pairs[i + 1]), Pair.unpack(self.pairs[i]))
            r_h, r_hu = sch.rates(i, State.unpack(self.states[i + 1]), sums)
            self.rates[i + 1] = ti.Vector([r_h, r_hu])
        elif ti.static(which == 5):
            h_new, speed = self.stepper.update.apply(fld.h, fld.hu, self.out_h, self.out_hu,
                                                     self.weight, True, i, self.rates[i + 1][0],
                                                     self.rates[i + 1][1])
            ti.atomic_max(fld.lam[None], speed)
        elif ti.static(which == 7):
            self.preds[i + 1] = State.pack(self.stepper.update.predict(
                i, State.unpack(self.states[i + 1]), Slopes.unpack(self.slopes[i + 1]),
                ti.cast(0.01, self.fld.real)))

    @ti.kernel
    def serial_phase(self, which: ti.template(), reps: ti.i32):
        ti.loop_config(serialize=True)
        for _ in range(reps):
            if ti.static(which == 6):
                self.stepper.ghosts.fill(self.fld.h, self.fld.hu, 0.0)
            else:
                for i in range(self.n):
                    self._phase(which, i)

    @ti.kernel
    def parallel_phase(self, which: ti.template()):
        if ti.static(which == 6):
            self.stepper.ghosts.fill(self.fld.h, self.fld.hu, 0.0)
        else:
            for i in range(self.n):
                self._phase(which, i)

    def time(self, which, reps):
        """Seconds per call of phase ``which`` (a first round warms up, not counted)."""
        def run():
            if self.serial:
                self.serial_phase(which, reps)
            else:
                for _ in range(reps):
                    self.parallel_phase(which)
        run()
        return per_unit(run, reps)


def per_unit(run, units, rounds=3):
    """Median over ``rounds`` of the synced wall time of ``run()`` divided by its ``units``."""
    times = []
    for _ in range(rounds):
        ti.sync()
        t0 = time.perf_counter()
        run()
        ti.sync()
        times.append((time.perf_counter() - t0) / units)
    return float(np.median(times))


NAMES = ("state", "slopes", "pair first order", "pair reconstruction", "finish", "update",
         "ghosts", "predict")


def profile(n, steps=None, dtype="f64"):
    """``(loop, {phase: seconds per step})`` plus ``step`` (the solver's) and ``host``."""
    sim = throughput_simulation(n, dtype, "auto", scheme="default")
    steps = steps or int(max(20, min(4000, 3e7 / n / 4)))
    ph = Phases(sim)
    sim.run(1e9, max_steps=steps)            # compile, and a state in motion
    reps = steps
    per = {name: ph.stages * ph.time(k, reps) for k, name in enumerate(NAMES)}
    if not ph.scheme.predicted:
        per["predict"] = 0.0
    per["pair reconstruction"] -= per["pair first order"]
    stepper = ph.stepper
    # the solver's step alone (kernel calls only), then Simulation.run around it
    def kernels():
        if sim.loop == "serial":
            stepper.advance_serial(1e18, steps)
        else:
            for _ in range(steps):
                stepper.step_parallel(1e18)
    per["step"] = per_unit(kernels, steps)
    per["host"] = per_unit(lambda: sim.run(1e9, max_steps=steps), steps) - per["step"]
    ph._tree.destroy()
    return sim.loop, per


COLUMNS = ("n", "loop") + tuple(f"{c}_us" for c in NAMES + ("sum of phases", "step", "host"))


def profile_rows(sizes):
    """One row per ``n``: microseconds per step of each phase, their sum, the step, the host."""
    rows = []
    for n in sizes:
        loop, per = profile(n)
        per["sum of phases"] = sum(per[c] for c in NAMES)
        rows.append({"n": n, "loop": loop, **{f"{c}_us": 1e6 * v for c, v in per.items()}})
    return rows
