"""The Cartesian lattice of the plane: ``nx x ny`` particles at the cell centres of
``domain = ((x0, x1), (y0, y1))``, each axis with the 1D lattice's renormalized pair
coefficients (``discretization.lattice.UniformLattice``)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..discretization.lattice import UniformLattice

AXES = ("x", "y")
SIDES_2D = ("left", "right", "bottom", "top")     # x = x0, x = x1, y = y0, y = y1


@dataclass(frozen=True)
class PlaneLattice:
    """Two 1D lattices, one an axis; build it with ``PlaneLattice.build`` (which validates)."""
    axes: tuple          # (UniformLattice along x, UniformLattice along y)

    @classmethod
    def build(cls, domain, n, kernel, kappa, order) -> "PlaneLattice":
        """``domain = ((x0, x1), (y0, y1))``, ``n = (nx, ny)``; a ``ValueError`` names the
        bad one (``UniformLattice.build``'s checks per axis)."""
        try:
            (x0, x1), (y0, y1) = domain
        except (TypeError, ValueError):
            raise ValueError(f"domain must be ((x0, x1), (y0, y1)), got {domain!r:.80}") from None
        try:
            nx, ny = n
        except (TypeError, ValueError):
            raise ValueError(f"n must be a pair (nx, ny), got {n!r:.80}") from None
        axes = []
        for name, dom, count in (("x", (x0, x1), nx), ("y", (y0, y1), ny)):
            try:
                axes.append(UniformLattice.build(dom, count, kernel, kappa, order))
            except ValueError as exc:
                raise ValueError(f"along {name}: {exc}") from None
        if axes[0].reach != axes[1].reach:      # the same kernel and kappa: only dx differs
            raise ValueError("kappa must give the same reach along x and y")
        return cls(tuple(axes))

    @property
    def shape(self) -> tuple:
        return (self.axes[0].n, self.axes[1].n)

    @property
    def spacing(self) -> tuple:
        return (self.axes[0].dx, self.axes[1].dx)

    @property
    def reach(self) -> int:
        return self.axes[0].reach

    @property
    def domain(self) -> tuple:
        return (self.axes[0].domain, self.axes[1].domain)

    def ghost_width(self, order: int) -> int:
        return self.axes[0].ghost_width(order)

    def grid(self) -> tuple:
        """``(X, Y)``, each ``(nx, ny)``: the particles' positions (``indexing="ij"``)."""
        return np.meshgrid(self.axes[0].x, self.axes[1].x, indexing="ij")

    def cell_area(self) -> float:
        return self.axes[0].dx * self.axes[1].dx
