"""Linear stability of the SPH-FV hybrid step at the lake at rest over tall topography.

A numpy copy of one forward-Euler stage of the solver (``operator.py``: ``state_of``, ``slope_of``,
``pair``, ``finish``; ``stepper.StageUpdate.apply``; wall ghosts), written as a map of the interior state
``(h, hu)``, with the choice of the pair fraction ``X_ij`` as an option:

- ``xpair="upwind"``: the code before the fix, ``X_ij = X`` of the upwind member of ``F^H``;
- ``xpair="hr"``: the fix, ``X_ij = min(X_up, ratio X*)`` of the upwind member (the solver also
  keeps the bound at or above ``ratio min(X_L, X_R)``, which at rest is ``X*``), where
  ``X*_M = max(0, H_M - Zmax) / H_M``, ``Zmax = max(H_L (1 - X_L), H_R (1 - X_R))`` is the higher
  of the pair's two (reconstructed) bottoms and ``H_M`` the (reconstructed) free surface of
  member ``M`` (the hydrostatic reconstruction of Audusse et al. applied to the fraction).

At rest the map is positively homogeneous and piecewise linear in the perturbation (which
member is upwind depends on the sign of the perturbed ``F^H``; order 2 adds the limiters'
kinks), so the analysis computes

- ``jacobian``: the Jacobian of the rates with the upwind sides frozen (central differences;
  exact up to O(eps^2) since the frozen map is smooth at order 1), and its spectrum; the
  forward-Euler amplification is ``max |1 + dt mu|`` over the eigenvalues ``mu``;
- ``growth``: the growth per step of the nonlinear step map itself from 1e-9 noise (a power
  iteration with renormalization), for any integrator: what the Taichi code does.

The tables of docs/tall_topography.md: ``python experiments/spike_stability.py``.
"""
from __future__ import annotations

import itertools

import numpy as np

from sphsw_ti.discretization.lattice import lattice_gradient

STAGES = {"euler": (0.0,), "ssprk2": (0.0, 0.5), "ssprk3": (0.0, 0.75, 1.0 / 3.0)}


def minmod(a, b):
    return np.where(a * b > 0.0, np.where(np.abs(a) < np.abs(b), a, b), 0.0)


def mc(a, b):
    m = np.minimum(np.minimum(2 * np.abs(a), 2 * np.abs(b)), 0.5 * np.abs(a + b))
    return np.where(a * b > 0.0, np.where(a < 0.0, -m, m), 0.0)


LIMITERS = {"minmod": minmod, "mc": mc}


def between(v, p, q):
    return np.minimum(np.maximum(v, np.minimum(p, q)), np.maximum(p, q))


def hll(HL, uL, cL, HR, uR, cR, g):
    sL = np.minimum(uL - cL, uR - cR)
    sR = np.maximum(uL + cL, uR + cR)
    qL, qR = HL * uL, HR * uR
    fqL, fqR = qL * uL + 0.5 * g * HL * HL, qR * uR + 0.5 * g * HR * HR
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / (sR - sL)
        FH = ((sR * qL - sL * qR) + sL * sR * (HR - HL)) * inv
        Fq = ((sR * fqL - sL * fqR) + sL * sR * (qR - qL)) * inv
    FH = np.where(sL >= 0.0, qL, np.where(sR <= 0.0, qR, FH))
    Fq = np.where(sL >= 0.0, fqL, np.where(sR <= 0.0, fqR, Fq))
    return FH, Fq


def rusanov(HL, uL, cL, HR, uR, cR, g):
    a = np.maximum(np.abs(uL) + cL, np.abs(uR) + cR)
    qL, qR = HL * uL, HR * uR
    fqL, fqR = qL * uL + 0.5 * g * HL * HL, qR * uR + 0.5 * g * HR * HR
    return 0.5 * (qL + qR) - 0.5 * a * (HR - HL), 0.5 * (fqL + fqR) - 0.5 * a * (qR - qL)


FLUXES = {"hll": hll, "rusanov": rusanov}


