"""The pair operator: what one pair of particles contributes, and a particle's rates from the
sums over its pairs (``docs/scheme.md`` §2, ``docs/scheme_notes.md``).

For a pair ``(L, R)``, ``x_L < x_R``, ``R = L + k``, with free surfaces ``H = h + Z`` and
fractions ``X = h / H``, a two-point flux ``F`` of the flat system gives ``(F^H, F^Hu)``; the
upwind side of ``F^H`` gives ``X_LR`` and ``H_LR``. With the lattice pair coefficients ``c_k``
(``smoothing.py``) and ``A[f]_i = sum_k c_k (f_{i,i+k} - f_{i-k,i})`` the rates are

    dh_i/dt  = - A[X F^H]_i
    dhu_i/dt = - A[X F^Hu]_i + s_i
    s_i   = g/2 (A[X H^2 (1-X)] + H_i^2 A[X^2]) - g Xbar_i H_i (A[H (1-X)] + H_i A[X - 1])
    Xbar_i = A[X^2]_i / (2 A[X - 1]_i)     (clipped to the range of X around i)

``pair`` returns the six pair values summed by ``A``; ``finish`` turns the sums into rates. The
poster's third source term carries ``sum_j omega_j W'_ij``, exactly zero on the lattice with
ghosts, so it is not computed. The sweeps (``sweep.py``) decide how pairs are visited; nothing
here knows about fields, chunks or time steps, so a reconstruction or a source term is added
here, as a ``ti.func``, and both sweeps use it.

Compile-time choices (``ti.static``): ``flat`` (Z constant: no source, X = 1), ``wet`` (no
dry particle can occur: no wet/dry guards), ``banks`` (dry banks at shorelines), ``order``
(2: MUSCL along the pair), the flux, the limiter, the limiter at moving bores
(``bore_limiter``, ``_moving_bore``; ``None`` compiles the test away) and an optional pointwise
``source`` hook, a
``ti.func (i, h, u, H) -> (dh/dt, dhu/dt)`` added to the rates of particle ``i``.
"""

import numpy as np
import taichi as ti

from . import limiters

# components of a particle state vector
H_DEPTH, H_SURFACE, VELOCITY, FRACTION, CELERITY = range(5)
STATE_SIZE = 5
PAIR_SIZE = 6        # (X F^H, X F^Hu, X H^2 (1 - X), H (1 - X), X^2, X - 1)
SLOPE_SIZE = 4       # limited slopes of (H, u, X), and 1 where the stencil is (nearly) dry
# Bound of a pair's fraction over tall bottoms (pair()): inactive unless the bottom rises by
# more than a third of the upwind depth across the pair;
# None turns it off (the scheme before, for comparisons). Read when a solver is built.
X_RATIO = 1.5
# what PairOperator._moving_bore takes for a moving bore (order 2's bore_limiter acts there)
BORE_JUMP = 0.1           # |h2 - h0| above this fraction of min h: steep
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


class SceneValue:
    """A value a scene's data sets, not a compile-time choice: with a ``scene`` (the lattice)
    it is read from the scene's field of the same name, so scenes that differ in it share
    their compiled kernels; without one it is the number it was set to."""

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        scene = obj.__dict__.get("scene")
        if scene is None:
            return obj.__dict__[self.name]
        field = getattr(scene, self.name)
        if ti.lang.impl.inside_kernel():
            return ti.lang.impl.subscript(None, field, None)
        return float(field[None])

    def __set__(self, obj, value):
        obj.__dict__[self.name] = value


