"""``balance="rest"``: the poster's well-balanced scheme, which keeps the lake at rest to
round-off (``docs/scheme.md`` §2, ``docs/scheme_notes.md``).

For a pair ``(L, R)``, ``x_L < x_R``, ``R = L + k``, with free surfaces ``H = h + Z`` and
fractions ``X = h / H``, a two-point flux ``F`` of the flat system gives ``(F^H, F^Hu)``; the
upwind side of ``F^H`` (where ``F^H = 0``: the member of the smaller ``(X, H)``, so a mirror
image picks the mirror member) gives ``X_LR`` and ``H_LR``. With the lattice pair coefficients ``c_k``
and ``A[f]_i = sum_k c_k (f_{i,i+k} - f_{i-k,i})`` the rates are

    dh_i/dt  = - A[X F^H]_i
    dhu_i/dt = - A[X F^Hu]_i + s_i
    s_i   = g/2 (A[X H^2 (1-X)] + H_i^2 A[X^2]) - g Xbar_i H_i (A[H (1-X)] + H_i A[X - 1])
    Xbar_i = A[X^2]_i / (2 A[X - 1]_i)     (clipped to the range of X around i)

Records: ``State (h, H, u, X, c)`` with ``c = sqrt(g H)``; ``Slopes (H, u, X, dry)``; a pair's
upwind values ``Pair (mass, momentum, hZ, Z, X2, Xm1)`` = ``(X F^H, X F^Hu, X H^2 (1 - X),
H (1 - X), X^2, X - 1)`` (``X H^2 (1 - X) = h Z`` and ``H (1 - X) = Z`` at the upwind member);
``Sums``: their sums ``A[.]`` and the range ``Xm1_lo .. Xm1_hi`` of ``X_ij - 1`` over the pairs
of the particle. On a flat bed (``flat``) ``X = 1``, the source vanishes and a pair is only
``(mass, momentum)``.

Compile-time choices: ``flat``, ``wet`` (no dry particle can occur: no wet/dry guards),
``banks`` (dry banks at shorelines), ``order`` (2: MUSCL along the pair), the flux, the limiter,
the limiter at moving bores and the bound of a pair's fraction over tall bottoms
(``fraction_cap``).
"""
import taichi as ti

from . import limiters
from ..runtime.fields import SceneValue
from .base import PairScheme
from .records import Record


