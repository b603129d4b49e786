"""Particles anywhere in the plane (issue 24): an irregular particle set's pairs, their
vectors and the particles' volumes (docs/plane.md, "Particles anywhere").

A particle's operator is ``A[f]_i = (1/omega_i) sum_pairs s f_ij n_ij`` (``n_ij`` the pair's
vector, ``s = +1`` at its first member, ``-1`` at its second: ``n_ji = -n_ij``), the flux of
the pair along ``n_ij / |n_ij|`` weighted by ``|n_ij|``: every pair term is the same for both
members, so the mass is conserved to round-off, and the rest balance's source
(``scheme.rest``) cancels the momentum flux at rest for any such vectors, so the lake at rest
holds whatever the particles. Consistency is the vectors' part: for ``A`` to be exact on
constant and linear fluxes,

    sum_j n_ij = 0                                   (closure: a uniform flow stays uniform)
    C_i = sum_j n_ij (x_j - x_i)^T = 2 omega_i I     (a linear flux's divergence exactly)

``tr C_i`` defines ``omega_i``; ``C_xx - C_yy``, ``C_xy``, ``C_yx`` are three conditions, five
with the closure. On a square lattice the kernel's vectors ``n0_ij = 2 w_i w_j |W'(r_ij,
l_ij)| e_ij`` hold them by symmetry (``w`` the Shepard volumes, ``l_ij = kappa (d_i + d_j) /
2``, ``d_i = sqrt(w_i)``); on irregular particles they are corrected to the nearest vectors
that hold them (``correct_pair_vectors``: a weighted least-norm change, one sparse solve),
and the volumes scaled to fill the box. A corrected vector may turn off its pair's
direction; the flux is then along the vector (a face normal), the reconstruction along the
pair.

Sides: a wall mirrors the particles within the reach across it (the pair ``(a, image of
b)``, ``b``'s velocity reflected), a periodic side shifts them; a pair ``(a, T b)`` stands for
its image ``(b, T^-1 a)`` as well, whose member ``b`` sees it with the directions reflected
(``PlanePairs.reflect``); a particle's pair with its own mirror image counts half each way.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..discretization.kernels import KERNELS, SmoothingKernel
from ..discretization.particles import place_by_resolution as place_on_line
from ..validation import integer, shown

# the pairs' sparse LU fills superlinearly (74.7 s at 22 500 particles on this machine): a
# larger set would run for hours or out of memory before its first step
MAX_PARTICLES_2D = 50_000
REFINEMENTS = 8            # the pair vectors' correction: solves at most
CLOSURE_TOL = 1e-11        # ... until each condition is below this share of sum_j |n_ij|


def check_positions(positions, domain) -> np.ndarray:
    """``positions`` as an ``(N, 2)`` float64 array: finite, strictly inside the box, no two
    the same; a ``ValueError`` names what fails."""
    (x0, x1), (y0, y1) = domain
    try:
        p = np.array(positions, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"positions must be an (N, 2) array of numbers, got {shown(positions)}") \
            from None
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] == 0:
        raise ValueError(f"positions must be an (N, 2) array, got shape {p.shape}")
    if p.shape[0] > MAX_PARTICLES_2D:
        raise ValueError(f"positions must hold at most {MAX_PARTICLES_2D} particles, got "
                         f"{p.shape[0]}")
    if not np.all(np.isfinite(p)):
        raise ValueError("positions must be finite numbers")
    inside = (p[:, 0] > x0) & (p[:, 0] < x1) & (p[:, 1] > y0) & (p[:, 1] < y1)
    if not inside.all():
        k = int(np.argmin(inside))
        raise ValueError(f"positions must lie strictly inside the domain (({x0}, {x1}), ({y0}, "
                         f"{y1})), got {tuple(p[k])} at row {k}")
    order = np.lexsort((p[:, 1], p[:, 0]))
    same = np.all(p[order[1:]] == p[order[:-1]], axis=1)
    if same.any():
        k = int(order[1:][np.argmax(same)])
        raise ValueError(f"positions must be distinct, got {tuple(p[k])} twice")
    return p


def place_by_resolution(resolution, domain, n) -> np.ndarray:
    """``nx ny`` particles of density proportional to ``resolution(x, y)`` (a callable of
    arrays, positive and finite): rows at ``y_j`` placed by the density of ``y`` (``int r dx``),
    each row's ``x`` by ``r(., y_j)`` (the 1D ``place_by_resolution``: the Knothe–Rosenblatt map
    of a lattice of cell centres)."""
    (x0, x1), (y0, y1) = domain
    nx, ny = n
    if not callable(resolution):
        raise ValueError(f"resolution must be a callable of (x, y), got {shown(resolution)}")

    def r(x, y):
        try:
            out = np.asarray(resolution(x, y), dtype=np.float64)
        except Exception as exc:
            raise ValueError(f"resolution(x, y) raised {type(exc).__name__}: {exc}") from None
        out = np.broadcast_to(out, np.broadcast(x, y).shape)
        if not (np.all(np.isfinite(out)) and np.all(out > 0.0)):
            raise ValueError("resolution(x, y) must be positive and finite over the domain")
        return out

    xs = np.linspace(x0, x1, 129)

    def density_y(y):          # int_x0^x1 r(x, y) dx, trapezoids
        y = np.atleast_1d(y)
        values = r(xs[None, :], y[:, None])
        return np.sum(0.5 * (values[:, 1:] + values[:, :-1]), axis=1) * (xs[1] - xs[0])

    rows = place_on_line(density_y, (y0, y1), ny)
    out = [np.column_stack([place_on_line(lambda x, y=y: r(x, np.full_like(x, y)),
                                                (x0, x1), nx), np.full(nx, y)]) for y in rows]
    return np.concatenate(out)


def kernel_profile(kernel) -> SmoothingKernel:
    return kernel if isinstance(kernel, SmoothingKernel) else KERNELS[kernel]


def planar_normalization(profile) -> float:
    """``C_2 = 1 / (2 pi int_0^1 theta(q) q dq)``: ``W(r, l) = (C_2 / l^2) theta(|r| / l)``
    integrates to one over the plane (Gauss–Legendre, 400 nodes)."""
    nodes, weights = np.polynomial.legendre.leggauss(400)
    q = 0.5 * (nodes + 1.0)
    return 1.0 / (2.0 * math.pi * float(np.sum(0.5 * weights * profile.theta(q) * q)))


def _images(points, domain, periodic, reach):
    """Every particle's images within ``reach`` of the box: ``(positions, source index,
    reflection (r_x, r_y))`` with the particles themselves first (``r = (1, 1)``): per axis
    the identity, a wall's mirror (``2 x0 - x``, ``r = -1``) or a period's shift."""
    n = points.shape[0]
    per_axis = []
    for axis, ((lo, hi), wrap) in enumerate(zip(domain, periodic)):
        x = points[:, axis]
        options = [(np.arange(n), x, 1)]
        if wrap:
            near_lo, near_hi = x - lo < reach, hi - x < reach
            options += [(np.flatnonzero(near_lo), x[near_lo] + (hi - lo), 1),
                        (np.flatnonzero(near_hi), x[near_hi] - (hi - lo), 1)]
        else:
            near_lo, near_hi = x - lo < reach, hi - x < reach
            options += [(np.flatnonzero(near_lo), 2.0 * lo - x[near_lo], -1),
                        (np.flatnonzero(near_hi), 2.0 * hi - x[near_hi], -1)]
        per_axis.append(options)
    pos, src, refl = [], [], []
    for ix, x_vals, rx in per_axis[0]:
        for iy, y_vals, ry in per_axis[1]:
            both, a, b = np.intersect1d(ix, iy, assume_unique=True, return_indices=True)
            pos.append(np.column_stack([x_vals[a], y_vals[b]]))
            src.append(both)
            refl.append(np.tile([rx, ry], (both.size, 1)))
    # the identity first (the product's first term), so image k < n is particle k
    return np.concatenate(pos), np.concatenate(src), np.concatenate(refl).astype(np.int8)


def _close_pairs(points, targets, radius):
    """Index pairs ``(i, t)``, ``points[i]`` within ``radius`` of ``targets[t]`` (a cell list
    of cells ``radius`` wide: each point against the targets of its 3 x 3 cells)."""
    lo = np.minimum(points.min(axis=0), targets.min(axis=0))
    cell_t = np.floor((targets - lo) / radius).astype(np.int64)
    cell_p = np.floor((points - lo) / radius).astype(np.int64)
    width = int(max(cell_t[:, 1].max(), cell_p[:, 1].max())) + 3
    key_t = (cell_t[:, 0] + 1) * width + cell_t[:, 1] + 1
    order = np.argsort(key_t, kind="stable")
    sorted_keys = key_t[order]
    out_i, out_t = [], []
    for ox in (-1, 0, 1):
        for oy in (-1, 0, 1):
            key = (cell_p[:, 0] + 1 + ox) * width + cell_p[:, 1] + 1 + oy
            start = np.searchsorted(sorted_keys, key, side="left")
            stop = np.searchsorted(sorted_keys, key, side="right")
            counts = stop - start
            i = np.repeat(np.arange(points.shape[0]), counts)
            offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
            t = order[np.repeat(start, counts) + offsets]
            close = np.sum((points[i] - targets[t]) ** 2, axis=1) < radius * radius
            out_i.append(i[close])
            out_t.append(t[close])
    return np.concatenate(out_i), np.concatenate(out_t)


def shepard_volumes(points, images, profile, kappa, spacing) -> np.ndarray:
    """``w_i = 1 / sum_j W(r_ij, l_i)`` over the particles and their images (itself
    included), ``l_i = kappa d_i``: twice, first with ``d`` the mean spacing ``spacing``, then
    with each particle's ``d_i = sqrt(w_i)``."""
    c2 = planar_normalization(profile)
    d = np.full(points.shape[0], spacing)
    for _ in range(2):
        ell = kappa * d
        i, t = _close_pairs(points, images, float(ell.max()))
        q = np.sqrt(np.sum((points[i] - images[t]) ** 2, axis=1)) / ell[i]
        total = np.bincount(i, c2 / ell[i] ** 2 * profile.theta(q), minlength=points.shape[0])
        w = 1.0 / total
        d = np.sqrt(w)
    return w


