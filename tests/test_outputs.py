"""sphsw run/plot/view outputs: checked before the run, written whole (readable like PNGs),
interrupts, progress without changing the bits, refused absurd runs, frames over the run,
quiet Taichi."""
import io
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from processes import default_signals

from sphsw_ti import cases
from sphsw_ti.cli import commands as cli
from sphsw_ti.viz import render
from sphsw_ti.io import results, runner
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = {**os.environ, "PYTHONPATH": ROOT}


def sphsw(*args, cwd=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "sphsw_ti.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=ENV, timeout=timeout)


def one_line(err):
    return err.startswith("sphsw: ") and err.count("\n") == 1 and "Traceback" not in err


def fake_results(name="demo"):
    x = np.linspace(0.0, 1.0, 5)
    snap = {"x": x, "Z": 0 * x, "h": 1 + x, "hu": 0 * x, "t": 1.0, "steps": 3}
    return {"case": name, "n": 5, "steps": 3, "wall_time_s": 0.0, "mass_drift": 0.0,
            "errors": [], "snapshots": [snap], "options": {}, "backend": "x64"}


# ---------------------------------------------------------------- D: modes, both targets
@pytest.mark.parametrize("mask", [0o022, 0o002, 0o077, 0o027])
def test_results_get_the_umask_mode_like_any_file(tmp_path, mask):
    old = os.umask(mask)
    try:
        npz, js = results.save_results(fake_results(), tmp_path / "out")
        plain = tmp_path / "plain.txt"
        plain.write_text("x")
    finally:
        os.umask(old)
    want = plain.stat().st_mode & 0o777
    assert want == 0o666 & ~mask
    assert npz.stat().st_mode & 0o777 == want and js.stat().st_mode & 0o777 == want


@pytest.mark.parametrize("blocked", ["demo.json", "demo.npz"])
def test_a_folder_in_place_of_either_result_writes_nothing(tmp_path, blocked):
    (tmp_path / blocked).mkdir()
    with pytest.raises(results.OutputError, match=blocked):
        results.save_results(fake_results(), tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [blocked]


def _file(t, *below):
    (t / "file").write_text("x")
    return t.joinpath("file", *below)


def _json_folder(t):
    (t / "o" / "stoker.json").mkdir(parents=True)
    return t / "o"


@pytest.mark.parametrize("make, pattern", [
    (_file, "is a file, not a folder"),
    (lambda t: _file(t, "sub"), "is a file, not a folder"),
    (_json_folder, "stoker.json is a folder"),
])
def test_bad_out_is_reported_before_running(tmp_path, monkeypatch, capsys, make, pattern):
    out = make(tmp_path)
    monkeypatch.setattr(runner, "run_case", lambda *a, **k: pytest.fail("ran before checking --out"))
    assert cli.main(["run", "stoker", "--n", "50", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert one_line(err) and pattern in err
    assert not (tmp_path / "o" / "stoker.npz").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_unwritable_out_is_reported_before_running(tmp_path, monkeypatch, capsys):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    monkeypatch.setattr(runner, "run_case", lambda *a, **k: pytest.fail("ran"))
    assert cli.main(["run", "stoker", "--n", "50", "--out", str(locked / "x")]) == 2
    assert "cannot write" in capsys.readouterr().err


# ---------------------------------------------------------------- B/D: interrupts
@pytest.mark.heavy
def test_interrupted_frames_leave_nothing(tmp_path, monkeypatch, capsys):
    calls = []
    real = render.Renderer.save

    def save(self, path, huds=None):
        calls.append(path)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(self, path, huds)

    monkeypatch.setattr(render.Renderer, "save", save)
    out = tmp_path / "out"
    assert cli.main(["run", "stoker", "--n", "60", "--t-end", "0.5", "--frames", "5",
                     "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert err.splitlines()[-1] == "sphsw: interrupted" and "Traceback" not in err
    assert len(calls) == 3 and not out.exists()
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    calls.clear()
    assert cli.main(["run", "stoker", "--n", "60", "--t-end", "0.5", "--frames", "5",
                     "--out", str(out)]) == 130
    assert [p.name for p in out.iterdir()] == ["keep.txt"]      # no frames, no hidden folder


@pytest.mark.heavy
@pytest.mark.subprocess
def test_ctrl_c_prints_one_line_and_exit_130(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "sphsw_ti.cli", "run", "stoker", "--n", "50000",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=ENV, cwd=tmp_path, preexec_fn=default_signals)
    time.sleep(6)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert stderr.splitlines()[-1] == "sphsw: interrupted" and "Traceback" not in stderr
    assert all(line.startswith("sphsw") or line.startswith("stoker:") for line in stderr.splitlines())
    assert not out.exists() and stdout == ""


# ---------------------------------------------------------------- C: inputs not dropped
def test_movie_without_frames_is_an_error(tmp_path, capsys):
    assert cli.main(["run", "stoker", "--movie", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert one_line(err) and "--movie needs --frames" in err and not any(tmp_path.iterdir())


def test_t_end_override_says_which_output_times_it_skips(tmp_path, capsys):
    assert cli.main(["run", "stoker", "--n", "50", "--t-end", "1.5", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "output times after t_end=1.5 skipped: 2, 3" in err


@pytest.fixture(scope="module")
def results_npz(tmp_path_factory):
    out = tmp_path_factory.mktemp("res")
    assert cli.main(["run", "stoker", "--n", "60", "--t-end", "1", "--out", str(out)]) == 0
    return out / "stoker.npz"


@pytest.mark.parametrize("given, expected", [("result", "result.png"), ("pic.svg", "pic.svg"),
                                             ("folder", "folder/stoker.png")])
def test_plot_prints_the_path_it_wrote(results_npz, tmp_path, capsys, given, expected):
    if given == "folder":
        (tmp_path / "folder").mkdir()
    capsys.readouterr()
    assert cli.main(["plot", str(results_npz), "--out", str(tmp_path / given)]) == 0
    written = capsys.readouterr().out.strip()
    assert written == f"wrote {tmp_path / expected}"
    assert (tmp_path / expected).is_file() and (tmp_path / expected).stat().st_size > 0
    assert not (tmp_path / "folder.png").exists()


@pytest.mark.parametrize("content", [b"", b"garbage", b"PK\x03\x04broken zip", None])
def test_plot_of_an_empty_or_corrupt_file_is_one_line(tmp_path, capsys, content):
    path = tmp_path / "r.npz"
    if content is None:
        np.save(tmp_path / "r.npy", np.zeros(3))
        path = tmp_path / "r.npy"
    else:
        path.write_bytes(content)
    assert cli.main(["plot", str(path)]) == 2
    err = capsys.readouterr().err
    assert one_line(err) and str(path) in err and "not a results .npz" in err


# ---------------------------------------------------------------- E: progress, refusals
class _Tty(io.StringIO):
    def isatty(self):
        return True


@pytest.mark.heavy
@pytest.mark.parametrize("name, t_end", [("stoker", 1.0), ("thacker", 0.5), ("ritter", 0.5),
                                         ("bump_transcritical_shock", 2.0)])
def test_progress_rounds_keep_the_bits(name, t_end):
    """Property: running in rounds of a few steps with progress reports gives the very bits
    (and step counts) of plain ``sim.run`` at every output time."""
    case = cases.load(cases.find(name))
    _, times, _ = runner.output_times(case, t_end)
    plain, rounds = case.simulation(80), case.simulation(80)
    stream = io.StringIO()
    progress = runner.Progress(t_end, stream=stream, tty=False, delay=0.0, plain_interval=0.0)
    for t in times:
        plain.run(t)
        runner.advance(rounds, t, progress, round_s=1e-9, chunk=3)     # rounds of 1-3 steps
        a, b = plain.state(), rounds.state()
        assert a["steps"] == b["steps"] and a["t"] == b["t"]
        assert np.array_equal(a["h"], b["h"]) and np.array_equal(a["hu"], b["hu"])
    lines = stream.getvalue().splitlines()
    assert len(lines) >= plain.state()["steps"] // 3 and all("\r" not in ln and "\x1b" not in ln for ln in lines)
    assert "left" in lines[0] and "%" in lines[0]


def test_progress_on_a_terminal_rewrites_one_line():
    tty = _Tty()
    p = runner.Progress(10.0, label="x", stream=tty, delay=0.0, interval=0.0)
    p.update(2.5, 100)
    p.update(5.0, 200)
    p.close()
    text = tty.getvalue()
    assert text.count("\r") == 3 and "\n" not in text and "50%" in text and "left" in text


@pytest.mark.parametrize("argv, pattern", [
    (["--t-end", "1e300"], "particle-steps; the limit is 1e+11"),
    (["--t-end", "1e9"], "lower --t-end or --n, or pass --force"),
    (["--frames", "20000"], "--frames 20000 is over the limit of 10000"),
])
def test_absurd_runs_are_refused_before_starting(tmp_path, capsys, monkeypatch, argv, pattern):
    monkeypatch.setattr(runner, "run_case", lambda *a, **k: pytest.fail("started"))
    assert cli.main(["run", "stoker", "--n", "100", *argv, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert one_line(err) and pattern in err and not (tmp_path / "o").exists()


def test_step_estimate_matches_the_run_and_force_passes():
    case = cases.load(cases.find("stoker"))
    sim = case.simulation(200)
    guess = runner.check_budget(sim, 3.0)
    sim.run(3.0)
    assert 0.7 < guess / sim.state()["steps"] < 1.3
    assert runner.check_budget(case.simulation(100), 1e300, force=True) > 1e290


# ---------------------------------------------------------------- F: frames, quiet Taichi
def test_view_offscreen_frames_span_the_run(tmp_path, monkeypatch, capsys):
    seen = []
    real = render.hud_lines

    def spy(sim, renderer):
        seen.append(sim.t)
        return real(sim, renderer)

    monkeypatch.setattr(render, "hud_lines", spy)
    assert cli.main(["view", "stoker", "--n", "60", "--offscreen", str(tmp_path), "--frames", "5"]) == 0
    assert seen == runner.frame_times(3.0, 5) == [0.0, 0.75, 1.5, 2.25, 3.0]
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"stoker_{k:04d}.png" for k in range(5)]
    assert "(t = 0 .. 3)" in capsys.readouterr().out


@pytest.mark.heavy
@pytest.mark.subprocess
@pytest.mark.xfail(strict=True, reason=(
    "issue 22 finding: with the auto default an f32 run's --verbose output holds Taichi's "
    "'may lose precision: f32 <- f64' warnings from the moving balance's and the auto "
    "balance's float literals (MovingBalance._depth, _carry, _momentum, steady_pair; "
    "AutoBalance.slopes_of, _critical, _hydrostatic): to be fixed, then this xfail goes"))
def test_taichi_is_quiet_unless_verbose(tmp_path):
    case = tmp_path / "f32.toml"
    case.write_text('description = "x"\nproblem = "dam_break"\nn = 50\nt_end = 0.2\n'
                    '[solver]\ndtype = "f32"\n')
    # discharge in, height out over the bump, order 2: its kernel holds the flat dam break's
    # pair terms (plus the bed's) and the open-boundary ghosts (boundary.open_ghost,
    # continue_ghost); one loud compile of it costs less than a second run
    bump = tmp_path / "f32_open.toml"
    bump.write_text('description = "x"\nproblem = "bump_flow"\nn = 50\nt_end = 0.2\n'
                    '[solver]\ndtype = "f32"\norder = 2\n')
    env = {**ENV, "TI_OFFLINE_CACHE": "0"}       # compile afresh: warnings come at compile time

    def run(*args):
        return subprocess.run([sys.executable, "-m", "sphsw_ti.cli", *args], capture_output=True,
                              text=True, env=env, timeout=300)

    loud = run("--verbose", "run", str(bump), "--out", str(tmp_path / "v"))
    assert loud.returncode == 0, loud.stderr
    # f32 compiles without "lose precision" warnings since its literals are typed (issue 13)
    assert "[Taichi] version" in loud.stdout and "lose precision" not in loud.stderr
    quiet = run("run", str(case), "--out", str(tmp_path / "q"))
    assert quiet.returncode == 0, quiet.stderr
    assert "[Taichi]" not in quiet.stdout + quiet.stderr
    assert "lose precision" not in quiet.stderr and "TaichiWarning" not in quiet.stderr
    assert quiet.stdout.startswith("f32: n=50")


def test_ggui_frames_have_tick_values_and_a_legend():
    sim = cases.load(cases.find("stoker")).simulation(60)
    r = render.Renderer(sim, backend="matplotlib")
    panel = r.panels[0]
    segs = panel.label_segments(r.res)
    assert len(segs) > 40 and len(segs) % 2 == 0
    ax0, ay0 = panel.area[:2]
    assert (segs[:, 1] < ay0).any() and (segs[:, 0] < ax0).any()   # below and left of the plot
    assert len(render._stroke_text("-1.5e+3", 0, 0, 0.02, r.res)) > 0
    img = r.image()
    ax = r._axes[0]
    assert ax.get_xlabel() == "x [m]" and "elevation" in ax.get_ylabel()
    assert any("water" in t.get_text() and "ground" in t.get_text() for t in r._texts)
    assert img.shape == (540, 960, 3)
