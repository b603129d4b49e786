"""Measured profiles: a bed (and an initial state) from a file.

``load(path)``: topography (and optionally the initial ``h`` or ``H``, and ``hu``) from a file,
a CSV with a header naming the columns ``x, Z[, h | H][, hu]`` or an ``.npz`` with arrays of
those names; ``x`` strictly increasing. ``Profile.topography(x)`` etc. sample it at the
particle positions by linear interpolation; positions outside the file's x-range are an error
naming both ranges.
"""
from __future__ import annotations

import csv
import io
import os

import numpy as np

COLUMNS = ("x", "Z", "h", "H", "hu")


class Profile:
    """Columns of a measured profile file (``x`` increasing)."""

    def __init__(self, columns: dict, source: str):
        self.columns, self.source = columns, source
        self.x = columns["x"]

    def _sample(self, name, x):
        x = np.asarray(x, dtype=np.float64)
        lo, hi = float(self.x[0]), float(self.x[-1])
        if x.size and (x.min() < lo or x.max() > hi):
            raise ValueError(f"{self.source}: covers x in [{lo:g}, {hi:g}], the particles need "
                             f"[{float(x.min()):g}, {float(x.max()):g}]; extend the file or "
                             f"shorten the domain")
        return np.interp(x, self.x, self.columns[name])

    def has(self, name):
        return name in self.columns

    def topography(self, x):
        return self._sample("Z", x)

    def h0(self, x):
        if "h" in self.columns:
            return np.maximum(self._sample("h", x), 0.0)
        return np.maximum(self._sample("H", x) - self._sample("Z", x), 0.0)

    def hu0(self, x):
        return self._sample("hu", x)


def load(path, *, text=None, data=None) -> Profile:
    """Read a profile file (``text``/``data``: its contents already read, e.g. a package
    resource). ``ValueError`` names the file and what is wrong."""
    name = os.fspath(path) if isinstance(path, (str, os.PathLike)) else str(path)
    try:
        if name.endswith(".npz"):
            raw = data if data is not None else open(name, "rb").read()
            with np.load(io.BytesIO(raw), allow_pickle=False) as z:
                columns = {k: np.asarray(z[k], dtype=np.float64) for k in z.files if k in COLUMNS}
        else:
            content = text if text is not None else open(name, newline="").read()
            rows = [r for r in csv.reader(io.StringIO(content)) if r and not r[0].startswith("#")]
            if not rows:
                raise ValueError("empty")
            header = [c.strip() for c in rows[0]]
            unknown = [c for c in header if c not in COLUMNS]
            if unknown:
                raise ValueError(f"unknown column {unknown[0]!r} (allowed: {', '.join(COLUMNS)})")
            try:
                table = np.array([[float(c) for c in r] for r in rows[1:]], dtype=np.float64)
            except ValueError as exc:
                raise ValueError(f"a row is not numbers ({exc})") from None
            if table.ndim != 2 or table.shape[1] != len(header):
                raise ValueError(f"every row must have {len(header)} values")
            columns = {h: table[:, k] for k, h in enumerate(header)}
    except OSError as exc:
        raise ValueError(f"{name}: cannot read ({exc.strerror or exc})") from None
    except ValueError as exc:
        raise ValueError(f"{name}: {exc}") from None
    except Exception as exc:      # a broken .npz
        raise ValueError(f"{name}: not a profile file ({type(exc).__name__}: {exc})") from None
    for need in ("x", "Z"):
        if need not in columns:
            raise ValueError(f"{name}: needs columns x and Z (has {', '.join(columns) or 'none'})")
    if "h" in columns and "H" in columns:
        raise ValueError(f"{name}: give h or H, not both")
    x = columns["x"]
    if x.size < 2 or np.any(np.diff(x) <= 0):
        raise ValueError(f"{name}: x must be strictly increasing with at least 2 rows")
    for k, v in columns.items():
        if v.shape != x.shape or not np.all(np.isfinite(v)):
            raise ValueError(f"{name}: column {k} must be finite numbers, one per row")
    if "h" in columns and np.any(columns["h"] < 0):
        raise ValueError(f"{name}: column h must be >= 0 (a depth)")
    return Profile(columns, name)
