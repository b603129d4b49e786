"""``balance="moving"``: a fully well-balanced hydrodynamic reconstruction along each pair,
which keeps the moving steady states ``hu = q``, ``u^2/2 + g (h + Z) = B`` to round-off as well
as the lake at rest with wet and dry areas (``docs/fully_well_balanced.md``).

Records: ``State (h, H, u, Z, c)``; ``Slopes (q, E, Z, dry)`` of the steady-state variables
``q = h u`` and the head ``E = h + q^2 / (2 g h^2) + Z``; ``Pair (mass, left, right)``, the
pair's mass flux ``F^h`` and the momentum contributions ``Phi_L``, ``Phi_R`` to its left and
right members (not the same: the source is in them); ``Sums (mass, momentum)``:

    dh_i/dt  = - sum_k c_k (F^h_{i,i+k} - F^h_{i-k,i})
    dhu_i/dt = - sum_k c_k (Phi_L(i, i+k) - Phi_R(i-k, i))

On a flat bed the reconstruction is the identity and the rest balance's flat path runs
(``scheme.pair_scheme``).
"""
import taichi as ti

from . import limiters
from .base import PairScheme
from .records import Record


@ti.data_oriented
class MovingBalance(PairScheme):
    """The fully well-balanced scheme, ``balance="moving"``."""

    def __init__(self, choices, fields, thinning=(2.0, 2.0)):
        super().__init__(choices, fields)
        real = self.real
        # (subcritical, supercritical): a carry that thins a moving member's depth by more
        # than this factor falls back to the hydrostatic pair (_thinned)
        self.thinning = tuple(float(r) for r in thinning)
        # Newton on the Bernoulli relation stops below this relative step
        self.newton_tol = 4.0 * self.eps
        self.State = Record(real, ("h", "H", "u", "Z", "c"))
        self.Slopes = Record(real, ("q", "E", "Z", "dry"))
        self.Pair = Record(real, ("mass", "left", "right"))
        self.Sums = Record(real, ("mass", "momentum"))

    # ------------------------------------------------------------ one particle
    @ti.func
    def state_of(self, h, hu, Z):
        """``(h, H, u, Z, c)`` of one particle, ``c = sqrt(g H)``."""
        H = h + Z
        c = ti.sqrt(self.real(self.g_value) * H)
        return self.State.type(h=h, H=H, u=self.velocity(h, hu), Z=Z, c=c)

    @ti.func
    def with_depth(self, state, h, hu):
        """``state`` with the depth ``h`` and discharge ``hu`` the sources gave it (its bed kept)."""
        H = state.H + (h - state.h)
        return self.State.type(h=h, H=H, u=self.velocity(h, hu), Z=state.Z,
                               c=ti.sqrt(self.real(self.g_value) * H))

    @ti.func
    def slopes_of(self, m, st0, st1, st2):
        """Order 2: limited slopes of ``q``, ``E`` and ``Z`` at the middle of three consecutive
        states (``bore_limiter`` for ``q`` and ``E`` where they straddle a moving bore); ``dry``
        = 1 and no slopes if one of them is (nearly) dry."""
        out = self.Slopes.zero()
        if ti.static(self.order == 2):
            if ti.min(st0.h, st1.h, st2.h) <= self.real(self.shore_depth):
                out.dry = ti.cast(1.0, self.real)
            else:
                q0, E0 = self.steady_variables(st0.h, st0.u, st0.Z)
                q1, E1 = self.steady_variables(st1.h, st1.u, st1.Z)
                q2, E2 = self.steady_variables(st2.h, st2.u, st2.Z)
                bore = 0
                if ti.static(self.limits_bores):
                    if self.moving_bore(st0, st1, st2):
                        bore = 1
                geo = self.spacings(m)
                dq_f, dq_b = self.differences(q0, q1, q2, geo)
                dE_f, dE_b = self.differences(E0, E1, E2, geo)
                q, E = self.limited(dq_f, dq_b, dE_f, dE_b, bore)
                limit = ti.static(self.limiter)
                out = self.Slopes.type(q=q, E=E, Z=self.slope(limit, st0.Z, st1.Z, st2.Z, geo),
                                       dry=0.0)
        return out

    @ti.func
    def steady_variables(self, h, u, Z):
        """``(q, E)``: the discharge ``q = h u`` and the head ``E = h + q^2 / (2 g h^2) + Z``
        of a wet state (the variables a steady state keeps)."""
        q = h * u
        return q, h + q * q / (2.0 * self.real(self.g_value) * h * h) + Z

    @ti.func
    def limited(self, dq_f, dq_b, dE_f, dE_b, bore):
        """The limited slopes of ``q`` and ``E`` from their forward and backward differences:
        ``limiter``, or ``bore_limiter`` where ``bore = 1`` (the stencil straddles a moving
        bore, ``moving_bore``)."""
        limit = ti.static(self.limiter)
        q = limit(dq_f, dq_b)
        E = limit(dE_f, dE_b)
        if ti.static(self.limits_bores):
            bore_limit = ti.static(self.bore_limiter)
            if bore == 1:
                q = bore_limit(dq_f, dq_b)
                E = bore_limit(dE_f, dE_b)
        return q, E

    @ti.func
    def predict(self, state, slopes, f):
        """MUSCL–Hancock's predictor, ``f = dt / (2 dx)``: ``h_t = -q_x``,
        ``q_t = -u q_x - g h E_x`` from the slopes of ``(q, E)`` (zero on a steady state:
        ``q_x = E_x = 0``, which is then kept exactly). The state itself where its stencil is
        (nearly) dry, where ``f = 0`` or where the predicted depth would not be positive."""
        out = state
        if ti.static(self.predicted):
            if slopes.dry == 0.0 and f != 0.0:
                g = self.real(self.g_value)
                h, H, u = state.h, state.H, state.u
                u_new = u
                q = h * u
                h_new = h - f * slopes.q
                q_new = q - f * (u * slopes.q + g * h * slopes.E)
                if h_new > 0.0:
                    u_new = q_new / h_new
                dh = h_new - h
                h_new = h + dh
                if h_new > 0.0:
                    H_new = H + dh                   # H itself where h is unchanged
                    out = self.State.type(h=h_new, H=H_new, u=u_new, Z=state.Z,
                                          c=ti.sqrt(g * H_new))
        return out

    # ------------------------------------------------------------ steady states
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
    def _extrapolate(self, state, slopes, other, half, sub):
        """Order 2: a wet member's state at the pair midpoint from its limited slopes of
        ``(q, E, Z)`` (``half = +-k/2``), each kept between the two members' values ->
        ``(h~, q~, Z~, s)``. ``U^``: the member carried along its own steady state to ``Z~``
        (``_carry``; ``U`` where ``Z~ = Z``); ``h~ = h^ + (dE - q dq/(g h^2))/(1 - Fr^2)`` at
        ``U^``, the Bernoulli relation linearized (no solve; exactly ``U^`` where
        ``dq = dE = 0``, as on a steady state). ``s = f^q(U) - f^q(U^)``: the quadrature of
        ``-g h Z_x`` over the half pair that is exact on steady states. (A linearization of
        ``s`` itself was 1.46x worse on the step dam break at n = 3200: it adds a momentum source
        of the order of the jump cubed at a shock.) The member's own values and ``s = 0`` where
        it is near a dry particle, where ``U^`` does not exist, where ``|1 - Fr^2| < 0.1`` at
        ``U^``, where ``h~`` leaves the member's branch, or where ``h~ > 2 h`` (which keeps the
        positivity bound of order 2)."""
        g = self.real(self.g_value)
        h, Z = state.h, state.Z
        q = h * state.u
        ht, qt, Zt = h, q, Z
        src = ti.cast(0.0, self.real)
        if ti.static(self.order == 2):
            if slopes.dry == 0.0:
                q_o = other.h * other.u
                qx = limiters.between(q + half * slopes.q, q, q_o)
                Zx = limiters.between(Z + half * slopes.Z, Z, other.Z)
                k = 0.5 * q * q / g
                e = h + k / (h * h)
                E = e + Z
                E_o = other.h + (0.5 * q_o * q_o / g) / (other.h * other.h) + other.Z
                dE = limiters.between(E + half * slopes.E, E, E_o) - E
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

    # ------------------------------------------------------------ one pair
    @ti.func
    def pair(self, k: ti.template(), L, state_L, state_R, slopes_L, slopes_R):
        """``(F^h, Phi_L, Phi_R)`` of the pair ``(L, L + k)``: the mass flux and the momentum
        contributions to its left and right members.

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
        both_wet = True
        if ti.static(not self.wet):
            both_wet = (state_L.h > self.real(self.shore_depth)
                        and state_R.h > self.real(self.shore_depth))
        wb, hs_L, hs_R, us_L, us_R, ht_L, ht_R, qt_L, qt_R, corr_L, corr_R = self.steady_pair(
            k, L, state_L, state_R, slopes_L, slopes_R, both_wet)
        if wb == 0:                                   # the hydrostatic reconstruction
            hs_L, hs_R, corr_L, corr_R = self.hydrostatic(state_L.h, state_L.H, state_L.Z,
                                                          state_R.h, state_R.H, state_R.Z)
        F_h, left, right = self.pair_flux(wb, hs_L, hs_R, us_L, us_R, ht_L, ht_R, qt_L, qt_R,
                                          corr_L, corr_R)
        return self.Pair.type(mass=F_h, left=left, right=right)

    @ti.func
    def steady_pair(self, k: ti.template(), L, state_L, state_R, slopes_L, slopes_R, carry):
        """The pair reconstructed along its steady state where ``carry`` (``pair``'s first
        case) -> ``(wb, h*_L, h*_R, u*_L, u*_R, h~_L, h~_R, q~_L, q~_R, corr_L, corr_R)``:
        ``wb = 1`` where both members are in one regime and the steady state through the pair
        exists, ``corr`` the sources ``f^q(U) - f^q(U*)`` (without ``_energy_fix``, which
        ``pair_flux`` adds); ``wb = 0`` and the members' own values otherwise."""
        g = self.real(self.g_value)
        h_L, u_L, Z_L = state_L.h, state_L.u, state_L.Z
        h_R, u_R, Z_R = state_R.h, state_R.u, state_R.Z
        hs_L, hs_R, us_L, us_R = h_L, h_R, u_L, u_R
        ht_L, ht_R, qt_L, qt_R = h_L, h_R, h_L * u_L, h_R * u_R
        corr_L = ti.cast(0.0, self.real)
        corr_R = ti.cast(0.0, self.real)
        wb = 0
        sub = 0
        if carry:
            q_L, q_R = h_L * u_L, h_R * u_R
            gh3_L = g * h_L * h_L * h_L
            gh3_R = g * h_R * h_R * h_R
            if q_L * q_L < gh3_L and q_R * q_R < gh3_R:
                wb, sub = 1, 1                       # both subcritical: up to max Z
            elif q_L * q_L > gh3_L and q_R * q_R > gh3_R:
                wb, sub = 1, 0                       # both supercritical: down to min Z
            if wb == 1:
                half = self.pair_half(k, L)
                ht_L, qt_L, Zt_L, src_L = self._extrapolate(state_L, slopes_L, state_R, half, sub)
                ht_R, qt_R, Zt_R, src_R = self._extrapolate(state_R, slopes_R, state_L, -half, sub)
                hs_L, hs_R = ht_L, ht_R
                ok = 1
                if Zt_L != Zt_R:
                    if (Zt_L < Zt_R) == (sub == 1):
                        hs_L, ok = self._carry(ht_L, qt_L, Zt_R - Zt_L, sub)
                        if qt_L != 0.0 and self._thinned(hs_L, ht_L, sub):
                            ok = 0      # thinned: r = h/h* - 1 large in _energy_fix (docs §8)
                    else:
                        hs_R, ok = self._carry(ht_R, qt_R, Zt_L - Zt_R, sub)
                        if qt_R != 0.0 and self._thinned(hs_R, ht_R, sub):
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
        return wb, hs_L, hs_R, us_L, us_R, ht_L, ht_R, qt_L, qt_R, corr_L, corr_R

    @ti.func
    def _thinned(self, h_s, h, sub):
        """Whether a carry from ``h`` to ``h_s`` thins the member by more than ``thinning``
        (subcritical, supercritical): it then falls back to the hydrostatic pair, where
        ``r = h/h* - 1`` in ``_energy_fix`` is large (docs §8: thin fast films carried down a
        steep bed at ``r > 1``; a lake's noise over a spike of 99 % of the depth at ``r = 99``).
        ``MovingBalance`` thins by 2 at most; ``balance="auto"``, which carries no films, by
        ``auto.THINNING`` subcritically (a dam break up a bed step carries the upstream state
        onto the step at ``r`` up to about 5)."""
        ratio = self.real(self.thinning[0])
        if sub == 0:
            ratio = self.real(self.thinning[1])
        return ratio * h_s < h

    @ti.func
    def hydrostatic(self, h_L, H_L, Z_L, h_R, H_R, Z_R):
        """The hydrostatic reconstruction of Audusse et al. (2004) of the members ``(h, H, Z)``
        -> ``(h*_L, h*_R, corr_L, corr_R)``: ``h* = max(0, H - max Z)``, ``corr = g (h^2 -
        h*^2) / 2`` (``pair``'s fallback, on the members' own states)."""
        g = self.real(self.g_value)
        z_top = ti.max(Z_L, Z_R)
        hs_L = ti.max(0.0, H_L - z_top)
        hs_R = ti.max(0.0, H_R - z_top)
        corr_L = 0.5 * g * (h_L * h_L - hs_L * hs_L)
        corr_R = 0.5 * g * (h_R * h_R - hs_R * hs_R)
        return hs_L, hs_R, corr_L, corr_R

    @ti.func
    def pair_flux(self, wb, hs_L, hs_R, us_L, us_R, ht_L, ht_R, qt_L, qt_R, corr_L, corr_R):
        """``(F^h, Phi_L, Phi_R)`` from the reconstructed states ``U*``: the flux ``F(U*_L,
        U*_R)``, ``Phi_M = F^q + corr_M``, plus each carried member's ``_energy_fix`` where
        ``wb = 1``."""
        g = self.real(self.g_value)
        F_h, F_q = self.flux(hs_L, us_L, ti.sqrt(g * hs_L), hs_R, us_R, ti.sqrt(g * hs_R), g)
        if wb == 1:
            corr_L += self._energy_fix(ht_L, qt_L, hs_L, us_L, F_h, F_q)
            corr_R += self._energy_fix(ht_R, qt_R, hs_R, us_R, F_h, F_q)
        return F_h, F_q + corr_L, F_q + corr_R

    # ------------------------------------------------------------ a particle's sums
    @ti.func
    def start_sums(self):
        return self.Sums.zero()

    @ti.func
    def accumulate(self, sums, c, right, left):
        """``sums`` plus ``c_k`` times particle ``i``'s share of its right pair ``(i, i + k)``
        (as its left member) and of its left pair ``(i - k, i)`` (as its right member)."""
        out = sums
        out.mass = sums.mass + c * (right.mass - left.mass)
        out.momentum = sums.momentum + c * (right.left - left.right)
        return out

    @ti.func
    def balance_rates(self, state, sums):
        """``(dh/dt, dhu/dt)``: the source is in the pair contributions."""
        return -sums.mass, -sums.momentum