@dataclass(frozen=True)
class PlanePairs:
    """The pairs of an irregular particle set: members ``a`` and ``b`` (``b`` through an image
    where ``reflect`` is not ``(1, 1)`` or the pair crosses a period), the displacement
    ``delta`` from ``a`` to (the image of) ``b``, the corrected pair vectors ``n`` (the flux's
    direction ``n / |n|`` and weight ``|n|``; a self-image pair's halved), ``reflect``
    (``b``'s image's reflection per axis) and the volumes ``omega``; ``solves`` and
    ``residual`` (the largest condition's share of the particle's ``sum |n|``) say how the
    correction went."""
    a: np.ndarray
    b: np.ndarray
    delta: np.ndarray
    n: np.ndarray
    reflect: np.ndarray
    omega: np.ndarray
    solves: int
    residual: float

    @classmethod
    def build(cls, points, domain, periodic, kernel, kappa) -> "PlanePairs":
        profile = kernel_profile(kernel)
        n = points.shape[0]
        area = (domain[0][1] - domain[0][0]) * (domain[1][1] - domain[1][0])
        mean = math.sqrt(area / n)
        first, _, _ = _images(points, domain, periodic, 2.0 * kappa * mean)
        w = shepard_volumes(points, first, profile, kappa, mean)
        d = np.sqrt(w)
        reach = kappa * float(d.max())
        if any(wrap and hi - lo <= 2.0 * reach for (lo, hi), wrap in zip(domain, periodic)):
            raise ValueError(f"a periodic axis must be longer than twice the kernel's reach "
                             f"({2 * reach:.3g}): more particles, or a smaller kappa")
        images, source, reflect = _images(points, domain, periodic, reach)
        i, t = _close_pairs(points, images, reach)
        m = source[t]
        vec = images[t] - points[i]
        r = np.sqrt(np.sum(vec ** 2, axis=1))
        ell = 0.5 * kappa * (d[i] + d[m])
        keep = (r > 0.0) & (r < ell)
        is_image = t >= n
        # each pair once: (a, T b) with a < b, or a's own image (a == b, not the identity)
        keep &= (i < m) | ((i == m) & is_image)
        # a period's own image (a shift of itself) moves nothing: dropped
        keep &= ~((i == m) & np.all(reflect[t] == 1, axis=1))
        i, t, m, vec, r, ell = i[keep], t[keep], m[keep], vec[keep], r[keep], ell[keep]
        slope = -profile.dtheta(r / ell) * planar_normalization(profile) / ell ** 3
        beta0 = 2.0 * w[i] * w[m] * slope      # the SPH pair weight 2 w_i w_j |W'_ij|
        beta0 = np.where(i == m, 0.5 * beta0, beta0)
        live = beta0 > 0.0
        i, t, m, vec, r, beta0 = i[live], t[live], m[live], vec[live], r[live], beta0[live]
        refl = reflect[t].astype(np.float64)
        order = np.lexsort((m, i))
        i, m, vec, r, beta0, refl = i[order], m[order], vec[order], r[order], beta0[order], refl[order]
        scale = float(np.median(beta0)) if beta0.size else 1.0
        vectors, solves, residual = correct_pair_vectors(
            n, i, m, vec / mean, refl, (beta0 / scale)[:, None] * vec / r[:, None])
        size = np.hypot(vectors[:, 0], vectors[:, 1])   # a vector corrected to ~0 carries
        live = size > 1e-14 * float(np.max(size, initial=0.0))   # nothing: dropped
        i, m, vec, refl, vectors = i[live], m[live], vec[live], refl[live], vectors[live]
        work = np.sum(vectors * vec, axis=1)        # n . delta: tr C_i takes it at both members
        omega = (np.bincount(i, work, minlength=n) + np.bincount(m, work, minlength=n)) / 4.0
        if not np.all(omega > 0.0):
            k = int(np.argmin(omega > 0.0))
            raise ValueError(f"the particle at {tuple(float(v) for v in points[k])} gets no "
                             f"positive volume from its corrected pair vectors (its neighbours "
                             f"within the kernel's reach do not surround it): place the "
                             f"particles more evenly there, or raise kappa")
        total = math.fsum(omega)          # the volumes fill the box: sum omega = its area
        vectors, omega = vectors * (area / total), omega * (area / total)
        return cls(i.astype(np.int32), m.astype(np.int32), vec, vectors, refl.astype(np.int8),
                   omega, solves, residual)

    @property
    def count(self) -> int:
        return int(self.a.size)

    def conditions(self) -> np.ndarray:
        """Per particle its five conditions (``_member_rows``) at the pairs' vectors, over
        ``sum |n|``: zero to round-off after the correction."""
        n = self.omega.size
        J_a, J_b = _member_rows(self.delta, self.reflect.astype(np.float64))
        out = np.empty((n, 5))
        ca = np.einsum("pkl,pl->pk", J_a, self.n)
        cb = np.einsum("pkl,pl->pk", J_b, self.n)
        for k in range(5):
            out[:, k] = np.bincount(self.a, ca[:, k], minlength=n) + \
                np.bincount(self.b, cb[:, k], minlength=n)
        size = np.sqrt(np.sum(self.n ** 2, axis=1))
        return out / (np.bincount(self.a, size, minlength=n)
                      + np.bincount(self.b, size, minlength=n))[:, None]


