"""The plane's matplotlib picture (no display needed): the depth over the particles with the
bed's contours and the dry ground in its colour, and a section along x at one y (the free
surface over the ground), from a ``Simulation2D.state()``."""
from pathlib import Path

import numpy as np

from .render import GROUND, WATER

DEPTH_COLOURS = ((0.85, 0.93, 1.0), WATER, (0.05, 0.2, 0.5))    # thin film to deep water


def plane_figure(state, *, section_y=None, title="", solid=None):
    """A matplotlib ``Figure`` of ``state`` (``x``, ``y``, ``Z``, ``h`` as ``(nx, ny)``
    arrays, or ``(N,)`` on particles anywhere: ``particle_figure``): the depth map (dry
    particles in the ground colour, ``Z`` contours) and the section at ``section_y``
    (default: the middle row), ``H = h + Z`` over ``Z``; ``solid``: the obstacles' particles
    (drawn on particles anywhere as holes)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LinearSegmentedColormap
    from matplotlib.figure import Figure
    x, y, Z, h = (np.asarray(state[k], dtype=np.float64) for k in ("x", "y", "Z", "h"))
    if x.ndim == 1:
        return particle_figure(state, section_y=section_y, title=title, solid=solid)
    xs, ys = x[:, 0], y[0, :]
    row = len(ys) // 2 if section_y is None else int(np.argmin(np.abs(ys - section_y)))
    fig = Figure(figsize=(7.0, 7.5), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    ax_map, ax_cut = fig.subplots(2, 1, height_ratios=(3, 1))
    extent = (xs[0] - 0.5 * (xs[1] - xs[0]), xs[-1] + 0.5 * (xs[1] - xs[0]),
              ys[0] - 0.5 * (ys[1] - ys[0]), ys[-1] + 0.5 * (ys[1] - ys[0]))
    # films thinner than the scheme's shore depth (1e-6 of the deepest water) show as ground
    film = 1e-6 * h.max() if h.size and h.max() > 0 else 0.0
    dry = np.ma.masked_where(h > film, np.ones_like(h))
    ax_map.imshow(dry.T, origin="lower", extent=extent, cmap=LinearSegmentedColormap.from_list(
        "ground", [GROUND, GROUND]), vmin=0, vmax=1, interpolation="nearest")
    wet = np.ma.masked_where(h <= film, h)
    depth_map = ax_map.imshow(wet.T, origin="lower", extent=extent, interpolation="nearest",
                              cmap=LinearSegmentedColormap.from_list("depth", DEPTH_COLOURS))
    if np.ptp(Z) > 0:
        ax_map.contour(xs, ys, Z.T, levels=8, colors="0.3", linewidths=0.6)
    ax_map.axhline(ys[row], color="k", ls=":", lw=0.8)
    fig.colorbar(depth_map, ax=ax_map, label="h", shrink=0.8)
    ax_map.set_xlabel("x")
    ax_map.set_ylabel("y")
    t = state.get("t")
    ax_map.set_title(f"{title}{' ' if title else ''}t = {t:.4g}" if t is not None else title, fontsize=10)
    Z_row, h_row = Z[:, row], h[:, row]
    low = Z_row.min() - 0.05 * max(np.ptp(Z_row + h_row), 1e-12)
    ax_cut.fill_between(xs, low, Z_row, color=GROUND, lw=0)
    ax_cut.fill_between(xs, Z_row, np.where(h_row > film, Z_row + h_row, Z_row), color=WATER, lw=0)
    ax_cut.plot(xs, np.where(h_row > film, Z_row + h_row, np.nan), color="k", lw=0.8)
    ax_cut.set_xlim(extent[0], extent[1])
    ax_cut.set_xlabel("x")
    ax_cut.set_ylabel(f"H, Z at y = {ys[row]:.3g}")
    return fig


def particle_triangles(x, y, solid=None) -> np.ndarray:
    """The Delaunay triangles ``(T, 3)`` of particles at ``(x, y)`` (matplotlib's), less
    those with a solid particle (an obstacle's inside shows as a hole in both surfaces)."""
    from matplotlib.tri import Triangulation
    tri = Triangulation(x, y).triangles
    if solid is not None:
        tri = tri[~np.any(solid[tri], axis=1)]
    return tri


def particle_figure(state, *, section_y=None, title="", solid=None):
    """``plane_figure`` of a state on particles anywhere (``(N,)`` arrays): the depth over
    the particles' Delaunay triangles (``particle_triangles``; a triangle of
    dry particles in the ground colour, of an obstacle's (``solid``) left out), the bed's
    contours, and the section at ``section_y`` (default: the middle of the particles)
    interpolated linearly on the triangles at 400 points."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LinearSegmentedColormap
    from matplotlib.figure import Figure
    from matplotlib.tri import LinearTriInterpolator, Triangulation
    x, y, Z, h = (np.asarray(state[k], dtype=np.float64) for k in ("x", "y", "Z", "h"))
    tri = Triangulation(x, y, particle_triangles(x, y, solid))
    cut_y = 0.5 * (y.min() + y.max()) if section_y is None else float(section_y)
    fig = Figure(figsize=(7.0, 7.5), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    ax_map, ax_cut = fig.subplots(2, 1, height_ratios=(3, 1))
    film = 1e-6 * h.max() if h.size and h.max() > 0 else 0.0
    dry_face = np.all(h[tri.triangles] <= film, axis=1)
    ax_map.tripcolor(tri, np.where(dry_face, 1.0, np.nan), cmap=LinearSegmentedColormap.from_list(
        "ground", [GROUND, GROUND]), vmin=0, vmax=1)
    wet = Triangulation(x, y, tri.triangles[~dry_face]) if (~dry_face).any() else None
    if wet is not None:
        depth_map = ax_map.tripcolor(wet, np.where(h > film, h, 0.0), shading="gouraud",
                                     cmap=LinearSegmentedColormap.from_list("depth",
                                                                            DEPTH_COLOURS))
        fig.colorbar(depth_map, ax=ax_map, label="h", shrink=0.8)
    if np.ptp(Z) > 0:
        ax_map.tricontour(tri, Z, levels=8, colors="0.3", linewidths=0.6)
    ax_map.axhline(cut_y, color="k", ls=":", lw=0.8)
    ax_map.set_aspect("equal")
    ax_map.set_xlabel("x")
    ax_map.set_ylabel("y")
    t = state.get("t")
    ax_map.set_title(f"{title}{' ' if title else ''}t = {t:.4g}" if t is not None else title,
                     fontsize=10)
    xs = np.linspace(x.min(), x.max(), 400)
    Z_cut = np.ma.filled(LinearTriInterpolator(tri, Z)(xs, np.full_like(xs, cut_y)), np.nan)
    h_cut = np.ma.filled(LinearTriInterpolator(tri, h)(xs, np.full_like(xs, cut_y)), np.nan)
    wet_cut = h_cut > film
    finite = np.isfinite(Z_cut)
    low = np.nanmin(Z_cut) - 0.05 * max(np.nanmax(Z_cut + h_cut) - np.nanmin(Z_cut), 1e-12) \
        if finite.any() else 0.0
    ax_cut.fill_between(xs, low, Z_cut, where=finite, color=GROUND, lw=0)
    ax_cut.fill_between(xs, Z_cut, np.where(wet_cut, Z_cut + h_cut, Z_cut), where=finite,
                        color=WATER, lw=0)
    ax_cut.plot(xs, np.where(wet_cut, Z_cut + h_cut, np.nan), color="k", lw=0.8)
    ax_cut.set_xlim(xs[0], xs[-1])
    ax_cut.set_xlabel("x")
    ax_cut.set_ylabel(f"H, Z at y = {cut_y:.3g}")
    return fig


def save_plane_figure(state, path, **kwargs) -> Path:
    """``plane_figure`` written to ``path`` (PNG, whole or not at all: ``atomic_write``)."""
    from ..io.results import atomic_write
    path = Path(path)
    fig = plane_figure(state, **kwargs)
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"), suffix=".png")
    return path
