"""``balance="auto"``: per pair, the moving balance's steady-state reconstruction where the pair's
bed jumps or the flow through it is steady and both members are deep, the rest balance's pair
elsewhere (films, shorelines, smooth beds under unsteady flow), the hydrostatic reconstruction
at order 2 across shocks and a critical (controlled) state where a bed jump has no steady
state through it (issue 22; prototyped in the r22a research branch).

It composes ``RestBalance`` and ``MovingBalance`` (their ``ti.func`` s, not copies). The two
kinds of pair meet at a particle through the moving balance's form: a pair contributes
``(F^h, Phi_L, Phi_R)`` and the rest pair's bracket ``B_L, B_R`` and fraction ``X``:

    dh_i/dt  = - sum_k c_k (F^h_{i,i+k} - F^h_{i-k,i})
    dhu_i/dt = - sum_k c_k (Phi_L(i, i+k) - Phi_R(i-k, i))
               - g Xbar_i H_i sum_k c_k (B_L(i, i+k) - B_R(i-k, i))
    Xbar_i   = sum_k c_k (X_{i,i+k} + X_{i-k,i}) / (2 sum_k c_k)

A rest pair (``_rest_pair``) has ``Phi_M = X F^Hu - g/2 (X H^2 (1-X) + H_M^2 X^2) + g h_M^2 / 2``
and ``B_M = H (1-X) + H_M (X-1)`` (its upwind values, ``rest.py``): the added ``g h_M^2 / 2`` is
the same in both pairs of ``M`` at one offset, so ``Phi_M(U, U) = f^q(U)`` like every moving
pair; at rest both kinds give ``Phi_M = g h_M^2 / 2`` and ``B = 0``. Every other pair has
``B = 0`` and its upwind member's fraction as ``X`` (``Xbar`` only weights the rest pairs'
bracket). Mass: both members see one ``F^h``.

Records: ``State (h, H, u, X, Z, c)``; ``Slopes (q_f, q_b, E_f, E_b, bore, Z, H, u, X, dry,
steady)``: the moving balance's slopes -- of ``q`` and ``E`` their forward and backward
differences and its bore flag, limited only where a pair or the predictor reads them
(``_moving_slopes``: most pairs are not carried) --, the rest balance's (none across a bed
jump) and ``steady = 1`` where MUSCL-Hancock predicts in ``(q, E)`` (a steady stencil or one
across a bed jump);
``Pair (mass, left, right, B_L, B_R, X)``; ``Sums (mass, momentum, X, B, weight)``.
"""
import taichi as ti

from . import limiters
from .base import PairScheme
from .moving import MovingBalance
from .records import Record
from .rest import RestBalance

# a pair is carried along its steady state only where both members are deeper than FILM shore
# depths (1e-3 of the deepest initial water): films and the last particles at a shoreline take
# the rest pair
FILM = 1e3
# ... and where the bed jumps across it: the members' midpoint bottoms differ by more than JUMP
# of the smaller depth (on a smooth bed they agree to O(dx^2)), or where the flow through it is
# steady: q and the head E agree to STEADY relative (a discrete steady state: to round-off)
JUMP = 0.03
STEADY = 1e-13
# order 2: a stencil straddles a bed jump where its bed curvature |Z0 - 2 Z1 + Z2| is above JUMP
# of the depth and above STEP_SHARPNESS of its larger bed difference (one difference at least
# four times the other, or of the other sign), not at a kink of a steep bed (MacDonald's bed
# where its flow jumps falls by 0.070, 0.042, 0.014 per spacing over 0.57 of depth at n = 400)
STEP_SHARPNESS = 0.75
# a pair that is not carried takes the hydrostatic pair at order 2 instead of the rest pair
# across a moving shock over a raised bed (a member's X < 1: the rest pair is conservative
# where both are 1) -- a compression u_L - u_R above SHOCK of c = sqrt(g (h_L + h_R) / 2)
# whose speed |dq / dh| is above SHOCK_SPEED c -- where both depths are at least SHORE times
# the bed's change across the pair (not a shoreline). A stationary jump keeps the rest pair:
# while it settles its pairs show |dq / dh| up to half of c, and switching them to the
# hydrostatic pair and back keeps it from settling (a limit cycle). A bore into still water
# (or water moving its way) runs faster than c, |dq / dh| >= c sqrt(h_behind / h_ahead); one
# running against a current (a bore reflected from a wall) may be slower and keeps the rest pair.
SHOCK = 0.02
SHOCK_SPEED = 1.0
# a subcritical carry that thins a member by more than THINNING falls back to the hydrostatic
# pair (MovingBalance._thinned): a lake's noise over a spike of 99 % of the depth (r = 99) grew
# to |H - H0| = 64 in 0.1 s
THINNING = 10.0
SHORE = 4.0


