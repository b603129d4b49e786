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
WALL_FOR_A, WALL_FOR_B = 1, 2    # ``PlanePairs.wall``: whose wall a pair is (0: both members')
MASK_SAMPLING = 0.125     # an obstacle's mask is sampled along a pair at this share of d,
RING = 32                 # ... and at this many points about where the pair enters it
MIRROR_FLOOR = 0.25       # a wall pair's mirror image at least this share of d behind the wall
# the walls' conditions on the vectors (``PlanePairs.build``), fewer where a particle set
# cannot hold them all (uniformly random sets near obstacles: 4 of 40 in a seeded family)
WALL_CONDITIONS = (("tangent", "mirror"), ("mirror",), ())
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


def _folded(at, domain, periodic):
    """Points ``(..., 2)`` beyond the box brought back: mirrored across a wall, shifted by a
    period; returns their ``x`` and ``y``, flattened."""
    out = []
    for axis, ((x0, x1), wrap) in enumerate(zip(domain, periodic)):
        x = at[..., axis].ravel()
        if wrap:
            x = x0 + np.mod(x - x0, x1 - x0)
        else:
            x = np.where(x < x0, 2.0 * x0 - x, np.where(x > x1, 2.0 * x1 - x, x))
        out.append(x)
    return out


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
    correction went. ``wall``: 0 for a pair of two fluid particles, ``WALL_FOR_A`` where ``a``
    sees a wall across it (``b`` solid, or an obstacle between them) and the pair is ``a``'s
    alone, ``WALL_FOR_B`` likewise, with the wall's unit normal ``wall_normal``; and which of
    the walls' conditions the vectors hold, ``wall_conditions`` (``build``)."""
    a: np.ndarray
    b: np.ndarray
    delta: np.ndarray
    n: np.ndarray
    reflect: np.ndarray
    omega: np.ndarray
    solves: int
    residual: float
    wall: np.ndarray = None
    wall_normal: np.ndarray = None
    wall_conditions: tuple = ()

    def __post_init__(self):
        if self.wall is None:
            object.__setattr__(self, "wall", np.zeros(self.a.size, dtype=np.int8))
        if self.wall_normal is None:
            object.__setattr__(self, "wall_normal", np.zeros((self.a.size, 2)))

    @classmethod
    def build(cls, points, domain, periodic, kernel, kappa, solid=None,
              solid_at=None) -> "PlanePairs":
        """The pairs of ``points`` within the kernel's reach (``kappa`` spacings, per pair the
        mean of its members' ``d = sqrt(w)``), their corrected vectors and the volumes.
        Obstacles: ``solid`` (an ``(N,)`` boolean array: particles that hold no water) and
        ``solid_at`` (the mask as a function of points, ``obstacles``): a pair of two solid
        particles is dropped; a pair of a fluid particle with a solid one is the fluid
        member's wall (``WALL_FOR_A`` / ``WALL_FOR_B``); a pair of two fluid particles whose
        segment meets a solid point is a wall for each, two entries with the same vector
        (``_walls``). Each wall pair has the wall's normal where its segment enters the
        obstacle from its fluid member, and each fluid particle's wall vectors are corrected
        to sum along its walls' mean normal (``_tangent_rows``: a flow along a straight wall
        then feels its pressure alone). Each fluid particle keeps its closure and linear
        moment over all its pairs, walls included, a wall pair's neighbour in the moment its
        mirror image across the wall (``_walls``: a flow along a wall keeps its derivative
        along it); the lake at rest holds around obstacles (docs/plane.md §6). Where the vectors
        cannot hold the walls' conditions (a particle left without a volume), the tangent
        condition goes first, then the mirror in the moment (``WALL_CONDITIONS``; which held:
        ``wall_conditions``); the closure, and so the lake at rest and the mass, always."""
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
        walls, held = None, None
        if solid is not None:
            if solid_at is None:
                raise ValueError("PlanePairs.build: solid needs solid_at, the mask as a "
                                 "function of points (obstacles.mask_function, or "
                                 "obstacles.nearest_particle_function for an array)")
            walls = _walls(points, i, m, vec, d, solid, solid_at, domain, periodic)
            held = ~solid
        attempts = WALL_CONDITIONS if walls is not None else ((),)
        for attempt, conditions in enumerate(attempts):
            vec_a, vec_b, extra = vec, vec, None
            if "mirror" in conditions:
                vec_a, vec_b = walls["mirror_a"], walls["mirror_b"]
            if "tangent" in conditions:
                extra = _tangent_rows(n, i, m, refl, beta0, walls)
            try:
                vectors, solves, residual = correct_pair_vectors(
                    n, i, m, vec_a / mean, refl, (beta0 / scale)[:, None] * vec / r[:, None],
                    extra=extra, delta_b=vec_b / mean, held=held)
                live, omega = _live_volumes(points, i, m, vectors, vec_a, vec_b, solid, w)
                break
            except ValueError:
                if attempt == len(attempts) - 1:
                    raise
        i, m, vec, refl, vectors = i[live], m[live], vec[live], refl[live], vectors[live]
        vec_a, vec_b = vec_a[live], vec_b[live]
        if walls is not None:
            walls = {key: value[live] for key, value in walls.items()}
        total = math.fsum(omega)          # the volumes fill the box: sum omega = its area
        vectors, omega = vectors * (area / total), omega * (area / total)
        wall, normal = None, None
        if walls is not None:             # the entries: a wall pair its fluid member's alone
            plain = ~walls["drop"] & ~walls["a"] & ~walls["b"]
            first, second = np.flatnonzero(walls["a"]), np.flatnonzero(walls["b"])
            index = np.concatenate([np.flatnonzero(plain), first, second])
            wall = np.concatenate([np.zeros(plain.sum(), np.int8),
                                   np.full(first.size, WALL_FOR_A, np.int8),
                                   np.full(second.size, WALL_FOR_B, np.int8)])
            normal = np.concatenate([np.zeros((plain.sum(), 2)), walls["normal_a"][first],
                                     walls["normal_b"][second]])
            vec = np.concatenate([vec[plain], vec_a[first], vec_b[second]])
            order = np.lexsort((m[index], i[index]))
            index, wall, normal, vec = index[order], wall[order], normal[order], vec[order]
            i, m, vectors, refl = i[index], m[index], vectors[index], refl[index]
        return cls(i.astype(np.int32), m.astype(np.int32), vec, vectors, refl.astype(np.int8),
                   omega, solves, residual, wall, normal, conditions)

    @property
    def count(self) -> int:
        return int(self.a.size)

    def conditions(self) -> np.ndarray:
        """Per particle its five conditions (``_member_rows``) at the pairs' vectors, over
        ``sum |n|`` (over the pairs it lists: a wall pair's ``delta`` is its fluid member's
        displacement to its mirror, ``_walls``): zero to round-off after the correction (and
        at solid particles, which list none)."""
        n = self.omega.size
        J_a, J_b = _member_rows(self.delta, self.reflect.astype(np.float64))
        on_a = (self.wall != WALL_FOR_B).astype(np.float64)    # the members that list the pair
        on_b = (self.wall != WALL_FOR_A).astype(np.float64)
        out = np.empty((n, 5))
        ca = np.einsum("pkl,pl->pk", J_a, self.n) * on_a[:, None]
        cb = np.einsum("pkl,pl->pk", J_b, self.n) * on_b[:, None]
        for k in range(5):
            out[:, k] = np.bincount(self.a, ca[:, k], minlength=n) + \
                np.bincount(self.b, cb[:, k], minlength=n)
        size = np.sqrt(np.sum(self.n ** 2, axis=1))
        total = np.bincount(self.a, size * on_a, minlength=n) + \
            np.bincount(self.b, size * on_b, minlength=n)
        return out / np.maximum(total, np.finfo(float).tiny)[:, None]


