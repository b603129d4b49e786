"""The tables and figure of docs/tall_topography.md §2–4: the linear stability of the step at
the lake at rest over tall topography, before and after the fraction cap (the analysis is the
numpy model in ``tests/linearization.py``).

    python experiments/spike_stability.py [--plot docs/tall_topography_eigs.png]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from linearization import (Scheme, amplification, growth, random_spiky, spike,  # noqa: E402
                           worst_pattern)


def table_spike(cfl=0.9):
    """Worst forward-Euler amplification over the upwind patterns, isolated spike (order 1)."""
    print(f"== isolated spike of height f H under H = 1 (n = 32), order 1, cfl = {cfl}: "
          "worst max|1 + dt mu| over upwind patterns; prediction before: max(1, cfl/X_s - 1)")
    for f in (0.5, 0.75, 0.9, 0.99):
        Z = np.zeros(32)
        Z[16] = f
        h, hu = 1.0 - Z, np.zeros(32)
        for label, xpair, ratio in VARIANTS:
            cells = []
            for kernel, kappa in KERNELS:
                for flux in ("hll", "rusanov"):
                    sch = Scheme(Z, 1.0, kernel=kernel, kappa=kappa, flux=flux, xpair=xpair,
                                 ratio=ratio)
                    cells.append(worst_pattern(sch, h, hu, [cfl])[0][0])
            print(f"  f={f:4.2f} X_s={1 - f:4.2f} {label:6s} "
                  + " ".join(f"{k[0]}/{k[1]:g}: {max(cells[2 * j:2 * j + 2]):7.3f}"
                             for j, k in enumerate(KERNELS))
                  + (f"   predicted {max(1.0, cfl / (1 - f) - 1):.3f}" if label == "before" else ""))


def table_cfl():
    """Worst amplification against cfl (spike f = 0.975, the issue's 49 m under 50 m over 10 m)."""
    print("== the issue's spike (Z = 10, Z[20] = 49, H = 50: X_s = 1/40), bell kappa = 2, order 1")
    Z = spike()
    h, hu = 50.0 - Z, np.zeros_like(Z)
    cfls = [0.02, 0.05, 0.1, 0.2, 0.5, 0.9, 1.0]
    for label, xpair, ratio in VARIANTS:
        sch = Scheme(Z, 5.0, xpair=xpair, ratio=ratio)
        w, _ = worst_pattern(sch, h, hu, cfls)
        print(f"  {label:6s} " + " ".join(f"cfl {c:4.2f}: {a:7.3f}" for c, a in zip(cfls, w)))
    sch = Scheme(Z, 5.0)
    N = len(h) + 2 * sch.G
    print("  before, eigenvalues dt*mu (cfl 0.9) with the smallest real part, per pattern of the "
          "spike's two pairs (+1: left member upwind):")
    for pat in itertools.product((1, -1), repeat=2):
        force = {1: np.ones(N - 1, int)}
        force[1][sch.G + 19], force[1][sch.G + 20] = pat
        J = sch.jacobian(h, hu, force)
        mu = np.linalg.eigvals(J) * sch.dt_of(h, hu, 0.9)
        print(f"    pattern {pat}: min Re {mu.real.min():8.3f}, max |Im| {np.abs(mu.imag).max():.3f},"
              f" max|1+dt mu| {np.max(np.abs(1 + mu)):.3f}")


def table_growth(seeds=(0, 1, 2), steps=200):
    """Growth per step of 1e-9 noise under the nonlinear step (all wet, spikes to 99 %)."""
    print(f"== growth per step of 1e-9 noise, random spiky bottoms (seeds {seeds}, n = 48, "
          "spikes up to 0.99 H), worst over kernels, fluxes and cfl in (0.9, 1.0)")
    for order in (1, 2):
        for integrator in ("euler", "ssprk2", "ssprk3"):
            row = []
            for label, xpair, ratio in VARIANTS:
                worst = 0.0
                for seed in seeds:
                    Z = random_spiky(seed, n=48)
                    h, hu = 1.0 - Z, np.zeros(48)
                    for kernel, kappa in KERNELS:
                        for flux in ("hll", "rusanov"):
                            sch = Scheme(Z, 1.0, kernel=kernel, kappa=kappa, order=order,
                                         flux=flux, xpair=xpair, ratio=ratio)
                            for cfl in (0.9, 1.0):
                                worst = max(worst, growth(sch, h, hu, cfl, integrator, steps))
                row.append(f"{label} {worst:10.4f}")
            print(f"  order {order} {integrator:6s} " + "   ".join(row), flush=True)
    print("== the same on a flat bottom (no topography at all), order 2, forward Euler, bell")
    for kappa in (2.0, 3.0):
        sch = Scheme(np.zeros(48), 1.0, kappa=kappa, order=2)
        print(f"  kappa {kappa:g}: " + " ".join(
            f"cfl {c}: {growth(sch, np.ones(48), np.zeros(48), c, 'euler', 300):.4f}"
            for c in (0.25, 0.5, 0.9)))


def plot(path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    Z = spike()
    h, hu = 50.0 - Z, np.zeros_like(Z)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, (label, xpair, ratio) in zip(axes, VARIANTS):
        sch = Scheme(Z, 5.0, xpair=xpair, ratio=ratio)
        N = len(h) + 2 * sch.G
        for pat, mark in zip(itertools.product((1, -1), repeat=2), "o^sv"):
            force = {1: np.ones(N - 1, int)}
            force[1][sch.G + 19], force[1][sch.G + 20] = pat
            mu = np.linalg.eigvals(sch.jacobian(h, hu, force)) * sch.dt_of(h, hu, 0.9)
            ax.plot(mu.real, mu.imag, mark, ms=4, mfc="none", label=f"upwind pattern {pat}")
        t = np.linspace(0, 2 * np.pi, 200)
        ax.plot(-1 + np.cos(t), np.sin(t), "k-", lw=0.8, label="forward Euler |1 + z| = 1")
        ax.set_title(f"{label}: dt*mu, spike 49 m under 50 m, cfl 0.9")
        ax.set_xlabel("Re dt mu")
        ax.set_ylabel("Im dt mu")
        ax.axvline(-2, color="gray", lw=0.5)
        ax.legend(fontsize=7, loc="lower left")
    axes[1].set_xlim(-2.6, 0.4)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print("wrote", path)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--growth", action="store_true", help="also the nonlinear growth table (minutes)")
    ap.add_argument("--plot", metavar="PNG", help="eigenvalue figure of the issue's spike")
    args = ap.parse_args(argv)
    table_spike()
    table_cfl()
    if args.growth:
        table_growth()
    if args.plot:
        plot(args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
