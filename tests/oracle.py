"""A second, independent implementation of the scheme's rates and time steps, in numpy.

Written from the formulas (``docs/scheme.md`` §2, ``docs/scheme_notes.md`` §1–3, the docstrings
of ``sphsw_ti/scheme/``, ``stepping/``, ``boundaries/ghosts.py``),
whole arrays at a time, not by following the Taichi sweeps: every pair ``(L, L + k)`` of the
lattice is evaluated once for each offset ``k``, and a particle's rate is

    A[f]_i = sum_k c_k (f_{i,i+k} - f_{i-k,i})
    dh_i/dt  = - A[X F^H]_i
    dhu_i/dt = - A[X F^Hu]_i + g/2 (A[X H^2 (1-X)] + H_i^2 A[X^2])
               - g Xbar_i H_i (A[H (1-X)] + H_i A[X - 1])
    Xbar_i = A[X^2]_i / (2 A[X - 1]_i), clipped to the range of X_i and the pair values X_ij,
             and X_i where |A[X - 1]_i| <= 64 eps sum_k c_k (round-off: scheme_notes §1).

Pair values: free surface ``H = h + Z`` (``Z`` shifted so that its minimum is 0), ``X = h/H``
(1 where ``H = 0``), ``u = hu/h`` (desingularized below ``1e-10 max h0``); dry banks (a dry
member at or above the wet member's free surface: ``F^H = 0``, ``F^Hu = g H_w^2/2``, the wet
member's ``X`` and ``H``); at order 2 ``H, u, X`` of both members extrapolated to the pair
midpoint with limited slopes (mc or minmod of the two one-sided differences; ``H``, ``u`` and
``X`` by ``bore_limiter`` where the stencil ``(i-1, i, i+1)`` is a moving bore: ``|h2 - h0| > 0.1
min h``, ``min h > 0.1 max h``, ``min h > 1e-3 max h0``, ``|H2 - H0| > |h2 - h0| / 2``,
``u0 - u2 > |h2 - h0| sqrt(g (h0 + h2) / (2 h0 h2)) / 2``, ``|h2 u2 - h0 u0| > |h2 - h0|
sqrt(g (h0 + h2) / 2) / 4``) and clipped to
the pair's interval, except in bank pairs and where a slope stencil holds a particle with
``h <= 1e-6 max h0``; the flux (HLL or Rusanov) of the reconstructed states; ``X`` and ``H``
upwinded by the sign of ``F^H``.

Ghosts: ``G = K (+1 at order 2)`` particles a side, mirror images at a wall (``h``, ``-hu``,
``Z``), copies from the other end for periodic boundaries.

Irregular particles (``Scheme.x``, issue 23): ``c_k`` at unit spacing, ghosts mirrored across
the ends (``2a - x``) or shifted by the period, ``omega_i = sum_k c_k (x_{i+k} - x_{i-k}) / 2``,
rates ``A[f]_i / omega_i``; order 2's differences per unit length (over the actual gaps) and
the midpoint at half the pair's distance; the step bound's speed at ``i`` times the largest
``1 / omega_j`` over ``|j - i| <= K``; clipped mass ``sum omega_i (-h_i)``.

Time: SSP stages in increment form ``dst = u0 + (1 - a)(src + dt L(src) - u0)``, ``h < 0``
clipped to ``(0, 0)``; ``dt = cfl / (lambda abs_sum)`` from the wave speed
``max |u| + sqrt(g H)`` of the step's start (``abs_sum = sum_k c_k``, doubled at order 2); an
attempt whose intermediate stage is faster than ``1 / (dt abs_sum)`` is redone with
``dt = cfl / (lambda_stage abs_sum)`` (scheme_notes §2b).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# the thresholds are the solver's (the oracle restates the formulas, not the constants)
from sphsw_ti.scheme.base import (BORE_COMPRESSION, BORE_DEPTH, BORE_JUMP, BORE_SPEED,
                                  BORE_SURFACE, BORE_WET)

EPS = float(np.finfo(np.float64).eps)


# ---------------------------------------------------------------- kernels and coefficients
def _dtheta(kernel: str, q):
    """Derivative of the kernel profile ``theta(q)`` on ``0 <= q < 1`` (smoothing.py's names)."""
    q = np.asarray(q, dtype=np.float64)
    if kernel == "bell":                       # theta = exp(-1 / (1 - q^2))
        s = 1.0 - q * q
        return np.exp(-1.0 / s) * (-2.0 * q / s ** 2)
    if kernel == "wendland_c2":                # theta = (1 - q)^3 (1 + 3q)
        return -12.0 * q * (1.0 - q) ** 2
    if kernel == "cubic_spline":               # Monaghan's M4 in s = 2q
        s = 2.0 * q
        return 2.0 * np.where(s < 1.0, -3.0 * s + 2.25 * s * s, -0.75 * (2.0 - s) ** 2)
    raise ValueError(kernel)


def pair_coefficients(kernel: str, kappa: float, dx: float) -> tuple:
    """``c_k``, ``k = 1 .. K``: proportional to ``W'_{i,i+k}`` (``-theta'(k/kappa)``) and
    renormalized so that ``sum_k c_k k dx = 1`` (the discrete gradient is exact on linear
    functions, scheme.md §4)."""
    k = np.arange(1, int(math.ceil(kappa)))
    w = -_dtheta(kernel, k / kappa)
    k, w = k[w > 0.0], w[w > 0.0]
    return tuple(float(c) for c in w / (dx * np.sum(k * w)))


# ---------------------------------------------------------------- the scheme's pieces
def limiter(name: str, a, b):
    """Limited slope from the one-sided differences ``a``, ``b``; 0 unless ``a b > 0``."""
    same = a * b > 0.0
    if name == "minmod":
        out = np.where(np.abs(a) < np.abs(b), a, b)
    elif name == "mc":
        out = np.sign(a) * np.minimum(np.minimum(2.0 * np.abs(a), 2.0 * np.abs(b)),
                                      0.5 * np.abs(a + b))
    else:
        raise ValueError(name)
    return np.where(same, out, 0.0)


def moving_bore(s, h, u, H):
    """Where the stencil ``(i - 1, i, i + 1)`` of particles ``1 .. size - 2`` is a moving bore
    (the module docstring's six conditions)."""
    h0, h1, h2, u0, u2 = h[:-2], h[1:-1], h[2:], u[:-2], u[2:]
    h_min = np.minimum(np.minimum(h0, h1), h2)
    dh = np.abs(h2 - h0)
    ok = (dh > BORE_JUMP * h_min) & (h_min > BORE_WET * np.maximum(np.maximum(h0, h1), h2))
    ok &= h_min > BORE_DEPTH * (1e-6 * s.h_scale)        # BORE_DEPTH shore depths
    ok &= np.abs(H[2:] - H[:-2]) > BORE_SURFACE * dh      # the surface jumps, not the bed
    with np.errstate(divide="ignore", invalid="ignore"):
        jump_u = dh * np.sqrt(s.g * (h0 + h2) / (2.0 * h0 * h2))
        ok &= u0 - u2 > BORE_COMPRESSION * jump_u
        ok &= np.abs(h2 * u2 - h0 * u0) > BORE_SPEED * dh * np.sqrt(0.5 * s.g * (h0 + h2))
    return ok


def flux(name: str, HL, uL, HR, uR, g):
    """Two-point flux of the flat system in ``(H, Hu)``: HLL (Davis speeds) or Rusanov."""
    cL, cR = np.sqrt(g * HL), np.sqrt(g * HR)
    fHL, fHR = HL * uL, HR * uR
    fqL, fqR = fHL * uL + 0.5 * g * HL * HL, fHR * uR + 0.5 * g * HR * HR
    if name == "rusanov":
        a = np.maximum(np.abs(uL) + cL, np.abs(uR) + cR)
        return (0.5 * (fHL + fHR) - 0.5 * a * (HR - HL),
                0.5 * (fqL + fqR) - 0.5 * a * (HR * uR - HL * uL))
    if name != "hll":
        raise ValueError(name)
    sL = np.minimum(uL - cL, uR - cR)
    sR = np.maximum(uL + cL, uR + cR)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / (sR - sL)
        mid_H = ((sR * fHL - sL * fHR) + sL * sR * (HR - HL)) * inv
        mid_q = ((sR * fqL - sL * fqR) + sL * sR * (HR * uR - HL * uL)) * inv
    F_H = np.where(sL >= 0.0, fHL, np.where(sR <= 0.0, fHR, mid_H))
    F_q = np.where(sL >= 0.0, fqL, np.where(sR <= 0.0, fqR, mid_q))
    return F_H, F_q


@dataclass(frozen=True)
class Scheme:
    coefficients: tuple
    order: int = 2
    flux: str = "hll"
    limiter: str = "mc"
    bc: str = "wall"            # "wall" (both sides) or "periodic"
    banks: bool = True
    integrator: str = "ssprk2"
    cfl: float = 0.9
    g: float = 9.81
    h_scale: float = 1.0        # max h0 of the scene the simulation was built with
    x_ratio: float = 1.5        # X_ij <= x_ratio X*_ij (docs/tall_topography.md); None: off
    balance: str = "rest"       # "moving": moving_rates (docs/fully_well_balanced.md)
    bore_limiter: str | None = "minmod"     # H, u, X at moving bores (order 2); None: limiter
    x: object = None            # irregular particles: their positions (None: the lattice)
    domain: tuple = (0.0, 10.0)

    @property
    def K(self):
        return len(self.coefficients)

    @property
    def G(self):
        return self.K + (1 if self.order == 2 else 0)

    @property
    def abs_sum(self):
        """``sum_k c_k``, doubled at order 2 (MUSCL's step bound is half the first-order one)."""
        return float(sum(self.coefficients)) * (2.0 if self.order == 2 else 1.0)

    @property
    def weights(self):
        return {"euler": (0.0,), "ssprk2": (0.0, 0.5)}[self.integrator]


def geometry(s: Scheme):
    """Irregular particles: ``(x over -G .. n + G - 1, omega_i, speed scale over 0 .. n-1)``."""
    x, G, K = np.asarray(s.x, dtype=np.float64), s.G, s.K
    a, b = s.domain
    P = G + K
    if s.bc == "periodic":
        xe = np.concatenate([x[-P:] - (b - a), x, x[:P] + (b - a)])
    else:
        xe = np.concatenate([2 * a - x[:P][::-1], x, 2 * b - x[-P:][::-1]])
    n = x.size
    omega = np.zeros(n + 2 * P)
    for i in range(K, n + 2 * P - K):
        omega[i] = sum(c * 0.5 * (xe[i + k] - xe[i - k]) for k, c in enumerate(s.coefficients, 1))
    scale = np.array([max(1.0 / omega[j] for j in range(i - K, i + K + 1))
                      for i in range(P, P + n)])
    return xe[K:-K], omega[P:P + n], scale


def with_ghosts(s: Scheme, h, hu, Z):
    """``h, hu, Z`` over the particles ``-G .. n + G - 1``."""
    mode = {"wall": "symmetric", "periodic": "wrap"}[s.bc]
    sign = -1.0 if s.bc == "wall" else 1.0
    hg, Zg = np.pad(h, s.G, mode=mode), np.pad(Z, s.G, mode=mode)
    hug = np.pad(hu, s.G, mode=mode)
    hug[:s.G] *= sign
    hug[-s.G:] *= sign
    return hg, hug, Zg


def velocity(s: Scheme, h, hu):
    eps2 = (1e-10 * s.h_scale) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(h * h >= eps2, hu / h,
                        np.where(h > 0.0, 2.0 * h * hu / (h * h + eps2), 0.0))


def wave_speed(s: Scheme, h, hu, Z) -> float:
    """``max |u| + sqrt(g H)`` over the real particles (times the speed scale, irregular)."""
    speed = np.abs(velocity(s, h, hu)) + np.sqrt(s.g * (h + Z))
    if s.x is not None:
        speed = speed * geometry(s)[2]
    return float(np.max(speed))


def _branch_root(e, k, hc, sub):
    """Root of ``x + k/x^2 = e`` on the sub (``x >= hc``) or super (``x <= hc``) branch, by
    bisection to the last bit (``e >= 1.5 hc``, ``k > 0``)."""
    lo = np.where(sub, hc, np.sqrt(k / e))
    hi = np.where(sub, e, hc)
    for _ in range(2000):
        mid = 0.5 * (lo + hi)
        f = mid + k / (mid * mid) - e
        root_below = np.where(sub, f > 0.0, f < 0.0)
        new_lo, new_hi = np.where(root_below, lo, mid), np.where(root_below, mid, hi)
        if np.array_equal(new_lo, lo) and np.array_equal(new_hi, hi):
            break
        lo, hi = new_lo, new_hi
    return 0.5 * (lo + hi)


def moving_rates(s: Scheme, h, hu, Z):
    """``balance="moving"`` at order 1: for each pair ``(L, R)``, both members wet (above
    ``1e-6 h_scale``), in one regime, the carry not more than halving a moving member's depth,
    and the head ``h + q^2/(2 g h^2)`` of the member on the
    lower bottom reaching the higher bottom (``> 1.5 h_c`` there): subcritical, that member
    carried up to the higher bottom with its ``q`` and ``x + q^2/(2 g x^2) + Z``;
    supercritical, the member on the higher bottom carried down the same way; ``u* = q / h*``,
    ``Phi_M = F^q(U*) + f^q(U_M) - f^q(U*_M)``, plus for the carried member (``q != 0``)
    ``(h/h* - 1) ((F^q - f^q(U*)) - (u + u*) (F^h - q))`` (its energy term). Otherwise
    ``h* = max(0, H - max Z)``, ``u* = u``, ``Phi_M = F^q(U*) + g (h_M^2 - h*_M^2)/2``.
    ``dh_i/dt = -sum_k c_k (F^h_{i,i+k} - F^h_{i-k,i})``,
    ``dhu_i/dt = -sum_k c_k (Phi_L(i, i+k) - Phi_R(i-k, i))``."""
    n, G, g = h.size, s.G, s.g
    he, hue, Ze = with_ghosts(s, h, hu, Z)
    u = velocity(s, he, hue)
    rate_h, rate_hu = np.zeros(n), np.zeros(n)
    for k, c in enumerate(s.coefficients, start=1):
        L = np.arange(G - k, G + n)
        R = L + k
        hL, hR, uL, uR, ZL, ZR = he[L], he[R], u[L], u[R], Ze[L], Ze[R]
        qL, qR = hL * uL, hR * uR
        wet = (hL > 1e-6 * s.h_scale) & (hR > 1e-6 * s.h_scale)
        subL, subR = qL * qL < g * hL ** 3, qR * qR < g * hR ** 3
        supL, supR = qL * qL > g * hL ** 3, qR * qR > g * hR ** 3
        sub = wet & subL & subR
        sup = wet & supL & supR
        wb = sub | sup
        hsL, hsR = hL.copy(), hR.copy()
        with np.errstate(divide="ignore", invalid="ignore"):
            for hm, um, Zm, Zo in ((hL, uL, ZL, ZR), (hR, uR, ZR, ZL)):
                # the lower member's head must reach the higher bottom (both regimes)
                kk = 0.5 * (hm * um) ** 2 / g
                e = hm + kk / (hm * hm) - (Zo - Zm)
                reach = (kk == 0.0) | ((e > 0.0) & (4.0 * e ** 3 > 27.0 * kk))
                wb &= ~((Zm < Zo) & ~reach)
            sub &= wb
            sup &= wb
            for hm, um, Zm, Zo, hs in ((hL, uL, ZL, ZR, hsL), (hR, uR, ZR, ZL, hsR)):
                kk = 0.5 * (hm * um) ** 2 / g
                hc = np.cbrt(2.0 * kk)
                up = sub & (Zm < Zo)           # carried up (subcritical)
                down = sup & (Zm > Zo)         # carried down (supercritical)
                e = hm + kk / (hm * hm) + np.where(up, -(Zo - Zm), Zm - Zo)
                move = up | down
                still = move & (kk == 0.0)
                hs[still] = np.maximum(e[still], 0.0)
                solve = move & (kk > 0.0)
                if solve.any():
                    hs[solve] = _branch_root(e[solve], kk[solve], hc[solve], up[solve])
                # a carry that more than halves a moving member's depth: the hydrostatic pair
                far = solve & (2.0 * hs < hm)
                wb &= ~far
                hs[far] = hm[far]
            usL = np.where(wb & (hsL != hL), np.where(hsL > 0, qL / hsL, 0.0), uL)
            usR = np.where(wb & (hsR != hR), np.where(hsR > 0, qR / hsR, 0.0), uR)
        top = np.maximum(ZL, ZR)
        hsL = np.where(wb, hsL, np.maximum(0.0, (hL + ZL) - top))
        hsR = np.where(wb, hsR, np.maximum(0.0, (hR + ZR) - top))
        F_h, F_q = flux(s.flux, hsL, usL, hsR, usR, g)
        corrL = 0.5 * g * (hL * hL - hsL * hsL) + np.where(wb, qL * uL - hsL * usL * usL, 0.0)
        corrR = 0.5 * g * (hR * hR - hsR * hsR) + np.where(wb, qR * uR - hsR * usR * usR, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            for hm, qm, um, hs, us, corr in ((hL, qL, uL, hsL, usL, corrL),
                                             (hR, qR, uR, hsR, usR, corrR)):
                # the carried member's energy term: r ((F^q - f^q(U*)) - (u + u*) (F^h - q))
                fix = wb & (hs != hm) & (qm != 0.0) & (hs > 0.0)
                delta = (hm / hs - 1.0) * ((F_q - (qm * us + 0.5 * g * hs * hs))
                                           - (um + us) * (F_h - qm))
                corr[fix] += delta[fix]
        PhiL, PhiR = F_q + corrL, F_q + corrR
        rate_h -= c * (F_h[k:] - F_h[:n])
        rate_hu -= c * (PhiL[k:] - PhiR[:n])
    if s.x is not None:
        omega = geometry(s)[1]
        rate_h, rate_hu = rate_h / omega, rate_hu / omega
    return rate_h, rate_hu


def rates(s: Scheme, h, hu, Z):
    """``(dh/dt, dhu/dt)`` of the real particles; ``Z`` in the internal datum (min 0)."""
    if s.balance == "moving":
        return moving_rates(s, h, hu, Z)
    n, G, g = h.size, s.G, s.g
    he, hue, Ze = with_ghosts(s, h, hu, Z)
    H = he + Ze
    with np.errstate(divide="ignore", invalid="ignore"):
        X = np.where(H > 0.0, he / H, 1.0)
    u = velocity(s, he, hue)
    xe = None if s.x is None else geometry(s)[0]
    if s.order == 2:           # slopes of (H, u, X) at every particle with both neighbours
        slope = {}
        bore = moving_bore(s, he, u, H) if s.bore_limiter is not None else None
        for name, q in (("H", H), ("u", u), ("X", X)):
            sl = np.zeros_like(q)
            fwd, bwd = q[2:] - q[1:-1], q[1:-1] - q[:-2]
            if xe is not None:            # per unit length over the actual gaps
                fwd, bwd = fwd / (xe[2:] - xe[1:-1]), bwd / (xe[1:-1] - xe[:-2])
            sl[1:-1] = limiter(s.limiter, fwd, bwd)
            if bore is not None:
                sl[1:-1] = np.where(bore, limiter(s.bore_limiter, fwd, bwd), sl[1:-1])
            slope[name] = sl
        near = np.zeros(he.size, dtype=bool)
        near[1:-1] = np.minimum(np.minimum(he[:-2], he[1:-1]), he[2:]) <= 1e-6 * s.h_scale

    acc = np.zeros((6, n))
    x_lo, x_hi = np.full(n, np.inf), np.full(n, -np.inf)
    for k, c in enumerate(s.coefficients, start=1):
        Ls = np.arange(G - k, G + n)          # extended index of L for the pairs (L, L + k)
        Rs = Ls + k                           # left pairs of 0..n-1 and right pairs of 0..n-1
        hL, hR = he[Ls], he[Rs]
        HL, HR, uL, uR, XL, XR = H[Ls], H[Rs], u[Ls], u[Rs], X[Ls], X[Rs]
        bank = np.zeros(Ls.size, dtype=bool)
        if s.banks:
            right_dry = (hR <= 0.0) & (hL > 0.0) & (HR >= HL)
            left_dry = ~right_dry & (hL <= 0.0) & (hR > 0.0) & (HL >= HR)
            HR, XR = np.where(right_dry, HL, HR), np.where(right_dry, XL, XR)
            HL, XL = np.where(left_dry, HR, HL), np.where(left_dry, XR, XL)
            bank = right_dry | left_dry
        if s.order == 2:
            smooth = ~bank & ~near[Ls] & ~near[Rs]
            reach = 0.5 * k if xe is None else 0.5 * (xe[Rs] - xe[Ls])
            new = {}
            for name, qL, qR in (("H", HL, HR), ("u", uL, uR), ("X", XL, XR)):
                lo, hi = np.minimum(qL, qR), np.maximum(qL, qR)
                new[name] = (np.where(smooth, np.clip(qL + reach * slope[name][Ls], lo, hi), qL),
                             np.where(smooth, np.clip(qR - reach * slope[name][Rs], lo, hi), qR))
            (HL, HR), (uL, uR), (XL, XR) = new["H"], new["u"], new["X"]
        F_H, F_q = flux(s.flux, HL, uL, HR, uR, g)
        F_H = np.where(bank, 0.0, F_H)
        F_q = np.where(bank, 0.5 * g * HL * HL, F_q)
        # upwind; where F^H = 0 the member of the smaller (X, H) (mirror symmetric)
        right_up = (F_H < 0.0) | ((F_H == 0.0) & ((XR < XL) | ((XR == XL) & (HR < HL))))
        up_X = np.where(right_up, XR, XL)
        up_H = np.where(right_up, HR, HL)
        if s.x_ratio is not None:   # the pair fraction bound over tall bottoms
            z_top = np.maximum(HL * (1.0 - XL), HR * (1.0 - XR))
            with np.errstate(divide="ignore", invalid="ignore"):
                x_top = np.where(up_H > 0.0, np.maximum(up_H - z_top, 0.0) / up_H, up_X)
            x_min = np.minimum(np.where(hL > 0.0, XL, 1.0), np.where(hR > 0.0, XR, 1.0))
            up_X = np.minimum(up_X, s.x_ratio * np.maximum(x_top, x_min))
        P = np.array([up_X * F_H, up_X * F_q, up_X * up_H * up_H * (1.0 - up_X),
                      up_H * (1.0 - up_X), up_X * up_X, up_X - 1.0])
        right, left = P[:, k:], P[:, :n]      # pairs (i, i + k) and (i - k, i)
        acc = acc + c * (right - left)
        x_lo = np.minimum(x_lo, np.minimum(right[5], left[5]) + 1.0)
        x_hi = np.maximum(x_hi, np.maximum(right[5], left[5]) + 1.0)

    H_i, X_i = H[G:G + n], X[G:G + n]
    tol = 64.0 * EPS * float(sum(s.coefficients))
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = 0.5 * acc[4] / acc[5]
    x_bar = np.where(np.abs(acc[5]) > tol,
                     np.clip(ratio, np.minimum(x_lo, X_i), np.maximum(x_hi, X_i)), X_i)
    rate_h = -acc[0]
    rate_hu = (-acc[1] + 0.5 * g * (acc[2] + H_i * H_i * acc[4])
               - g * x_bar * H_i * (acc[3] + H_i * acc[5]))
    if xe is not None:
        omega = geometry(s)[1]
        rate_h, rate_hu = rate_h / omega, rate_hu / omega
    return rate_h, rate_hu


@dataclass
class Stepper:
    """The oracle's run: state, time, counters of accepted steps, rejections, clipped mass."""
    s: Scheme
    h: np.ndarray
    hu: np.ndarray
    Z: np.ndarray            # the user's datum; shifted to min 0 inside
    dx: float
    steps: int = 0
    rejections: int = 0
    clipped: float = 0.0     # dx * sum of -h clipped to 0, over every stage evaluated
    dt: float = 0.0
    max_retries: int = 16

    def __post_init__(self):
        self.Zi = self.Z - self.Z.min()

    def _stage(self, src, u0, a, dt):
        rh, rhu = rates(self.s, src[0], src[1], self.Zi)
        h, hu = src[0] + dt * rh, src[1] + dt * rhu
        if a != 0.0:
            h = u0[0] + (1.0 - a) * (h - u0[0])
            hu = u0[1] + (1.0 - a) * (hu - u0[1])
        dry = h <= 0.0
        if self.s.x is None:
            self.clipped += float(np.sum(-h[h < 0.0])) * self.dx
        else:
            self.clipped += float(np.sum(np.where(h < 0.0, -h, 0.0) * geometry(self.s)[1]))
        return np.where(dry, 0.0, h), np.where(dry, 0.0, hu)

    def step(self):
        """One accepted step (with its rejected attempts); returns the dt taken."""
        s, u0 = self.s, (self.h, self.hu)
        lam = wave_speed(s, self.h, self.hu, self.Zi)
        dt = s.cfl / (lam * s.abs_sum)
        retries = 0
        while True:
            state, rejected = u0, False
            for j, a in enumerate(s.weights):
                state = self._stage(state, u0, a, dt)
                if j < len(s.weights) - 1:
                    lam_s = max(wave_speed(s, state[0], state[1], self.Zi), lam)
                    if retries < self.max_retries and dt * lam_s * s.abs_sum > 1.0:
                        rejected = True       # retried with the stage's speed
                        dt = s.cfl / (lam_s * s.abs_sum)
                        break
            if not rejected:
                break
            retries += 1
            self.rejections += 1
        self.h, self.hu = state
        self.steps += 1
        self.dt = dt
        return dt