@ti.data_oriented
class PairOperator:
    """The scheme's pointwise and pair terms for one scene's compile-time options.

    ``scene``: the lattice whose ``shore_depth`` and ``dry_eps2`` fields hold the depth
    thresholds (``depth_thresholds``); without it they are compiled in from ``h_scale``."""

    shore_depth = SceneValue()
    dry_eps2 = SceneValue()

    def __init__(self, *, real, g, flux, limiter, order, flat, wet, banks, abs_sum, h_scale=1.0,
                 source=None, x_ratio=X_RATIO, balance="rest", scene=None, predicted=False,
                 bore_limiter=None):
        self.scene = scene
        self.real = real
        self.g_value = float(g)
        self.flux = flux
        self.limiter = limiter
        self.order = int(order)
        self.flat, self.wet = bool(flat), bool(wet)
        self.banks = bool(banks) and not self.flat and not self.wet   # shorelines can occur
        self.source = source
        self.has_source = source is not None
        # balance="moving": the fully well-balanced hydrodynamic reconstruction (_pair_moving);
        # on a flat bottom it is the rest scheme's flat path, so it is compiled in only with Z
        self.moving = balance == "moving" and not self.flat
        self.predicted = bool(predicted) and self.order == 2     # MUSCL–Hancock (predict)
        # order 2: the limiter where three particles straddle a moving bore (_moving_bore)
        self.bore_limiter = bore_limiter
        self.limits_bores = bore_limiter is not None and self.order == 2
        self.x_cap = x_ratio is not None
        self.x_ratio = float(x_ratio) if self.x_cap else 0.0
        f64 = real == ti.f64
        eps = float(np.finfo(np.float64 if f64 else np.float32).eps)
        # Xbar is a ratio of two sums; below this its denominator is round-off (scheme_notes §1)
        self.xbar_tol = 64.0 * eps * abs_sum
        if scene is None:
            for name, value in depth_thresholds(h_scale, real).items():
                setattr(self, name, value)
        # balance="moving": Newton on the Bernoulli relation stops below this relative step
        self.newton_tol = 4.0 * eps
        # a predicted update rejects an attempt whose depth falls below -negative_ratio *
        # shore_depth (= -64 eps h_scale); shallower negatives are round-off, clipped
        self.negative_ratio = 64.0 * eps / 1e-6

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
    def state_of(self, h, hu, Z):
        """``(h, H, u, X, c)`` of one particle, ``c = sqrt(g H)`` (computed once per particle,
        not once per pair)."""
        H = h + Z
        X = ti.cast(1.0, self.real)
        if ti.static(self.moving):
            X = Z                       # balance="moving" needs Z itself, not X (_pair_moving)
        elif ti.static(not self.flat):
            X = self.fraction(h, H)
        c = ti.sqrt(self.real(self.g_value) * H)
        return ti.Vector([h, H, self.velocity(h, hu), X, c], dt=self.real)

    @ti.func
    def slope_of(self, st0, st1, st2):
        """Order 2: limited slopes of ``(H, u, X)`` at the middle of three consecutive particle
        states, and ``1`` in the last slot if the stencil holds a (nearly) dry particle."""
        out = ti.Vector.zero(self.real, SLOPE_SIZE)
        if ti.static(self.order == 2 and self.moving):
            out = self._slope_moving(st0, st1, st2)
        elif ti.static(self.order == 2):
            limit = ti.static(self.limiter)
            near = ti.cast(0.0, self.real)
            if ti.static(not self.wet):
                if ti.min(st0[0], st1[0], st2[0]) <= self.real(self.shore_depth):
                    near = self.real(1.0)
            out = ti.Vector([limit(st2[1] - st1[1], st1[1] - st0[1]),
                             limit(st2[2] - st1[2], st1[2] - st0[2]),
                             limit(st2[3] - st1[3], st1[3] - st0[3]), near], dt=self.real)
            if ti.static(self.limits_bores):
                bore = ti.static(self.bore_limiter)
                if self._moving_bore(st0, st1, st2):
                    out[0] = bore(st2[1] - st1[1], st1[1] - st0[1])
                    out[1] = bore(st2[2] - st1[2], st1[2] - st0[2])
        return out

    @ti.func
    def _moving_bore(self, st0, st1, st2):
        """Whether three consecutive states straddle a moving bore, where the compressive
        ``limiter`` (MC) leaves a post-shock oscillation that does not shrink with n and
        ``bore_limiter`` replaces it (docs/fully_well_balanced.md §8). All of:

        - steep and wet on both sides: ``|h2 - h0| > BORE_JUMP min h``, ``min h > BORE_WET max h``
          and ``min h > BORE_DEPTH shore_depth`` (not a shoreline, not a film);
        - compressive: ``u0 - u2 > BORE_COMPRESSION |h2 - h0| sqrt(g (h0 + h2) / (2 h0 h2))``, a
          fraction of the velocity jump of a bore between ``h0`` and ``h2`` (Rankine–Hugoniot);
        - moving: ``|q2 - q0| > BORE_SPEED |h2 - h0| sqrt(g (h0 + h2) / 2)``, the jump's speed
          ``dq / dh`` a fraction of the wave speed.

        Every steady state fails the last (``q0 = q2``; a stationary jump is placed better by
        the limiter), the lake at rest the compression (``u = 0``), and a smooth wave the first
        unless it steepens to ``BORE_JUMP`` of the depth over two particle spacings."""
        g = self.real(self.g_value)
        h0, h1, h2 = st0[0], st1[0], st2[0]
        h_min = ti.min(h0, h1, h2)
        dh = ti.abs(h2 - h0)
        out = False
        if (dh > BORE_JUMP * h_min and h_min > BORE_WET * ti.max(h0, h1, h2)
                and h_min > BORE_DEPTH * self.real(self.shore_depth)):
            jump_u = dh * ti.sqrt(g * (h0 + h2) / (2.0 * h0 * h2))
            jump_q = ti.abs(h2 * st2[2] - h0 * st0[2])
            out = (st0[2] - st2[2] > BORE_COMPRESSION * jump_u
                   and jump_q > BORE_SPEED * dh * ti.sqrt(0.5 * g * (h0 + h2)))
        return out

    @ti.func
    def predict(self, state, slope, f):
        """MUSCL–Hancock's predictor: the particle ``state`` at ``t + dt/2`` from its limited
        slopes (per particle spacing), ``f = dt / (2 dx)``, by the quasi-linear form of the
        shallow-water equations (van Leer 1984; Toro 2009, §14.4):

        - ``balance="rest"``, slopes of ``(H, u, X)``: ``H_t = -(u h_x + h u_x)`` with
          ``h_x = X H_x + H X_x``, ``u_t = -(u u_x + g H_x)``; ``X = h / H`` after.
        - ``balance="moving"``, slopes of ``(q, E, Z)``: ``h_t = -q_x``,
          ``q_t = -u q_x - g h E_x`` (zero on a steady state: ``q_x = E_x = 0``).

        The lake at rest (``H_x = u = u_x = 0``) and a steady state are
        kept exactly. The state itself where its stencil is (nearly) dry, where ``f = 0`` (a
        redone attempt) or where the predicted depth would not be positive."""
        out = state
        if ti.static(self.predicted):
            if slope[3] == 0.0 and f != 0.0:
                g = self.real(self.g_value)
                h, H, u = state[0], state[1], state[2]
                u_new = u
                dh = ti.cast(0.0, self.real)
                if ti.static(self.moving):
                    q = h * u
                    h_new = h - f * slope[0]
                    q_new = q - f * (u * slope[0] + g * h * slope[1])
                    if h_new > 0.0:
                        u_new = q_new / h_new
                    dh = h_new - h
                else:
                    X = state[3]
                    h_x = X * slope[0] + H * slope[2]
                    H_new = H - f * (u * h_x + h * slope[1])
                    u_new = u - f * (u * slope[1] + g * slope[0])
                    dh = H_new - H
                h_new = h + dh
                if h_new > 0.0:
                    H_new = H + dh                   # H itself where h is unchanged
                    X_new = state[3]                 # moving: Z; flat: 1
                    if ti.static(not self.moving and not self.flat):
                        X_new = self.fraction(h_new, H_new)
                    out = ti.Vector([h_new, H_new, u_new, X_new,
                                     ti.sqrt(g * H_new)], dt=self.real)
        return out

    # ------------------------------------------------------------ one pair
    @ti.func
    def pair(self, k: ti.template(), state_L, state_R, slope_L, slope_R):
        """The pair's values summed by ``A`` (``combine``): ``_pair_rest`` (the poster's
        scheme, ``balance="rest"``) or ``_pair_moving`` (``balance="moving"``)."""
        out = ti.Vector.zero(self.real, PAIR_SIZE)
        if ti.static(self.moving):
            out = self._pair_moving(k, state_L, state_R, slope_L, slope_R)
        else:
            out = self._pair_rest(k, state_L, state_R, slope_L, slope_R)
        return out

    @ti.func
    def combine(self, right, left):
        """What the pair coefficient ``c_k`` multiplies at particle ``i`` from its right pair
        ``(i, i + k)`` and its left pair ``(i - k, i)``: their difference (the pair values are
        the same for both members), or with ``balance="moving"`` the mass flux difference and
        the momentum contribution of ``i`` as the left member of one and the right of the other."""
        out = right - left
        if ti.static(self.moving):
            out = ti.Vector([right[0] - left[0], right[1] - left[2], 0.0, 0.0, 0.0, 0.0],
                            dt=self.real)
        return out

    # ------------------------------------------------------------ balance="moving"
    @ti.func
    def _depth(self, k, e, x0, sub):
        """Root ``x`` of ``x + k / x^2 = e`` (``k = q^2 / 2g > 0``) on the subcritical
        (``sub = 1``: ``x > h_c``) or supercritical branch, by Newton from ``x0`` on that branch;
        the caller checks that a root exists (``e > 1.5 h_c``). Subcritical: ``phi(x) = x + k/x^2``
        is convex and increasing above ``h_c``; supercritical: in ``s = 1/x^2``,
        ``phi = s^(-1/2) + k s`` is convex and increasing below ``h_c``. Either way Newton steps
        past the root at most once, then decrease monotonically to it without leaving the branch.
        Stops at a relative step of ``4 eps``, 60 iterations at most."""
        x = x0
        if sub == 1:
            it = 0
            while it < 60:
                step = (x + k / (x * x) - e) / (1.0 - 2.0 * k / (x * x * x))
                x -= step
                it += 1
                if ti.abs(step) <= self.real(self.newton_tol) * x:
                    break
        else:
            s = 1.0 / (x0 * x0)
            it = 0
            while it < 60:
                r = 1.0 / ti.sqrt(s)
                step = (r + k * s - e) / (k - 0.5 * r * r * r)
                s -= step
                it += 1
                if ti.abs(step) <= self.real(self.newton_tol) * s:
                    break
            x = 1.0 / ti.sqrt(s)
        return x

    @ti.func
    def _head(self, h, q, dz):
        """``(e, k, ok)`` of the state ``(h, q)`` moved by ``dz`` along its steady state:
        ``k = q^2 / 2g``, ``e = h + k / h^2 - dz`` (its specific head above the new bottom) and
        ``ok = 1`` where a state of that head exists there (``k = 0``, or ``e > 1.5 h_c``, i.e.
        ``4 e^3 > 27 k``: no cube root)."""
        k = 0.5 * q * q / self.real(self.g_value)
        e = (h + k / (h * h)) - dz              # h + k/h^2: as _extrapolate writes it
        ok = 0
        if k == 0.0 or (e > 0.0 and 4.0 * e * e * e > 27.0 * k):
            ok = 1
        return e, k, ok

    @ti.func
    def _carry(self, h, q, dz, sub):
        """``(x, ok)``: the depth ``x`` of the state ``(h, q)`` carried by ``dz`` (up if
        ``dz > 0``) along its own steady state (``q`` and the head ``h + q^2/(2 g h^2) + Z``
        kept), on its branch; ``h`` for ``dz = 0``; ``q = 0``: ``max(h - dz, 0)``
        (hydrostatic). ``ok = 0`` where the head does not reach (``_head``; only going up): no
        steady state through ``(h, q)`` exists at that bottom, and ``x = h`` (not to be used)."""
        x = h
        ok = 1
        if dz != 0.0:
            e, k, ok = self._head(h, q, dz)
            if ok == 1:
                if k == 0.0:
                    x = ti.max(e, 0.0)
                else:
                    x = self._depth(k, e, h, sub)
        return x, ok

    @ti.func
    def _energy_fix(self, h, q, h_s, u_s, F_h, F_q):
        """The momentum term that gives a member ``U = (h, q)`` carried along its steady state to
        ``U* = (h_s, q)`` the energy exchange of the hydrostatic reconstruction
        (docs/fully_well_balanced.md §2c): ``delta = r ((F^q - f^q(U*)) - (u + u*) (F^h - q))``,
        ``r = h / h* - 1 = (u* - u) / u``, so that ``v(U) . (F^h, Phi) = v*(U*) . F + psi(U) -
        psi(U*)`` with the entropy variables ``v = (g (h + Z) - u^2 / 2, u)``, ``psi = g h q / 2``.
        Zero on a steady state (``F = f(U*)``), and where the member was not carried or ``q = 0``
        (``u = u* = 0``: its momentum does not enter the energy)."""
        out = ti.cast(0.0, self.real)
        if h_s != h and q != 0.0 and h_s > 0.0:
            out = (h / h_s - 1.0) * ((F_q - self._momentum(h_s, q)) - (q / h + u_s) * (F_h - q))
        return out

    @ti.func
    def _momentum(self, h, q):
        """``f^q = q^2 / h + g h^2 / 2`` (0 for ``h = 0``)."""
        f = ti.cast(0.0, self.real)
        if h > 0.0:
            f = q * q / h + 0.5 * self.real(self.g_value) * h * h
        return f

    @ti.func
    def _slope_moving(self, st0, st1, st2):
        """Order 2, ``balance="moving"``: limited slopes of the steady-state variables ``q = h u``
        and the head ``E = h + q^2 / (2 g h^2) + Z``, and of ``Z``, at the middle of three
        consecutive states; ``1`` in the last slot if one of them is (nearly) dry (no slopes)."""
        g = self.real(self.g_value)
        limit = ti.static(self.limiter)
        out = ti.Vector.zero(self.real, SLOPE_SIZE)
        if ti.min(st0[0], st1[0], st2[0]) <= self.real(self.shore_depth):
            out[3] = 1.0
        else:
            q0, q1, q2 = st0[0] * st0[2], st1[0] * st1[2], st2[0] * st2[2]
            E0 = st0[0] + q0 * q0 / (2.0 * g * st0[0] * st0[0]) + st0[3]
            E1 = st1[0] + q1 * q1 / (2.0 * g * st1[0] * st1[0]) + st1[3]
            E2 = st2[0] + q2 * q2 / (2.0 * g * st2[0] * st2[0]) + st2[3]
            out = ti.Vector([limit(q2 - q1, q1 - q0), limit(E2 - E1, E1 - E0),
                             limit(st2[3] - st1[3], st1[3] - st0[3]), 0.0], dt=self.real)
            if ti.static(self.limits_bores):
                bore = ti.static(self.bore_limiter)
                if self._moving_bore(st0, st1, st2):
                    out[0] = bore(q2 - q1, q1 - q0)
                    out[1] = bore(E2 - E1, E1 - E0)
        return out

    @ti.func
    def _extrapolate(self, state, slope, other, half, sub):
        """Order 2, ``balance="moving"``: a wet member's state at the pair midpoint from its
        limited slopes of ``(q, E, Z)`` (``half = +-k/2``), each kept between the two members'
        values -> ``(h~, q~, Z~, s)``. ``U^``: the member carried along its own steady state to
        ``Z~`` (``_carry``; ``U`` where ``Z~ = Z``); ``h~ = h^ + (dE - q dq/(g h^2))/(1 - Fr^2)``
        at ``U^``, the Bernoulli relation linearized (no solve; exactly ``U^`` where ``dq = dE = 0``,
        as on a steady state). ``s = f^q(U) - f^q(U^)``: the quadrature of ``-g h Z_x`` over the
        half pair that is exact on steady states. (A linearization of ``s`` itself was 1.46x worse
        on the step dam break at n = 3200: it adds a momentum source of the order of the jump
        cubed at a shock.) The member's own values and ``s = 0`` where it is near a dry
        particle, where ``U^`` does not exist, where ``|1 - Fr^2| < 0.1`` at ``U^``, where ``h~``
        leaves the member's branch, or where ``h~ > 2 h`` (which keeps the positivity bound of
        order 2)."""
        g = self.real(self.g_value)
        h, Z = state[0], state[3]
        q = h * state[2]
        ht, qt, Zt = h, q, Z
        src = ti.cast(0.0, self.real)
        if ti.static(self.order == 2):
            if slope[3] == 0.0:
                q_o = other[0] * other[2]
                qx = limiters.between(q + half * slope[0], q, q_o)
                Zx = limiters.between(Z + half * slope[2], Z, other[3])
                k = 0.5 * q * q / g
                e = h + k / (h * h)
                E = e + Z
                E_o = other[0] + (0.5 * q_o * q_o / g) / (other[0] * other[0]) + other[3]
                dE = limiters.between(E + half * slope[1], E, E_o) - E
                # U^: U carried along its own steady state to Z~ (where that head reaches Z~)
                h_hat, ok = self._carry(h, q, Zx - Z, sub)
                # U~ from U^ by the Bernoulli relation linearized at U^ (Z~ fixed):
                # dh = (dE - q dq / (g h^2)) / (1 - Fr^2); exactly U^ where dE = 0 and q~ = q
                hx = h_hat
                if ok == 1 and h_hat > 0.0 and (dE != 0.0 or qx != q):
                    fr2 = q * q / (g * h_hat * h_hat * h_hat)
                    ok = 0
                    if ti.abs(1.0 - fr2) >= 0.1:
                        hx = h_hat + (dE - q * (qx - q) / (g * h_hat * h_hat)) / (1.0 - fr2)
                        if hx > 0.0 and (g * hx * hx * hx > qx * qx) == (sub == 1):
                            ok = 1
                if ok == 1 and hx > 0.0 and hx <= 2.0 * h:
                    ht, qt, Zt = hx, qx, Zx
                    if Zx != Z:
                        src = self._momentum(h, q) - self._momentum(h_hat, q)
        return ht, qt, Zt, src

    @ti.func
    def _pair_moving(self, k: ti.template(), state_L, state_R, slope_L, slope_R):
        """``(F^h, Phi_L, Phi_R, 0, 0, 0)`` of the pair: the mass flux and the momentum
        contributions to its left and right members (docs/fully_well_balanced.md).

        Both members wet, in one regime, and the head of the member on the lower bottom
        reaching the higher bottom (a steady state through the pair exists): subcritical, the
        one on the lower bottom is carried up to the higher bottom along its own steady state
        (``_carry``); supercritical, the one on the higher bottom is carried down. Either way
        the reconstructed depths ``h*`` are at most ``h``, the discharges are kept and
        ``Phi_M = F^q(U*_L, U*_R) + f^q(U_M) - f^q(U*_M) + delta_M``, ``delta_M`` the carried
        member's energy term (``_energy_fix``: the pair then dissipates energy as the
        hydrostatic reconstruction does): two states on one steady state reconstruct to one
        state, so ``F = f(U*)``, ``delta = 0`` and ``Phi_M = f^q(U_M)``, and the pair sums of
        every particle cancel. Order 2 first moves each member to the pair midpoint in
        ``(q, E, Z)`` (``_extrapolate``, which is the identity on a steady state) and adds the
        source of that move. Otherwise (a dry or thin member, mixed regimes, the sonic point, a
        head that does not reach) the hydrostatic reconstruction of Audusse et al. at first
        order on the members' own states: ``h* = max(0, H - max Z)``, ``u* = u`` and
        ``Phi_M = F^q + g (h_M^2 - h*_M^2) / 2``, which keeps the lake at rest with wet and dry
        areas and ``h >= 0`` and satisfies a semi-discrete energy inequality.
        """
        g = self.real(self.g_value)
        h_L, H_L, u_L, Z_L = state_L[0], state_L[1], state_L[2], state_L[3]
        h_R, H_R, u_R, Z_R = state_R[0], state_R[1], state_R[2], state_R[3]
        hs_L, hs_R, us_L, us_R = h_L, h_R, u_L, u_R
        ht_L, ht_R, qt_L, qt_R = h_L, h_R, h_L * u_L, h_R * u_R
        corr_L = ti.cast(0.0, self.real)
        corr_R = ti.cast(0.0, self.real)
        wb = 0
        sub = 0
        both_wet = True
        if ti.static(not self.wet):
            both_wet = h_L > self.real(self.shore_depth) and h_R > self.real(self.shore_depth)
        if both_wet:
            q_L, q_R = h_L * u_L, h_R * u_R
            gh3_L = g * h_L * h_L * h_L
            gh3_R = g * h_R * h_R * h_R
            if q_L * q_L < gh3_L and q_R * q_R < gh3_R:
                wb, sub = 1, 1                       # both subcritical: up to max Z
            elif q_L * q_L > gh3_L and q_R * q_R > gh3_R:
                wb, sub = 1, 0                       # both supercritical: down to min Z
            if wb == 1:
                half = ti.static(0.5 * k)
                ht_L, qt_L, Zt_L, src_L = self._extrapolate(state_L, slope_L, state_R, half, sub)
                ht_R, qt_R, Zt_R, src_R = self._extrapolate(state_R, slope_R, state_L, -half, sub)
                hs_L, hs_R = ht_L, ht_R
                ok = 1
                if Zt_L != Zt_R:
                    if (Zt_L < Zt_R) == (sub == 1):
                        hs_L, ok = self._carry(ht_L, qt_L, Zt_R - Zt_L, sub)
                        if 2.0 * hs_L < ht_L and qt_L != 0.0:
                            ok = 0      # halved: r = h/h* - 1 > 1 in _energy_fix (docs §8)
                    else:
                        hs_R, ok = self._carry(ht_R, qt_R, Zt_L - Zt_R, sub)
                        if 2.0 * hs_R < ht_R and qt_R != 0.0:
                            ok = 0
                    if sub == 0 and ok == 1:
                        # supercritical: the higher member always carries down, but the steady
                        # state exists through the pair only where the lower one's head also
                        # reaches the higher bottom
                        if Zt_L < Zt_R:
                            _, _, ok = self._head(ht_L, qt_L, Zt_R - Zt_L)
                        else:
                            _, _, ok = self._head(ht_R, qt_R, Zt_L - Zt_R)
                if ok == 0:
                    wb = 0          # no steady state through the pair: hydrostatic, dissipative
                else:
                    us_L, us_R = 0.0, 0.0
                    if hs_L > 0.0:
                        us_L = qt_L / hs_L
                    if hs_R > 0.0:
                        us_R = qt_R / hs_R
                    # f^q(U) - f^q(U*): the source along each member's steady state (only the
                    # member that was carried has one), plus the move
                    corr_L, corr_R = src_L, src_R
                    if hs_L != ht_L:
                        corr_L += self._momentum(ht_L, qt_L) - self._momentum(hs_L, qt_L)
                    if hs_R != ht_R:
                        corr_R += self._momentum(ht_R, qt_R) - self._momentum(hs_R, qt_R)
        if wb == 0:                                   # the hydrostatic reconstruction
            z_top = ti.max(Z_L, Z_R)
            hs_L = ti.max(0.0, H_L - z_top)
            hs_R = ti.max(0.0, H_R - z_top)
            corr_L = 0.5 * g * (h_L * h_L - hs_L * hs_L)
            corr_R = 0.5 * g * (h_R * h_R - hs_R * hs_R)
        F_h, F_q = self.flux(hs_L, us_L, ti.sqrt(g * hs_L), hs_R, us_R, ti.sqrt(g * hs_R), g)
        if wb == 1:
            corr_L += self._energy_fix(ht_L, qt_L, hs_L, us_L, F_h, F_q)
            corr_R += self._energy_fix(ht_R, qt_R, hs_R, us_R, F_h, F_q)
        return ti.Vector([F_h, F_q + corr_L, F_q + corr_R, 0.0, 0.0, 0.0], dt=self.real)

    @ti.func
    def _pair_rest(self, k: ti.template(), state_L, state_R, slope_L, slope_R):
        """``(X F^H, X F^Hu, X H^2 (1-X), H (1-X), X^2, X - 1)`` of the pair ``(L, L + k)``.

        Order 2 (scheme_notes §3): ``H``, ``u`` and ``X`` are extrapolated from both members to
        the pair midpoint with their limited slopes and kept within the pair's range (MUSCL
        along the pair); pairs whose slope stencils touch a (nearly) dry particle stay first
        order, which keeps ``h >= 0`` at moving shorelines.
        Tall bottoms (docs/tall_topography.md): ``X_ij = min(X_up, 1.5 max(X*, min X))``, ``X*``
        the upwind fraction above the pair's higher bottom, ``min X`` over the wet members;
        ``H_ij = H_up``.
        Dry banks (scheme_notes §2): a pair whose dry member (``h = 0``, so ``H = Z``) stands at
        or above the wet member's free surface is a bank for both: ``F^H = 0``,
        ``F^Hu = g H_w^2 / 2`` and ``X``, ``H`` of the wet member ``w`` (its hydrostatic
        pressure, no reflection), so the pair moves no mass and the lake at rest holds.
        """
        g = self.real(self.g_value)
        h_L, H_L, u_L, X_L, c_L = state_L[0], state_L[1], state_L[2], state_L[3], state_L[4]
        h_R, H_R, u_R, X_R, c_R = state_R[0], state_R[1], state_R[2], state_R[3], state_R[4]
        bank = 0
        if ti.static(self.banks):
            if h_R <= 0.0 and h_L > 0.0 and H_R >= H_L:
                H_R, X_R, c_R = H_L, X_L, c_L
                bank = 1
            elif h_L <= 0.0 and h_R > 0.0 and H_L >= H_R:
                H_L, X_L, c_L = H_R, X_R, c_R
                bank = 1
        if ti.static(self.order == 2):
            smooth = bank == 0
            if ti.static(not self.wet):
                smooth = smooth and slope_L[3] == 0.0 and slope_R[3] == 0.0
            if smooth:
                half = self.real(0.5 * k)       # q_L + (k/2) s_L and q_R - (k/2) s_R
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
            if bank == 1:               # the bank: no mass, the wet side's hydrostatic pressure
                F_H = self.real(0.0)
                F_q = self.real(0.5) * g * H_L * H_L
        out = ti.Vector([F_H, F_q, 0.0, 0.0, 0.0, 0.0], dt=self.real)
        if ti.static(not self.flat):
            X, H = X_L, H_L             # upwind by the sign of F^H
            if F_H < 0.0:
                X, H = X_R, H_R
            # The pair fraction is bounded by X_RATIO times the upwind member's fraction above
            # the pair's higher bottom z_top (docs/tall_topography.md): a deep upwind member's X
            # then never weights a thin member's H u = hu / X, which made the momentum diffusion
            # at rest -cfl / X_thin (unstable over tall spikes for cfl > 2 X_thin). At rest that
            # fraction is the smaller member fraction; the bound never goes below that (over
            # wet members), so water below the other bottom (thin films) is not cut off.
            if ti.static(self.x_cap):
                z_top = ti.max(H_L * (1 - X_L), H_R * (1 - X_R))
                x_top = X
                if ti.static(self.wet):
                    x_top = ti.max(H - z_top, 0) / H
                elif H > 0.0:
                    x_top = ti.max(H - z_top, 0) / H
                x_L, x_R = X_L, X_R
                if ti.static(not self.wet):
                    if h_L <= 0.0:
                        x_L = self.real(1.0)
                    if h_R <= 0.0:
                        x_R = self.real(1.0)
                X = ti.min(X, self.real(self.x_ratio) * ti.max(x_top, ti.min(x_L, x_R)))
            out = ti.Vector([X * F_H, X * F_q, X * H * H * (1 - X), H * (1 - X), X * X, X - 1],
                            dt=self.real)
        return out

    # ------------------------------------------------------------ a particle's rates
    @ti.func
    def finish(self, i, state_i, acc, x_lo, x_hi):
        """``(dh/dt, dhu/dt)`` at particle ``i`` from its pair sums ``acc = A[pair]`` and the
        range ``[x_lo, x_hi]`` of ``X_ij - 1`` over its pairs.

        The source is the poster's, rearranged with ``Xbar A[X - 1] = A[X^2] / 2`` so the
        balance with the momentum flux at rest does not pass through ``Xbar``; it only
        multiplies the last bracket, which vanishes at rest, and is clipped to the range of
        ``X`` around ``i`` where the ratio is ill-conditioned (scheme_notes §1).
        """
        rate_h = -acc[0]
        rate_hu = -acc[1]
        if ti.static(not self.flat and not self.moving):
            g = self.real(self.g_value)
            H_i = state_i[1]
            X_i = state_i[3]
            lo = ti.min(x_lo + 1, X_i)
            hi = ti.max(x_hi + 1, X_i)
            x_bar = X_i
            if ti.abs(acc[5]) > self.real(self.xbar_tol):
                x_bar = ti.min(ti.max(self.real(0.5) * acc[4] / acc[5], lo), hi)
            rate_hu = (-acc[1] + self.real(0.5) * g * (acc[2] + H_i * H_i * acc[4])
                       - g * x_bar * H_i * (acc[3] + H_i * acc[5]))
        if ti.static(self.has_source):
            extra_h, extra_hu = self.source(i, state_i[0], state_i[2], state_i[1])
            rate_h += extra_h
            rate_hu += extra_hu
        return rate_h, rate_hu
