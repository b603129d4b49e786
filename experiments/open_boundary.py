"""Open boundaries of the SPH-FV hybrid scheme: a numpy prototype and the measurements of
docs/open_boundaries.md (issue 10).

    python experiments/open_boundary.py eig       # linearized boundary: old zero-gradient vs characteristic ghost
    python experiments/open_boundary.py lumped    # the 2x2 model of the edge particle that explains the old +eigenvalue
    python experiments/open_boundary.py drain     # Taichi: step down into the last particle, 1e-6 noise, transmissive
    python experiments/open_boundary.py reflect   # Taichi: reflection coefficient of a small pulse at the open end
    python experiments/open_boundary.py bump      # Taichi: supercritical Goutal-Maurel bump, q = 25.0567, h = 2 upstream

Run from the repository root with PYTHONPATH=. (numpy only for eig/lumped).

The prototype ports solver._rates (order 1 and 2, banks, HLL/Rusanov, any kernel) to numpy with
pluggable ghost rules. At rest the upwind side of every pair is decided by the sign of F^H = 0,
so the operator is only piecewise linear there; ``branch_eigs`` linearizes on one branch by
adding a uniform discharge q0 = +-1e-6 (outflow / inflow at the right end) and perturbing by
1e-10. At order 2 the limiters add further kinks at rest and the finite-difference Jacobian is
not a linearization of anything: use the time-domain runs there.
"""
import numpy as np
from sphsw_ti.discretization.kernels import lattice_gradient

g = 9.81


def limiter_mc(a, b):
    out = np.minimum(np.minimum(2 * np.abs(a), 2 * np.abs(b)), 0.5 * np.abs(a + b))
    return np.where(a * b > 0, np.sign(a) * out, 0.0)


def limiter_minmod(a, b):
    return np.where(a * b > 0, np.where(np.abs(a) < np.abs(b), a, b), 0.0)


def flux_hll(HL, uL, cL, HR, uR, cR):
    sL = np.minimum(uL - cL, uR - cR)
    sR = np.maximum(uL + cL, uR + cR)
    fHL, fqL = HL * uL, HL * uL * uL + 0.5 * g * HL * HL
    fHR, fqR = HR * uR, HR * uR * uR + 0.5 * g * HR * HR
    inv = 1.0 / np.where(sR - sL == 0, 1.0, sR - sL)
    FH = ((sR * fHL - sL * fHR) + sL * sR * (HR - HL)) * inv
    Fq = ((sR * fqL - sL * fqR) + sL * sR * (HR * uR - HL * uL)) * inv
    FH = np.where(sL >= 0, fHL, np.where(sR <= 0, fHR, FH))
    Fq = np.where(sL >= 0, fqL, np.where(sR <= 0, fqR, Fq))
    return FH, Fq


def flux_rusanov(HL, uL, cL, HR, uR, cR):
    a = np.maximum(np.abs(uL) + cL, np.abs(uR) + cR)
    F_H = 0.5 * (HL * uL + HR * uR) - 0.5 * a * (HR - HL)
    F_q = 0.5 * (HL * uL * uL + 0.5 * g * HL * HL + HR * uR * uR + 0.5 * g * HR * HR) \
        - 0.5 * a * (HR * uR - HL * uL)
    return F_H, F_q


FLUX = {"hll": flux_hll, "rusanov": flux_rusanov}