def _member_rows(delta, refl):
    """Per pair the rows ``J_a``, ``J_b`` (``(P, 5, 2)``): what the pair vector ``n`` adds to
    each member's five conditions (closure x, y; ``C_xx - C_yy``, ``C_xy``, ``C_yx`` of
    ``C_i = sum s n (x_j - x_i)^T``). Member ``b`` sees the image ``(-R n, -R delta)``."""
    dx, dy = delta[:, 0], delta[:, 1]
    rx, ry = refl[:, 0], refl[:, 1]
    zero, one = np.zeros_like(dx), np.ones_like(dx)
    J_a = np.stack([np.stack([one, zero], 1), np.stack([zero, one], 1), np.stack([dx, -dy], 1),
                    np.stack([dy, zero], 1), np.stack([zero, dx], 1)], 1)
    J_b = np.stack([np.stack([-rx, zero], 1), np.stack([zero, -ry], 1), np.stack([dx, -dy], 1),
                    np.stack([rx * ry * dy, zero], 1), np.stack([zero, rx * ry * dx], 1)], 1)
    return J_a, J_b


def correct_pair_vectors(n, a, b, delta, refl, vectors, tol=CLOSURE_TOL):
    """The pair vectors nearest ``vectors`` (``sum |n_p - n0_p|^2 / |n0_p|``) whose
    conditions vanish at every particle (``_member_rows``): ``n = n0 + W C^T y`` with ``(C W
    C^T) y = -C n0``, solved by a sparse LU factorization (``scipy.sparse.linalg.splu``; the
    system is too ill-conditioned for plain iterations: 1e4 block-preconditioned conjugate
    gradient steps at 1800 particles), with a ridge of ``1e-12`` of its diagonal (a periodic
    scene's constant ``lambda`` is in its null space), refined until the largest condition is
    below ``tol`` of the particle's ``sum |n|`` (``REFINEMENTS`` solves at most). Returns
    ``(vectors, solves, residual)``; a ``ValueError`` where it cannot (a particle whose pairs
    do not surround it)."""
    try:
        import scipy.sparse as sparse
        import scipy.sparse.linalg as sparse_linalg
    except ImportError:
        raise ImportError("particles anywhere in the plane need scipy (its sparse LU solves the "
                          "pair vectors' correction): pip install 'sphsw_ti[particles]'") from None
    J_a, J_b = _member_rows(delta, refl)
    P = a.size
    rows = np.concatenate([np.repeat(5 * a[:, None] + np.arange(5), 2, axis=1).ravel(),
                           np.repeat(5 * b[:, None] + np.arange(5), 2, axis=1).ravel()])
    cols = np.tile(np.tile(2 * np.arange(P)[:, None] + np.arange(2), (1, 5)).ravel(), 2)
    C = sparse.csr_matrix((np.concatenate([J_a.ravel(), J_b.ravel()]), (rows, cols)),
                          shape=(5 * n, 2 * P))
    w = np.sqrt(np.sum(vectors * vectors, axis=1))
    W = sparse.diags(np.repeat(w, 2))
    K = (C @ W @ C.T).tocsc()
    K = (K + sparse.diags(1e-12 * K.diagonal() + 1e-300)).tocsc()
    size = np.maximum(np.bincount(a, w, minlength=n) + np.bincount(b, w, minlength=n),
                      np.finfo(float).tiny)
    out = vectors.ravel().copy()
    residual, lu = math.inf, None
    for solve in range(REFINEMENTS + 1):
        res = C @ out
        residual = float(np.max(np.abs(res).reshape(n, 5) / size[:, None])) if n else 0.0
        if residual <= tol:
            return out.reshape(P, 2), solve, residual
        if solve == REFINEMENTS or not math.isfinite(residual):
            break
        if lu is None:
            try:
                lu = sparse_linalg.splu(K)
            except RuntimeError:          # exactly singular: no such vectors
                break
        out = out + W @ (C.T @ lu.solve(-res))
    raise ValueError(f"the particles' pair vectors could not be made consistent (largest "
                     f"condition {residual:.2g} of a particle's pair weights): some particle's "
                     f"neighbours do not surround it; place the particles more evenly or raise "
                     f"kappa")


def particle_set(domain, n, positions, resolution):
    """The ``(N, 2)`` positions of a scene: ``positions`` checked, or ``n = (nx, ny)`` placed by
    ``resolution`` (``place_by_resolution``)."""
    if (positions is None) == (resolution is None):
        raise ValueError("give one of positions= or resolution=")
    if positions is not None:
        return check_positions(positions, domain)
    try:
        nx, ny = n
    except (TypeError, ValueError):
        raise ValueError(f"n must be a pair (nx, ny), got {shown(n)}") from None
    nx, ny = integer("n[0]", nx, low=2, high=4000), integer("n[1]", ny, low=2, high=4000)
    if nx * ny > MAX_PARTICLES_2D:     # before the placement allocates them
        raise ValueError(f"n = ({nx}, {ny}) places {nx * ny} particles; at most "
                         f"{MAX_PARTICLES_2D} on particles anywhere (the lattice takes more)")
    return check_positions(place_by_resolution(resolution, domain, (nx, ny)), domain)
