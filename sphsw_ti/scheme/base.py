"""The pair-scheme interface, and what the balances share (``docs/scheme.md`` §2,
``docs/architecture.md``).

A pair scheme says what one pair of particles contributes and what a particle's rates are
from the sums over its pairs; it knows nothing of fields, chunks or time steps (the assembly
visits the pairs, the stepper sequences the stages), so a reconstruction or a source term is
added in a scheme, as a ``ti.func``, and every assembly uses it. Each scheme declares four
named records (``records.Record``):

- ``State``: one particle, computed once per particle and stage (``state_of``);
- ``Slopes``: order 2's limited slopes of a particle's stencil (``slopes_of``), with a member
  ``dry``, 1 where the stencil holds a (nearly) dry particle (no reconstruction there);
- ``Pair``: what the pair ``(L, L + k)`` contributes (``pair``), with a member ``mass``, the
  pair's mass flux, which the open ends book;
- ``Sums``: a particle's sums over its pairs (``start_sums``, ``accumulate``), which ``rates``
  turns into ``(dh/dt, dhu/dt)``.

MUSCL–Hancock's predictor (``predict``) moves a particle's state to ``t + dt/2`` from its
slopes; ``with_depth`` rebuilds a state after the sources changed its depth and discharge.

A scheme is built from the solver's compile-time choices (``choices``: ``Choices`` of ``run/solver.py``,
read as it is, never copied field by field) and the scene's fields, whose ``shore_depth`` and
``dry_eps2`` it reads as data (``SceneValue``), so scenes that differ in them share kernels.
"""
import numpy as np
import taichi as ti

from ..runtime.fields import SceneValue

# what PairScheme.moving_bore takes for a moving bore (order 2's bore_limiter acts there)
BORE_JUMP = 0.1           # |h2 - h0| above this fraction of min h: steep
BORE_SURFACE = 0.5        # |H2 - H0| above this fraction of |h2 - h0|: the surface jumps, not the bed
BORE_WET = 0.1            # min h above this fraction of max h: wet on both sides, not a shoreline
BORE_DEPTH = 1e3          # min h above this many shore depths (1e-3 of the deepest initial water)
BORE_COMPRESSION = 0.5    # u0 - u2 above this fraction of a bore's velocity jump
BORE_SPEED = 0.25         # |dq / dh| above this fraction of sqrt(g h): not a stationary jump


def depth_thresholds(h_scale: float, real) -> dict:
    """A scene's depth thresholds from its deepest initial water ``h_scale``: ``shore_depth
    = 1e-6 h_scale`` (at or below it a particle counts as nearly dry for order 2 and ``wet``)
    and ``dry_eps2 = (1e-10 h_scale)^2`` in f64, ``(1e-5 h_scale)^2`` in f32 (below it ``u``
    is desingularized)."""
    f64 = real == ti.f64
    return {"shore_depth": 1e-6 * h_scale,
            "dry_eps2": (1e-10 * h_scale) ** 2 if f64 else (1e-5 * h_scale) ** 2}


