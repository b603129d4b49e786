"""Boundary values that vary in time: tables of ``(t, value)`` rows, CSV files and callables
of ``t`` (``TimeSeries``), the per-scene tables the kernels read them from, and the sampled
window of a callable.

The fields hold ``2 * len(SIDES)`` table slots, one per side and key (``SLOT``); the kernels
interpolate a slot linearly at each stage's time (``value``), held at its end values outside its
time range. A callable is sampled by the host on a fixed grid ``t_k = k * sample_dt`` into a
window of ``SERIES_WINDOW`` rows that moves with the run (``CallableWindow``): the grid does not
depend on how a run is split into calls, so neither do the results.
"""
import csv
import math
import os

import numpy as np
import taichi as ti

from ..discretization.lattice import SIDES
from ..validation import finite_number, is_number, real_array, shown

KEYS = ("discharge", "height")
# table slots of the fields' series tables: side * 2 + (0 discharge, 1 height)
SLOT = {(side, key): 2 * s + k for s, side in enumerate(SIDES) for k, key in enumerate(KEYS)}
SERIES_WINDOW = 4096      # rows of a callable's sampled window: a host refresh every ~this many steps


class TimeSeries:
    """A boundary value that varies in time.

    - a table: ``times`` strictly increasing, ``values`` finite (a height > 0), linearly
      interpolated inside the solver's kernels at each stage's time, held at the first/last
      value outside ``[times[0], times[-1]]``;
    - a callable ``func(t)``: sampled by the ``Simulation`` on the grid ``t_k = k * sample_dt``
      (``sample_dt`` defaults to the first step's ``dt``) into a window of table rows that moves
      with the run; between grid points the kernels interpolate linearly. The grid does not
      depend on how a run is split into ``run`` calls, so neither do the results. The
      interpolation error is ``<= sample_dt^2 / 8 max|f''|``, the order of SSP-RK2's own error
      in time (docs/open_boundaries.md §6 measures it).
    """

    def __init__(self, key, times=None, values=None, func=None, sample_dt=None, source=""):
        self.key, self.func, self.sample_dt, self.source = key, func, sample_dt, source
        # numbers only (np.asarray would read "1" and True as 1); parse_value checks the table
        self.times = None if times is None else real_array("TimeSeries times", times, "numbers")
        self.values = None if values is None else real_array("TimeSeries values", values, "numbers")

    @property
    def is_callable(self):
        return self.func is not None

    @property
    def label(self):
        if self.is_callable:
            return f"callable {getattr(self.func, '__name__', 'f')}(t)"
        if self.source:
            return f"table {self.source} ({len(self.times)} rows)"
        return [[float(t), float(v)] for t, v in zip(self.times, self.values)]

    def peak(self):
        """Largest ``|value|`` of a table (None for a callable)."""
        return None if self.is_callable else float(np.max(np.abs(self.values)))

    def initial(self):
        """The value at the table's first time (None for a callable)."""
        return None if self.is_callable else float(self.values[0])

    def __call__(self, t):
        """The value at ``t`` (the table interpolated as the kernels do, or the callable)."""
        if self.is_callable:
            return float(self.func(t))
        return float(np.interp(t, self.times, self.values))

    def sample(self, grid, where):
        """The callable on ``grid`` (vectorized when it accepts an array), checked."""
        try:
            out = np.asarray(self.func(grid.copy()), dtype=np.float64)
            if out.shape != grid.shape:
                raise TypeError
        except Exception:
            try:
                out = np.array([float(self.func(float(t))) for t in grid])
            except Exception as exc:
                raise ValueError(f"{where}: calling it at t={float(grid[0]):g}.. failed: {exc}") from exc
        check_values(where, self.key, out, grid)
        return out


def check_values(where, key, values, times):
    bad = ~np.isfinite(values)
    if bad.any():
        raise ValueError(f"{where}: {key} is not finite (NaN or Inf) at t={float(times[bad.argmax()]):g}")
    if key == "height" and np.any(values <= 0.0):
        i = int(np.argmax(values <= 0.0))
        raise ValueError(f"{where}: height must be > 0 (a depth), got {float(values[i]):g} "
                         f"at t={float(times[i]):g}")


MAX_TABLE_ROWS = 1_000_000      # rows of a boundary table (a CSV file or rows given)