class Scheme:
    """Full arrays (ghosts included) of length n + 2G; interior G .. G + n."""

    def __init__(self, n, dx, kernel="bell", kappa=2.0, order=1, flux="hll", limiter="mc",
                 banks=True):
        grad = lattice_gradient(kernel, kappa, dx)
        self.c = np.array(grad.coefficients)
        self.K = grad.reach
        self.order = order
        self.G = self.K + (1 if order == 2 else 0)
        self.n, self.dx = n, dx
        self.flux = FLUX[flux]
        self.lim = {"mc": limiter_mc, "minmod": limiter_minmod}[limiter]
        self.banks = banks
        self.abs_sum = grad.abs_sum * (2.0 if order == 2 else 1.0)
        self.xbar_tol = 64.0 * np.finfo(float).eps * grad.abs_sum
        self.shore = 1e-6

    def states(self, h, hu, Z):
        H = h + Z
        X = np.where(H > 0, h / np.where(H > 0, H, 1.0), 1.0)
        u = np.where(h > 0, hu / np.where(h > 0, h, 1.0), 0.0)
        return H, u, X

    def rates(self, h, hu, Z):
        """h, hu, Z: full arrays with ghosts filled. Returns interior (dh/dt, dhu/dt)."""
        N, G, K = self.n, self.G, self.K
        H, u, X = self.states(h, hu, Z)
        M = h.size
        if self.order == 2:
            sl = np.zeros((3, M))
            near = np.zeros(M, bool)
            for v, q in enumerate((H, u, X)):
                sl[v, 1:-1] = self.lim(q[2:] - q[1:-1], q[1:-1] - q[:-2])
            near[1:-1] = np.minimum(np.minimum(h[2:], h[1:-1]), h[:-2]) <= self.shore
        acc = np.zeros((6, N))
        x_lo = np.zeros(N)
        x_hi = -np.ones(N)
        idx = np.arange(G, G + N)
        for k in range(1, K + 1):
            # pairs (m, m + k) for m = G - k .. G + N - 1
            L = np.arange(G - k, G + N)
            R = L + k
            HL, uL, XL = H[L].copy(), u[L].copy(), X[L].copy()
            HR, uR, XR = H[R].copy(), u[R].copy(), X[R].copy()
            hL, hR = h[L], h[R]
            wall = np.zeros(L.size, bool)
            if self.banks:
                wr = (hR <= 0) & (hL > 0) & (Z[R] >= HL)
                wl = (hL <= 0) & (hR > 0) & (Z[L] >= HR) & ~wr
                HR, XR = np.where(wr, HL, HR), np.where(wr, XL, XR)
                HL, XL = np.where(wl, HR, HL), np.where(wl, XR, XL)
                wall = wr | wl
            if self.order == 2:
                smooth = ~wall & ~near[L] & ~near[R]
                half = 0.5 * k

                def btw(v, p, q):
                    return np.minimum(np.maximum(v, np.minimum(p, q)), np.maximum(p, q))
                for (a, b, s) in ((0, None, 0),):
                    pass
                nHL = btw(HL + half * sl[0, L], HL, HR)
                nHR = btw(HR - half * sl[0, R], HL, HR)
                nuL = btw(uL + half * sl[1, L], uL, uR)
                nuR = btw(uR - half * sl[1, R], uL, uR)
                nXL = btw(XL + half * sl[2, L], XL, XR)
                nXR = btw(XR - half * sl[2, R], XL, XR)
                HL, HR = np.where(smooth, nHL, HL), np.where(smooth, nHR, HR)
                uL, uR = np.where(smooth, nuL, uL), np.where(smooth, nuR, uR)
                XL, XR = np.where(smooth, nXL, XL), np.where(smooth, nXR, XR)
            cL, cR = np.sqrt(g * HL), np.sqrt(g * HR)
            FH, Fq = self.flux(HL, uL, cL, HR, uR, cR)
            FH = np.where(wall, 0.0, FH)
            Fq = np.where(wall, 0.5 * g * HL * HL, Fq)
            Xp = np.where(FH < 0, XR, XL)
            Hp = np.where(FH < 0, HR, HL)
            P = np.array([Xp * FH, Xp * Fq, Xp * Hp * Hp * (1 - Xp), Hp * (1 - Xp), Xp * Xp, Xp - 1])
            right = P[:, k:]          # pair (i, i+k): L index i = G..G+N-1 -> positions k..
            left = P[:, :N]           # pair (i-k, i): L = i-k -> positions 0..N-1
            acc += self.c[k - 1] * (right - left)
            x_lo = np.minimum(x_lo, np.minimum(right[5], left[5]))
            x_hi = np.maximum(x_hi, np.maximum(right[5], left[5]))
        Hi, Xi = H[idx], X[idx]
        lo = np.minimum(x_lo + 1, Xi)
        hi = np.maximum(x_hi + 1, Xi)
        ok = np.abs(acc[5]) > self.xbar_tol
        xbar = np.where(ok, np.clip(0.5 * acc[4] / np.where(ok, acc[5], 1.0), lo, hi), Xi)
        rate_h = -acc[0]
        rate_hu = -acc[1] + 0.5 * g * (acc[2] + Hi * Hi * acc[4]) - g * xbar * Hi * (acc[3] + Hi * acc[5])
        return rate_h, rate_hu