class Scheme:
    """One scene: lattice, topography (internal datum, min Z = 0) and scheme options."""

    def __init__(self, Z, length, *, kernel="bell", kappa=2.0, order=1, flux="hll",
                 limiter="mc", xpair="upwind", ratio=1.0, g=9.81, h_scale=None, wet=True):
        self.n = len(Z)
        self.dx = length / self.n
        grad = lattice_gradient(kernel, kappa, self.dx)
        self.c = np.array(grad.coefficients)
        self.K = grad.reach
        self.order = order
        self.G = self.K + (1 if order == 2 else 0)
        self.abs_sum = grad.abs_sum * (2.0 if order == 2 else 1.0)
        self.flux = FLUXES[flux]
        self.limiter = LIMITERS[limiter]
        self.xpair = xpair
        self.ratio = ratio
        self.g = g
        self.wet = wet
        Z = np.asarray(Z, float) - np.min(Z)
        self.Z = Z
        G, n = self.G, self.n
        self.Zx = np.concatenate([Z[:G][::-1], Z, Z[n - G:][::-1]])   # wall ghosts
        self.h_scale = h_scale
        self.xbar_tol = 64.0 * np.finfo(float).eps * grad.abs_sum
        self.shore_depth = 1e-6 * (h_scale or 1.0)
        self.dry_eps2 = (1e-10 * (h_scale or 1.0)) ** 2

    # ------------------------------------------------------------------ pieces
    def extend(self, h, hu):
        G, n = self.G, self.n
        hx = np.concatenate([h[:G][::-1], h, h[n - G:][::-1]])
        qx = np.concatenate([-hu[:G][::-1], hu, -hu[n - G:][::-1]])
        return hx, qx

    def states(self, hx, qx):
        H = hx + self.Zx
        with np.errstate(divide="ignore", invalid="ignore"):
            X = np.where(H > 0.0, hx / np.where(H > 0, H, 1.0), 1.0)
            if self.wet:
                u = qx / hx
            else:
                u = np.where(hx * hx >= self.dry_eps2, qx / np.where(hx > 0, hx, 1.0),
                             np.where(hx > 0, 2 * hx * qx / (hx * hx + self.dry_eps2), 0.0))
        return hx, H, u, X, np.sqrt(self.g * H)

    def pairs(self, st, k, force=None):
        """Pair vectors ``(X F^H, X F^Hu, X H^2 (1-X), H (1-X), X^2, X - 1)`` of the pairs
        ``(m, m + k)``, m over the extended lattice; ``force``: +1 upwind L, -1 upwind R, 0 by
        the sign of ``F^H`` (per pair, same length). Returns the vectors and the sign used."""
        h, H, u, X, c = st
        N = len(h)
        L = np.arange(0, N - k)
        R = L + k
        hL, HL, uL, XL, cL = h[L], H[L], u[L], X[L], c[L]
        hR, HR, uR, XR, cR = h[R], H[R], u[R], X[R], c[R]
        ZL, ZR = self.Zx[L], self.Zx[R]
        wall = np.zeros(len(L), bool)
        if not self.wet:
            wR = (hR <= 0) & (hL > 0) & (ZR >= HL)
            wL = ~wR & (hL <= 0) & (hR > 0) & (ZL >= HR)
            HR, XR, cR = np.where(wR, HL, HR), np.where(wR, XL, XR), np.where(wR, cL, cR)
            HL, XL, cL = np.where(wL, HR, HL), np.where(wL, XR, XL), np.where(wL, cR, cL)
            wall = wR | wL
        if self.order == 2:
            sl = self.slopes
            smooth = ~wall
            if not self.wet:
                smooth &= (sl[3][L] == 0) & (sl[3][R] == 0)
            half = 0.5 * k
            HL2 = between(HL + half * sl[0][L], HL, HR)
            HR2 = between(HR - half * sl[0][R], HL, HR)
            uL2 = between(uL + half * sl[1][L], uL, uR)
            uR2 = between(uR - half * sl[1][R], uL, uR)
            XL2 = between(XL + half * sl[2][L], XL, XR)
            XR2 = between(XR - half * sl[2][R], XL, XR)
            HL, HR = np.where(smooth, HL2, HL), np.where(smooth, HR2, HR)
            uL, uR = np.where(smooth, uL2, uL), np.where(smooth, uR2, uR)
            XL, XR = np.where(smooth, XL2, XL), np.where(smooth, XR2, XR)
            cL = np.where(smooth, np.sqrt(self.g * HL), cL)
            cR = np.where(smooth, np.sqrt(self.g * HR), cR)
        FH, Fq = self.flux(HL, uL, cL, HR, uR, cR, self.g)
        FH = np.where(wall, 0.0, FH)
        Fq = np.where(wall, 0.5 * self.g * HL * HL, Fq)
        if self.xpair == "hr":
            # X*_M = max(0, H_M - Zmax)/H_M with the pair's higher (reconstructed) bottom
            Zmax = np.maximum(HL * (1.0 - XL), HR * (1.0 - XR))
            with np.errstate(divide="ignore", invalid="ignore"):
                XsL = np.where(HL > 0, np.maximum(HL - Zmax, 0.0) / np.where(HL > 0, HL, 1), XL)
                XsR = np.where(HR > 0, np.maximum(HR - Zmax, 0.0) / np.where(HR > 0, HR, 1), XR)
            XL, XR = np.minimum(XL, self.ratio * XsL), np.minimum(XR, self.ratio * XsR)
        sign = np.where(FH < 0.0, -1, 1) if force is None else np.where(force == 0, np.where(FH < 0.0, -1, 1), force)
        Xp = np.where(sign < 0, XR, XL)
        Hp = np.where(sign < 0, HR, HL)
        out = np.stack([Xp * FH, Xp * Fq, Xp * Hp * Hp * (1 - Xp), Hp * (1 - Xp), Xp * Xp, Xp - 1])
        return out, sign

    def rates(self, h, hu, force=None):
        """``(dh/dt, dhu/dt)`` of the interior and the upwind signs used (dict k -> array)."""
        hx, qx = self.extend(h, hu)
        st = self.states(hx, qx)
        G, n, K = self.G, self.n, self.K
        if self.order == 2:
            hh, H, u, X, _ = st
            N = len(hh)
            sl = [np.zeros(N) for _ in range(4)]
            for q_, arr in ((H, 0), (u, 1), (X, 2)):
                sl[arr][1:-1] = self.limiter(q_[2:] - q_[1:-1], q_[1:-1] - q_[:-2])
            if not self.wet:
                near = np.zeros(N)
                near[1:-1] = (np.minimum(np.minimum(hh[:-2], hh[1:-1]), hh[2:]) <= self.shore_depth)
                sl[3] = near
            self.slopes = sl
        acc = np.zeros((6, n))
        x_lo = np.zeros(n)
        x_hi = -np.ones(n)
        signs = {}
        i = np.arange(n) + G                     # extended index of the interior
        for k in range(1, K + 1):
            P, sgn = self.pairs(st, k, None if force is None else force[k])
            signs[k] = sgn
            right, left = P[:, i], P[:, i - k]   # pair (m, m+k) is stored at column m
            acc += self.c[k - 1] * (right - left)
            x_lo = np.minimum(x_lo, np.minimum(right[5], left[5]))
            x_hi = np.maximum(x_hi, np.maximum(right[5], left[5]))
        H_i, X_i = st[1][i], st[3][i]
        lo = np.minimum(x_lo + 1.0, X_i)
        hi = np.maximum(x_hi + 1.0, X_i)
        with np.errstate(divide="ignore", invalid="ignore"):
            xb = np.where(np.abs(acc[5]) > self.xbar_tol,
                          np.minimum(np.maximum(0.5 * acc[4] / acc[5], lo), hi), X_i)
        g = self.g
        rate_h = -acc[0]
        rate_hu = -acc[1] + 0.5 * g * (acc[2] + H_i * H_i * acc[4]) - g * xb * H_i * (acc[3] + H_i * acc[5])
        return rate_h, rate_hu, signs

    def speed(self, h, hu):
        st = self.states(*self.extend(h, hu))
        G = self.G
        return float(np.max(np.abs(st[2][G:G + self.n]) + st[4][G:G + self.n]))

    def dt_of(self, h, hu, cfl):
        return cfl / (self.speed(h, hu) * self.abs_sum)

    def step(self, h, hu, dt, integrator="euler"):
        """One step of the Shu-Osher SSP scheme (each stage a forward-Euler step, _update)."""
        h0, q0 = h, hu
        hs, qs = h, hu
        for a in STAGES[integrator]:
            rh, rq, _ = self.rates(hs, qs)
            hn = hs + dt * rh
            qn = qs + dt * rq
            if a != 0.0:
                hn = h0 + (1.0 - a) * (hn - h0)
                qn = q0 + (1.0 - a) * (qn - q0)
            qn = np.where(hn <= 0.0, 0.0, qn)
            hn = np.where(hn <= 0.0, 0.0, hn)
            hs, qs = hn, qn
        return hs, qs

    # ------------------------------------------------------------------ linearization
    def jacobian(self, h, hu, force, eps=1e-7):
        """Jacobian of the rates w.r.t. (h, hu) at (h, hu), upwind sides ``force`` frozen."""
        n = self.n
        J = np.zeros((2 * n, 2 * n))
        scale = max(1.0, float(np.max(h)))
        for j in range(2 * n):
            e = np.zeros(2 * n)
            e[j] = eps * scale
            hp, qp = h + e[:n], hu + e[n:]
            hm, qm = h - e[:n], hu - e[n:]
            rp = np.concatenate(self.rates(hp, qp, force)[:2])
            rm = np.concatenate(self.rates(hm, qm, force)[:2])
            J[:, j] = (rp - rm) / (2 * eps * scale)
        return J

    def relevant_pairs(self, h, hu):
        """Pairs ``(k, column)`` of interior particles whose upwind choice can matter to first
        order at rest: those with a member whose ``X < 1`` (where ``X = 1`` on both members
        the pair values and their first variations are the same from either side)."""
        hx, qx = self.extend(h, hu)
        X = self.states(hx, qx)[3]
        out = []
        G, n = self.G, self.n
        for k in range(1, self.K + 1):
            for m in range(G - k, G + n):
                if min(X[m], X[m + k]) < 1.0 - 1e-14:
                    out.append((k, m))
        return out


