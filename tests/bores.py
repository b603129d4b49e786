"""The bore reflected off a slope, and the wall bore (issue 11, docs/fully_well_balanced.md §8):
the scenes and the measures ``test_reflected_bore.py`` asserts on and
``experiments/reflected_bore.py`` prints tables of.

Scene (``scene()``): domain [0, 10], walls, water at rest h = 1 on x < 3, dry elsewhere, bed
``Z = clip(x - 6, 0, 2)`` (a 1:1 slope up to a plateau at 2 = u^2/2g of the dam-break tip,
u = 2 sqrt(g h0): the rest balance and Clawpack leave the plateau dry). The dam break runs up
the slope (t ~ 1.5) and comes back as a bore, at t = 2.5 near x = 4.5 moving left, with the
shoreline on the slope near x = 6.7.

The reference is the rest balance (order 2, the same limiter) at ``n_ref``; its bore front
``x_b`` (largest |dH| left of the slope) and shoreline ``x_s`` (first x > 6 with h < 1e-3) fix
the reflected part ``[x_b - 0.25, x_s - 0.15]`` (both ends in smooth water; the bore jump is
inside). ``measure`` gives the total variation of H over that part and its excess over the
reference block-averaged to n, and ``osc``: the largest ``|H - H_ref|`` over the part more than
6 dx away from the run's own front. ``wall_bore_tv_excess``: uniform flow into a wall on a flat
bed, the TV of h behind the reflected bore against its exact jump.
"""
import numpy as np

import sphsw_ti
from sphsw_ti import exact
T_END = 2.5
DOMAIN = (0.0, 10.0)


def bed(x):
    return np.clip(np.asarray(x, dtype=float) - 6.0, 0.0, 2.0)


def depth0(x):
    return np.where(np.asarray(x, dtype=float) < 3.0, 1.0, 0.0)


def scene(n, t_end=T_END, **options):
    """``(x, H, h)`` at ``t_end`` of the dam break reflected off the slope, public API only."""
    sim = sphsw_ti.Simulation(DOMAIN, n, topography=bed, h0=depth0, bc="wall", **options)
    sim.run(t_end)
    st = sim.state()
    return st["x"], st["h"] + st["Z"], st["h"]


def energy_history(n, times, **options):
    """``E(t) / E(0)`` at ``times``, ``E = sum (h u^2 / 2 + g h^2 / 2 + g h Z) dx`` (the total
    energy, which the exact solution never increases; walls: nothing leaves)."""
    sim = sphsw_ti.Simulation(DOMAIN, n, topography=bed, h0=depth0, bc="wall", **options)

    def energy():
        st = sim.state()
        h, hu, Z = st["h"], st["hu"], st["Z"]
        u = np.divide(hu, h, out=np.zeros_like(h), where=h > 1e-8)
        return np.sum(0.5 * h * u * u + 0.5 * sim.g * h * h + sim.g * h * Z) * sim.dx
    e0, out = energy(), []
    for t in times:
        sim.run(t)
        out.append(energy() / e0)
    return out


def front_and_shore(x, H, h):
    """The bore front (left node of the largest |dH| on x < 6) and the shoreline on the slope
    (first particle x > 6 with h < 1e-3)."""
    d = np.where(x[1:] < 6.0, np.abs(np.diff(H)), 0.0)
    dry = np.flatnonzero((x > 6.0) & (h < 1e-3))
    return float(x[np.argmax(d)]), float(x[dry[0]]) if dry.size else float(x[-1])


def reflected_part(x_ref, H_ref, h_ref):
    """``[x_b - 0.25, x_s - 0.15]`` from the reference's front and shoreline."""
    xb, xs = front_and_shore(x_ref, H_ref, h_ref)
    return xb - 0.25, xs - 0.15


def total_variation(x, H, part):
    m = (x > part[0]) & (x < part[1])
    return float(np.abs(np.diff(H[m])).sum())


def block_mean(H_fine, n):
    return H_fine.reshape(n, -1).mean(axis=1)


def oscillation(x, H, h, H_ref_n, part):
    """``(osc, over)`` as in the module docstring."""
    dx = x[1] - x[0]
    xf, _ = front_and_shore(x, H, h)
    m = (x > part[0]) & (x < part[1]) & (np.abs(x - xf) > 6 * dx)
    behind = (x > xf + 4 * dx) & (x < xf + 0.3)
    osc = float(np.max(np.abs(H - H_ref_n)[m]))
    over = float(np.max(H[behind]) - np.interp(xf + 0.35, x, H))
    return osc, over


def measure(n, ref, part, **options):
    """Figures of one run against a fine reference ``ref = (x, H)`` block-averaged to n."""
    x, H, h = scene(n, **options)
    H_ref_n = block_mean(ref[1], n)
    tv, tv_ref = total_variation(x, H, part), total_variation(x, H_ref_n, part)
    osc, over = oscillation(x, H, h, H_ref_n, part)
    front, shore = front_and_shore(x, H, h)
    return {"tv": tv, "tv_ref": tv_ref, "excess": tv / tv_ref - 1.0, "osc": osc, "over": over,
            "front": front, "shore": shore, "h": h}


def wall_bore_tv_excess(h0, froude, n, **options):
    """The wall bore on a flat bed (domain [0, 40], walls, uniform ``h0`` and ``u0 = Fr
    sqrt(g h0)`` toward the right wall): TV of h over ``[x_bore - 2, 40]`` at t = 1.5 against
    the exact jump ``h1 - h0``, minus 1 (the left wall's rarefaction stays left of x = 17)."""
    length, t = 40.0, 1.5
    u0 = froude * np.sqrt(9.81 * h0)
    h1, s = exact.wall_bore(h0, u0)
    sim = sphsw_ti.Simulation((0.0, length), n, h0=h0, hu0=h0 * u0, bc="wall", **options)
    sim.run(t)
    st = sim.state()
    part = st["x"] > length + s * t - 2.0
    return np.sum(np.abs(np.diff(st["h"][part]))) / (h1 - h0) - 1.0