def _live_volumes(points, a, b, vectors, delta_a, delta_b, solid, shepard):
    """The pairs whose corrected vector is not ~0 (``live``) and the volumes ``omega_i =
    tr C_i / 4`` (each member with its own displacement; an obstacle's its Shepard volume:
    its conditions are not held, it holds no water, it fills the box); a ``ValueError``
    where a particle gets none."""
    n = points.shape[0]
    size = np.hypot(vectors[:, 0], vectors[:, 1])
    live = size > 1e-14 * float(np.max(size, initial=0.0))
    omega = (np.bincount(a[live], np.sum(vectors[live] * delta_a[live], axis=1), minlength=n)
             + np.bincount(b[live], np.sum(vectors[live] * delta_b[live], axis=1),
                           minlength=n)) / 4.0
    if solid is not None:
        omega = np.where(solid, shepard, omega)
    if not np.all(omega > 0.0):
        k = int(np.argmin(omega > 0.0))
        raise ValueError(f"the particle at {tuple(float(v) for v in points[k])} gets no "
                         f"positive volume from its corrected pair vectors (its neighbours "
                         f"within the kernel's reach do not surround it): place the "
                         f"particles more evenly there, or raise kappa")
    return live, omega


def _walls(points, a, b, delta, d, solid, solid_at, domain, periodic) -> dict:
    """Per pair: ``drop`` (both members solid), ``a`` / ``b`` (that member is fluid and sees a
    wall: the other is solid, or the segment between them meets a solid point), the wall's
    unit normal into the obstacle seen from ``a`` / from ``b`` (``normal_a``, ``normal_b``,
    in ``a``'s frame: ``_entry_normals``) and the member's displacement to its mirror image
    across the wall, ``2 ((w - x) . nu) nu`` (``w`` where the segment enters it), in the
    convention of ``delta`` (``mirror_a``; ``mirror_b`` is minus ``b``'s, so that ``b`` sees
    ``-R delta`` as for any pair), ``(w - x) . nu`` at least ``MIRROR_FLOOR d`` (a particle
    on the wall would get no volume from its walls): the wall pair's neighbour is the mirror,
    and the vectors' linear moment is held with it (a flow along a wall keeps its derivative
    along it)."""
    a_solid, b_solid = solid[a], solid[b]
    fluid = np.flatnonzero(~a_solid & ~b_solid)
    blocked = np.zeros(a.size, dtype=bool)
    blocked[fluid] = _entry_normals(points, a[fluid], delta[fluid], d[a[fluid]], d[b[fluid]],
                                    domain, periodic, solid_at)[0]
    out = {"drop": a_solid & b_solid, "a": ~a_solid & (b_solid | blocked),
           "b": ~b_solid & (a_solid | blocked)}
    for side, from_b in (("a", False), ("b", True)):
        rows = np.flatnonzero(out[side])
        normal, mirror = np.zeros((a.size, 2)), delta.copy()
        _, normal[rows], wall_at = _entry_normals(points, a[rows], delta[rows], d[a[rows]],
                                                  d[b[rows]], domain, periodic, solid_at, from_b)
        start = points[a[rows]] + (delta[rows] if from_b else 0.0)
        own = d[b[rows]] if from_b else d[a[rows]]
        depth = np.maximum(np.sum((wall_at - start) * normal[rows], axis=1), MIRROR_FLOOR * own)
        mirror[rows] = (-2.0 if from_b else 2.0) * depth[:, None] * normal[rows]
        out["normal_" + side], out["mirror_" + side] = normal, mirror
    return out


