"""Issue 25's reproducers, each through the ``sphsw`` command as a user types it: inputs that
would eat the machine are refused before anything is built (one line, exit 2, low peak RSS),
a terminated run leaves nothing behind, a rerun replaces the previous frames."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from processes import default_signals

from sphsw_ti.cli import commands as cli
from sphsw_ti.io import budget

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = {**os.environ, "PYTHONPATH": ROOT}
MAX_RSS_MB = 1024          # issue 25: every refused reproducer peaks under 1 GB


# The child's peak RSS is read by a small launcher: a process forked from pytest itself would
# inherit pytest's RSS as its starting high-water mark (Linux keeps it across exec).
LAUNCHER = """
import os, signal, sys
pid = os.fork()
if pid == 0:
    os.execv(sys.executable, [sys.executable, "-m", "sphsw_ti.cli", *sys.argv[2:]])
for s in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
    signal.signal(s, lambda num, frame: os.kill(pid, num))
_, status, usage = os.wait4(pid, 0)
with open(sys.argv[1], "w") as f:
    f.write(str(usage.ru_maxrss))
code = os.waitstatus_to_exitcode(status)
sys.exit(code if code >= 0 else 128 - code)
"""


def measured(args, tmp_path, *, timeout=300, signal_when=None, sig=signal.SIGINT, env=None):
    """Run ``sphsw args`` in ``tmp_path``: ``(returncode, stdout, stderr, peak RSS in MB,
    wall seconds)``; ``signal_when``: send ``sig`` once this predicate of the folder holds."""
    out, err, rss = tmp_path / ".stdout", tmp_path / ".stderr", tmp_path / ".rss"
    with open(out, "w") as fo, open(err, "w") as fe:
        start = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-c", LAUNCHER, str(rss), *args], stdout=fo,
                                stderr=fe, cwd=tmp_path, env=env or ENV,
                                preexec_fn=default_signals)
        sent = False
        while proc.poll() is None:
            elapsed = time.perf_counter() - start
            if signal_when is not None and not sent and signal_when(tmp_path):
                proc.send_signal(sig)
                sent = True
            if elapsed > timeout:
                proc.kill()
                pytest.fail(f"sphsw {' '.join(args)} ran past {timeout} s")
            time.sleep(0.02)
    wall = time.perf_counter() - start
    text_out, text_err = out.read_text(), err.read_text()
    peak_mb = int(rss.read_text()) / 1024.0
    for path in (out, err, rss):
        path.unlink()
    return proc.returncode, text_out, text_err, peak_mb, wall


def one_line(err):
    return err.startswith("sphsw: ") and err.count("\n") == 1 and "Traceback" not in err


def leftovers(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*")) if folder.exists() else []


def write_case(folder, name, text):
    path = folder / f"{name}.toml"
    path.write_text('description = "issue 25"\nproblem = "dam_break"\n' + text)
    return f"./{name}.toml"


# ------------------------------------------------------------------ inputs that eat the machine
@pytest.mark.parametrize("args, text", [
    (["sweep", "stoker", "--param", "h_left=1.5:2.5:1000000000"],
     "the grid has 1000000000 points; the limit is 1000000 members"),
    (["sweep", "stoker", "--param", "h_left=1.5:2.5:1000", "--param", "cfl=0.1:0.9:100000"],
     "the grid has 1000 x 100000 = 100000000 points; the limit is 1000000 members"),
    (["sweep", "stoker", "--param", "h_left=1.5:2.5:100000"],
     "a sweep of 100000 members at n=400 with 3 output times needs about 6.81 GB of memory; "
     "the limit is 4 GB"),
    (["sweep", "stoker", "--param", "h_left=1.5:2.5"],
     "give a count k (h_left=1.5:2.5:k) or use --samples K"),
    (["sweep", "stoker", "--param", "h_left=1,2", "--seed", "-1"],
     "argument --seed: must be >= 0, got -1"),
    (["run", "stoker", "--frames", "100000000", "--t-end", "0.01"],
     "--frames 100000000 is over the limit of 10000 frames; pass --force to write up to 1000000"),
    (["run", "stoker", "--frames", "100000000", "--t-end", "0.01", "--force"],
     "--frames 100000000 is over the limit of 1000000 frames (with --force)"),
    (["run", "huge", "n = 1000000000\nt_end = 1.0\n"], "n must be in [6, 2e8]"),
    (["run", "big", "n = 30000000\nt_end = 1.0\n"],
     "n=30000000 with 1 output time needs about 6.72 GB of memory; the limit is 4 GB"),
    (["run", "stoker", "--n", "200000000"], "n=200000000 with 3 output times needs about 64 GB of memory, more than the"),
    (["run", "gauged", "n = 400\nt_end = 3.0\n[gauges]\nx = [10.0, 20.0]\nevery = 1e-9\n"],
     "[gauges] every gives about 3e+09 records x 2 gauges = 6e+09 samples; the limit is 1e+06"),
])
@pytest.mark.subprocess
def test_absurd_sizes_are_refused_at_once_in_one_line(tmp_path, args, text):
    if args[1] in ("huge", "big", "gauged"):
        args = [args[0], write_case(tmp_path, args[1], args[2])]
    if "64 GB" in text and budget.available_memory() > 64e9:
        pytest.skip("this machine has the memory for n = 2e8")
    rc, out, err, rss, wall = measured([*args, "--out", "o"], tmp_path)
    assert rc == 2 and one_line(err) and text in err, err
    assert rss < 300 and wall < 60, (rss, wall)         # before: 23.6 GB, 4.8 GB after 14 s
    assert not (tmp_path / "o").exists() and out == ""


@pytest.mark.heavy
@pytest.mark.subprocess
def test_the_memory_estimate_bounds_a_measured_run(tmp_path):
    """``budget.run_bytes`` against the peak RSS of a real run at n = 1e6 (less the RSS at
    n = 1000): above it, and within 1.6 times of it."""
    peaks = {}
    for n in (1000, 1_000_000):
        case = write_case(tmp_path, f"m{n}", f"n = {n}\nt_end = 0.0004\n"
                                             "output_times = [0.0002, 0.0004]\n")
        rc, _, err, rss, _ = measured(["run", case, "--out", "o", "--no-progress"], tmp_path)
        assert rc == 0, err
        peaks[n] = rss * 1024 * 1024
    used = peaks[1_000_000] - peaks[1000]
    estimate = budget.run_bytes(1_000_000 - 1000, 2)
    assert used < estimate < 1.6 * used, (used, estimate)


# ------------------------------------------------------------------ leftovers
def frames_begun(folder):
    """The run is past compiling: its temporary frames folder holds a frame."""
    return any(folder.glob("o/.stoker_frames*/*.png"))


@pytest.mark.subprocess
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_a_terminated_run_with_frames_leaves_nothing(tmp_path, sig):
    """SIGTERM (before: ``out/.stoker_frames.*/`` left), SIGINT and SIGHUP during a run that
    writes frames: exit 128 + signal (130 for Ctrl-C), one line, no folder, no frame."""
    rc, out, err, _, _ = measured(["run", "stoker", "--n", "20000", "--frames", "20",
                                   "--no-progress", "--out", "o"], tmp_path,
                                  signal_when=frames_begun, sig=sig)
    assert rc == 128 + sig, err
    assert err.splitlines()[-1] in ("sphsw: interrupted", f"sphsw: terminated ({sig.name})")
    assert "Traceback" not in err and out == ""
    assert leftovers(tmp_path) == []


@pytest.mark.heavy
def test_a_rerun_replaces_the_frames_and_movies_of_the_case(tmp_path, capsys):
    out = tmp_path / "o"
    (tmp_path / "o").mkdir()
    (out / "stoker_notes.txt").write_text("mine")
    (out / "other_0003.png").write_bytes(b"another case's frame")
    for k, movie in ((5, ["--movie"]), (2, [])):
        assert cli.main(["run", "stoker", "--n", "60", "--t-end", "0.5", "--frames", str(k),
                         "--out", str(out), "--no-progress", *movie]) == 0
    capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == [
        "other_0003.png", "stoker.json", "stoker.npz", "stoker_0000.png", "stoker_0001.png",
        "stoker_notes.txt"]
