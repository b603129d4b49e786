"""Result plots (matplotlib) from a ``<case>.npz`` written by ``results.save_results``.

Panels against x, one colour per chosen time: the free surface ``H = h + Z`` over the ground
``Z`` (filled), the depth ``h``, the velocity ``u = hu/h`` (where wet) and, when the case has an
exact solution, ``h - h_exact``; the exact solution is overlaid dashed in black. When the file
holds gauges (``gauge_x``, ``gauge_t``, ...) their positions are marked on the first panel and
two more panels show ``H`` and ``hu`` against ``t`` at each gauge. A 2D run's file
(``dimension = 2``) is drawn by ``plot_plane_results``: the plane's picture at each time.
"""
import os
from pathlib import Path

import numpy as np

from ..io import cases
from .render import GROUND


def load_results(path) -> dict:
    """The arrays of a results file, plus ``name`` (the case) and ``case_path`` (or '')."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path}: is a folder, not a results .npz")
    try:
        with np.load(path, allow_pickle=False) as data:
            out = {k: data[k] for k in data.files}
    except FileNotFoundError:
        raise ValueError(f"{path}: no such results file") from None
    except PermissionError as exc:
        raise ValueError(f"{path}: cannot read ({exc.strerror})") from None
    except EOFError:
        raise ValueError(f"{path}: not a results .npz (the file is empty)") from None
    except Exception as exc:  # zipfile.BadZipFile, a truncated or foreign file: one line
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if "pickle" in why:     # numpy's guess for a file that is no .npy/.npz at all
            why = "not a NumPy .npz archive"
        raise ValueError(f"{path}: not a results .npz ({why})") from None
    if not isinstance(out, dict):
        raise ValueError(f"{path}: not a results .npz (a single array)")
    if any(k.startswith("param_") for k in out):
        m = out["h"].shape[0] if "h" in out and out["h"].ndim else "?"
        raise ValueError(f"{path}: is a sphsw sweep file (the states of {m} members), not the "
                         f"results of one run; sphsw plot draws a <case>.npz of sphsw run")
    plane = "dimension" in out and out["dimension"].shape == () and int(out["dimension"]) == 2
    fields = ("x", "y", "Z", "times", "h", "hu", "hv") if plane else ("x", "Z", "times", "h", "hu")
    missing = [k for k in fields if k not in out]
    if missing:
        raise ValueError(f"{path}: not a results .npz (missing {', '.join(missing)})")
    k = out["times"].size
    if plane:           # a 2D run's: (nx, ny) lattices, (k, nx, ny) states; (N,), (k, N)
        grid = out["x"].shape if out["x"].ndim in (1, 2) else (-1, -1)    # on particles
        shapes = {"x": grid, "y": grid, "Z": grid, "times": (k,), "h": (k, *grid),
                  "hu": (k, *grid), "hv": (k, *grid)}
    else:
        n = out["x"].shape[-1] if out["x"].ndim == 1 else -1
        shapes = {"x": (n,), "Z": (n,), "times": (k,), "h": (k, n), "hu": (k, n)}
    for key, shape in shapes.items():
        if out[key].shape != shape or out[key].dtype.kind not in "iuf":
            raise ValueError(f"{path}: not a results .npz ({key} has shape {out[key].shape} "
                             f"and type {out[key].dtype}; expected numbers of shape {shape})")
    if k == 0:
        raise ValueError(f"{path}: not a results .npz (no output time)")
    out["name"] = str(out.get("case", path.stem))
    out["case_path"] = str(out.get("case_path", ""))
    out["plane"] = plane
    return out


def exact_solution(results):
    """``(x, t) -> (h, hu)`` of the case behind ``results`` (its stored path, else the bundled case
    of that name), or None where there is none or it is not this case's: the file's
    ``exact_applies`` (``Case.exact_status`` when the run wrote it), else the case's own
    status now."""
    if "exact_applies" in results and not bool(results["exact_applies"]):
        return None
    candidates = [Path(results["case_path"])] if results["case_path"] else []
    try:
        candidates.append(cases.find(results["name"]))
    except cases.CaseError:
        pass
    for candidate in candidates:
        if candidate.is_file():
            try:
                case = cases.load(candidate)
                setup = case.setup()
                return setup.exact if case.exact_status(setup)[0] else None
            except (cases.CaseError, ValueError):
                return None
    return None


def pick_times(stored, wanted=None, limit=6, notes=None):
    """Indices of the stored times nearest to ``wanted`` (default: up to ``limit`` spread out).
    A wanted time outside the stored range is a ``ValueError`` naming the range; one that is
    not stored appends to ``notes`` the stored time it maps to."""
    stored = np.asarray(stored)
    if wanted is None:
        k = len(stored)
        return list(range(k)) if k <= limit else sorted({round(i) for i in np.linspace(0, k - 1, limit)})
    lo, hi = float(stored.min()), float(stored.max())
    slack = 1e-9 * max(abs(lo), abs(hi), 1.0)
    out = set()
    for t in wanted:
        if not lo - slack <= t <= hi + slack:
            raise ValueError(f"--times {t:g} is outside the stored times [{lo:g}, {hi:g}] "
                             f"(stored: {', '.join(f'{v:g}' for v in stored[:12])}"
                             f"{', ...' if stored.size > 12 else ''})")
        k = int(np.argmin(np.abs(stored - t)))
        if notes is not None and abs(float(stored[k]) - t) > slack:
            notes.append(f"--times {t:g} plotted as the stored t = {float(stored[k]):g}")
        out.add(k)
    return sorted(out)


def velocity(h, hu):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(h > 1e-8 * max(float(np.max(h)), 1e-300), hu / h, np.nan)


def output_path(results_path, name, out=None) -> Path:
    """Where ``plot_results`` writes: ``out`` as given when it has an image suffix matplotlib
    writes, ``<out>.png`` when it has none, ``<out>/<name>.png`` when ``out`` is an existing
    folder (default ``<npz stem>.png``). Checked before drawing: ``ValueError`` names ``--out``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    if out is None:
        target = Path(results_path).with_suffix(".png")
    else:
        target = Path(out)
        if target.is_dir():
            target = target / f"{name}.png"
        elif not target.suffix:
            target = target.with_suffix(".png")
    formats = FigureCanvasAgg.get_supported_filetypes()
    suffix = target.suffix.lower().lstrip(".")
    if suffix not in formats:
        raise ValueError(f"--out {out}: the image type must be one of "
                         f"{', '.join('.' + f for f in sorted(formats))}, got {target.suffix!r}")
    if target.is_dir():
        raise ValueError(f"--out {out}: {target} is a folder")
    parent = target.parent
    if not parent.is_dir():
        raise ValueError(f"--out {out}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ValueError(f"--out {out}: cannot write in {parent}")
    return target


def plot_results(path, *, times=None, out=None, notes=None):
    """Draw the result plots of ``path`` into ``out`` (see ``output_path``); returns the path
    written. ``notes``: a list the stored time each wanted time maps to is appended to."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    res = load_results(path)
    out = output_path(path, res["name"], out)
    if res["plane"]:
        return plot_plane_results(res, out, times=times, notes=notes)
    x, Z, stored = res["x"], res["Z"], res["times"]
    idx = pick_times(stored, times, notes=notes)
    exact = exact_solution(res)
    rows = 4 if exact is not None else 3
    gauged = "gauge_t" in res and len(res["gauge_t"]) > 0
    fig = Figure(figsize=(8.0, 2.2 * (rows + 2 * gauged)), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    every = fig.subplots(rows + 2 * gauged, 1)
    axes = list(every[:rows])
    for ax in axes[1:]:
        ax.sharex(axes[0])
    ax_H, ax_h, ax_u = axes[:3]
    span = max(float(np.max(res["h"][idx] + Z) - Z.min()), 1e-12)
    ax_H.fill_between(x, Z.min() - 0.05 * span, Z, color=GROUND, lw=0)
    colours = [f"C{k % 10}" for k in range(len(idx))]
    for k, c in zip(idx, colours):
        h, hu, t = res["h"][k], res["hu"][k], float(stored[k])
        wet = h > 0
        ax_H.plot(x, np.where(wet, h + Z, np.nan), color=c, lw=1.2, label=f"t = {t:.4g}")
        ax_h.plot(x, h, color=c, lw=1.2)
        ax_u.plot(x, velocity(h, hu), color=c, lw=1.2)
        if exact is not None:
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                h_ex, hu_ex = (np.asarray(a, dtype=float) for a in exact(x, t))
            ax_H.plot(x, np.where(h_ex > 0, h_ex + Z, np.nan), "k--", lw=0.8)
            ax_h.plot(x, h_ex, "k--", lw=0.8)
            ax_u.plot(x, velocity(h_ex, hu_ex), "k--", lw=0.8)
            axes[3].plot(x, h - h_ex, color=c, lw=1.0)
    ax_H.set_ylabel("H, Z")
    ax_h.set_ylabel("h")
    ax_u.set_ylabel("u")
    if exact is not None:
        axes[3].set_ylabel("h - h_exact")
        axes[3].axhline(0.0, color="0.6", lw=0.6)
        ax_H.plot([], [], "k--", lw=0.8, label="exact")
    axes[-1].set_xlabel("x")
    if gauged:
        ax_gH, ax_gq = every[rows:]
        for j, xg in enumerate(res["gauge_x"]):
            c = f"C{j % 10}"
            ax_H.axvline(float(xg), color=c, ls=":", lw=1.0)
            ax_H.annotate(f"g{j}", (float(xg), 1.0), xycoords=("data", "axes fraction"),
                          fontsize=7, color=c, ha="center", va="bottom")
            ax_gH.plot(res["gauge_t"], res["gauge_H"][:, j], color=c, lw=1.2, label=f"g{j}: x = {float(xg):.4g}")
            ax_gq.plot(res["gauge_t"], res["gauge_hu"][:, j], color=c, lw=1.2)
        ax_gH.set_ylabel("H at gauges")
        ax_gq.set_ylabel("hu at gauges")
        ax_gq.set_xlabel("t")
        ax_gH.legend(fontsize=7, loc="best")
        ax_gq.sharex(ax_gH)
        axes += [ax_gH, ax_gq]
    ax_H.legend(fontsize=7, loc="best")
    title = res["name"]
    if exact is None and "exact_why" in res and not bool(res.get("exact_applies", True)):
        title += f" (no exact solution: {res['exact_why']})"
    ax_H.set_title(title, fontsize=10)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.savefig(out)
    return out


def plot_plane_results(res, out, *, times=None, notes=None) -> list:
    """A 2D run's results (``load_results``): ``viz.plane_plots.plane_figure`` at each chosen
    time (``pick_times``), one image each: ``out`` for one time, ``<out stem>_t<k><suffix>``
    (``k`` the stored time's index) for several. Returns the paths written."""
    from .plane_plots import save_plane_figure
    idx = pick_times(res["times"], times, notes=notes)
    paths = []
    for k in idx:
        target = out if len(idx) == 1 else out.with_name(f"{out.stem}_t{k}{out.suffix}")
        state = {"x": res["x"], "y": res["y"], "Z": res["Z"], "h": res["h"][k],
                 "t": float(res["times"][k])}
        paths.append(save_plane_figure(state, target, title=res["name"]))
    return paths