@ti.data_oriented
class RestBalance(PairScheme):
    """The poster's scheme, ``balance="rest"``; ``xbar_tol`` (``64 eps sum_k c_k``) is the
    scene's field of that name."""

    xbar_tol = SceneValue()

    def __init__(self, choices, fields):
        super().__init__(choices, fields)
        real = self.real
        self.banks = bool(choices.banks) and not self.flat and not self.wet   # shorelines can occur
        self.x_cap = choices.fraction_cap is not None
        self.x_ratio = float(choices.fraction_cap) if self.x_cap else 0.0
        self.State = Record(real, ("h", "H", "u", "X", "c"))
        self.Slopes = Record(real, ("H", "u", "X", "dry"))
        terms = ("mass", "momentum") if self.flat else ("mass", "momentum", "hZ", "Z", "X2", "Xm1")
        self.Pair = Record(real, terms)
        self.Sums = Record(real, terms if self.flat else terms + ("Xm1_lo", "Xm1_hi"))

    # ------------------------------------------------------------ one particle
    @ti.func
    def state_of(self, h, hu, Z):
        """``(h, H, u, X, c)`` of one particle (computed once per particle, not once per pair)."""
        H = h + Z
        X = ti.cast(1.0, self.real)
        if ti.static(not self.flat):
            X = self.fraction(h, H)
        c = ti.sqrt(self.real(self.g_value) * H)
        return self.State.type(h=h, H=H, u=self.velocity(h, hu), X=X, c=c)

    @ti.func
    def with_depth(self, state, h, hu):
        """``state`` with the depth ``h`` and discharge ``hu`` the sources gave it (its bed kept)."""
        H = state.H + (h - state.h)
        return self.State.type(h=h, H=H, u=self.velocity(h, hu), X=self.fraction(h, H),
                               c=ti.sqrt(self.real(self.g_value) * H))

    @ti.func
    def slopes_of(self, m, st0, st1, st2):
        """Order 2: limited slopes of ``(H, u, X)`` at the middle of three consecutive states
        (``bore_limiter`` for all three where they straddle a moving bore), ``dry`` = 1
        where the stencil holds a (nearly) dry particle. ``X`` takes the bore limiter with
        ``H``: a pair's bed is ``H (1 - X)`` at its reconstructed upwind state, and with MC's
        ``X`` beside minmod's ``H`` it left ``Z`` across a bore on a raised bed, a momentum
        source that did not shrink with n (docs/fully_well_balanced.md §8, issue 22). ``m`` is
        the middle particle (irregular particles: slopes per unit length, ``spacings``)."""
        out = self.Slopes.zero()
        if ti.static(self.order == 2):
            limit = ti.static(self.limiter)
            geo = self.spacings(m)
            out = self.Slopes.type(H=self.slope(limit, st0.H, st1.H, st2.H, geo),
                                   u=self.slope(limit, st0.u, st1.u, st2.u, geo),
                                   X=self.slope(limit, st0.X, st1.X, st2.X, geo),
                                   dry=self.near_dry(st0.h, st1.h, st2.h))
            if ti.static(self.limits_bores):
                bore = ti.static(self.bore_limiter)
                if self.moving_bore(st0, st1, st2):
                    out.H = self.slope(bore, st0.H, st1.H, st2.H, geo)
                    out.u = self.slope(bore, st0.u, st1.u, st2.u, geo)
                    out.X = self.slope(bore, st0.X, st1.X, st2.X, geo)
        return out

    @ti.func
    def predict(self, state, slopes, f):
        """MUSCL–Hancock's predictor: the particle ``state`` at ``t + dt/2`` from its limited
        slopes (per particle spacing), ``f = dt / (2 dx)``, by the quasi-linear form of the
        shallow-water equations (van Leer 1984; Toro 2009, §14.4): ``H_t = -(u h_x + h u_x)``
        with ``h_x = X H_x + H X_x``, ``u_t = -(u u_x + g H_x)``; ``X = h / H`` after. The lake
        at rest (``H_x = u = u_x = 0``) is kept exactly. The state itself where its stencil is
        (nearly) dry, where ``f = 0`` (a redone attempt) or where the predicted depth would not
        be positive."""
        out = state
        if ti.static(self.predicted):
            if slopes.dry == 0.0 and f != 0.0:
                g = self.real(self.g_value)
                h, H, u, X = state.h, state.H, state.u, state.X
                h_x = X * slopes.H + H * slopes.X
                H_new = H - f * (u * h_x + h * slopes.u)
                u_new = u - f * (u * slopes.u + g * slopes.H)
                dh = H_new - H
                h_new = h + dh
                if h_new > 0.0:
                    H_new = H + dh                   # H itself where h is unchanged
                    X_new = state.X                  # flat: 1
                    if ti.static(not self.flat):
                        X_new = self.fraction(h_new, H_new)
                    out = self.State.type(h=h_new, H=H_new, u=u_new, X=X_new,
                                          c=ti.sqrt(g * H_new))
        return out

    # ------------------------------------------------------------ one pair
    @ti.func
    def pair(self, k: ti.template(), L, state_L, state_R, slopes_L, slopes_R):
        """The upwind values of the pair ``(L, L + k)``.

        Order 2 (scheme_notes §3): ``H``, ``u`` and ``X`` are extrapolated from both members to
        the pair midpoint with their limited slopes and kept within the pair's range (MUSCL
        along the pair); pairs whose slope stencils touch a (nearly) dry particle stay first
        order, which keeps ``h >= 0`` at moving shorelines.
        Tall bottoms (docs/tall_topography.md): ``X_ij = min(X_up, x_ratio max(X*, min X))``,
        ``X*`` the upwind fraction above the pair's higher bottom, ``min X`` over the wet
        members; ``H_ij = H_up``.
        Dry banks (scheme_notes §2): a pair whose dry member (``h = 0``, so ``H = Z``) stands at
        or above the wet member's free surface is a bank for both: ``F^H = 0``,
        ``F^Hu = g H_w^2 / 2`` and ``X``, ``H`` of the wet member ``w`` (its hydrostatic
        pressure, no reflection), so the pair moves no mass and the lake at rest holds.
        """
        g = self.real(self.g_value)
        h_L, H_L, u_L, X_L, c_L = state_L.h, state_L.H, state_L.u, state_L.X, state_L.c
        h_R, H_R, u_R, X_R, c_R = state_R.h, state_R.H, state_R.u, state_R.X, state_R.c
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
                smooth = smooth and slopes_L.dry == 0.0 and slopes_R.dry == 0.0
            if smooth:
                half = self.pair_half(k, L)     # q_L + (k/2) s_L and q_R - (k/2) s_R
                if ti.static(self.predicted and k == 1):
                    # MUSCL–Hancock: the predicted state plus half its slope, not clipped to
                    # the pair's predicted interval; H >= 0 is the one guard kept
                    H_L = ti.max(H_L + half * slopes_L.H, self.real(0.0))
                    H_R = ti.max(H_R - half * slopes_R.H, self.real(0.0))
                    u_L, u_R = u_L + half * slopes_L.u, u_R - half * slopes_R.u
                else:
                    H_L, H_R = (limiters.between(H_L + half * slopes_L.H, H_L, H_R),
                                limiters.between(H_R - half * slopes_R.H, H_L, H_R))
                    u_L, u_R = (limiters.between(u_L + half * slopes_L.u, u_L, u_R),
                                limiters.between(u_R - half * slopes_R.u, u_L, u_R))
                if ti.static(not self.flat):
                    X_L, X_R = (limiters.between(X_L + half * slopes_L.X, X_L, X_R),
                                limiters.between(X_R - half * slopes_R.X, X_L, X_R))
                c_L = ti.sqrt(g * H_L)
                c_R = ti.sqrt(g * H_R)
        F_H, F_q = self.flux(H_L, u_L, c_L, H_R, u_R, c_R, g)
        if ti.static(self.banks):
            if bank == 1:               # the bank: no mass, the wet side's hydrostatic pressure
                F_H = self.real(0.0)
                F_q = self.real(0.5) * g * H_L * H_L
        out = self.Pair.zero()
        if ti.static(self.flat):
            out = self.Pair.type(mass=F_H, momentum=F_q)
        else:
            # upwind by the sign of F^H; where nothing flows (F^H = 0, also -0) the member of
            # the smaller (X, H), not always L: a mirror image must pick the mirror member (an
            # L-biased tie next to a thin film on a spike made h asymmetric by 7.6e-4 in a step)
            X, H = X_L, H_L
            if F_H < 0.0 or (F_H == 0.0 and (X_R < X_L or (X_R == X_L and H_R < H_L))):
                X, H = X_R, H_R
            # The pair fraction is bounded by x_ratio times the upwind member's fraction above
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
            out = self.Pair.type(mass=X * F_H, momentum=X * F_q, hZ=X * H * H * (1 - X),
                                 Z=H * (1 - X), X2=X * X, Xm1=X - 1)
        return out

    # ------------------------------------------------------------ a particle's sums
    @ti.func
    def start_sums(self):
        out = self.Sums.zero()
        if ti.static(not self.flat):
            out.Xm1_hi = ti.cast(-1.0, self.real)   # the range of X_ij - 1 starts empty: [0, -1]
        return out

    @ti.func
    def accumulate(self, sums, c, right, left):
        """``sums`` plus ``c_k`` times the difference of particle ``i``'s right pair
        ``(i, i + k)`` and left pair ``(i - k, i)`` (the pair values are the same for both
        members), and the range of ``X_ij - 1`` widened by both."""
        out = sums
        out.mass = sums.mass + c * (right.mass - left.mass)
        out.momentum = sums.momentum + c * (right.momentum - left.momentum)
        if ti.static(not self.flat):
            out.hZ = sums.hZ + c * (right.hZ - left.hZ)
            out.Z = sums.Z + c * (right.Z - left.Z)
            out.X2 = sums.X2 + c * (right.X2 - left.X2)
            out.Xm1 = sums.Xm1 + c * (right.Xm1 - left.Xm1)
            out.Xm1_lo = ti.min(sums.Xm1_lo, right.Xm1, left.Xm1)
            out.Xm1_hi = ti.max(sums.Xm1_hi, right.Xm1, left.Xm1)
        return out

    @ti.func
    def add_pair(self, sums, c, pair):
        """``sums`` plus ``c`` times one pair's values and the range of ``X_ij - 1`` widened
        by it: the plane's particles anywhere weight each pair on its own (``c = s beta e``)."""
        out = sums
        out.mass = sums.mass + c * pair.mass
        out.momentum = sums.momentum + c * pair.momentum
        if ti.static(not self.flat):
            out.hZ = sums.hZ + c * pair.hZ
            out.Z = sums.Z + c * pair.Z
            out.X2 = sums.X2 + c * pair.X2
            out.Xm1 = sums.Xm1 + c * pair.Xm1
            out.Xm1_lo = ti.min(sums.Xm1_lo, pair.Xm1)
            out.Xm1_hi = ti.max(sums.Xm1_hi, pair.Xm1)
        return out

    @ti.func
    def merge_sums(self, sums, other):
        """The sums of two sets of pairs, ``sums`` and ``other`` (each from ``start_sums``):
        the same in either order, to the bit (the plane adds its two diagonal directions so,
        keeping mirror images mirror images)."""
        out = sums
        out.mass = sums.mass + other.mass
        out.momentum = sums.momentum + other.momentum
        if ti.static(not self.flat):
            out.hZ = sums.hZ + other.hZ
            out.Z = sums.Z + other.Z
            out.X2 = sums.X2 + other.X2
            out.Xm1 = sums.Xm1 + other.Xm1
            out.Xm1_lo = ti.min(sums.Xm1_lo, other.Xm1_lo)
            out.Xm1_hi = ti.max(sums.Xm1_hi, other.Xm1_hi)
        return out

    @ti.func
    def balance_rates(self, state, sums):
        """``(dh/dt, dhu/dt)`` from the pair sums. The source is the poster's, rearranged with
        ``Xbar A[X - 1] = A[X^2] / 2`` so the balance with the momentum flux at rest does not
        pass through ``Xbar``; it only multiplies the last bracket, which vanishes at rest, and
        is clipped to the range of ``X`` around ``i`` where the ratio is ill-conditioned
        (scheme_notes §1)."""
        rate_h = -sums.mass
        rate_hu = -sums.momentum
        if ti.static(not self.flat):
            g = self.real(self.g_value)
            H_i = state.H
            X_i = state.X
            lo = ti.min(sums.Xm1_lo + 1, X_i)
            hi = ti.max(sums.Xm1_hi + 1, X_i)
            x_bar = X_i
            if ti.abs(sums.Xm1) > self.real(self.xbar_tol):      # else round-off (scheme_notes §1)
                x_bar = ti.min(ti.max(self.real(0.5) * sums.X2 / sums.Xm1, lo), hi)
            rate_hu = (-sums.momentum + self.real(0.5) * g * (sums.hZ + H_i * H_i * sums.X2)
                       - g * x_bar * H_i * (sums.Z + H_i * sums.Xm1))
        return rate_h, rate_hu