def amplification(J, dt, integrator="euler"):
    """max |R(dt mu)| over the eigenvalues mu of J, R the stability polynomial."""
    mu = np.linalg.eigvals(J) * dt
    poly = {"euler": lambda z: 1 + z, "ssprk2": lambda z: 1 + z + z * z / 2,
            "ssprk3": lambda z: 1 + z + z * z / 2 + z ** 3 / 6}[integrator]
    return float(np.max(np.abs(poly(mu)))), mu


def spike(n=40, H=50.0, base=10.0, top=49.0, where=20):
    Z = np.full(n, base)
    Z[where] = top
    return Z


def worst_pattern(sch, h, hu, cfls, integrator="euler", max_enum=12, samples=64, seed=0):
    """Largest amplification over upwind patterns of the pairs that matter (all of them when
    there are at most ``max_enum``, else the two uniform ones and random samples)."""
    rel = sch.relevant_pairs(h, hu)
    N = len(h) + 2 * sch.G
    if len(rel) <= max_enum:
        pats = list(itertools.product((1, -1), repeat=len(rel)))
    else:
        rng = np.random.default_rng(seed)
        pats = [(1,) * len(rel), (-1,) * len(rel)] + [tuple(rng.choice((1, -1), len(rel)))
                                                         for _ in range(samples)]
    lam = sch.speed(h, hu)
    worst = np.zeros(len(cfls))
    for pat in pats:
        force = {k: np.ones(N - k, int) for k in range(1, sch.K + 1)}
        for (k, m), s in zip(rel, pat):
            force[k][m] = s
        J = sch.jacobian(h, hu, force)
        for c_i, cfl in enumerate(cfls):
            dt = cfl / (lam * sch.abs_sum)
            worst[c_i] = max(worst[c_i], amplification(J, dt, integrator)[0])
    return worst, len(pats)


