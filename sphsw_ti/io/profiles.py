"""Measured profiles: a bed (and an initial state) from a file.

``load(path)``: topography (and optionally the initial ``h`` or ``H``, and ``hu``) from a file,
a CSV with a header naming the columns ``x, Z[, h | H][, hu]`` (UTF-8, a byte-order mark
allowed, read a chunk of rows at a time) or an ``.npz`` with arrays of those names; ``x``
strictly increasing, at most ``MAX_ROWS`` rows. ``Profile.topography(x)`` etc. sample it at the
particle positions by linear interpolation; positions outside the file's x-range are an error
naming both ranges.
"""
from __future__ import annotations

import csv
import io
import itertools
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


MAX_ROWS = 5_000_000             # rows of a profile file (5 columns: 200 MB of float64)
CHUNK_ROWS = 65_536              # rows parsed at a time: memory bounded by a chunk
NPY_MAGIC, ZIP_MAGIC = b"\x93NUMPY", b"PK\x03\x04"


def _opened(path, text, data, mode):
    """A file object over ``text``/``data`` (already read) or ``path`` (a path or a package
    resource with ``open``)."""
    if text is not None:
        return io.StringIO(text)
    if data is not None:
        return io.BytesIO(data)
    if hasattr(path, "open") and not isinstance(path, (str, os.PathLike)):
        return path.open(mode)
    return open(os.fspath(path), mode)


def _read_npz(fh, name) -> dict:
    head = fh.read(len(ZIP_MAGIC))
    fh.seek(0)
    if head != ZIP_MAGIC:
        raise ValueError("not an .npz archive (a zip of .npy arrays): it does not start as a zip")
    with np.load(fh, allow_pickle=False) as z:
        columns = {}
        for k in z.files:
            if k in COLUMNS:
                arr = z[k]
                if arr.dtype.kind not in "iuf" or arr.ndim != 1:
                    raise ValueError(f"array {k} must be a 1-D array of numbers, got "
                                     f"{arr.dtype} of shape {arr.shape}")
                if arr.size > MAX_ROWS:
                    raise ValueError(f"array {k} has {arr.size} values; at most {MAX_ROWS}")
                columns[k] = np.asarray(arr, dtype=np.float64)
    return columns


def _read_csv(fh) -> dict:
    """Rows of numbers under a header naming the columns, read ``CHUNK_ROWS`` lines at a time
    (numpy's parser; a chunk it refuses is read row by row for the message), lines starting
    with ``#`` and blank lines skipped; ``ValueError`` names the line."""
    header, line = None, 0
    chunks, count = [], 0
    while True:
        lines = list(itertools.islice(fh, CHUNK_ROWS))
        if not lines:
            break
        first = line + 1
        line += len(lines)
        if header is None:
            for k, text in enumerate(lines):
                row = next(csv.reader([text]), [])
                if _blank(row):
                    continue
                header = _header(row, first + k)
                first, lines = first + k + 1, lines[k + 1:]
                break
        kept = [(first + k, text) for k, text in enumerate(lines)
                if text.strip() and not text.lstrip().startswith("#")]
        if not kept:
            continue
        count += len(kept)
        if count > MAX_ROWS:
            raise ValueError(f"more than {MAX_ROWS} rows; a profile may have at most {MAX_ROWS}")
        try:
            table = np.loadtxt([t for _, t in kept], delimiter=",", dtype=np.float64, ndmin=2)
            if table.shape[1] != len(header):
                raise ValueError
        except ValueError:
            table = _rows(kept, header)
        chunks.append(table)
    if header is None:
        raise ValueError("empty (no header x,Z[,h|H][,hu])")
    table = np.concatenate(chunks) if chunks else np.zeros((0, len(header)))
    return {h: table[:, k].copy() for k, h in enumerate(header)}


def _blank(row) -> bool:
    return not row or not any(c.strip() for c in row) or row[0].lstrip().startswith("#")


def _header(row, line) -> list:
    header = [c.strip() for c in row]
    unknown = [c for c in header if c not in COLUMNS]
    if unknown:
        numeric = "" if _numbers(row) is None else "; the first row must name the columns, e.g. x,Z"
        raise ValueError(f"unknown column {unknown[0]!r} in the header at line {line} "
                         f"(allowed: {', '.join(COLUMNS)}){numeric}")
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        raise ValueError(f"column {dup[0]!r} appears twice in the header")
    return header


def _rows(kept, header) -> np.ndarray:
    """``kept`` lines ``(number, text)`` parsed row by row (CSV quoting allowed)."""
    out = []
    for number, text in kept:
        row = next(csv.reader([text]), [])
        if len(row) != len(header):
            raise ValueError(f"line {number} has {len(row)} values, the header names "
                             f"{len(header)} ({','.join(header)})")
        values = _numbers(row)
        if values is None:
            raise ValueError(f"line {number} is not numbers: {text.strip()[:80]!r}")
        out.append(values)
    return np.array(out, dtype=np.float64).reshape(-1, len(header))


def _numbers(row):
    try:
        return [float(c) for c in row]
    except ValueError:
        return None


def load(path, *, text=None, data=None) -> Profile:
    """Read a profile file (``text``/``data``: its contents already read, e.g. a package
    resource; else ``path`` is opened, a CSV read a chunk of rows at a time). At most
    ``MAX_ROWS`` rows; ``ValueError`` names the file and what is wrong."""
    name = os.fspath(path) if isinstance(path, (str, os.PathLike)) else str(path)
    try:
        if name.endswith(".npz"):
            with _opened(path, None, data, "rb") as fh:
                columns = _read_npz(fh, name)
        else:
            if text is not None:
                text = text[1:] if text.startswith("\ufeff") else text
                fh = io.StringIO(text, newline="")
            elif data is not None:
                fh = io.TextIOWrapper(io.BytesIO(data), encoding="utf-8-sig", newline="")
            else:
                fh = io.TextIOWrapper(_opened(path, None, None, "rb"), encoding="utf-8-sig",
                                      newline="")
            with fh:
                columns = _read_csv(fh)
    except UnicodeDecodeError as exc:
        raise ValueError(f"{name}: not UTF-8 text (byte {exc.object[exc.start:exc.start + 1]!r} "
                         f"cannot be decoded); save it as UTF-8 CSV") from None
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