@ti.data_oriented
class AutoBalance(PairScheme):
    """The per-pair hybrid of the rest and the moving balance, ``balance="auto"``."""

    def __init__(self, choices, fields):
        super().__init__(choices, fields)
        real = self.real
        self.rest = RestBalance(choices, fields)
        # this balance carries no films: a subcritical carry may thin a member by THINNING
        self.moving = MovingBalance(choices, fields, thinning=(THINNING, 2.0))
        self.State = Record(real, ("h", "H", "u", "X", "Z", "c"))
        self.Slopes = Record(real, ("q_f", "q_b", "E_f", "E_b", "bore", "Z", "H", "u", "X", "dry",
                                    "steady"))
        self.Pair = Record(real, ("mass", "left", "right", "B_L", "B_R", "X"))
        self.Sums = Record(real, ("mass", "momentum", "X", "B", "weight"))

    # ------------------------------------------------------------ the composed records
    @ti.func
    def _as_rest(self, st):
        return self.rest.State.type(h=st.h, H=st.H, u=st.u, X=st.X, c=st.c)

    @ti.func
    def _as_moving(self, st):
        return self.moving.State.type(h=st.h, H=st.H, u=st.u, Z=st.Z, c=st.c)

    @ti.func
    def _rest_slopes(self, sl):
        return self.rest.Slopes.type(H=sl.H, u=sl.u, X=sl.X, dry=sl.dry)

    @ti.func
    def _moving_slopes(self, sl):
        """The moving balance's slopes (``MovingBalance.limited``)."""
        q, E = self.moving.limited(sl.q_f, sl.q_b, sl.E_f, sl.E_b, sl.bore)
        return self.moving.Slopes.type(q=q, E=E, Z=sl.Z, dry=sl.dry)

    # ------------------------------------------------------------ one particle
    @ti.func
    def state_of(self, h, hu, Z):
        """``(h, H, u, X, Z, c)`` of one particle, ``c = sqrt(g H)``."""
        H = h + Z
        return self.State.type(h=h, H=H, u=self.velocity(h, hu), X=self.fraction(h, H), Z=Z,
                               c=ti.sqrt(self.real(self.g_value) * H))

    @ti.func
    def with_depth(self, state, h, hu):
        """``state`` with the depth ``h`` and discharge ``hu`` the sources gave it (its bed kept)."""
        H = state.H + (h - state.h)
        return self.State.type(h=h, H=H, u=self.velocity(h, hu), X=self.fraction(h, H),
                               Z=state.Z, c=ti.sqrt(self.real(self.g_value) * H))

    @ti.func
    def slopes_of(self, m, st0, st1, st2):
        """Order 2: the moving balance's slopes of ``(q, E, Z)`` and the rest balance's of
        ``(H, u, X)`` (each with its bore limiter). The latter are zero where the stencil
        straddles a bed jump (``|Z0 - 2 Z1 + Z2|`` above ``JUMP h1`` and above ``STEP_SHARPNESS``
        of the larger bed difference): ``H``, ``u`` and ``X`` jump there with the flow's steady state, and a
        slope across it leaves the particle next to the step free to drift. ``steady = 1``
        there and where ``q`` and ``E`` are constant to ``STEADY`` over a bed that is not flat.
        Each part only where it is read (Taichi's ``and`` does not short-circuit: nested ``if`` s):
        the slopes of ``(q, E)`` only over a stencil whose bed is not flat."""
        out = self.Slopes.zero()
        if ti.static(self.order == 2):
            if ti.min(st0.h, st1.h, st2.h) <= self.real(self.shore_depth):
                out.dry = ti.cast(1.0, self.real)          # MovingBalance.slopes_of's test
            else:
                limit = ti.static(self.limiter)
                geo = self.spacings(m)
                out.Z = self.slope(limit, st0.Z, st1.Z, st2.Z, geo)
                curv = ti.abs(st0.Z - 2.0 * st1.Z + st2.Z)
                if (curv <= self.real(JUMP) * st1.h or curv <= self.real(STEP_SHARPNESS)
                        * ti.max(ti.abs(st2.Z - st1.Z), ti.abs(st1.Z - st0.Z))):
                    rs = self.rest.slopes_of(m, self._as_rest(st0), self._as_rest(st1),
                                             self._as_rest(st2))
                    out.H, out.u, out.X = rs.H, rs.u, rs.X
                else:
                    out.steady = 1.0
                if st0.Z != st1.Z or st1.Z != st2.Z:
                    # (on a flat stencil no pair reads them: its pairs have Z_L = Z_R and, the
                    # limiter giving 0 where one difference is 0, flat midpoint bottoms)
                    q0, E0 = self.moving.steady_variables(st0.h, st0.u, st0.Z)
                    q1, E1 = self.moving.steady_variables(st1.h, st1.u, st1.Z)
                    q2, E2 = self.moving.steady_variables(st2.h, st2.u, st2.Z)
                    out.q_f, out.q_b = self.differences(q0, q1, q2, geo)
                    out.E_f, out.E_b = self.differences(E0, E1, E2, geo)
                    if ti.static(self.limits_bores):
                        if self.moving_bore(st0, st1, st2):
                            out.bore = 1.0
                    if out.steady == 0.0:
                        tol = self.real(STEADY)
                        dq = ti.max(ti.abs(q2 - q1), ti.abs(q1 - q0))
                        if dq <= tol * (ti.abs(q0) + ti.abs(q1) + ti.abs(q2)):
                            dE = ti.max(ti.abs(E2 - E1), ti.abs(E1 - E0))
                            if dE <= tol * (E0 + E1 + E2):
                                out.steady = 1.0
        return out

    @ti.func
    def predict(self, state, slopes, f):
        """MUSCL–Hancock's predictor: the moving balance's in ``(q, E)`` where ``steady`` (which
        keeps a steady stencil exactly), the rest balance's in ``(H, u, X)`` elsewhere (which
        keeps the lake at rest exactly)."""
        out = state
        if ti.static(self.predicted):
            if slopes.steady != 0.0:
                m = self.moving.predict(self._as_moving(state), self._moving_slopes(slopes), f)
                out = self.State.type(h=m.h, H=m.H, u=m.u, X=self.fraction(m.h, m.H), Z=state.Z,
                                      c=m.c)
            else:
                r = self.rest.predict(self._as_rest(state), self._rest_slopes(slopes), f)
                out = self.State.type(h=r.h, H=r.H, u=r.u, X=r.X, Z=state.Z, c=r.c)
        return out

    # ------------------------------------------------------------ an open end's ghosts
    steady_ghosts = True

    @ti.func
    def steady_ghost(self, h: ti.template(), hu: ti.template(), Z: ti.template(), e,
                     inward: ti.template(), h_o, hu_o, ghost):
        """``(h_g, hu_g, ok)``: ghost ``ghost`` of an open end on the steady state of the
        boundary's state ``(h_o, hu_o)`` over the edge particle ``e``'s bed (from the
        characteristics, so a transmissive end keeps its far field) -- carried along ``q`` and
        the head ``E`` from ``Z_e`` to ``Z_ghost`` on its branch (``MovingBalance._carry``) --
        where the last three particles
        (deeper than ``FILM`` shore depths) and the boundary's state ``(h_o, hu_o)`` over the
        edge's bed hold one ``q`` and ``E`` to ``STEADY``; ``ok = 0`` (keep the continued
        ghost) elsewhere, and where the head does not reach ``Z_ghost``. The continued ghost
        (``boundaries.ghosts.continue_ghost``) follows ``H`` and ``hu`` linearly: off a moving
        steady state by ``O(dx^2)``, which the carried pairs would then not keep."""
        e1 = e + inward
        e2 = e1 + inward
        film = self.real(FILM) * self.real(self.shore_depth)
        ok = 0
        h_g, hu_g = h[ghost], hu[ghost]
        if ti.min(h[e], h[e1], h[e2], h_o) > film:
            q0, E0 = self.moving.steady_variables(h[e], hu[e] / h[e], Z[e])
            q1, E1 = self.moving.steady_variables(h[e1], hu[e1] / h[e1], Z[e1])
            q2, E2 = self.moving.steady_variables(h[e2], hu[e2] / h[e2], Z[e2])
            qo, Eo = self.moving.steady_variables(h_o, hu_o / h_o, Z[e])
            tol = self.real(STEADY)
            dq = ti.max(ti.abs(q1 - q0), ti.abs(q2 - q1), ti.abs(qo - q0))
            dE = ti.max(ti.abs(E1 - E0), ti.abs(E2 - E1), ti.abs(Eo - E0))
            if (dq <= tol * (ti.abs(q0) + ti.abs(q1) + ti.abs(q2))
                    and dE <= tol * (E0 + E1 + E2)):
                g = self.real(self.g_value)
                sub = 0
                if qo * qo < g * h_o * h_o * h_o:
                    sub = 1
                x, reach = self.moving._carry(h_o, qo, Z[ghost] - Z[e], sub)
                if reach == 1 and x > 0.0:
                    ok, h_g, hu_g = 1, x, qo
        return h_g, hu_g, ok

    # ------------------------------------------------------------ one pair
    @ti.func
    def _carried(self, k: ti.template(), L, state_L, state_R, slopes_L, slopes_R):
        """``(carry, jump)``: whether the pair is carried along its steady state
        (``MovingBalance.steady_pair``) and whether its bed jumps. Both members deeper than
        ``FILM`` shore depths, neither slope stencil (nearly) dry, and either a bed jump (the
        members' midpoint bottoms ``Z +- (k/2) s_Z`` differ by more than ``JUMP`` of the smaller
        depth and by more than ``STEP_SHARPNESS`` of the bottoms themselves: a step, not a kink
        where one member's slope closes half the gap, as at a wall's mirrored bed or the foot of
        a coarse bump) or a steady flow through the pair (``q`` and ``E`` agree to ``STEADY``); never on
        a flat stretch (every pair keeps uniform flow there). It reads only the pair's two
        states and slopes: both members see one decision."""
        h_L, h_R = state_L.h, state_R.h
        film = self.real(FILM) * self.real(self.shore_depth)
        out = h_L > film and h_R > film
        jump = 0
        if ti.static(self.order == 2):
            out = out and slopes_L.dry == 0.0 and slopes_R.dry == 0.0
        if out:
            Z_L, Z_R = state_L.Z, state_R.Z
            half = self.pair_half(k, L)
            gap = Z_R - Z_L
            flat = Z_L == Z_R
            if ti.static(self.order == 2):
                gap = (limiters.between(Z_R - half * slopes_R.Z, Z_L, Z_R)
                       - limiters.between(Z_L + half * slopes_L.Z, Z_L, Z_R))
                flat = flat and slopes_L.Z == 0.0 and slopes_R.Z == 0.0
            if (ti.abs(gap) > self.real(JUMP) * ti.min(h_L, h_R)
                    and ti.abs(gap) > self.real(STEP_SHARPNESS) * ti.abs(Z_R - Z_L)):
                jump = 1
            if flat:
                out = False
            elif jump == 0:
                q_L, E_L = self.moving.steady_variables(h_L, state_L.u, Z_L)
                q_R, E_R = self.moving.steady_variables(h_R, state_R.u, Z_R)
                tol = self.real(STEADY)
                out = (ti.abs(q_R - q_L) <= tol * (ti.abs(q_L) + ti.abs(q_R))
                       and ti.abs(E_R - E_L) <= tol * (E_L + E_R))
        return out, jump

    @ti.func
    def _critical(self, state_L, state_R):
        """A pair across a bed jump whose upstream member ``U`` (by the sign of ``q_L + q_R``) is
        subcritical but has no steady state through the pair: the flow is controlled at the
        top of the jump. ``U*`` is the critical state of ``U``'s head over the higher bottom,
        ``h* = 2 e / 3``, ``e = E_U - max Z`` (the choked flow over an up-step); over a down-step
        that critical state at the brink carried down ``U``'s head on the supercritical branch.
        ``D* = D``, ``Phi_U = F^q + f^q(U) - f^q(U*)``, ``Phi_D = F^q``. Returns ``(ok, h*_L,
        h*_R, u*_L, u*_R, corr_L, corr_R)``; ``ok = 0`` where ``U`` is supercritical, at rest,
        its head is below the top, or the flow is not controlled there: over an up-step a
        steady state of ``U`` climbs it (``e > 1.5 h_c``: the carry was refused for another
        reason, ``MovingBalance._thinned``), over a down-step ``D`` is subcritical with a
        steady state of its own reaching the brink (a drowned step)."""
        g = self.real(self.g_value)
        h_L, u_L, Z_L = state_L.h, state_L.u, state_L.Z
        h_R, u_R, Z_R = state_R.h, state_R.u, state_R.Z
        q_L, q_R = h_L * u_L, h_R * u_R
        ok = 0
        hs_L, hs_R, us_L, us_R = h_L, h_R, u_L, u_R
        corr_L = ti.cast(0.0, self.real)
        corr_R = ti.cast(0.0, self.real)
        right = q_L + q_R > 0.0
        h_U, q_U, Z_U, h_D, q_D, Z_D = h_R, q_R, Z_R, h_L, q_L, Z_L
        if right:
            h_U, q_U, Z_U, h_D, q_D, Z_D = h_L, q_L, Z_L, h_R, q_R, Z_R
        if q_U != 0.0 and q_U * q_U < g * h_U * h_U * h_U:
            E_U = h_U + q_U * q_U / (2.0 * g * h_U * h_U) + Z_U
            e = E_U - ti.max(Z_U, Z_D)
            # controlled: an up-step that no steady state of U climbs (e <= 1.5 h_c, i.e.
            # 8 g e^3 <= 27 q_U^2), or a brink whose downstream D is dry, supercritical, or
            # subcritical with no steady state of its own reaching the brink (a drowned step
            # is not controlled)
            control = e > 0.0 and 8.0 * g * e * e * e <= 27.0 * q_U * q_U
            if Z_D < Z_U and e > 0.0:
                control = True
                if h_D > self.real(self.shore_depth) and q_D * q_D < g * h_D * h_D * h_D:
                    e_D = h_D + q_D * q_D / (2.0 * g * h_D * h_D) + Z_D - Z_U
                    control = e_D <= 0.0 or 8.0 * g * e_D * e_D * e_D <= 27.0 * q_D * q_D
            if control:
                ok = 1
                hc = 2.0 * e / 3.0
                uc = ti.sqrt(g * hc)
                if not right:
                    uc = -uc
                hs = hc
                if Z_D < Z_U:           # the brink: down U's head on the supercritical branch
                    qc = hc * uc
                    hs = self.moving._depth(0.5 * qc * qc / g, E_U - Z_D, 0.5 * hc, 0)
                us = hc * uc / hs
                corr = self.moving._momentum(h_U, q_U) - self.moving._momentum(hs, hs * us)
                if right:
                    hs_L, us_L, corr_L = hs, us, corr
                else:
                    hs_R, us_R, corr_R = hs, us, corr
        return ok, hs_L, hs_R, us_L, us_R, corr_L, corr_R

    @ti.func
    def _midpoint(self, state, slopes, other, half):
        """Order 2: a member's ``(h~, u~, H~, Z~)`` at the pair midpoint for the hydrostatic
        pair (Audusse et al. 2004, order 2): ``H``, ``u`` and ``Z`` extrapolated with their
        limited slopes and kept between the two members' values, ``h~ = H~ - Z~``, clipped to
        the members' range of ``h`` (then ``Z~ = H~ - h~``)."""
        h, H, u, Z = state.h, state.H, state.u, state.Z
        Ht = limiters.between(H + half * slopes.H, H, other.H)
        ut = limiters.between(u + half * slopes.u, u, other.u)
        Zt = limiters.between(Z + half * slopes.Z, Z, other.Z)
        ht = Ht - Zt
        hc = limiters.between(ht, h, other.h)
        if hc != ht:
            ht = hc
            Zt = Ht - ht
        return ht, ut, Ht, Zt

    @ti.func
    def _hydrostatic(self, k: ti.template(), L, state_L, state_R, slopes_L, slopes_R):
        """``(h*_L, h*_R, u*_L, u*_R, corr_L, corr_R)`` of the hydrostatic pair at order 2
        (Audusse et al. 2004): ``MovingBalance.hydrostatic`` of the members at the pair
        midpoint (``_midpoint``; their own values where a stencil is nearly dry), ``u* = u~``,
        plus each member's trapezoidal quadrature ``g (h + h~) (Z~ - Z) / 2`` of ``-g h Z_x``
        over the half pair. At rest (``H~ = H``) each member's ``Phi`` is ``g h^2 / 2``."""
        g = self.real(self.g_value)
        ht_L, ut_L, Ht_L, Zt_L = state_L.h, state_L.u, state_L.H, state_L.Z
        ht_R, ut_R, Ht_R, Zt_R = state_R.h, state_R.u, state_R.H, state_R.Z
        if ti.static(self.order == 2):
            if slopes_L.dry == 0.0 and slopes_R.dry == 0.0:
                half = self.pair_half(k, L)
                ht_L, ut_L, Ht_L, Zt_L = self._midpoint(state_L, slopes_L, state_R, half)
                ht_R, ut_R, Ht_R, Zt_R = self._midpoint(state_R, slopes_R, state_L, -half)
        hs_L, hs_R, corr_L, corr_R = self.moving.hydrostatic(ht_L, Ht_L, Zt_L, ht_R, Ht_R, Zt_R)
        if ti.static(self.order == 2):
            corr_L += 0.5 * g * (state_L.h + ht_L) * (Zt_L - state_L.Z)
            corr_R += 0.5 * g * (state_R.h + ht_R) * (Zt_R - state_R.Z)
        return hs_L, hs_R, ut_L, ut_R, corr_L, corr_R

    @ti.func
    def _rest_pair(self, k: ti.template(), L, state_L, state_R, slopes_L, slopes_R):
        """``RestBalance.pair`` as ``(F^h, Phi_L, Phi_R, B_L, B_R, X)`` (the module docstring)."""
        g = self.real(self.g_value)
        H_L, H_R = state_L.H, state_R.H
        p = self.rest.pair(k, L, self._as_rest(state_L), self._as_rest(state_R),
                           self._rest_slopes(slopes_L), self._rest_slopes(slopes_R))
        P_L, P_R = p.momentum, p.momentum
        if state_L.X != 1.0 or state_R.X != 1.0:     # (both X = 1: the flat pair, bit for bit)
            P_L = p.momentum - 0.5 * g * (p.hZ + H_L * H_L * p.X2) + 0.5 * g * state_L.h * state_L.h
            P_R = p.momentum - 0.5 * g * (p.hZ + H_R * H_R * p.X2) + 0.5 * g * state_R.h * state_R.h
        return self.Pair.type(mass=p.mass, left=P_L, right=P_R, B_L=p.Z + H_L * p.Xm1,
                              B_R=p.Z + H_R * p.Xm1, X=p.Xm1 + 1.0)

    @ti.func
    def pair(self, k: ti.template(), L, state_L, state_R, slopes_L, slopes_R):
        """The pair ``(L, L + k)``: carried along its steady state (``_carried``,
        ``MovingBalance.steady_pair``); else across a bed jump the critical state
        (``_critical``); else the rest pair (``_rest_pair``), or the hydrostatic pair at order 2
        (``_hydrostatic``) across a moving shock over a raised bed away from shorelines, where
        the rest pair is not conservative with ``X < 1`` (a dam break on a raised bed converges
        to a wrong shock). On a bed at the datum everywhere (``X = 1``) every pair is the rest
        pair, the flat one: ``pair_scheme`` compiles the rest balance's flat path there."""
        g = self.real(self.g_value)
        h_L, u_L, Z_L = state_L.h, state_L.u, state_L.Z
        h_R, u_R, Z_R = state_R.h, state_R.u, state_R.Z
        carry, jump = self._carried(k, L, state_L, state_R, slopes_L, slopes_R)
        ms_L, ms_R = self.moving.Slopes.zero(), self.moving.Slopes.zero()
        if carry:                           # (only a carried pair reads the moving slopes)
            ms_L, ms_R = self._moving_slopes(slopes_L), self._moving_slopes(slopes_R)
        wb, hs_L, hs_R, us_L, us_R, ht_L, ht_R, qt_L, qt_R, corr_L, corr_R = (
            self.moving.steady_pair(k, L, self._as_moving(state_L), self._as_moving(state_R),
                                    ms_L, ms_R, carry))
        crit = 0
        if wb == 0 and jump == 1:
            crit, hs_L, hs_R, us_L, us_R, corr_L, corr_R = self._critical(state_L, state_R)
        out = self.Pair.zero()
        rest = 0
        if wb == 0 and crit == 0:
            rest = 1
            # (a compression at all, over a raised bed: the shock test's cheap half first)
            if u_L > u_R and (state_L.X < 1.0 or state_R.X < 1.0):
                if (u_L - u_R > self.real(SHOCK) * ti.sqrt(0.5 * g * (h_L + h_R))
                        and ti.min(h_L, h_R) >= self.real(SHORE) * ti.abs(Z_R - Z_L)
                        and ti.abs(h_R * u_R - h_L * u_L)
                        > self.real(SHOCK_SPEED) * ti.abs(h_R - h_L) * ti.sqrt(0.5 * g * (h_L + h_R))):
                    rest = 0
                    hs_L, hs_R, us_L, us_R, corr_L, corr_R = self._hydrostatic(
                        k, L, state_L, state_R, slopes_L, slopes_R)
        if rest == 1:
            out = self._rest_pair(k, L, state_L, state_R, slopes_L, slopes_R)
        else:
            F_h, left, right = self.moving.pair_flux(wb, hs_L, hs_R, us_L, us_R, ht_L, ht_R,
                                                     qt_L, qt_R, corr_L, corr_R)
            X = state_L.X                     # the upwind fraction, for Xbar's mean
            if F_h < 0.0:
                X = state_R.X
            out = self.Pair.type(mass=F_h, left=left, right=right, B_L=0.0, B_R=0.0, X=X)
        return out

    # ------------------------------------------------------------ a particle's sums
    @ti.func
    def start_sums(self):
        return self.Sums.zero()

    @ti.func
    def accumulate(self, sums, c, right, left):
        """``sums`` plus ``c_k`` times particle ``i``'s share of its right pair ``(i, i + k)``
        (as its left member) and of its left pair ``(i - k, i)`` (as its right member), the
        two pair fractions and their weight ``2 c_k``."""
        out = sums
        out.mass = sums.mass + c * (right.mass - left.mass)
        out.momentum = sums.momentum + c * (right.left - left.right)
        out.X = sums.X + c * (right.X + left.X)
        out.B = sums.B + c * (right.B_L - left.B_R)
        out.weight = sums.weight + 2.0 * c
        return out

    @ti.func
    def balance_rates(self, state, sums):
        """``(dh/dt, dhu/dt)``: the rest pairs' ``Xbar`` term, ``Xbar`` the ``c_k``-weighted mean
        of the pair fractions (between them: the rest balance's bound of ``Xbar``)."""
        x_bar = sums.X / sums.weight
        rate_hu = -sums.momentum - self.real(self.g_value) * x_bar * state.H * sums.B
        return -sums.mass, rate_hu
