"""Result plots and the CLI around frames: sphsw plot, sphsw run --frames, sphsw view offscreen."""
import contextlib

import numpy as np
import pytest

import sphsw_ti
from sphsw_ti.cli import commands as cli
from sphsw_ti.viz import plots
sphsw_ti.init("cpu")


@pytest.fixture(scope="module")
def stoker_run(tmp_path_factory):
    """``sphsw run stoker --n 100 --t-end 1 --frames 4``: results, frames and a GIF."""
    out = tmp_path_factory.mktemp("run")
    code = cli.main(["run", "stoker", "--n", "100", "--t-end", "1", "--out", str(out),
                     "--frames", "4", "--movie"])
    assert code == 0
    return out


def test_run_frames_are_evenly_spaced_and_assembled(stoker_run):
    from PIL import Image
    frames = sorted(stoker_run.glob("stoker_*.png"))
    assert [f.name for f in frames] == [f"stoker_{k:04d}.png" for k in range(4)]
    with Image.open(frames[0]) as im:
        assert im.size == (960, 540)
    from sphsw_ti.viz import animate
    assert animate.frame_count(stoker_run / "stoker.gif") == 4
    with np.load(stoker_run / "stoker.npz") as data:
        assert str(data["case"]) == "stoker" and str(data["case_path"]).endswith("stoker.toml")
        assert data["times"][-1] == 1.0


def test_plot_with_the_exact_solution(stoker_run, capsys):
    res = plots.load_results(stoker_run / "stoker.npz")
    assert plots.exact_solution(res) is not None
    out = stoker_run / "plot.png"
    assert cli.main(["plot", str(stoker_run / "stoker.npz"), "--times", "1", "--out", str(out)]) == 0
    from matplotlib.image import imread
    img = imread(out)
    assert img.shape[:2] == (880, 800)                 # four panels of 2.2 in at 100 dpi
    assert img[:, :, :3].std() > 0.05


def test_plot_without_an_exact_solution_has_three_panels(stoker_run, tmp_path):
    with np.load(stoker_run / "stoker.npz") as data:
        arrays = {k: data[k] for k in ("x", "Z", "times", "h", "hu")}
    np.savez(tmp_path / "mystery.npz", **arrays)       # an old file: no case name stored
    out = plots.plot_results(tmp_path / "mystery.npz")
    from matplotlib.image import imread
    assert out == tmp_path / "mystery.png" and imread(out).shape[0] == 660


def test_pick_times_and_velocity():
    notes = []
    assert plots.pick_times([0.0, 1.0, 2.0], [0.9, 2.0], notes=notes) == [1, 2]
    assert notes == ["--times 0.9 plotted as the stored t = 1"]
    with pytest.raises(ValueError, match=r"--times 2.2 is outside the stored times \[0, 2\]"):
        plots.pick_times([0.0, 1.0, 2.0], [0.9, 2.2])
    assert len(plots.pick_times(np.arange(20.0))) == 6
    u = plots.velocity(np.array([0.0, 2.0]), np.array([1.0, 1.0]))
    assert np.isnan(u[0]) and u[1] == 0.5


@pytest.mark.parametrize("argv", [["plot", "missing.npz"], ["view", "no_such_case"],
                                  ["run", "stoker", "--frames", "0"]])
def test_cli_errors_are_one_line_exit_2(argv, capsys, tmp_path):
    with pytest.raises(SystemExit) if "--frames" in argv else contextlib.nullcontext():
        assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("sphsw: ") and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.heavy
def test_view_offscreen_and_bench(tmp_path, capsys):
    assert cli.main(["view", "stoker", "--n", "100", "--offscreen", str(tmp_path), "--frames", "3"]) == 0
    assert len(list(tmp_path.glob("stoker_*.png"))) == 3
    assert cli.main(["view", "stoker", "--n", "100", "--bench", "5", "--steps-per-frame", "2"]) == 0
    assert "frames/s at 2 steps/frame" in capsys.readouterr().out

