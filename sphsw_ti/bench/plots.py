"""The bench's plots: work-precision curves per problem, and throughput against n."""
from __future__ import annotations

from pathlib import Path

from .harness import _curves
from .scenes import PROBLEMS
from .reference import error_measure

def plot_work_precision(rows, out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    paths = []
    curves = _curves(rows)
    for problem in dict.fromkeys(r["problem"] for r in rows):
        fig, ax = plt.subplots(figsize=(7, 5))
        for (p, solver, variant), pts in curves.items():
            if p != problem:
                continue
            t, e = zip(*pts)
            style = "--" if solver != "sphsw_ti" else "-"
            ax.loglog(t, e, style, marker="o", ms=3, label=f"{solver} {variant}")
        label, targets = error_measure(problem)
        for target in targets:
            ax.axhline(target, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("warm wall time [s]")
        ax.set_ylabel(label)
        ax.set_title(f"work–precision: {PROBLEMS[problem]}")
        ax.legend(fontsize=7)
        fig.tight_layout()
        path = out / f"work_precision_{problem}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


def plot_throughput(rows, out: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 5))
    groups = {}
    for r in rows:
        if r["status"] == "ok":
            groups.setdefault((r["arch"], r.get("scheme", ""), r["dtype"], r["loop"]), []).append(r)
    for (arch, scheme, dtype, loop), rs in groups.items():
        rs.sort(key=lambda r: r["n"])
        ax.loglog([r["n"] for r in rs], [r["particle_steps_per_s"] for r in rs], marker="o",
                  label=f"{arch} {scheme} {dtype} {loop}")
    ax.set_xlabel("n (particles)")
    ax.set_ylabel("particle-steps / s")
    ax.set_title("throughput")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "throughput.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path