class Model:
    """A scheme + interior topography + ghost rules. bc: (fillL, fillR); each
    fill(side, h, hu, Z, G, n, sch) writes the ghosts of that side in place; zfill(side, Z, G, n)
    sets the ghost topography once."""

    def __init__(self, sch, Z_int, bc, zbc):
        self.s = sch
        G, n = sch.G, sch.n
        self.Z = np.zeros(n + 2 * G)
        self.Z[G:G + n] = Z_int
        zbc[0](-1, self.Z, G, n)
        zbc[1](+1, self.Z, G, n)
        self.bc = bc

    def full(self, h, hu):
        G, n = self.s.G, self.s.n
        fh = np.zeros(n + 2 * G)
        fq = np.zeros(n + 2 * G)
        fh[G:G + n], fq[G:G + n] = h, hu
        self.bc[0](-1, fh, fq, self.Z, G, n, self.s)
        self.bc[1](+1, fh, fq, self.Z, G, n, self.s)
        return fh, fq

    def rates(self, h, hu):
        fh, fq = self.full(h, hu)
        return self.s.rates(fh, fq, self.Z)

    def L(self, U):
        n = self.s.n
        a, b = self.rates(U[:n], U[n:])
        return np.concatenate([a, b])

    def jacobian(self, U0, eps=1e-7, sign=1.0):
        n2 = U0.size
        R0 = self.L(U0)
        J = np.zeros((n2, n2))
        for j in range(n2):
            U = U0.copy()
            U[j] += sign * eps
            J[:, j] = (self.L(U) - R0) / (sign * eps)
        return J

    def speed(self, h, hu, Zi):
        u = np.where(h > 0, hu / np.where(h > 0, h, 1), 0)
        return np.max(np.abs(u) + np.sqrt(g * (h + Zi)))

    def step(self, h, hu, dt, integrator="ssprk2"):
        n = self.s.n
        G = self.s.G
        def fe(h1, q1):
            a, b = self.rates(h1, q1)
            hn = h1 + dt * a
            qn = q1 + dt * b
            qn = np.where(hn <= 0, 0.0, qn)
            hn = np.maximum(hn, 0.0)
            return hn, qn
        if integrator == "euler":
            return fe(h, hu)
        h1, q1 = fe(h, hu)
        h2, q2 = fe(h1, q1)
        return 0.5 * h + 0.5 * h2, 0.5 * hu + 0.5 * q2

    def run(self, h, hu, t_end, cfl=0.9, integrator="ssprk2", record=None, every=None):
        G, n = self.s.G, self.s.n
        Zi = self.Z[G:G + n]
        t = 0.0
        rec = []
        next_rec = 0.0
        while t < t_end:
            lam = self.speed(h, hu, Zi)
            dt = min(cfl / (lam * self.s.abs_sum), t_end - t)
            if record is not None and t >= next_rec:
                rec.append((t, record(h, hu)))
                next_rec += every
            h, hu = self.step(h, hu, dt, integrator)
            t += dt
        if record is not None:
            rec.append((t, record(h, hu)))
        return h, hu, rec


# ----------------------------------------------------------------- ghost rules (old)
def z_ghost_bed(source):
    """A ghost-bed rule: ghost ``m`` (0 nearest the edge) takes the bed of the interior
    particle ``source(m)`` places in from the edge particle."""
    def rule(side, Z, G, n):
        for m in range(G):
            if side < 0:
                Z[G - 1 - m] = Z[G + source(m)]
            else:
                Z[G + n + m] = Z[G + n - 1 - source(m)]
    return rule


z_copy_edge = z_ghost_bed(lambda m: 0)          # the edge particle's bed
z_wall = z_ghost_bed(lambda m: m)               # mirrored about the edge face


def bc_wall(side, h, hu, Z, G, n, s):
    for m in range(G):
        gi, src = (G - 1 - m, G + m) if side < 0 else (G + n + m, G + n - 1 - m)
        h[gi], hu[gi] = h[src], -hu[src]