def read_table(path, where, key):
    """A CSV file of ``t, value`` rows (UTF-8, a byte-order mark allowed; one optional header
    line of names, then numbers), at most ``MAX_TABLE_ROWS`` rows; ``ValueError`` names the
    file and the line."""
    out = []
    reader = None
    try:
        with open(os.fspath(path), newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh)
            for line, row in enumerate(reader, start=1):
                if not row or not any(c.strip() for c in row):
                    continue
                if not out and line == 1 and not _numeric(row):
                    continue                        # the header
                if len(row) != 2 or not _numeric(row):
                    raise ValueError(f"{where}: {key} table {path}: line {line} must be two "
                                     f"numbers 't, value', got {','.join(row)[:80]!r}")
                if len(out) >= MAX_TABLE_ROWS:
                    raise ValueError(f"{where}: {key} table {path}: more than {MAX_TABLE_ROWS} "
                                     f"rows; a boundary table may have at most {MAX_TABLE_ROWS}")
                out.append([float(c) for c in row])
    except UnicodeDecodeError as exc:
        raise ValueError(f"{where}: {key} table {path}: not UTF-8 text (byte "
                         f"{exc.object[exc.start:exc.start + 1]!r} cannot be decoded)") from None
    except OSError as exc:
        raise ValueError(f"{where}: {key} table {path}: cannot read ({exc.strerror or exc})") from None
    except csv.Error as exc:        # e.g. an unclosed quote: a field over the csv field limit
        raise ValueError(f"{where}: {key} table {path}: not CSV text near line "
                         f"{reader.line_num} ({exc})") from None
    return out


def _numeric(row):
    try:
        [float(c) for c in row]
        return True
    except ValueError:
        return False


def parse_value(side, key, value, *, base=None):
    """A spec's value: a float, or a ``TimeSeries``; ``ValueError`` names the side and key.
    ``base``: the folder a relative CSV path is read from (default the current one)."""
    where = f"bc ({side})"
    source = ""
    if isinstance(value, TimeSeries):
        value.key = key
        if not value.is_callable:       # its table is checked as rows (t, value) are, below
            t, v = value.times, value.values
            if t is None or v is None or t.ndim != 1 or t.shape != v.shape:
                raise ValueError(f"{where} {key}: a TimeSeries needs func, or times and values "
                                 f"of one length, got shapes {getattr(t, 'shape', None)} and "
                                 f"{getattr(v, 'shape', None)}")
            source, value = value.source, np.column_stack((t, v))
    if callable(value):         # a function of t, or a TimeSeries of one
        series = value if isinstance(value, TimeSeries) else TimeSeries(key, func=value)
        if series.sample_dt is not None:
            series.sample_dt = finite_number(f"{where} {key} sample_dt", series.sample_dt, low=0.0)
        series.sample(np.zeros(1), f"{where} {key}")     # fails here, before any field exists
        return series
    if isinstance(value, (str, os.PathLike)):
        path = os.fspath(value)
        if base is not None and not os.path.isabs(path):
            path = os.path.join(os.fspath(base), path)
        if isinstance(value, str) and _numeric([value]) and not os.path.exists(path):
            raise ValueError(f"{where} {key} must be a number, got the string {shown(value)} (a "
                             f"string names a CSV file of (t, value) rows)")
        source = os.fspath(value)
        value = read_table(path, where, key)
    if isinstance(value, (list, tuple, np.ndarray)):
        if len(value) > MAX_TABLE_ROWS:
            raise ValueError(f"{where} {key}: a table may have at most {MAX_TABLE_ROWS} rows, "
                             f"got {len(value)}")
        table = real_array(f"{where} {key}", value, "a table of rows of two numbers (t, value)")
        if table.ndim != 2 or table.shape[1] != 2 or table.shape[0] < 1:
            raise ValueError(f"{where} {key}: a table must be rows of two numbers (t, value), "
                             f"got shape {table.shape}")
        t, v = table[:, 0], table[:, 1]
        if not np.all(np.isfinite(t)):
            raise ValueError(f"{where} {key}: table times must be finite (found NaN or Inf)")
        if np.any(np.diff(t) <= 0.0):
            i = int(np.argmax(np.diff(t) <= 0.0))
            raise ValueError(f"{where} {key}: table times must be strictly increasing, got "
                             f"t={t[i]:g} then t={t[i + 1]:g} (rows {i + 1} and {i + 2})")
        check_values(f"{where} {key} table", key, v, t)
        return TimeSeries(key, t, v, source=source)
    if not is_number(value):     # float(True) and float(b"1") would be 1
        raise ValueError(f"{where} {key} must be a number, a table of (t, value) rows, a CSV "
                         f"file or a callable of t, got {shown(value)}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{where} {key} must be finite, got {shown(value)}")
    if key == "height" and number <= 0.0:
        raise ValueError(f"{where} height must be > 0, got {shown(value)}")
    return number


