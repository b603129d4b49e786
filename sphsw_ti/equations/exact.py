"""Exact solutions of the 1D shallow-water equations with topography.

    h_t + (hu)_x = 0
    (hu)_t + (hu^2 + g h^2 / 2)_x = -g h Z_x

Pure numpy, vectorized over ``x``.  Every function returns float64 arrays of
the shape of ``x``.  Sources:

* Stoker, *Water Waves*, 1957 (wet dam break: rarefaction + shock);
* Ritter, Z. Ver. Dtsch. Ing. 36, 1892 (dry dam break);
* Goutal & Maurel, *Proc. 2nd Workshop on Dam-Break Wave Simulation*, 1997,
  as collected in SWASHES (Delestre et al., Int. J. Numer. Meth. Fluids 72,
  2013) (steady flows over a bump);
* Thacker, J. Fluid Mech. 107, 1981 (planar surface in a parabolic bowl);
* with friction (SWASHES section 4): MacDonald (1996-97) steady flows with Manning friction,
  Sampson (2006) bowl with linear friction, Dressler (1952) dam break with Chezy friction.
"""

import math

import numpy as np

__all__ = [
    "stoker_middle_state",
    "dam_break",
    "bump_topography",
    "bump_steady",
    "bump_shock_position",
    "step_topography",
    "step_dam_break_states",
    "step_dam_break",
    "step_dam_break_general_states",
    "step_dam_break_general",
    "thacker_topography",
    "thacker_planar",
    "thacker_period",
    "lake_at_rest",
    "manning_slope",
    "macdonald_depth",
    "macdonald_topography",
    "macdonald_steady",
    "sampson_topography",
    "sampson",
    "sampson_period",
    "dressler",
    "dressler_tip",
    "rain_on_slope_discharge",
    "rain_on_slope_kinematic_depth",
]


def _arrays(*a):
    """Return float64 ndarrays (0-d for scalar input), never numpy scalars."""
    return tuple(np.asarray(v, dtype=np.float64) for v in a)


# ---------------------------------------------------------------------------
# Dam break (Stoker / Ritter)
# ---------------------------------------------------------------------------