def bc_transmissive_old(side, h, hu, Z, G, n, s):
    e = G if side < 0 else G + n - 1
    for m in range(G):
        gi = G - 1 - m if side < 0 else G + n + m
        h[gi], hu[gi] = h[e], hu[e]


def bc_height_old(value):
    def f(side, h, hu, Z, G, n, s):
        e = G if side < 0 else G + n - 1
        for m in range(G):
            gi = G - 1 - m if side < 0 else G + n + m
            h[gi], hu[gi] = h[e], hu[e]
            if hu[e] ** 2 < g * h[e] ** 3:
                h[gi] = value
    return f


def _gi(side, G, n, m):
    return (G - 1 - m, G + m) if side < 0 else (G + n + m, G + n - 1 - m)


def bc_trans_B(side, h, hu, Z, G, n, s):
    """free surface and velocity of the edge particle continued, over the ghost's own Z."""
    e = G if side < 0 else G + n - 1
    He = h[e] + Z[e]
    ue = hu[e] / h[e] if h[e] > 0 else 0.0
    for m in range(G):
        gi, _ = _gi(side, G, n, m)
        h[gi] = max(He - Z[gi], 0.0)
        hu[gi] = h[gi] * ue


def bc_trans_Bq(side, h, hu, Z, G, n, s):
    """free surface continued, discharge copied."""
    e = G if side < 0 else G + n - 1
    He = h[e] + Z[e]
    for m in range(G):
        gi, _ = _gi(side, G, n, m)
        h[gi] = max(He - Z[gi], 0.0)
        hu[gi] = hu[e] if h[gi] > 0 else 0.0


def bc_trans_mirror_state(side, h, hu, Z, G, n, s):
    """free surface of the mirror particle, velocity of the mirror particle."""
    for m in range(G):
        gi, src = _gi(side, G, n, m)
        Hs = h[src] + Z[src]
        us = hu[src] / h[src] if h[src] > 0 else 0.0
        h[gi] = max(Hs - Z[gi], 0.0)
        hu[gi] = h[gi] * us


def branch_eigs(model, U0, q0=1e-6, eps=1e-10):
    """Eigenvalues of the Jacobian at U0 + a uniform discharge q0 (fixes the upwind side of every
    pair: the branch of the piecewise-linear operator that a flow of sign q0 selects)."""
    n = model.s.n
    U = U0.copy()
    U[n:] += q0
    J = model.jacobian(U, eps=eps)
    return np.linalg.eigvals(J)


# topography reflected about the edge particle: Z_{e+m+1} = Z_{e-m-1} (ghost m)
z_point = z_ghost_bed(lambda m: m + 1)


def z_const(idx_from_edge):
    return z_ghost_bed(lambda m: idx_from_edge)


def bc_char_ref(Href_fn):
    """outgoing invariant from the edge particle, incoming from rest at free surface Href
    (depth over the ghost's own Z)."""
    def f(side, h, hu, Z, G, n, s):
        e = G if side < 0 else G + n - 1
        ce = np.sqrt(g * h[e]); ue = hu[e] / h[e] if h[e] > 0 else 0.0
        for m in range(G):
            gi, _ = _gi(side, G, n, m)
            href = max(Href_fn() - Z[e], 0.0)
            cr = np.sqrt(g * href)
            if side > 0:
                wp, wm = ue + 2 * ce, -2 * cr
            else:
                wp, wm = 2 * cr, ue - 2 * ce
            cg = max((wp - wm) / 4, 0.0)
            hg_e = cg * cg / g                      # depth over Z_e
            Hg = hg_e + Z[e]
            h[gi] = max(Hg - Z[gi], 0.0)
            hu[gi] = h[gi] * (wp + wm) / 2
    return f


