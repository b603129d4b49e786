"""Two-point numerical fluxes for the flat-bottom system in ``Psi = (H, Hu)``.

    d_t H + d_x (Hu) = 0,    d_t (Hu) + d_x (Hu^2 + g H^2 / 2) = 0          (docs/scheme.md §1)

Each flux is a ``@ti.func (H_L, u_L, c_L, H_R, u_R, c_R, g) -> (F^H, F^Hu)`` with the
celerities ``c = sqrt(g H)`` passed in (the solver computes them once per particle, not once
per pair), and is consistent:
``F(Psi, Psi) = f(Psi)``. Both are reflection symmetric, ``F^H(Psi_R*, Psi_L*) = -F^H(Psi_L, Psi_R)``
with ``Psi* = (H, -Hu)``, to the last bit, which is what makes mirror walls conserve mass
exactly. They are picked by name (``FLUXES``) and compiled in with ``ti.static``.
"""

import taichi as ti

from ..runtime.shims import like


@ti.func
def half(x):
    """``x / 2`` in ``x``'s own precision: a float literal (or ``/ 2``) would make f32
    arithmetic f64 (Taichi promotes to ``default_fp``)."""
    return x * like(x, 0.5)


@ti.func
def _physical(H, u, g):
    q = H * u
    return q, q * u + half(g * H * H)


@ti.func
def hll(H_L, u_L, c_L, H_R, u_R, c_R, g):
    """HLL flux with Davis/Einfeldt speeds ``s_L = min(u_L - c_L, u_R - c_R)``,
    ``s_R = max(u_L + c_L, u_R + c_R)``, ``c = sqrt(g H)`` (Harten, Lax, van Leer 1983)."""
    s_L = ti.min(u_L - c_L, u_R - c_R)
    s_R = ti.max(u_L + c_L, u_R + c_R)
    fH_L, fq_L = _physical(H_L, u_L, g)
    fH_R, fq_R = _physical(H_R, u_R, g)
    F_H = fH_L
    F_q = fq_L
    if s_L >= 0.0:
        F_H = fH_L
        F_q = fq_L
    elif s_R <= 0.0:
        F_H = fH_R
        F_q = fq_R
    else:
        inv = like(H_L, 1.0) / (s_R - s_L)
        F_H = ((s_R * fH_L - s_L * fH_R) + s_L * s_R * (H_R - H_L)) * inv
        F_q = ((s_R * fq_L - s_L * fq_R) + s_L * s_R * (H_R * u_R - H_L * u_L)) * inv
    return F_H, F_q


@ti.func
def rusanov(H_L, u_L, c_L, H_R, u_R, c_R, g):
    """Rusanov (local Lax–Friedrichs) flux ``(f_L + f_R)/2 - a (U_R - U_L)/2``,
    ``a = max(|u_L| + c_L, |u_R| + c_R)`` (Rusanov 1961)."""
    a = ti.max(ti.abs(u_L) + c_L, ti.abs(u_R) + c_R)
    fH_L, fq_L = _physical(H_L, u_L, g)
    fH_R, fq_R = _physical(H_R, u_R, g)
    F_H = half(fH_L + fH_R) - half(a * (H_R - H_L))
    F_q = half(fq_L + fq_R) - half(a * (H_R * u_R - H_L * u_L))
    return F_H, F_q


FLUXES = {"hll": hll, "rusanov": rusanov}