def table_rows(series: dict) -> int:
    """Rows of a scene's series tables: a power of two (so scenes share compiled fields), 0
    without series."""
    if not series:
        return 0
    need = max([SERIES_WINDOW if s.is_callable else len(s.times) for s in series.values()])
    return 1 << max(4, (need - 1).bit_length())


def table_arrays(tables: dict, rows: int):
    """``(T, V, counts)`` arrays of one scene's slots from ``{slot: (times, values)}`` (an
    unused slot holds one row of zeros)."""
    T = np.zeros((len(SLOT), rows))
    V = np.zeros((len(SLOT), rows))
    counts = np.ones(len(SLOT), dtype=np.int32)
    for slot, (t, v) in tables.items():
        T[slot, :len(t)], V[slot, :len(t)], counts[slot] = t, v, len(t)
    return T, V, counts


def tables_of(series: dict) -> dict:
    """``{slot: (times, values)}`` of the table series (callables: ``CallableWindow``)."""
    return {SLOT[key]: (s.times, s.values) for key, s in series.items() if not s.is_callable}


def write_tables(fields, series: dict):
    """The table series into ``fields`` (callables are sampled by ``CallableWindow``)."""
    if not series:
        return
    T, V, counts = table_arrays(tables_of(series), fields.table_rows)
    fields.bc_t.from_numpy(T)
    fields.bc_v.from_numpy(V)
    fields.bc_rows.from_numpy(counts)
    fields.series_end[None] = math.inf


class CallableWindow:
    """The sampled window of a scene's callable series: rows ``k0 .. k0 + SERIES_WINDOW - 1``
    of the grid ``k * sample_dt``, in the fields' table slots; ``ensure(t, dt)`` samples anew
    unless the window covers ``t`` with room for a step, ``shift(t)`` when a step stalled at its
    end (``series_stall``)."""

    def __init__(self, fields, series: dict, sample_dt: float):
        self.fields, self.sample_dt = fields, float(sample_dt)
        self.callables = {key: s for key, s in series.items() if s.is_callable}
        self.k0 = None

    def ensure(self, t, dt):
        tau, R = self.sample_dt, SERIES_WINDOW
        if self.k0 is not None and self.k0 * tau <= t and t + 4 * tau + dt < (self.k0 + R - 1) * tau:
            return
        k0 = int(math.floor(t / tau))
        grid = (k0 + np.arange(R, dtype=np.float64)) * tau
        f = self.fields
        T, V = f.bc_t.to_numpy(), f.bc_v.to_numpy()
        counts = f.bc_rows.to_numpy()
        for (side, key), s in self.callables.items():
            slot = SLOT[(side, key)]
            T[slot, :R], V[slot, :R], counts[slot] = grid, s.sample(grid, f"bc ({side}) {key}"), R
        f.bc_t.from_numpy(T)
        f.bc_v.from_numpy(V)
        f.bc_rows.from_numpy(counts)
        f.series_end[None] = float(grid[-1])
        self.k0 = k0

    def shift(self, t, dt):
        self.k0 = None
        self.ensure(t, dt)

    def starts_at(self) -> float:
        """The first sampled time (``-inf`` before the first ``ensure``)."""
        return -math.inf if self.k0 is None else self.k0 * self.sample_dt


@ti.data_oriented
class SeriesReader:
    """The kernels' side of the series: slot ``slot`` at time ``t``."""

    def __init__(self, fields):
        self.fields = fields
        self.real = fields.real

    @ti.func
    def value(self, slot: ti.template(), t):
        """Linear between table rows, held at the end values outside them (binary search)."""
        f = self.fields
        last = f.bc_rows[slot] - 1
        v = f.bc_v[slot, 0]
        if t >= f.bc_t[slot, last]:
            v = f.bc_v[slot, last]
        elif t > f.bc_t[slot, 0]:
            lo, hi = 0, last
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if f.bc_t[slot, mid] <= t:
                    lo = mid
                else:
                    hi = mid
            t0, t1 = f.bc_t[slot, lo], f.bc_t[slot, hi]
            v = f.bc_v[slot, lo] + (f.bc_v[slot, hi] - f.bc_v[slot, lo]) * ((t - t0) / (t1 - t0))
        return ti.cast(v, self.real)