# ----------------------------------------------------------------- new ghost rules
def ghost_new(kind, side, h_e, hu_e, ref, qv=0.0, hv=0.0, dry=1e-10):
    """(h_g, hu_g) of every ghost of one side (ghost Z = edge Z). kind: 'T', 'H', 'Q', 'QH'.
    ref = (h_ref, hu_ref) of the edge at t = 0 (transmissive far field)."""
    n_s = float(side)
    if h_e <= dry:
        if kind == 'T':
            return 0.0, 0.0
        if kind == 'H':
            return hv, 0.0
        if kind == 'Q':
            return (qv * qv / g) ** (1 / 3), qv
        return hv, qv
    c_e = np.sqrt(g * h_e)
    un = n_s * hu_e / h_e
    if un >= c_e:                           # supercritical outflow: nothing imposed
        return h_e, hu_e
    w_o = un + 2 * c_e
    if kind == 'QH':
        ub, cb = -n_s * qv / hv, np.sqrt(g * hv)        # inward speed of the imposed state
        sup = ub > cb and (h_e <= hv or ub > np.sqrt(g * h_e * (h_e + hv) / (2 * hv)))
        if sup:
            return hv, qv
        kind = 'Q' if n_s * qv < 0 else 'H'
    if kind == 'T':
        hr, qr = ref
        cr = np.sqrt(g * hr)
        unr = n_s * qr / hr if hr > dry else 0.0
        if un <= -c_e:
            return hr, qr
        w_i = unr - 2 * cr
        cg = max(0.25 * (w_o - w_i), 0.0)
        ung = 0.5 * (w_o + w_i)
        hg = max(h_e + (cg - c_e) * (cg + c_e) / g, 0.0)
        return hg, n_s * hg * ung
    if kind == 'H':
        if un <= -c_e:
            return hv, hu_e / h_e * hv
        cb = np.sqrt(g * hv)
        ung = un + 2 * (c_e - cb)
        return hv, n_s * hv * ung
    # 'Q'
    qn = n_s * qv
    if un <= -c_e:
        return h_e, qv
    cc = (abs(qn) * g) ** (1 / 3)
    c = max(c_e, cc)
    for _ in range(30):
        f = qn * g / (c * c) + 2 * c - w_o
        df = -2 * qn * g / (c * c * c) + 2
        if df <= 0:
            break
        c_new = max(c - f / df, cc)
        if c_new == c:
            break
        c = c_new
    hg = max(h_e + (c - c_e) * (c + c_e) / g, 0.0)
    return hg, qv


def bc_new(kind, ref=None, qv=0.0, hv=0.0):
    def f(side, h, hu, Z, G, n, s):
        e = G if side < 0 else G + n - 1
        hg, qg = ghost_new(kind, side, h[e], hu[e], ref[side] if ref else None, qv, hv)
        for m in range(G):
            gi, _ = _gi(side, G, n, m)
            h[gi], hu[gi] = hg, qg
    return f


# ----------------------------------------------------------------- measurements
def _end_stepped(rng, n):
    Z = rng.uniform(-.3, .3, n)
    k = 1 + int(rng.integers(0, 3))
    Z[-k:] += rng.choice([-1, 1]) * rng.uniform(0.05, 0.6)
    Z[:k] += rng.choice([-1, 1]) * rng.uniform(0.05, 0.6)
    return Z - Z.min()