def _entry_normals(points, a, delta, d_a, d_b, domain, periodic, solid_at, from_b=False):
    """For segments from ``points[a]`` by ``delta``: whether each meets a solid point of
    ``solid_at`` (samples at spacings at most ``MASK_SAMPLING`` of the members' smaller ``d``;
    a sample beyond a wall is mirrored back, beyond a period shifted), and the unit normal
    into the obstacle where the segment first enters it walking from its start (from its
    end if ``from_b``): ``sum_k s_k (p_k - c)`` over ``RING`` points ``p_k`` at ``d / 2``
    about the last fluid sample ``c`` (``s_k`` 1 where solid), or the segment's direction
    where that sum vanishes or turns back (a ring wholly solid or fluid); and where it
    enters (midway between the two samples)."""
    count = a.size
    hit, normal, wall_at = np.zeros(count, dtype=bool), np.zeros((count, 2)), np.zeros((count, 2))
    if count == 0:
        return hit, normal, wall_at
    ends = np.minimum(d_a, d_b)
    start, step = points[a], delta
    if from_b:
        start, step = start + step, -step
    length = np.sqrt(np.sum(step ** 2, axis=1))
    samples = int(min(math.ceil(float(np.max(length / ends)) / MASK_SAMPLING), 256))
    where = np.arange(1, samples + 1) / samples
    turn = 2.0 * np.pi * np.arange(RING) / RING
    ring = np.column_stack([np.cos(turn), np.sin(turn)])
    chunk = max(1, 2 ** 20 // (samples + RING))
    for lo in range(0, count, chunk):
        part = slice(lo, lo + chunk)
        at = start[part, None, :] + where[None, :, None] * step[part, None, :]
        solid = solid_at(*_folded(at, domain, periodic)).reshape(at.shape[:2])
        hit[part] = solid.any(axis=1)
        first = np.argmax(solid, axis=1)              # the first solid sample
        centre = start[part] + (first / samples)[:, None] * step[part]     # the fluid one before
        wall_at[part] = start[part] + ((first + 0.5) / samples)[:, None] * step[part]
        around = centre[:, None, :] + 0.5 * ends[part, None, None] * ring[None, :, :]
        inside = solid_at(*_folded(around, domain, periodic)).reshape(around.shape[:2])
        into = inside.astype(np.float64) @ ring
        size = np.hypot(into[:, 0], into[:, 1])
        along = step[part] / length[part, None]
        ok = (size > 1e-9 * RING) & (np.sum(into * along, axis=1) > 0.0)
        normal[part] = np.where(ok[:, None], into / np.maximum(size, 1e-300)[:, None], along)
    return hit, normal, wall_at


def _tangent_rows(n, a, b, refl, weight, walls):
    """The walls' extra conditions on the pair vectors: at each fluid particle ``i`` with
    walls, ``t_i . sum_walls s n_ij = 0`` (``t_i`` normal to the mean of its walls' normals,
    weighted by ``weight``; member ``b`` sees ``-R n``). Returns ``(E, owners)``: the rows
    (``(rows, 2 P)``, sparse) and each row's particle."""
    import scipy.sparse as sparse
    first, second = np.flatnonzero(walls["a"]), np.flatnonzero(walls["b"])
    seen_b = walls["normal_b"][second] * refl[second]          # b's normal in b's frame
    mean = np.zeros((n, 2))
    np.add.at(mean, a[first], weight[first, None] * walls["normal_a"][first])
    np.add.at(mean, b[second], weight[second, None] * seen_b)
    owners = np.flatnonzero(np.hypot(mean[:, 0], mean[:, 1]) > 0.0)
    row_of = np.full(n, -1)
    row_of[owners] = np.arange(owners.size)
    tangent = np.column_stack([-mean[:, 1], mean[:, 0]])
    tangent /= np.maximum(np.hypot(tangent[:, 0], tangent[:, 1]), 1e-300)[:, None]
    coef_a = tangent[a[first]]                                 # t . n
    coef_b = -tangent[b[second]] * refl[second]                # t . (-R n) = -(R t) . n
    rows = np.concatenate([np.repeat(row_of[a[first]], 2), np.repeat(row_of[b[second]], 2)])
    cols = np.concatenate([(2 * first[:, None] + np.arange(2)).ravel(),
                           (2 * second[:, None] + np.arange(2)).ravel()])
    E = sparse.csr_matrix((np.concatenate([coef_a.ravel(), coef_b.ravel()]), (rows, cols)),
                          shape=(owners.size, 2 * a.size))
    return E, owners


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


def correct_pair_vectors(n, a, b, delta, refl, vectors, tol=CLOSURE_TOL, extra=None,
                         delta_b=None, held=None):
    """The pair vectors nearest ``vectors`` (``sum |n_p - n0_p|^2 / |n0_p|``) whose
    conditions vanish at every particle (``_member_rows``): ``n = n0 + W C^T y`` with ``(C W
    C^T) y = -C n0``, solved by a sparse LU factorization (``scipy.sparse.linalg.splu``; the
    system is too ill-conditioned for plain iterations: 1e4 block-preconditioned conjugate
    gradient steps at 1800 particles), with a ridge of ``1e-12`` of its diagonal (a periodic
    scene's constant ``lambda`` is in its null space), refined until the largest condition is
    below ``tol`` of the particle's ``sum |n|`` (``REFINEMENTS`` solves at most). Returns
    ``(vectors, solves, residual)``; a ``ValueError`` where it cannot (a particle whose pairs
    do not surround it). ``extra``: more conditions ``(E, owners)`` (rows on the vectors and
    each row's particle, ``_tangent_rows``), held alike; ``delta_b``: member ``b``'s own
    displacement where it differs from ``delta`` (a wall's mirror, ``_walls``); ``held``: the
    particles whose conditions are held (default all; an obstacle's are not)."""
    try:
        import scipy.sparse as sparse
        import scipy.sparse.linalg as sparse_linalg
    except ImportError:
        raise ImportError("particles anywhere in the plane need scipy (its sparse LU solves the "
                          "pair vectors' correction): pip install 'sphsw_ti[particles]'") from None
    J_a, J_b = _member_rows(delta, refl)
    if delta_b is not None:
        J_b = _member_rows(delta_b, refl)[1]
    P = a.size
    rows = np.concatenate([np.repeat(5 * a[:, None] + np.arange(5), 2, axis=1).ravel(),
                           np.repeat(5 * b[:, None] + np.arange(5), 2, axis=1).ravel()])
    cols = np.tile(np.tile(2 * np.arange(P)[:, None] + np.arange(2), (1, 5)).ravel(), 2)
    C = sparse.csr_matrix((np.concatenate([J_a.ravel(), J_b.ravel()]), (rows, cols)),
                          shape=(5 * n, 2 * P))
    owner = np.repeat(np.arange(n), 5)                 # each condition's particle
    if held is not None:
        rows_held = np.repeat(held, 5)
        C, owner = C[rows_held], owner[rows_held]
    if extra is not None:
        C = sparse.vstack([C, extra[0]]).tocsr()
        owner = np.concatenate([owner, extra[1]])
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
        residual = float(np.max(np.abs(res) / size[owner], initial=0.0))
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
