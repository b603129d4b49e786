"""Results files of a run, written whole or not at all: ``<case>.npz`` (the state at the
output times), ``<case>.json`` (what ran and what it measured), ``<case>_gauges.csv``, and PNG
frames staged in a hidden folder until the run ends."""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..run.callbacks import write_gauge_csv


class OutputError(ValueError):
    """An output target that cannot be written; the message names it."""


def umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: Path, write):
    """Write through a temporary file in the same folder, then rename: whole or not at all.
    The file gets the mode a plain ``open`` would give (0666 less the umask), not mkstemp's 0600."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def result_paths(out_dir, name) -> tuple[Path, Path]:
    out = Path(out_dir)
    return out / f"{name}.npz", out / f"{name}.json"


def gauges_path(out_dir, name) -> Path:
    return Path(out_dir) / f"{name}_gauges.csv"


def check_output_dir(out_dir, targets=(), *, option="--out"):
    """Before a run: ``out_dir`` must be a folder (or creatable: its nearest existing parent a
    writable folder) and none of ``targets`` (file names in it) an existing folder. Creates
    nothing; raises ``OutputError`` naming the path."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputError(f"{option} {out}: is a file, not a folder")
    probe = out
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe != out and not probe.is_dir():
        raise OutputError(f"{option} {out}: {probe} is a file, not a folder")
    try:
        fd, tmp = tempfile.mkstemp(dir=probe, prefix=".sphsw-probe-")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise OutputError(f"{option} {out}: cannot write in {probe} ({exc.strerror or exc})") from None
    for name in targets:
        target = out / name
        if target.is_dir():
            raise OutputError(f"{option} {out}: {target} is a folder; the results file cannot replace it")


def save_results(results: dict, out_dir, *, case_path=None) -> tuple[Path, Path]:
    """``<case>.npz`` (x, Z, times, h and hu per output time, the case name and, if given, the
    case file's path for ``sphsw plot``) and ``<case>.json`` (figures). Both targets are checked
    before either is written."""
    out = Path(out_dir)
    npz_path, json_path = result_paths(out, results["case"])
    check_output_dir(out, (npz_path.name, json_path.name))
    out.mkdir(parents=True, exist_ok=True)
    snaps = results["snapshots"]
    try:
        source = "" if case_path is None else str(Path(os.fspath(case_path)).resolve())
    except TypeError:      # a package resource that is not a file path
        source = str(case_path)

    gauges = results.get("gauges")
    extra = {} if gauges is None else {f"gauge_{k}": v for k, v in gauges.items()}
    if gauges is not None:
        check_output_dir(out, (gauges_path(out, results["case"]).name,))

    def write_npz(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, x=snaps[0]["x"], Z=snaps[0]["Z"], times=np.array([s["t"] for s in snaps]),
                     h=np.stack([s["h"] for s in snaps]), hu=np.stack([s["hu"] for s in snaps]),
                     case=np.array(results["case"]), case_path=np.array(source), **extra)

    summary = {k: v for k, v in results.items() if k not in ("snapshots", "gauges")}
    if gauges is not None:
        summary["gauges"] = {"x": [float(v) for v in gauges["x"]], "records": int(len(gauges["t"])),
                             "csv": gauges_path(out, results["case"]).name}

    def write_json(tmp):
        with open(tmp, "w") as fh:
            json.dump(summary, fh, indent=2, default=str)

    atomic_write(npz_path, write_npz)
    atomic_write(json_path, write_json)
    if gauges is not None:
        atomic_write(gauges_path(out, results["case"]), lambda tmp: write_gauge_csv(gauges, tmp))
    return npz_path, json_path


class StagedFrames:
    """PNG frames written into a hidden temporary folder inside ``out_dir`` and moved to
    ``out_dir/<prefix>_0000.png``... by ``commit``; ``discard`` (or an exception inside
    ``with``) removes them, so an interrupted run leaves no partial frame set."""

    def __init__(self, out_dir, prefix):
        self.out, self.prefix = Path(out_dir), prefix
        self.tmp = None
        self.paths = []

    def folder(self) -> Path:
        """The hidden temporary folder (made on first use, with ``out_dir``)."""
        if self.tmp is None:
            self.out.mkdir(parents=True, exist_ok=True)
            self.tmp = Path(tempfile.mkdtemp(dir=self.out, prefix=f".{self.prefix}_frames."))
        return self.tmp

    def path(self, k) -> Path:
        p = self.folder() / f"{self.prefix}_{k:04d}.png"
        self.paths.append(p)
        return p

    def final(self, p) -> Path:
        return self.out / Path(p).name

    def commit(self) -> list:
        mode = 0o666 & ~umask()
        done = []
        for p in self.paths:
            os.chmod(p, mode)
            os.replace(p, self.final(p))
            done.append(self.final(p))
        self.discard()
        return done

    def discard(self):
        if self.tmp is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.discard()
        return False


@contextmanager
def no_interrupt():
    """Defer Ctrl-C while the outputs are moved into place (milliseconds), so they land whole."""
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:            # not the main thread: nothing to defer
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