def cmd_eig():
    n, dx = 40, 0.1
    print("max Re(eigenvalue) [1/s] of the linearized step, outflow / inflow branch at the right end")
    print("(left end a wall; H0 = 1 above the highest bed point; dx = 0.1; first order, HLL)")
    cases = [("flat", np.zeros(n)), ("step down 5% into the last particle", np.r_[np.zeros(n - 1), -0.05]),
             ("step down 20%", np.r_[np.zeros(n - 1), -0.2]), ("step up 20%", np.r_[np.zeros(n - 1), 0.2])]
    for lab, Z in cases:
        Z = Z - Z.min()
        h0 = 1 + Z.max() - Z
        for kappa in (2.0, 3.0):
            s = Scheme(n, dx, kappa=kappa, order=1)
            ref = {-1: (h0[0], 0.0), 1: (h0[-1], 0.0)}
            row = []
            for name, bc in (("zero-gradient", bc_transmissive_old), ("characteristic", bc_new('T', ref)),
                             ("height (old)", bc_height_old(h0[-1])), ("height (new)", bc_new('H', hv=h0[-1]))):
                m = Model(s, Z, (bc_wall, bc), (z_wall, z_copy_edge))
                U0 = np.concatenate([h0, np.zeros(n)])
                e = [branch_eigs(m, U0, q0).real.max() for q0 in (1e-6, -1e-6)]
                row.append("%s %+.3f/%+.3f" % (name, *e))
            print("  %-36s kappa %g: %s" % (lab, kappa, " | ".join(row)))
    rng = np.random.default_rng(5)
    worst = {"zero-gradient": -9.0, "characteristic": -9.0}
    for trial in range(12):
        Z = _end_stepped(rng, n)
        h0 = 1 + Z.max() - Z
        for kappa in (2.0, 3.0):
            s = Scheme(n, dx, kappa=kappa, order=1, flux=["hll", "rusanov"][trial % 2])
            ref = {-1: (h0[0], 0.0), 1: (h0[-1], 0.0)}
            for name, bc in (("zero-gradient", bc_transmissive_old), ("characteristic", bc_new('T', ref))):
                m = Model(s, Z, (bc, bc), (z_copy_edge, z_copy_edge))
                U0 = np.concatenate([h0, np.zeros(n)])
                e = max(branch_eigs(m, U0, q0).real.max() for q0 in (1e-6, -1e-6))
                worst[name] = max(worst[name], e)
    print("12 random beds with steps in the last 1-3 particles at both ends, kappa 2 and 3, HLL/Rusanov:")
    for k, v in worst.items():
        print("  %-15s worst max Re = %+.3f /s" % (k, v))


def cmd_lumped():
    """Edge particle N alone (N-1 at rest), outflow branch (upwind X of N-1), first order, K = 1:
        dx dη/dt = -(1 - r/2) q - X_L c η / 2,    dx dq/dt = -a η - (r c / 2) q,
        r = X_L / X_N,  a = g H0 (X_L^2 + X_N (1 - X_L)) / 2.
    det = g H0 [X_L r / 4 - (X_L^2 + X_N (1 - X_L))(1 - r/2) / 2] < 0 for X_L < X_N: a real
    positive eigenvalue ~ (eps/2) c / dx for a step eps = 1 - X_L/X_N; 0 (neutral) when flat."""
    print(cmd_lumped.__doc__)
    dx = 0.1
    for step in (0.05, 0.2, 0.5):
        H0 = 1.0 + step
        XL, XN = 1.0 / H0, 1.0
        c = np.sqrt(g * H0)
        r = XL / XN
        a = 0.5 * g * H0 * (XL ** 2 + XN * (1 - XL))
        A = np.array([[-XL * c / 2, -(1 - r / 2)], [-a, -r * c / 2]]) / dx
        Zf = np.r_[np.zeros(39), -step]
        Zf -= Zf.min()
        m = Model(Scheme(40, dx, kappa=2.0), Zf, (bc_wall, bc_transmissive_old), (z_wall, z_copy_edge))
        full = branch_eigs(m, np.concatenate([1 + Zf.max() - Zf, np.zeros(40)]), 1e-6).real.max()
        print("step %.2f (depth 1 -> %.2f): lumped %+.3f /s, full operator %+.3f /s"
              % (step, H0, np.linalg.eigvals(A).real.max(), full))


def cmd_drain():
    import sphsw_ti
    sphsw_ti.init("cpu")
    n = 100
    Z = np.zeros(n)
    Z[-1] = -0.05
    rng = np.random.default_rng(0)
    for noise in (0.0, 1e-6):
        sim = sphsw_ti.Simulation((0, 10), n, topography=Z, h0=1.0 - Z + noise * rng.standard_normal(n),
                                  bc=("wall", "transmissive"))
        m0 = sim.mass()
        out = []
        for T in (10, 20, 50, 100):
            sim.run(T)
            st = sim.state()
            out.append("t=%g mass %.4f u_last %.2e max|H-H(n-1)| %.1e" % (
                T, sim.mass() / m0, st["hu"][-1] / st["h"][-1], np.ptp(st["h"] + st["Z"])))
        print("noise %g: %s" % (noise, "; ".join(out)))


