"""Slope limiters for the second-order (MUSCL) reconstruction along particle pairs.

Each takes the forward and backward differences ``(a, b)`` of a particle and returns a slope
per particle spacing; both are TVD (van Leer 1979; Sweby 1984).
"""
import taichi as ti

from .fluxes import half


@ti.func
def minmod(a, b):
    """``0`` if ``a b <= 0``, else the one of smaller magnitude."""
    out = a * 0
    if a * b > 0.0:
        out = a if ti.abs(a) < ti.abs(b) else b
    return out


@ti.func
def mc(a, b):
    """Monotonized central: ``minmod(2a, 2b, (a + b)/2)``."""
    out = a * 0
    if a * b > 0.0:
        out = ti.min(2 * ti.abs(a), 2 * ti.abs(b), half(ti.abs(a + b)))
        if a < 0.0:
            out = -out
    return out


@ti.func
def between(value, p, q):
    """``value`` clipped to the interval spanned by ``p`` and ``q``."""
    return ti.min(ti.max(value, ti.min(p, q)), ti.max(p, q))


@ti.func
def van_albada(a, b):
    """Van Albada (1982): ``a b (a + b) / (a^2 + b^2)`` where ``a b > 0``, else ``0``; a smooth
    function of ``(a, b)`` inside the monotone region, unlike minmod and MC."""
    out = a * 0
    if a * b > 0.0:
        out = a * b * (a + b) / (a * a + b * b)
    return out


LIMITERS = {"minmod": minmod, "mc": mc, "van_albada": van_albada}