@ti.data_oriented
class PairScheme:
    """What the balances share: the compile-time choices, the depth thresholds, a particle's
    velocity, wave speed and fraction, the moving-bore test, and the pointwise source hook."""

    shore_depth = SceneValue()
    dry_eps2 = SceneValue()
    # whether continued open-end ghosts are placed on a steady state the end lies on
    # (``steady_ghost``; the auto balance, which keeps such states exactly)
    steady_ghosts = False

    def __init__(self, choices, fields):
        self.scene = fields
        self.real = real = fields.real
        self.g_value = float(choices.g)
        self.flux = choices.flux_impl
        self.limiter = choices.limiter_impl
        self.order = int(choices.order)
        self.flat, self.wet = bool(choices.flat), bool(choices.wet)
        # particles anywhere (discretization/particles.py): slopes per unit length over the
        # actual spacings, the pair midpoint at half the pair's distance, rates over omega_i
        self.irregular = bool(choices.irregular)
        self.predicted = bool(choices.predicted) and self.order == 2     # MUSCL–Hancock
        # order 2: the limiter where three particles straddle a moving bore (moving_bore)
        self.bore_limiter = choices.bore_limiter_impl
        self.limits_bores = self.bore_limiter is not None and self.order == 2
        self.source = choices.source
        self.has_source = choices.source is not None
        eps = float(np.finfo(np.float64 if real == ti.f64 else np.float32).eps)
        self.eps = eps
        # a predicted update rejects an attempt whose depth falls below -negative_ratio *
        # shore_depth (= -64 eps h_scale); shallower negatives are round-off, clipped
        self.negative_ratio = 64.0 * eps / 1e-6

    # ------------------------------------------------------------ the particles' geometry
    @ti.func
    def spacings(self, m):
        """``(1 / (x_m - x_{m-1}), 1 / (x_{m+1} - x_m))`` on irregular particles: what turns
        a particle's backward and forward differences into slopes per unit length (unused on
        the lattice, whose slopes are per spacing)."""
        out = ti.Vector([1.0, 1.0], dt=self.real)
        if ti.static(self.irregular):
            x0, x1, x2 = self.scene.x[m - 1], self.scene.x[m], self.scene.x[m + 1]
            out = ti.Vector([1.0 / (x1 - x0), 1.0 / (x2 - x1)], dt=self.real)
        return out

    @ti.func
    def differences(self, a0, a1, a2, geo):
        """The forward and backward differences ``(a2 - a1, a1 - a0)`` of three consecutive
        values, per unit length on irregular particles (``geo``: ``spacings``)."""
        fwd = a2 - a1
        bwd = a1 - a0
        if ti.static(self.irregular):
            fwd = fwd * geo[1]
            bwd = bwd * geo[0]
        return fwd, bwd

    @ti.func
    def slope(self, limit: ti.template(), a0, a1, a2, geo):
        """The ``limit``-ed slope of three consecutive values (``differences``)."""
        fwd, bwd = self.differences(a0, a1, a2, geo)
        return limit(fwd, bwd)

    @ti.func
    def pair_half(self, k: ti.template(), L):
        """How far a member's slope reaches to the pair midpoint: ``k / 2`` spacings on the
        lattice, ``(x_{L+k} - x_L) / 2`` on irregular particles."""
        out = ti.cast(0.5 * k, self.real)
        if ti.static(self.irregular):
            out = ti.cast(0.5 * (self.scene.x[L + k] - self.scene.x[L]), self.real)
        return out

    @ti.func
    def speed_at(self, m, h, hu, Z):
        """``wave_speed`` as the step bound reads it at particle ``m``: times the largest
        ``1 / omega_j`` within the reach on irregular particles (``speed_scale``)."""
        speed = self.wave_speed(h, hu, Z)
        if ti.static(self.irregular):
            speed = speed * self.scene.speed_scale[m]
        return speed

    # ------------------------------------------------------------ one particle
    @ti.func
    def velocity(self, h, hu):
        """``u = hu / h``, desingularized on thin films as ``2 h hu / (h^2 + max(h^2, eps^2))``."""
        u = ti.cast(0.0, self.real)
        if ti.static(self.wet):
            u = hu / h
        elif h * h >= self.dry_eps2:
            u = hu / h
        elif h > 0.0:
            u = 2 * h * hu / (h * h + self.real(self.dry_eps2))
        return u

    @ti.func
    def wave_speed(self, h, hu, Z):
        """``|u| + sqrt(g (h + Z))``: the flat system's fastest wave at one particle."""
        return ti.abs(self.velocity(h, hu)) + ti.sqrt(self.real(self.g_value) * (h + Z))

    @ti.func
    def fraction(self, h, H):
        """Water fraction ``X = h / H``; 1 where ``H = 0`` (dry at the lowest point, so ``Z = 0``)."""
        X = ti.cast(1.0, self.real)
        if ti.static(self.wet):
            X = h / H
        elif H > 0.0:
            X = h / H
        return X

    @ti.func
    def near_dry(self, h0, h1, h2):
        """1 where one of three consecutive particles is at most the shore depth (no slopes)."""
        near = ti.cast(0.0, self.real)
        if ti.static(not self.wet):
            if ti.min(h0, h1, h2) <= self.real(self.shore_depth):
                near = self.real(1.0)
        return near

    @ti.func
    def moving_bore(self, st0, st1, st2):
        """Whether three consecutive states straddle a moving bore, where the compressive
        ``limiter`` (MC) leaves a post-shock oscillation that does not shrink with n and
        ``bore_limiter`` replaces it for every reconstructed variable of the balance
        (docs/fully_well_balanced.md §8). All of:

        - steep and wet on both sides: ``|h2 - h0| > BORE_JUMP min h``, ``min h > BORE_WET max h``
          and ``min h > BORE_DEPTH shore_depth`` (not a shoreline, not a film);
        - a jump of the surface: ``|H2 - H0| > BORE_SURFACE |h2 - h0|``, not of the bed under
          a smooth surface (the wedge of water at a shoreline on a slope, the flow over a
          steep bed; on a flat bed ``H2 - H0 = h2 - h0``);
        - compressive: ``u0 - u2 > BORE_COMPRESSION |h2 - h0| sqrt(g (h0 + h2) / (2 h0 h2))``, a
          fraction of the velocity jump of a bore between ``h0`` and ``h2`` (Rankine–Hugoniot);
        - moving: ``|q2 - q0| > BORE_SPEED |h2 - h0| sqrt(g (h0 + h2) / 2)``, the jump's speed
          ``dq / dh`` a fraction of the wave speed.

        Every steady state fails the last (``q0 = q2``; a stationary jump is placed better by
        the limiter), the lake at rest the compression (``u = 0``), and a smooth wave the first
        unless it steepens to ``BORE_JUMP`` of the depth over two particle spacings. Issue 22:
        without the surface test the particles next to a receding shoreline on a slope (a depth
        wedge 0.11, 0.27, 0.44 whose thin edge runs faster, u 5.4, 3.7, 3.7: sampson's bowl)
        passed as a bore."""
        g = self.real(self.g_value)
        h0, h1, h2 = st0.h, st1.h, st2.h
        h_min = ti.min(h0, h1, h2)
        dh = ti.abs(h2 - h0)
        out = False
        if (dh > BORE_JUMP * h_min and h_min > BORE_WET * ti.max(h0, h1, h2)
                and h_min > BORE_DEPTH * self.real(self.shore_depth)
                and ti.abs(st2.H - st0.H) > BORE_SURFACE * dh):
            jump_u = dh * ti.sqrt(g * (h0 + h2) / (2.0 * h0 * h2))
            jump_q = ti.abs(h2 * st2.u - h0 * st0.u)
            out = (st0.u - st2.u > BORE_COMPRESSION * jump_u
                   and jump_q > BORE_SPEED * dh * ti.sqrt(0.5 * g * (h0 + h2)))
        return out

    # ------------------------------------------------------------ a particle's rates
    @ti.func
    def rates(self, i, state, sums):
        """``(dh/dt, dhu/dt)`` at particle ``i`` from its pair sums (``balance_rates``; over
        ``omega_i`` on irregular particles, whose ``c_k`` are per unit spacing), plus
        the pointwise ``source`` hook, a ``ti.func (i, h, u, H) -> (dh/dt, dhu/dt)``."""
        rate_h, rate_hu = self.balance_rates(state, sums)
        if ti.static(self.irregular):            # A[f]_i = (1/omega_i) sum_k c_k (...)
            w = self.scene.weight[i]
            rate_h = rate_h / w
            rate_hu = rate_hu / w
        if ti.static(self.has_source):
            extra_h, extra_hu = self.source(i, state.h, state.u, state.H)
            rate_h += extra_h
            rate_hu += extra_hu
        return rate_h, rate_hu