def _bisect(f, lo, hi):
    """Bisection of ``f`` (``f(lo) > 0 >= f(hi)``) to the last representable midpoint ->
    the final ``(lo, hi)``."""
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if f(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    return lo, hi


def stoker_middle_state(h_left, h_right, g=9.81):
    """Middle state ``(h_m, u_m, s)`` of the Stoker dam break, h_left > h_right > 0.

    h_m solves  2 (sqrt(g h_l) - sqrt(g h_m)) = (h_m - h_r) sqrt(g/2 (1/h_m + 1/h_r)),
    i.e. the 1-rarefaction invariant u + 2 sqrt(g h) = 2 sqrt(g h_l) equals the
    2-shock Hugoniot locus through (h_r, 0) (Stoker 1957).  Then
    u_m = 2 (sqrt(g h_l) - sqrt(g h_m)) and the shock speed s = h_m u_m / (h_m - h_r).
    Solved by bisection on [h_r, h_l] to machine precision plus a Newton polish.
    """
    hl, hr, g = float(h_left), float(h_right), float(g)
    if not (hl > hr > 0.0):
        raise ValueError("stoker_middle_state needs h_left > h_right > 0")
    cl = math.sqrt(g * hl)

    def f(h):  # decreasing in h, f(h_r) > 0 > f(h_l)
        return 2.0 * (cl - math.sqrt(g * h)) - (h - hr) * math.sqrt(
            0.5 * g * (1.0 / h + 1.0 / hr))

    lo, hi = _bisect(f, hr, hl)
    h = 0.5 * (lo + hi)
    for _ in range(2):  # Newton polish (numerical derivative is enough here)
        d = 1e-7 * h
        df = (f(h + d) - f(h - d)) / (2.0 * d)
        hn = h - f(h) / df
        if lo <= hn <= hi:
            h = hn
    um = 2.0 * (cl - math.sqrt(g * h))
    s = h * um / (h - hr)
    return h, um, s


def _dam_break_right_lower(xi, hl, hr, g):
    """Self-similar profile h(xi), u(xi), xi = (x - x_dam)/t, for hl > hr >= 0."""
    cl = math.sqrt(g * hl)
    h = np.full_like(xi, hl)
    u = np.zeros_like(xi)
    rare_h = (2.0 * cl - xi) ** 2 / (9.0 * g)
    rare_u = 2.0 / 3.0 * (cl + xi)
    if hr == 0.0:  # Ritter: rarefaction down to the dry front at xi = 2 c_l
        m = (xi >= -cl) & (xi <= 2.0 * cl)
        h[m], u[m] = rare_h[m], rare_u[m]
        dry = xi > 2.0 * cl
        h[dry], u[dry] = 0.0, 0.0
        return h, u
    hm, um, s = stoker_middle_state(hl, hr, g)
    cm = math.sqrt(g * hm)
    m = (xi >= -cl) & (xi <= um - cm)
    h[m], u[m] = rare_h[m], rare_u[m]
    m = (xi > um - cm) & (xi < s)
    h[m], u[m] = hm, um
    m = xi >= s
    h[m], u[m] = hr, 0.0
    return h, u


def dam_break(x, t, h_left, h_right, x_dam, g=9.81):
    """Dam break (Riemann problem, u = 0 on both sides) -> ``(h, hu)``.

    h_right > 0: Stoker (1957), left rarefaction
        h = (2 c_l - xi)^2 / (9 g),  u = 2 (c_l + xi) / 3,   -c_l <= xi <= u_m - c_m,
    a constant middle state (h_m, u_m) from :func:`stoker_middle_state`, and a
    shock at xi = s; xi = (x - x_dam)/t, c = sqrt(g h).
    h_right == 0: Ritter (1892), the same rarefaction on -c_l <= xi <= 2 c_l,
    dry beyond the front x = x_dam + 2 sqrt(g h_left) t.
    h_left < h_right is the mirror image (x -> 2 x_dam - x, hu -> -hu).
    t == 0 returns the initial step (h_left for x < x_dam, h_right otherwise).
    Valid until the waves reach the ends of the domain.
    """
    x = np.asarray(x, dtype=np.float64)
    t, hl, hr, g, x0 = float(t), float(h_left), float(h_right), float(g), float(x_dam)
    if hl < 0.0 or hr < 0.0:
        raise ValueError("water heights must be non-negative")
    if t < 0.0:
        raise ValueError("t must be non-negative")
    if t == 0.0 or hl == hr:
        h = np.where(x < x0, hl, hr).astype(np.float64)
        return _arrays(h, np.zeros_like(h))
    if hl > hr:
        h, u = _dam_break_right_lower((x - x0) / t, hl, hr, g)
        return _arrays(h, h * u)
    # mirror: water on the right
    h, u = _dam_break_right_lower((x0 - x) / t, hr, hl, g)
    return _arrays(h, 0.0 - h * u)  # 0.0 - avoids -0.0


# ---------------------------------------------------------------------------
# Steady flow over a bump (Goutal & Maurel 1997 / SWASHES)
# ---------------------------------------------------------------------------

def bump_topography(x, amplitude=0.2, center=10.0, half_width=2.0):
    """Parabolic bump ``Z = A - (A / w^2) (x - c)^2`` for ``|x - c| < w``, else 0; the
    defaults are Goutal and Maurel's ``Z = 0.2 - 0.05 (x - 10)^2`` on ``8 < x < 12``."""
    x = np.asarray(x, dtype=np.float64)
    A, c, w = float(amplitude), float(center), float(half_width)
    return np.asarray(np.where((x > c - w) & (x < c + w), A - (A / (w * w)) * (x - c) ** 2, 0.0),
                      dtype=np.float64)


def _critical_depth(q, g):
    return (q * q / g) ** (1.0 / 3.0)


def _bernoulli_root(e, q, g, branch):
    """Root h of h + q^2/(2 g h^2) = e (vectorized over e) on one branch.

    ``branch='sub'``: h in [h_c, e]; ``branch='super'``: h in [q/sqrt(2 g e), h_c].
    Where e < 1.5 h_c (no root) e is raised to 1.5 h_c, giving h = h_c.
    Bisection to machine precision.
    """
    e = np.asarray(e, dtype=np.float64)
    hc = _critical_depth(q, g)
    e = np.maximum(e, 1.5 * hc)
    k = q * q / (2.0 * g)
    if branch == "sub":
        lo, hi = np.full_like(e, hc), e.copy()
        sign = 1.0  # F(h) = h + k/h^2 - e increasing on this branch
    elif branch == "super":
        lo, hi = q / np.sqrt(2.0 * g * e), np.full_like(e, hc)
        sign = -1.0  # decreasing
    else:
        raise ValueError(branch)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        F = sign * (mid + k / (mid * mid) - e)
        above = F > 0.0  # root is below mid
        hi = np.where(above, mid, hi)
        lo = np.where(above, lo, mid)
        if np.all(hi - lo <= 4.0 * np.finfo(np.float64).eps * hi):
            break
    return 0.5 * (lo + hi)


def _conjugate_depth(h1, q, g):
    """Belanger conjugate depth h2 = h1/2 (sqrt(1 + 8 Fr1^2) - 1), Fr1 = q/(h1 sqrt(g h1))."""
    fr2 = q * q / (g * h1 ** 3)
    return 0.5 * h1 * (np.sqrt(1.0 + 8.0 * fr2) - 1.0)


def _bump_regime(q, h_out, g, amplitude=0.2):
    q, h_out, g = float(q), float(h_out), float(g)
    if q <= 0.0 or h_out <= 0.0:
        raise ValueError("q and h_out must be positive")
    hc = _critical_depth(q, g)
    if h_out <= hc:
        raise ValueError("h_out must be subcritical (h_out > (q^2/g)^(1/3))")
    e_out = h_out + q * q / (2.0 * g * h_out ** 2)
    e_c = 1.5 * hc + float(amplitude)
    return q, h_out, g, hc, e_out, e_c


def bump_shock_position(q, h_out, g=9.81, amplitude=0.2, center=10.0, half_width=2.0):
    """Hydraulic-jump position of the bump flow, or None (no jump).

    Transcritical case only (E_out < E_c, see :func:`bump_steady`): the jump
    sits where the conjugate depth h2(h1(x)) of the supercritical depth h1
    (energy E_c) equals the subcritical depth of the energy-E_out branch,
    searched on the downstream slope c < x <= c + w (Z = 0 beyond, so the
    mismatch is constant there).  None if subcritical everywhere, or if
    h_out is below the conjugate depth all the way to the outlet. The bump is
    :func:`bump_topography`'s with ``amplitude``, ``center``, ``half_width``.
    """
    q, h_out, g, hc, e_out, e_c = _bump_regime(q, h_out, g, amplitude)
    if e_out >= e_c:
        return None
    A, c, w = float(amplitude), float(center), float(half_width)
    # the E_out subcritical branch exists only where Z <= E_out - 1.5 h_c
    xa = c + math.sqrt((A - (e_out - 1.5 * hc)) / (A / (w * w)))
    if xa >= c + w:
        return None

    def mismatch(xs):
        z = bump_topography(xs, A, c, w)
        h1 = _bernoulli_root(e_c - z, q, g, "super")
        return _conjugate_depth(h1, q, g) - _bernoulli_root(e_out - z, q, g, "sub")

    xs = np.linspace(xa, c + w, 401)
    d = mismatch(xs)
    idx = np.nonzero((d[:-1] > 0.0) & (d[1:] <= 0.0))[0]
    if idx.size == 0:
        return None
    lo, hi = float(xs[idx[0]]), float(xs[idx[0] + 1])
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if mismatch(np.array([mid]))[0] > 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def bump_steady(x, q, h_out, g=9.81, amplitude=0.2, center=10.0, half_width=2.0):
    """Steady flow over the Goutal-Maurel bump on [0, 25] -> ``(h, hu)``, hu = q (over
    another parabolic bump: ``amplitude`` A, ``center`` c, ``half_width`` w of
    :func:`bump_topography`; below, 0.2 is A and 10 is c).

    h solves the Bernoulli relation h + q^2/(2 g h^2) + Z(x) = E.  With
    E_out = h_out + q^2/(2 g h_out^2), h_c = (q^2/g)^(1/3), E_c = 1.5 h_c + 0.2:

    * E_out >= E_c: subcritical root with E = E_out everywhere;
    * otherwise transcritical: subcritical root with E = E_c for x < 10,
      h_c at x = 10, supercritical root with E = E_c for x > 10 up to the jump
      (:func:`bump_shock_position`), subcritical root with E = E_out after it;
      no jump -> supercritical to the outlet.

    Goutal & Maurel (1997); SWASHES (Delestre et al. 2013), section 3.1.1.
    Benchmarks: q = 4.42, h_out = 2 (subcritical); q = 1.53, h_out = 0.66
    (transcritical, no shock); q = 0.18, h_out = 0.33 (shock near x = 11.66).
    """
    x = np.asarray(x, dtype=np.float64)
    q, h_out, g, hc, e_out, e_c = _bump_regime(q, h_out, g, amplitude)
    z = bump_topography(x, amplitude, center, half_width)
    if e_out >= e_c:
        h = _bernoulli_root(e_out - z, q, g, "sub")
    else:
        xs = bump_shock_position(q, h_out, g, amplitude, center, half_width)
        h = _bernoulli_root(e_c - z, q, g, "sub")
        down = x > float(center)
        h = np.where(down, _bernoulli_root(e_c - z, q, g, "super"), h)
        h = np.where(x == float(center), hc, h)
        if xs is not None:
            after = x >= xs
            h = np.where(after, _bernoulli_root(e_out - z, q, g, "sub"), h)
    h = np.asarray(h, dtype=np.float64).reshape(x.shape)
    return _arrays(h, np.full_like(h, q))


# ---------------------------------------------------------------------------
# Dam break over a bottom step, both sides wet (energy-conserving standing wave)
# ---------------------------------------------------------------------------

def step_topography(x, z_step, x_step=0.0):
    """Bottom step: ``Z = 0`` for ``x < x_step``, ``z_step`` for ``x >= x_step``."""
    x = np.asarray(x, dtype=np.float64)
    return np.asarray(np.where(x >= x_step, float(z_step), 0.0), dtype=np.float64)


def _shock_speed_locus(h, hr, g):
    """Velocity behind a 2-shock into still water of depth ``hr`` (Hugoniot locus, h > hr)."""
    return (h - hr) * math.sqrt(0.5 * g * (1.0 / h + 1.0 / hr))


def wall_bore(h0, u0, g=9.81):
    """Uniform flow ``(h0, u0 > 0)`` against a wall on a flat bed: the bore it reflects,
    ``(h1, s)``, water at rest behind it. ``h1`` solves ``u0 = (h1 - h0) sqrt(g/2 (1/h1 +
    1/h0))`` (the Hugoniot locus through ``(h0, 0)``, seen from the water at rest), by
    bisection; the bore moves away from the wall at ``s = -h0 u0 / (h1 - h0)`` (mass)."""
    h0, u0, g = float(h0), float(u0), float(g)
    if not (h0 > 0.0 and u0 > 0.0):
        raise ValueError(f"wall_bore needs h0 > 0 and u0 > 0, got h0={h0}, u0={u0}")
    hi = 2.0 * h0
    while _shock_speed_locus(hi, h0, g) < u0:
        hi *= 2.0
    _, h1 = _bisect(lambda h: u0 - _shock_speed_locus(h, h0, g), h0, hi)
    return h1, -h0 * u0 / (h1 - h0)


def step_dam_break_states(h_left, h_right, z_step, g=9.81):
    """Constant states of the dam break over a step, water at rest on both sides: depth
    ``h_left`` on ``Z = 0`` (x < x_step), ``h_right`` on ``Z = z_step`` (x > x_step), both wet,
    ``h_left > h_right + z_step`` -> ``dict(h1, u1, h2, u2, s)``.

    Structure (left to right): a 1-rarefaction ``h_left -> h1`` (``u + 2 sqrt(g h)`` kept),
    the standing wave at the step ``(h1, u1) -> (h2, u2)`` with the **energy-conserving**
    jump relation of the smooth limit (Alcrudo & Benkhaldoun 2001, LeFloch & Thanh 2007):

        h1 u1 = h2 u2 = q,      u1^2/2 + g h1 = u2^2/2 + g (h2 + z_step),

    both subcritical, then a 2-shock ``(h2, u2) -> (h_right, 0)`` at speed
    ``s = q / (h2 - h_right)`` (Rankine–Hugoniot). ``h1`` is found by bisection on
    ``u2(h1) = W(h2(h1))``, ``W`` the shock locus. ``ValueError`` where the solution is not of
    this form (the flow at the step reaches the critical depth, or ``h2 <= h_right``).
    ``z_step = 0`` is Stoker's dam break (:func:`stoker_middle_state`).
    """
    hl, hr, dz, g = float(h_left), float(h_right), float(z_step), float(g)
    if not (hl > 0.0 and hr > 0.0):
        raise ValueError(f"step dam break needs h_left > 0 and h_right > 0, got {hl}, {hr}")
    if not hl > hr + dz:
        raise ValueError(f"step dam break needs h_left > h_right + z_step (water flows to the "
                         f"right), got {hl} <= {hr + dz}")
    cl = math.sqrt(g * hl)

    def right_state(h1):
        """(h2, u2) across the step from (h1, u1) on the rarefaction; None where none."""
        u1 = 2.0 * (cl - math.sqrt(g * h1))
        q = h1 * u1
        e = h1 + q * q / (2.0 * g * h1 * h1) - dz
        if q == 0.0:
            return (e, 0.0) if e > 0.0 else None
        if e < 1.5 * _critical_depth(q, g):
            return None
        k = q * q / (2.0 * g)
        lo, hi = _bisect(lambda h: e - (h + k / (h * h)), _critical_depth(q, g), e)
        h2 = 0.5 * (lo + hi)
        return h2, q / h2

    def mismatch(h1):
        h2, u2 = right_state(h1)
        return u2 - (_shock_speed_locus(h2, hr, g) if h2 > hr else -np.inf)

    # subcritical at the step: u1 < sqrt(g h1) <=> h1 > 4 h_l / 9; mismatch(h_l) < 0
    lo = 4.0 * hl / 9.0 * (1.0 + 1e-12)
    hi = hl
    # scan down from h_l while a subcritical state above the step exists, for a sign change
    grid = np.linspace(hi, lo, 401)
    bracket = None
    for a, b in zip(grid[1:], grid[:-1]):
        if right_state(a) is None:
            break
        if mismatch(a) > 0.0 >= mismatch(b):
            bracket = (float(a), float(b))
            break
    if bracket is None:
        raise ValueError(f"step dam break (h_left={hl}, h_right={hr}, z_step={dz}): the flow at the "
                         "step is critical or chokes; only the subcritical standing wave is covered")
    lo, hi = _bisect(mismatch, *bracket)
    h1 = 0.5 * (lo + hi)
    u1 = 2.0 * (cl - math.sqrt(g * h1))
    h2, u2 = right_state(h1)
    return dict(h1=h1, u1=u1, h2=h2, u2=u2, s=h2 * u2 / (h2 - hr))


def _left_of_step(xi, h, u, hl, st, g):
    """Fill ``h``, ``u`` left of the step (``xi = (x - x_step)/t < 0``) in place: the
    1-rarefaction ``h = (2 c_l - xi)^2 / (9 g)``, ``u = 2 (c_l + xi) / 3`` on ``-c_l <= xi <=
    u1 - c1``, then ``(h1, u1)`` of the states ``st`` up to the step."""
    cl, c1 = math.sqrt(g * hl), math.sqrt(g * st["h1"])
    m = (xi >= -cl) & (xi <= st["u1"] - c1)
    h[m] = (2.0 * cl - xi[m]) ** 2 / (9.0 * g)
    u[m] = 2.0 / 3.0 * (cl + xi[m])
    m = (xi > st["u1"] - c1) & (xi < 0.0)
    h[m], u[m] = st["h1"], st["u1"]


def step_dam_break(x, t, h_left, h_right, z_step, x_step=0.0, g=9.81):
    """Dam break over the bottom step :func:`step_topography` -> ``(h, hu)`` at time ``t``:
    the rarefaction ``h = (2 c_l - xi)^2 / (9 g)`` on ``-c_l <= xi <= u1 - c1``, ``(h1, u1)``
    up to the step, ``(h2, u2)`` from the step to the shock ``xi = s``, ``h_right`` beyond
    (``xi = (x - x_step)/t``; states from :func:`step_dam_break_states`). The step itself
    (``xi = 0``) belongs to the right. Valid until the waves reach the ends of the domain."""
    x = np.asarray(x, dtype=np.float64)
    t, hl, hr, g = float(t), float(h_left), float(h_right), float(g)
    if t < 0.0:
        raise ValueError("t must be non-negative")
    if t == 0.0:
        h = np.where(x >= x_step, hr, hl).astype(np.float64)
        return _arrays(h, np.zeros_like(h))
    st = step_dam_break_states(hl, hr, z_step, g)
    xi = (x - float(x_step)) / t
    h = np.full_like(xi, hl)
    u = np.zeros_like(xi)
    _left_of_step(xi, h, u, hl, st, g)
    m = (xi >= 0.0) & (xi < st["s"])
    h[m], u[m] = st["h2"], st["u2"]
    m = xi >= st["s"]
    h[m], u[m] = hr, 0.0
    return _arrays(h, h * u)


def _step_root(e, q, g, branch):
    """Scalar root ``h`` of ``h + q^2 / (2 g h^2) = e`` on ``branch`` (``e`` itself for ``q = 0``)."""
    if q == 0.0:
        return float(e)
    return float(_bernoulli_root(np.array([e]), q, g, branch)[0])


def step_dam_break_general_states(h_left, h_right, z_step, g=9.81):
    """States of the dam break over a bottom step of either sign, wet (``h_right > 0``) or
    dry (``h_right = 0``) downstream, water at rest: ``h_left`` on ``Z = 0`` (x < 0),
    ``h_right`` on ``Z = z_step`` (x > 0), ``h_left > h_right + max(z_step, 0)``, with the
    energy-conserving step relation of the smooth limit (``q`` and ``E = h + q^2/(2 g h^2) +
    Z`` continuous at the step; Alcrudo & Benkhaldoun 2001, LeFloch & Thanh 2007). In every
    kind a 1-rarefaction from ``h_left`` reaches ``(h1, u1)`` just left of the step:

    - ``"sub"``: subcritical on both sides, ``(h2, u2)`` past the step, a 2-shock into
      ``h_right`` (:func:`step_dam_break_states`);
    - ``"choked"`` (up-step): critical on the step's top, ``E1 - z_step = 1.5 h_c(q)``,
      ``(h2, u2) = (h_c, q / h_c)``; a 1-rarefaction centred at the step follows;
    - ``"critical_edge"`` (down-step): Ritter's critical state ``h1 = 4 h_left / 9`` at the
      upper edge, carried down the step on the supercritical branch to ``(h2, u2)``.

    Past a choked or critical step, the 1-wave from ``(h2, u2)`` meets the 2-shock into
    ``h_right`` at ``(h3, u3)`` (``kind`` gets ``"_fan"`` for a rarefaction, ``"_shock"``
    for a 1-shock moving downstream at ``s1``), or reaches the dry front at ``J = u2 + 2
    sqrt(g h2)`` (``"_dry"``). -> ``dict(kind, h1, u1, h2, u2, [h3, u3, s1, J, fan_from,
    fan_to], s)`` (``s`` the 2-shock's speed, None onto a dry bed). ``ValueError`` where
    the 1-shock would move upstream (not covered)."""
    hl, hr, dz, g = float(h_left), float(h_right), float(z_step), float(g)
    if not (hl > 0.0 and hr >= 0.0):
        raise ValueError(f"step dam break needs h_left > 0 and h_right >= 0, got {hl}, {hr}")
    if not hl > hr + max(dz, 0.0):
        raise ValueError(f"step dam break needs h_left > h_right + max(z_step, 0), got "
                         f"h_left={hl}, h_right={hr}, z_step={dz}")
    if hr > 0.0:
        try:
            st = step_dam_break_states(hl, hr, dz, g)
            return dict(kind="sub", s1=None, **st)
        except ValueError:
            pass
    cl = math.sqrt(g * hl)

    def left(h1):                      # the 1-rarefaction: u + 2 sqrt(g h) = 2 c_l
        return 2.0 * (cl - math.sqrt(g * h1))

    if dz > 0.0:                       # choked: critical on the step's top
        def excess(h1):
            q = h1 * left(h1)
            return h1 + q * q / (2.0 * g * h1 * h1) - dz - 1.5 * _critical_depth(q, g)
        lo, hi = _bisect(lambda h: -excess(h), 4.0 * hl / 9.0, hl)
        h1 = 0.5 * (lo + hi)
        q = h1 * left(h1)
        h2 = _critical_depth(q, g)
        kind = "choked"
    else:                              # Ritter's critical state at the upper edge
        h1 = 4.0 * hl / 9.0
        q = h1 * left(h1)
        h2 = _step_root(1.5 * h1 - dz, q, g, "super")
        kind = "critical_edge"
    u1, u2 = left(h1), q / h2
    c2 = math.sqrt(g * h2)
    J = u2 + 2.0 * c2                  # the 1-rarefaction from (h2, u2): u + 2 c = J
    out = dict(kind=kind, h1=h1, u1=u1, h2=h2, u2=u2, J=J, fan_from=u2 - c2, s1=None)
    if hr == 0.0:
        out.update(kind=kind + "_dry", h3=0.0, u3=J, fan_to=J, s=None)
        return out

    def one_wave(h3):                  # u behind the 1-wave from (h2, u2)
        if h3 <= h2:
            return u2 + 2.0 * (c2 - math.sqrt(g * h3))
        return u2 - (h3 - h2) * math.sqrt(0.5 * g * (1.0 / h3 + 1.0 / h2))
    hi = 2.0 * max(hl, h2)
    lo, hi = _bisect(lambda h: one_wave(h) - _shock_speed_locus(h, hr, g), hr * (1.0 + 1e-12), hi)
    h3 = 0.5 * (lo + hi)
    u3 = one_wave(h3)
    if h3 <= h2:
        out.update(kind=kind + "_fan", fan_to=u3 - math.sqrt(g * h3))
    else:
        s1 = u2 - math.sqrt(g * h3 * (h3 + h2) / (2.0 * h2))
        if s1 <= 0.0:
            raise ValueError(f"step dam break (h_left={hl}, h_right={hr}, z_step={dz}): the "
                             "1-shock past the step would move upstream; not covered")
        out.update(kind=kind + "_shock", s1=s1)
    out.update(h3=h3, u3=u3, s=h3 * u3 / (h3 - hr))
    return out


def step_dam_break_general(x, t, h_left, h_right, z_step, g=9.81):
    """Dam break over a step at ``x = 0`` of either sign, wet or dry downstream
    (:func:`step_dam_break_general_states`) -> ``(h, hu)`` at time ``t``; the step itself
    (``x = 0``) belongs to the right, as in :func:`step_dam_break`, which this equals where
    that one applies. Valid until the waves reach the ends of the domain."""
    x = np.asarray(x, dtype=np.float64)
    t, hl, hr = float(t), float(h_left), float(h_right)
    if t < 0.0:
        raise ValueError("t must be non-negative")
    if t == 0.0:
        h = np.where(x >= 0.0, hr, hl).astype(np.float64)
        return _arrays(h, np.zeros_like(h))
    st = step_dam_break_general_states(hl, hr, z_step, g)
    if st["kind"] == "sub":
        return step_dam_break(x, t, hl, hr, z_step, 0.0, g)
    xi = x / t
    h = np.where(xi >= 0.0, hr, hl).astype(np.float64)
    u = np.zeros_like(h)
    _left_of_step(xi, h, u, hl, st, g)
    right = xi >= 0.0
    if st["kind"].endswith("_shock"):
        m = right & (xi < st["s1"])
        h[m], u[m] = st["h2"], st["u2"]
        m = right & (xi >= st["s1"]) & (xi < st["s"])
        h[m], u[m] = st["h3"], st["u3"]
        return _arrays(h, h * u)
    m = right & (xi < st["fan_from"])
    h[m], u[m] = st["h2"], st["u2"]
    m = right & (xi >= st["fan_from"]) & (xi <= st["fan_to"])
    c = (st["J"] - xi[m]) / 3.0                 # u - c = xi, u + 2 c = J
    h[m], u[m] = c * c / g, xi[m] + c
    m = right & (xi > st["fan_to"])
    if st["kind"].endswith("_dry"):
        h[m], u[m] = 0.0, 0.0
    else:
        m &= xi < st["s"]
        h[m], u[m] = st["h3"], st["u3"]
    return _arrays(h, h * u)


# ---------------------------------------------------------------------------
# Thacker planar surface in a parabolic bowl
# ---------------------------------------------------------------------------

def thacker_topography(x, a=1.0, h0=0.5, L=4.0):
    """Parabolic bowl Z = h0 ((x - L/2)^2 / a^2 - 1) (Thacker 1981)."""
    x = np.asarray(x, dtype=np.float64)
    return np.asarray(h0 * ((x - 0.5 * L) ** 2 / (a * a) - 1.0), dtype=np.float64)


def thacker_period(a=1.0, h0=0.5, g=9.81):
    """Oscillation period 2 pi / omega, omega = sqrt(2 g h0) / a."""
    return 2.0 * math.pi * a / math.sqrt(2.0 * g * h0)


def thacker_planar(x, t, a=1.0, h0=0.5, eta=0.5, L=4.0, g=9.81):
    """Thacker (1981) planar free surface oscillating in the bowl -> ``(h, hu)``.

    omega = sqrt(2 g h0)/a, u(t) = -eta omega sin(omega t) (uniform),
    H(x, t) = (eta h0 / a^2) (2 (x - L/2) cos(omega t) - eta cos^2(omega t)),
    h = max(H - Z, 0) = h0 (1 - (x - L/2 - eta cos(omega t))^2 / a^2) on the wet
    interval |x - L/2 - eta cos(omega t)| <= a, 0 outside; hu = h u.
    Derivation: H = A + B (x - L/2) with uniform U gives B' = 2 h0 U / a^2,
    A' = -U B (mass) and U' = -g B (momentum).  The constant in A is chosen so
    the wet width stays 2a (SWASHES 3.1.3 writes a different constant there).
    """
    x = np.asarray(x, dtype=np.float64)
    omega = math.sqrt(2.0 * g * h0) / a
    c = math.cos(omega * float(t))
    u = -eta * omega * math.sin(omega * float(t))
    xi = x - 0.5 * L
    H = (eta * h0 / (a * a)) * (2.0 * xi * c - eta * c * c)
    h = np.maximum(H - thacker_topography(x, a, h0, L), 0.0)
    return _arrays(h, h * u)


def thacker_paraboloid_topography(x, y, a=1.0, h0=0.1, L=4.0):
    """The paraboloid ``Z = -h0 (1 - r^2 / a^2)``, ``r`` from the centre of ``[0, L]^2``."""
    r2 = (np.asarray(x, dtype=np.float64) - 0.5 * L) ** 2 + (np.asarray(y, dtype=np.float64) - 0.5 * L) ** 2
    return -h0 * (1.0 - r2 / (a * a))


def thacker_paraboloid_period(a=1.0, h0=0.1, g=9.81):
    """``2 pi / omega``, ``omega = sqrt(8 g h0) / a``."""
    return 2.0 * math.pi * a / math.sqrt(8.0 * g * h0)


def thacker_paraboloid(x, y, t, a=1.0, r0=0.8, h0=0.1, L=4.0, g=9.81):
    """Thacker's (1981) radially symmetric oscillation in the paraboloid
    (``thacker_paraboloid_topography``) -> ``(h, hu, hv)`` (SWASHES 4.2.2):

        H = h0 (sqrt(1 - A^2) / (1 - A cos wt) - 1 - r^2/a^2 ((1 - A^2) / (1 - A cos wt)^2 - 1)),
        h = max(H - Z, 0),   (u, v) = w A sin(wt) / (2 (1 - A cos wt)) (x - L/2, y - L/2),

    ``w = sqrt(8 g h0) / a``, ``A = (a^2 - r0^2) / (a^2 + r0^2)``: at ``t = 0`` the water is at
    rest on ``r^2 < a r0``."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    w = math.sqrt(8.0 * g * h0) / a
    A = (a * a - r0 * r0) / (a * a + r0 * r0)
    c, s = math.cos(w * float(t)), math.sin(w * float(t))
    d = 1.0 - A * c
    r2 = (x - 0.5 * L) ** 2 + (y - 0.5 * L) ** 2
    H = h0 * (math.sqrt(1.0 - A * A) / d - 1.0 - r2 / (a * a) * ((1.0 - A * A) / (d * d) - 1.0))
    h = np.maximum(H - thacker_paraboloid_topography(x, y, a, h0, L), 0.0)
    k = 0.5 * w * A * s / d
    return h, h * k * (x - 0.5 * L), h * k * (y - 0.5 * L)


def thacker_paraboloid_shore(x, y, t, a=1.0, r0=0.8, h0=0.1, L=4.0, g=9.81):
    """The signed distance from ``(x, y)`` to the shoreline of ``thacker_paraboloid`` at ``t``
    (negative in the water): ``r - R(t)``, ``R^2 = a^2 (1 - A cos wt) / sqrt(1 - A^2)``, where
    ``H = Z`` (``R^2 = a r0`` at ``t = 0``)."""
    w = math.sqrt(8.0 * g * h0) / a
    A = (a * a - r0 * r0) / (a * a + r0 * r0)
    R = a * math.sqrt((1.0 - A * math.cos(w * float(t))) / math.sqrt(1.0 - A * A))
    return np.hypot(np.asarray(x, dtype=np.float64) - 0.5 * L,
                    np.asarray(y, dtype=np.float64) - 0.5 * L) - R


def thacker_planar_paraboloid_period(a=1.0, h0=0.1, g=9.81):
    """``2 pi / omega``, ``omega = sqrt(2 g h0) / a`` (the 1D bowl's, ``thacker_period``)."""
    return thacker_period(a, h0, g)


def _planar_centre(t, a, h0, eta, L, g):
    omega = math.sqrt(2.0 * g * h0) / a
    wt = omega * float(t)
    return omega, math.cos(wt), math.sin(wt), 0.5 * L + eta * math.cos(wt), 0.5 * L + eta * math.sin(wt)


def thacker_planar_paraboloid(x, y, t, a=1.0, h0=0.1, eta=0.5, L=4.0, g=9.81):
    """Thacker's (1981) planar surface rotating in the paraboloid
    (``thacker_paraboloid_topography``) -> ``(h, hu, hv)`` (SWASHES 4.2.1):

        H = (eta h0 / a^2) (2 (x - L/2) cos wt + 2 (y - L/2) sin wt - eta),
        (u, v) = eta w (-sin wt, cos wt) on the wet disc,   h = max(H - Z, 0),

    ``w = sqrt(2 g h0) / a``. ``H > Z`` is the disc of radius ``a`` about
    ``(L/2 + eta cos wt, L/2 + eta sin wt)``: the water keeps its shape and its centre circles
    the bowl's. Check: ``u_t = -g H_x``, ``v_t = -g H_y`` (``w^2 = 2 g h0 / a^2``) and
    ``h_t + u h_x + v h_y = 0`` (the velocity is uniform)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    omega, c, s, _, _ = _planar_centre(t, a, h0, eta, L, g)
    H = (eta * h0 / (a * a)) * (2.0 * (x - 0.5 * L) * c + 2.0 * (y - 0.5 * L) * s - eta)
    h = np.maximum(H - thacker_paraboloid_topography(x, y, a, h0, L), 0.0)
    return h, h * (-eta * omega * s), h * (eta * omega * c)


def thacker_planar_paraboloid_shore(x, y, t, a=1.0, h0=0.1, eta=0.5, L=4.0, g=9.81):
    """The signed distance from ``(x, y)`` to the shoreline of ``thacker_planar_paraboloid``
    at ``t`` (negative in the water): the distance to the wet disc's centre minus ``a``."""
    _, _, _, cx, cy = _planar_centre(t, a, h0, eta, L, g)
    return np.hypot(np.asarray(x, dtype=np.float64) - cx, np.asarray(y, dtype=np.float64) - cy) - a


# ---------------------------------------------------------------------------
# Lake at rest
# ---------------------------------------------------------------------------

def lake_at_rest(x, H0, Z):
    """Still water at surface level H0 over the bed Z: h = max(H0 - Z, 0), hu = 0."""
    x = np.asarray(x, dtype=np.float64)
    Z = np.broadcast_to(np.asarray(Z, dtype=np.float64), x.shape)
    h = np.maximum(float(H0) - Z, 0.0)
    return _arrays(h, np.zeros_like(h))


# ---------------------------------------------------------------------------
# Friction (SWASHES, Delestre et al. 2013, section 4): MacDonald's steady flows with Manning
# friction, Sampson's bowl with linear friction, Dressler's dam break with Chezy friction
# ---------------------------------------------------------------------------

_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)


def _integrate(f, a, b):
    """``int_a^b f`` by 10-point Gauss-Legendre, vectorized over the arrays ``a``, ``b``."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    mid, half = 0.5 * (a + b), 0.5 * (b - a)
    return sum(w * f(mid + half * xk) for xk, w in zip(_GL_X, _GL_W)) * half


def manning_slope(h, dh, q, n, g=9.81):
    """Bed slope ``Z'`` that makes ``h(x)`` (with ``h' = dh``) a steady flow of discharge ``q``
    under Manning friction: from ``(q^2/h + g h^2/2)' = -g h Z' - g n^2 q |q| / h^(7/3)``,

        Z' = (q^2 / (g h^3) - 1) h' - n^2 q |q| / h^(10/3).
    """
    return (q * q / (g * h ** 3) - 1.0) * dh - n * n * q * abs(q) / h ** (10.0 / 3.0)


def _bed_from_slope(x, slope, L, breaks=(), cells=4000):
    """``Z(x) = -int_x^L Z'``, so ``Z(L) = 0``: composite Gauss-Legendre on ``cells`` pieces
    of ``[0, L]`` whose ends include ``breaks`` (where ``Z'`` jumps), accurate to round-off
    for the smooth pieces used here."""
    x = np.asarray(x, dtype=np.float64)
    edges = np.unique(np.concatenate([np.linspace(0.0, L, cells + 1), np.asarray(breaks, float)]))
    pieces = _integrate(slope, edges[:-1], edges[1:])
    tail = np.concatenate([np.cumsum(pieces[::-1])[::-1], [0.0]])   # int_{edge_j}^L
    j = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, len(edges) - 2)
    return np.asarray(-(tail[j + 1] + _integrate(slope, x, edges[j + 1])), dtype=np.float64)


def macdonald_depth(x, kind, q=2.0, n=0.033, L=1000.0, g=9.81):
    """``(h, h')`` of a MacDonald steady flow of discharge ``q`` in a channel of length ``L``;
    ``h_c = (q^2/g)^(1/3)``, ``s = x / L``:

    * ``"subcritical"`` (SWASHES 4.1.1): ``h = h_c (1 + exp(-16 (s - 1/2)^2) / 2)``;
    * ``"supercritical"`` (SWASHES 4.1.2): ``h = h_c (1 - exp(-36 (s - 1/2)^2) / 5)``;
    * ``"transcritical"`` (this project's, after SWASHES 4.1.3, built so that the inflow is
      subcritical and both boundaries are the existing discharge/height kinds):
      ``h = h_c (1 - tanh((s - 0.3)/0.2) / 4)`` (critical at ``s = 0.3``) up to the jump at
      ``s = 0.6``, then ``h = h_2 (1 + (s - 0.6)/4)`` with ``h_2`` the Belanger conjugate of the
      depth just upstream (momentum ``q^2/h + g h^2/2`` is continuous across the jump).
    """
    x = np.asarray(x, dtype=np.float64)
    hc = _critical_depth(q, g)
    s = x / L
    if kind == "subcritical":
        e = np.exp(-16.0 * (s - 0.5) ** 2)
        return hc * (1.0 + 0.5 * e), hc * 0.5 * e * (-32.0 * (s - 0.5)) / L
    if kind == "supercritical":
        e = np.exp(-36.0 * (s - 0.5) ** 2)
        return hc * (1.0 - 0.2 * e), hc * (-0.2) * e * (-72.0 * (s - 0.5)) / L
    if kind == "transcritical":
        th = np.tanh((s - 0.3) / 0.2)
        h_up, dh_up = hc * (1.0 - 0.25 * th), hc * (-0.25) * (1.0 - th * th) / 0.2 / L
        h2 = float(_conjugate_depth(hc * (1.0 - 0.25 * math.tanh(1.5)), q, g))
        h_dn, dh_dn = h2 * (1.0 + 0.25 * (s - 0.6)), np.full_like(s, h2 * 0.25 / L)
        down = s >= 0.6
        return np.where(down, h_dn, h_up), np.where(down, dh_dn, dh_up)
    raise ValueError(f"kind must be 'subcritical', 'supercritical' or 'transcritical', got {kind!r}")


MACDONALD_JUMP = 0.6      # the transcritical flow's jump, as a fraction of L


def macdonald_topography(x, kind, q=2.0, n=0.033, L=1000.0, g=9.81):
    """The bed of :func:`macdonald_depth`, ``Z(L) = 0``, integrated from :func:`manning_slope`."""
    def slope(xx):
        h, dh = macdonald_depth(xx, kind, q, n, L, g)
        return manning_slope(h, dh, q, n, g)
    breaks = (MACDONALD_JUMP * L,) if kind == "transcritical" else ()
    return _bed_from_slope(x, slope, L, breaks)


def macdonald_steady(x, kind, q=2.0, n=0.033, L=1000.0, g=9.81):
    """The steady MacDonald flow ``(h, hu)``, ``hu = q``."""
    h, _ = macdonald_depth(x, kind, q, n, L, g)
    return _arrays(h, np.full_like(h, q))


def sampson_topography(x, a=3000.0, h0=10.0, L=10000.0):
    """Sampson's bowl ``Z = h0 (x - L/2)^2 / a^2``."""
    x = np.asarray(x, dtype=np.float64)
    return np.asarray(h0 * (x - 0.5 * L) ** 2 / (a * a), dtype=np.float64)


def sampson(x, t, a=3000.0, h0=10.0, tau=1e-3, B=5.0, L=10000.0, g=9.81):
    """Sampson's planar surface in a parabolic bowl with linear friction ``-tau hu``
    (SWASHES 4.2.2) -> ``(h, hu)``. With ``p = sqrt(8 g h0)/a``, ``s = sqrt(p^2 - tau^2)/2``,
    ``xi = x - L/2``, the velocity is uniform, ``u = B exp(-tau t/2) sin(s t)``, and the surface

        zeta = h0 + a^2 B^2 e^(-tau t) / (8 g^2 h0) (-s tau sin(2st) + (tau^2/4 - s^2) cos(2st))
               - B^2 e^(-tau t) / (4 g) - e^(-tau t/2) / g (B s cos(st) + tau B/2 sin(st)) xi;

    derivation: ``zeta = A(t) + b(t) xi`` with uniform ``u`` solves mass if ``b' = 2 h0 u/a^2``,
    ``A' = -u b``, and momentum ``u' = -g b - tau u``, so ``u'' + tau u' + p^2 u / 4 = 0``.
    ``h = max(zeta - Z, 0)``, ``hu = h u``.
    """
    x = np.asarray(x, dtype=np.float64)
    t = float(t)
    p = math.sqrt(8.0 * g * h0) / a
    if not tau < p:
        raise ValueError(f"sampson needs tau < p = sqrt(8 g h0)/a = {p:.4g} (an oscillation)")
    s = 0.5 * math.sqrt(p * p - tau * tau)
    e1, e2 = math.exp(-0.5 * tau * t), math.exp(-tau * t)
    u = B * e1 * math.sin(s * t)
    xi = x - 0.5 * L
    zeta = (h0 + a * a * B * B * e2 / (8.0 * g * g * h0)
            * (-s * tau * math.sin(2 * s * t) + (0.25 * tau * tau - s * s) * math.cos(2 * s * t))
            - B * B * e2 / (4.0 * g)
            - e1 / g * (B * s * math.cos(s * t) + 0.5 * tau * B * math.sin(s * t)) * xi)
    h = np.maximum(zeta - sampson_topography(x, a, h0, L), 0.0)
    return _arrays(h, h * u)


def sampson_period(a=3000.0, h0=10.0, tau=1e-3, g=9.81):
    """``2 pi / s``: the period of the oscillation (its amplitude decays as ``exp(-tau t/2)``)."""
    p = math.sqrt(8.0 * g * h0) / a
    return 2.0 * math.pi / (0.5 * math.sqrt(p * p - tau * tau))


def _dressler_parts(x, t, h_left, x_dam, C, g):
    cl = math.sqrt(g * h_left)
    xi = (np.asarray(x, dtype=np.float64) - x_dam) / (t * cl)
    z = 2.0 - xi
    with np.errstate(divide="ignore", invalid="ignore"):
        a1 = 6.0 / (5.0 * z) - 2.0 / 3.0 + 4.0 * math.sqrt(3.0) / 135.0 * z ** 1.5
        a2 = (12.0 / z - 8.0 / 3.0 + 8.0 * math.sqrt(3.0) / 189.0 * z ** 1.5
              - 108.0 / (7.0 * z * z))
    r = g * g * t / (C * C)
    c = cl * z / 3.0 + r * a1
    u = 2.0 * cl / 3.0 * (1.0 + xi) + r * a2
    return xi, c * c / g, u


def dressler_tip(t, h_left=6.0, x_dam=1000.0, C=40.0, g=9.81):
    """``x_T(t)``: where Dressler's corrected velocity is largest; his expansion holds behind it."""
    cl = math.sqrt(g * h_left)
    xs = x_dam + t * cl * np.linspace(-1.0, 2.0 - 1e-9, 200001)
    _, _, u = _dressler_parts(xs, t, h_left, x_dam, C, g)
    return float(xs[int(np.nanargmax(u))])


def dressler(x, t, h_left=6.0, x_dam=1000.0, C=40.0, g=9.81):
    """Dressler's (1952) first-order asymptotic dam break onto a dry bed with Chezy friction
    (momentum rate ``-g |q| q / (C^2 h^2)``), SWASHES 4.1.x -> ``(h, hu)``; ``xi = (x - x_dam) /
    (t sqrt(g h_l))``, ``r = g^2 t / C^2``:

        sqrt(g h) = sqrt(g h_l) (2 - xi) / 3 + r alpha1(xi),   u = 2 sqrt(g h_l)(1 + xi)/3 + r alpha2(xi)
        alpha1 = 6/(5(2 - xi)) - 2/3 + 4 sqrt(3)/135 (2 - xi)^(3/2)
        alpha2 = 12/(2 - xi) - 8/3 + 8 sqrt(3)/189 (2 - xi)^(3/2) - 108/(7 (2 - xi)^2)

    (the O(r) terms of an expansion of the characteristic equations about Ritter's solution,
    zero at the rarefaction head ``xi = -1``). It holds for ``x <= x_T`` (:func:`dressler_tip`);
    in the tip beyond it friction dominates and the expansion fails: NaN there, so error norms
    only count the region where the comparison applies. ``h = h_l`` left of the head.
    """
    x = np.asarray(x, dtype=np.float64)
    t = float(t)
    if t <= 0.0:
        h = np.where(x < x_dam, h_left, 0.0).astype(np.float64)
        return _arrays(h, np.zeros_like(h))
    xi, h, u = _dressler_parts(x, t, h_left, x_dam, C, g)
    x_tip = dressler_tip(t, h_left, x_dam, C, g)
    h = np.where(xi <= -1.0, h_left, h)
    u = np.where(xi <= -1.0, 0.0, u)
    tip = x > x_tip
    h = np.where(tip, np.nan, h)
    return _arrays(h, h * u)


def rain_on_slope_discharge(x, rate):
    """Steady discharge on a slope under uniform rain ``rate`` with a closed upstream end at
    ``x = 0``: ``q(x) = rate * x`` (mass: ``q' = rate``); the outflow at ``x = L`` is
    ``rate * L``."""
    x = np.asarray(x, dtype=np.float64)
    return np.asarray(rate * x, dtype=np.float64)


def rain_on_slope_kinematic_depth(x, rate, slope, n):
    """The kinematic-wave depth ``h = (n q / sqrt(S0))^(3/5)`` of ``q = rate x`` on a slope
    ``S0`` with Manning friction (friction balances the slope; an approximation of the full
    equations, exact only as the Froude number goes to 0)."""
    q = rain_on_slope_discharge(x, rate)
    return np.asarray((n * q / math.sqrt(slope)) ** 0.6, dtype=np.float64)