def cmd_reflect():
    import sphsw_ti
    sphsw_ti.init("cpu")
    n, L, a, H0 = 400, 20.0, 1e-3, 1.0
    x = (np.arange(n) + 0.5) * L / n

    def peak(bc, end_Z, order):
        Z = np.zeros(n)
        Z[-len(end_Z):] += end_Z
        eta = a * np.exp(-((x - 10) / 0.5) ** 2)
        h = H0 - Z + eta
        sim = sphsw_ti.Simulation((0, L), n, topography=Z, h0=h, hu0=np.sqrt(g * h) * eta,
                                  bc=("wall", bc), order=order)
        sim.run(20.0 / np.sqrt(g * H0))      # to the end and back to x = 10
        st = sim.state()
        return np.max(np.abs(st["h"] + Z - H0)[x < 15])

    print("R = reflected peak / peak reflected by a wall (same path, same numerical damping)")
    for lab, ez in (("flat", [0.0]), ("step down 5% in the last particle", [-0.05]),
                    ("step up 20% in the last particle", [0.2]), ("3 rough last particles", [0.1, -0.15, 0.05])):
        ez = np.array(ez)
        d1, d2 = 1.0 - ez[-1], 1.0
        phys = abs(np.sqrt(d2) - np.sqrt(d1)) / (np.sqrt(d2) + np.sqrt(d1))
        rs = ["order %d R = %.4f" % (o, peak("transmissive", ez, o) / peak("wall", ez, o)) for o in (1, 2)]
        print("  %-36s %s   (depth-step reflection |c1-c2|/(c1+c2) = %.4f)" % (lab, ", ".join(rs), phys))


def cmd_bump():
    import time
    import sphsw_ti
    from sphsw_ti import exact
    sphsw_ti.init("cpu")
    q, h_in = 25.0567, 2.0
    e_in = h_in + q * q / (2 * g * h_in ** 2)
    for limiter in ("van_albada", "mc"):
        for n in (200, 400):
            t0 = time.time()
            sim = sphsw_ti.Simulation((0, 25), n, topography=exact.bump_topography,
                                      h0=lambda x: h_in - exact.bump_topography(x), hu0=0.0,
                                      bc=({"discharge": q, "height": h_in}, "transmissive"), limiter=limiter)
            res = sim.run_to_steady(tol=1e-9, t_max=40.0)
            st = sim.state()
            he = exact._bernoulli_root(e_in - exact.bump_topography(st["x"]), q, g, "super")
            print("limiter %-10s n %d: t %.0f residual %.1e L1(h) %.2e max|hu-q|/q %.1e (%.1f s)" % (
                limiter, n, sim.t, res, np.mean(np.abs(st["h"] - he)), np.max(np.abs(st["hu"] - q)) / q,
                time.time() - t0))


def cmd_balance():
    """Mass balance with time-dependent ends over random beds (tables and a callable)."""
    import sphsw_ti
    sphsw_ti.init("cpu")
    n, L = 200, 100.0
    for integrator in ("euler", "ssprk2", "ssprk3"):
        worst = 0.0
        for seed in range(4):
            rng = np.random.default_rng(seed)
            Z = np.cumsum(rng.normal(0, 0.02, n))
            Z = Z - Z.min() + np.linspace(0.5, 0.0, n)
            H = Z.max() + 1.0
            t = np.r_[0, np.sort(rng.uniform(0, 60, 5))]
            q = np.column_stack([t, rng.uniform(0.2, 3.0, 6)]) if seed % 2 else (
                lambda s, a=rng.uniform(0.5, 2): 1.0 + a * np.sin(s / 5.0) ** 2)
            tide = np.column_stack([t, H - Z[-1] + rng.uniform(-0.3, 0.3, 6)])
            sim = sphsw_ti.Simulation((0, L), n, topography=Z, h0=H - Z, integrator=integrator,
                                      bc=({"discharge": q}, {"height": tide}))
            sim.run(120.0)
            worst = max(worst, sim.mass_balance()["relative"])
        print("%-7s worst relative residual over 4 beds, t = 120: %.1e" % (integrator, worst))


if __name__ == "__main__":
    import sys
    {"eig": cmd_eig, "lumped": cmd_lumped, "drain": cmd_drain, "reflect": cmd_reflect,
     "bump": cmd_bump, "balance": cmd_balance}[sys.argv[1] if len(sys.argv) > 1 else "eig"]()