def growth(sch, h, hu, cfl=0.9, integrator="euler", steps=400, noise=1e-9, seed=0):
    """Geometric-mean growth per step of a 1e-9 perturbation under the nonlinear step map
    (renormalized every step, so it measures the at-rest linear dynamics)."""
    rng = np.random.default_rng(seed)
    dt = sch.dt_of(h, hu, cfl)
    d = rng.standard_normal(2 * sch.n)
    d *= noise / np.linalg.norm(d)
    logs = []
    hb, qb = sch.step(h, hu, dt, integrator)      # the rest state's own step (round-off)
    for _ in range(steps):
        hp, qp = sch.step(h + d[:sch.n], hu + d[sch.n:], dt, integrator)
        d = np.concatenate([hp - hb, qp - qb])
        nrm = np.linalg.norm(d)
        logs.append(np.log(nrm / noise))
        d *= noise / nrm
    return float(np.exp(np.mean(logs[steps // 4:])))


def random_spiky(seed, n=64, H=1.0, frac=0.99, nspikes=6):
    """Smooth random bottom under H plus isolated spikes up to ``frac`` of the depth."""
    rng = np.random.default_rng(seed)
    Z = 0.3 * H * rng.uniform(0, 1) * (1 + np.sin(2 * np.pi * rng.uniform(1, 3) * np.arange(n) / n))
    where = rng.choice(np.arange(2, n - 2), nspikes, replace=False)
    Z[where] = frac * H * rng.uniform(0.5, 1.0, nspikes) ** 0.1
    Z[where[0]] = frac * H
    return Z


KERNELS = (("bell", 2.0), ("bell", 3.0), ("wendland_c2", 3.0), ("cubic_spline", 3.0))
VARIANTS = (("before", "upwind", 1.0), ("after", "hr", 1.5))
