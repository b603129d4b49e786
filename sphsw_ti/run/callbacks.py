"""Callbacks of a run: what ``Simulation.run`` calls at the times it lands on.

A callback is any callable ``cb(sim)``; as an object it may name its own times with the
attributes ``every`` (a period) and ``at`` (times), and ``run(t_end, callbacks=[...])`` lands
on each and calls the ones due there (every callback is also called at ``t_end``). The ones
here: ``Gauges`` (``t, h, hu, H`` at points), ``MassBalanceLog`` (the mass balance over time)
and ``Snapshots`` (the state at given times).
"""
from __future__ import annotations

import csv

import numpy as np

from ..validation import finite_number, real_array, shown

MAX_STOPS = 10_000_000        # callback times one run may land on


def _none(values) -> bool:
    return values is None or (hasattr(values, "__len__") and not isinstance(values, (str, bytes))
                              and len(values) == 0)


def _times_of(name, values, t0, t_end) -> list:
    """``values`` (a number or a sequence of numbers) as times in ``[t0, t_end]``."""
    if _none(values):
        return []
    if isinstance(values, (int, float)) and not isinstance(values, bool):
        values = (values,)
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise ValueError(f"{name} must be a time or a sequence of times, got {shown(values)}")
    values = list(values)
    if len(values) > MAX_STOPS:
        raise ValueError(f"{name} has {len(values)} times; at most {MAX_STOPS:.0e}")
    return [finite_number(name, t, low=t0, low_open=False, high=t_end) for t in values]


def _grid(every, t0, t_end, name="every") -> list:
    every = finite_number(name, every, low=0.0)
    count = (t_end - t0) / every         # inf for a subnormal every: compared before int()
    if not count <= MAX_STOPS:
        raise ValueError(f"{name}={every} gives {count:.3g} callbacks up to t_end; at most "
                         f"{MAX_STOPS:.0e}")
    count = int(count)
    return [t0 + k * every for k in range(1, count + 1)]


def call_through(sim, calls, t_end, budget, advance):
    """Advance ``sim`` through ``calls`` (``stops_of``): ``advance(t, budget)`` to each time
    (it returns the steps it took), then the callbacks due there; stop early where ``budget``
    steps are spent before ``t_end``."""
    for t, due in calls:
        budget -= advance(t, budget)
        for cb in due:
            cb(sim)
        if budget <= 0 and sim.t < t_end:
            break


def stops_of(t0, t_end, *, callback=None, at=(), every=None, callbacks=()) -> list:
    """``[(t, [callbacks due at t]), ...]`` in time order for a run from ``t0`` to ``t_end``:
    ``callback`` at ``at``, every ``every`` and at ``t_end``; each of ``callbacks`` at its own
    ``at`` and ``every`` and at ``t_end``. ``[]`` without any callback. A ``ValueError`` names a
    bad ``at``/``every`` or a callback that is not callable."""
    due = {}
    if callback is None:
        if not _none(at) or every is not None:
            raise ValueError("at and every need a callback")
    else:
        if not callable(callback):
            raise ValueError(f"callback must be callable, got {shown(callback)}")
        times = _times_of("at", at, t0, t_end) + ([] if every is None else _grid(every, t0, t_end))
        for t in set(times) | {t_end}:
            due.setdefault(t, []).append(callback)
    for k, cb in enumerate(callbacks):
        if not callable(cb):
            raise ValueError(f"callbacks[{k}] must be callable, got {shown(cb)}")
        times = _times_of(f"callbacks[{k}].at", getattr(cb, "at", None), t0, t_end)
        if getattr(cb, "every", None) is not None:
            times += _grid(cb.every, t0, t_end, f"callbacks[{k}].every")
        for t in set(times) | {t_end}:
            due.setdefault(t, []).append(cb)
    return sorted((t, cbs) for t, cbs in due.items() if t >= t0)


