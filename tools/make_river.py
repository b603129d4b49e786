"""Generate the river case's data files once (seeded, so they can be regenerated bit for bit):

    pip install ".[tools]" && python tools/make_river.py   # writes cases/river_bed.csv, river_hydrograph.csv

``river_bed.csv``: a 20 km reach surveyed every 50 m: a mean fall of 2 m, pools and riffles
(a few random long waves), survey noise, and three drops of 0.3-0.6 m (old weirs) over a few
metres; the initial free surface ``H`` is the steady gradually-varied (backwater) profile of
the base flow ``q0`` with Manning friction ``n`` (the case's ``[friction]``) and the downstream
depth ``h_out``: ``dE/dx = -n^2 q0^2 / h^(10/3)``, ``E = h + q0^2/(2 g h^2) + Z``, integrated
upstream from ``h(L) = h_out`` over the piecewise linear bed (``gvf_profile``), and
``hu = q0``. ``river_hydrograph.csv``: a flood: base flow, rise to the peak in an hour,
a slow recession, every 15 minutes.
"""
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

G = 9.81
LENGTH, SPACING = 20_000.0, 50.0
Q0, Q_PEAK, H_OUT = 2.0, 6.0, 5.0
MANNING = 0.033                    # s m^(-1/3): a natural channel with some weeds and stones
OUT = Path(__file__).resolve().parent.parent / "cases"


def bed(rng):
    x = np.arange(0.0, LENGTH + SPACING / 2, SPACING)
    Z = 2.0 * (1.0 - x / LENGTH)
    for _ in range(4):                                   # pools and riffles
        wavelength = rng.uniform(800.0, 3000.0)
        Z += rng.uniform(0.05, 0.2) * np.sin(2 * np.pi * x / wavelength + rng.uniform(0, 2 * np.pi))
    noise = np.zeros_like(x)                             # survey noise, correlated over ~200 m
    for k in range(1, x.size):
        noise[k] = 0.8 * noise[k - 1] + rng.normal(0.0, 0.04)
    Z += noise
    for x_drop in rng.uniform(0.15, 0.85, 3) * LENGTH:   # old weirs: drops of 0.3-0.6 m
        Z += rng.uniform(0.3, 0.6) * np.clip((x_drop - x) / 20.0 + 0.5, 0.0, 1.0)
    Z -= Z[-1]
    return x, Z


def gvf_profile(x, Z, q, n, h_out, g=G):
    """Depth of the steady subcritical flow ``q`` over the bed ``Z`` (linear between the points
    ``x``) with Manning friction ``n`` and ``h(x[-1]) = h_out``: the steady momentum equation
    ``dh/dx = -(Z' + n^2 q^2 / h^(10/3)) / (1 - q^2 / (g h^3))``, integrated upstream segment
    by segment (RK45, rtol 1e-11). Raises if the flow reaches the critical depth."""
    h = np.empty_like(x)
    h[-1] = h_out
    h_c = (q * q / g) ** (1.0 / 3.0)
    for k in range(len(x) - 1, 0, -1):
        slope = (Z[k] - Z[k - 1]) / (x[k] - x[k - 1])

        def rate(_, y):
            return [-(slope + n * n * q * q / y[0] ** (10.0 / 3.0)) / (1.0 - q * q / (g * y[0] ** 3))]
        sol = solve_ivp(rate, (x[k], x[k - 1]), [h[k]], rtol=1e-11, atol=1e-12)
        h[k - 1] = sol.y[0, -1]
        if not sol.success or h[k - 1] <= 1.05 * h_c:
            raise ValueError(f"the base flow is not subcritical at x = {x[k - 1]:g}")
    return h


def main():
    rng = np.random.default_rng(20261213)
    x, Z = bed(rng)
    h = gvf_profile(x, Z, Q0, MANNING, H_OUT)
    OUT.mkdir(exist_ok=True)
    with open(OUT / "river_bed.csv", "w") as fh:
        fh.write("x,Z,H,hu\n")
        for xi, zi, hi in zip(x, Z, h):
            fh.write(f"{xi:.1f},{zi:.4f},{zi + hi:.6f},{Q0:.4f}\n")
    t = np.arange(0.0, 4 * 3600.0 + 1, 900.0)
    rise = np.clip((t - 1800.0) / 3600.0, 0.0, None)
    q = Q0 + (Q_PEAK - Q0) * (rise ** 2 * np.exp(2.0 * (1.0 - rise)))   # peak at t = 1.5 h
    with open(OUT / "river_hydrograph.csv", "w") as fh:
        fh.write("t,q\n")
        for ti, qi in zip(t, q):
            fh.write(f"{ti:.0f},{qi:.4f}\n")
    print(f"wrote {OUT / 'river_bed.csv'} ({x.size} points, Z {Z.min():.2f}..{Z.max():.2f}, "
          f"depth {h.min():.2f}..{h.max():.2f}) and {OUT / 'river_hydrograph.csv'} ({t.size} rows)")


if __name__ == "__main__":
    main()