class Gauges:
    """``t, h, hu, H`` at positions ``x`` (inside the domain, linear between the two nearest
    particles), a row per call (``record``). As a callback: ``every`` seconds and at
    ``t_end`` (``sim.run(t, callbacks=[Gauges(sim, x, every=60)])``), or pass ``g.record``."""

    def __init__(self, sim, x, *, every=None, at=None):
        x = np.atleast_1d(real_array("gauges x", x, "a list of positions (numbers)"))
        a, b = sim.domain
        if x.ndim != 1 or x.size == 0 or not np.all(np.isfinite(x)):
            raise ValueError(f"gauges x must be a non-empty list of finite positions, got {shown(x)}")
        bad = (x < a) | (x > b)
        if bad.any():
            raise ValueError(f"gauge at x={float(x[bad.argmax()]):g} is outside the domain [{a:g}, {b:g}]")
        self.x = x
        self.every, self.at = every, at
        self.rows = []

    def record(self, sim):
        st = sim.state()
        h = np.interp(self.x, st["x"], st["h"])
        hu = np.interp(self.x, st["x"], st["hu"])
        H = np.interp(self.x, st["x"], st["h"] + st["Z"])
        self.rows.append((st["t"], h, hu, H))

    __call__ = record

    def arrays(self) -> dict:
        if not self.rows:
            z = np.zeros((0, self.x.size))
            return {"x": self.x, "t": np.zeros(0), "h": z, "hu": z, "H": z}
        return {"x": self.x, "t": np.array([r[0] for r in self.rows]),
                "h": np.stack([r[1] for r in self.rows]), "hu": np.stack([r[2] for r in self.rows]),
                "H": np.stack([r[3] for r in self.rows])}

    def write_csv(self, path):
        """Long format: ``gauge, x, t, h, hu, H`` one row per gauge and time."""
        write_gauge_csv(self.arrays(), path)


class MassBalanceLog:
    """``sim.mass_balance()`` at each call (``every`` seconds, ``at`` times, and at ``t_end``):
    ``rows`` of ``(t, residual, relative, net boundary inflow)``; ``worst`` the largest
    relative residual seen."""

    def __init__(self, *, every=None, at=None):
        self.every, self.at = every, at
        self.rows = []

    def __call__(self, sim):
        bal = sim.mass_balance()
        self.rows.append((sim.t, bal["residual"], bal["relative"], bal["net_boundary_inflow"]))

    @property
    def worst(self) -> float:
        return max((r[2] for r in self.rows), default=0.0)


class Snapshots:
    """``sim.state()`` at each call (``at`` times, ``every`` seconds, and at ``t_end``)."""

    def __init__(self, *, every=None, at=None):
        self.every, self.at = every, at
        self.states = []

    def __call__(self, sim):
        self.states.append(sim.state())

    def times(self) -> list:
        return [s["t"] for s in self.states]


def write_gauge_csv(g: dict, path):
    """``Gauges.arrays()`` as CSV, long format: ``gauge, x, t, h, hu, H`` (``PlaneGauges``:
    ``gauge, x, y, t, h, hu, hv, H``) one row per gauge and time."""
    where = [k for k in ("x", "y") if k in g]
    values = [k for k in ("h", "hu", "hv", "H") if k in g]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["gauge", *where, "t", *values])
        for k in range(len(g["t"])):
            for j in range(len(g["x"])):
                w.writerow([j, *(repr(float(g[c][j])) for c in where), repr(float(g["t"][k])),
                            *(repr(float(g[c][k, j])) for c in values)])


class PlaneGauges:
    """``t, h, hu, hv, H`` of a ``Simulation2D`` at the particles nearest to ``points``
    (``(x, y)`` inside the domain; ``x``, ``y`` of ``arrays()`` are those particles'
    positions), a row per call (``record``)."""

    def __init__(self, sim, points):
        pts = real_array("gauges points", points, "a list of points [x, y]")
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] == 0:
            raise ValueError(f"gauges points must be a non-empty list of [x, y], got {shown(points)}")
        if np.ndim(sim.x) == 1:          # particles anywhere: the nearest particle
            far = (sim.x[None, :] - pts[:, :1]) ** 2 + (sim.y[None, :] - pts[:, 1:]) ** 2
            self.index = (far.argmin(axis=1),)
            self.x, self.y = sim.x[self.index[0]], sim.y[self.index[0]]
        else:
            xs, ys = sim.x[:, 0], sim.y[0, :]
            self.index = (np.abs(xs[None, :] - pts[:, :1]).argmin(axis=1),
                          np.abs(ys[None, :] - pts[:, 1:]).argmin(axis=1))
            self.x, self.y = xs[self.index[0]], ys[self.index[1]]
        self.rows = []

    def record(self, sim):
        st = sim.state()
        at = self.index
        self.rows.append((st["t"], st["h"][at], st["hu"][at], st["hv"][at],
                          (st["h"] + st["Z"])[at]))

    __call__ = record

    def arrays(self) -> dict:
        names = ("h", "hu", "hv", "H")
        if not self.rows:
            return {"x": self.x, "y": self.y, "t": np.zeros(0),
                    **{k: np.zeros((0, self.x.size)) for k in names}}
        return {"x": self.x, "y": self.y, "t": np.array([r[0] for r in self.rows]),
                **{k: np.stack([r[m + 1] for r in self.rows]) for m, k in enumerate(names)}}
