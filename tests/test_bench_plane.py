"""The bench in the plane (``bench/plane.py``): rows, errors against a 4x-finer reference, the
time to accuracy, and the path without pyclaw. Tiny lattices and short times: the plumbing,
not the figures (those are ``sphsw bench --problems dam_break_2d leveque_2d``'s)."""
import math
import sys
from dataclasses import replace

import numpy as np
import pytest

from sphsw_ti.bench import driver, plane
from sphsw_ti.bench.peer import peer_available

ORIGINAL_SETUP = plane.setup


def _claw():
    return peer_available()[0]


@pytest.fixture
def short(monkeypatch):
    """The problems to t = 0.1: a third of the dam break's time."""
    monkeypatch.setattr(plane, "setup", lambda p: replace(ORIGINAL_SETUP(p), t_end=0.1))


def _by(rows, solver, variant):
    return sorted((r for r in rows if r["solver"] == solver and r["variant"] == variant),
                  key=lambda r: r["n"])


def test_block_mean_is_the_mean_of_each_cells_fine_cells_and_errors_vanish_on_the_reference():
    fine = np.arange(8 * 4, dtype=float).reshape(8, 4)
    coarse = plane.block_mean(fine, (4, 2))
    assert coarse[0, 0] == pytest.approx(fine[:2, :2].mean())
    assert coarse[3, 1] == pytest.approx(fine[6:, 2:].mean())
    # a linear field: the means of the 4 x 4 fine cells are its values at the coarse centres
    x = (np.arange(64) + 0.5) / 64
    X, Y = np.meshgrid(x, x[:32], indexing="ij")
    xc = (np.arange(16) + 0.5) / 16
    Xc, Yc = np.meshgrid(xc, xc[:8], indexing="ij")
    assert np.allclose(plane.block_mean(2 * X - 3 * Y, (16, 8)), 2 * Xc - 3 * Yc, atol=1e-13)
    with pytest.raises(ValueError, match="same whole multiple"):
        plane.block_mean(fine, (3, 2))
    # LeVeque's error is relative to the reference's perturbation: twice the pulse -> 1
    Z = np.zeros((8, 4))
    ref = {"h": 1.0 + 0.01 * (fine > 20), "Z": Z}
    err = plane.errors("leveque_2d", 1.0 + 0.02 * (fine > 20), Z, ref)
    assert err["error"] == pytest.approx(1.0) and err["L1"] == pytest.approx(0.01 * 11 / 32)


def test_lattices_keep_the_problems_ratio_and_bad_names_and_sizes_are_refused():
    assert plane.lattice("dam_break_2d", 50) == (50, 50)
    assert plane.lattice("leveque_2d", 50) == (100, 50)
    with pytest.raises(ValueError, match="n must be an integer >= 4"):
        plane.lattice("leveque_2d", 3)
    with pytest.raises(ValueError, match="plane problem must be one of"):
        plane.setup("dam_break_3d")
    with pytest.raises(ValueError, match="variant must be one of .*hancock"):
        plane.sphsw_simulation("dam_break_2d", (8, 8), "muscl")
    with pytest.raises(ValueError, match="problem must be one of .*dam_break_2d"):
        driver.run_bench("/nonexistent/never", problems=["dam_break"], throughput=False)


@pytest.mark.heavy
@pytest.mark.skipif(not _claw(), reason="pyclaw not installed")
def test_plane_bench_sets_sphsw_beside_pyclaw_against_a_4x_finer_reference(tmp_path, short):
    res = plane.run(["dam_break_2d"], sizes=[16, 32], repeats=1, log_dir=tmp_path)
    rows = res["rows"]
    for solver, variant in (("sphsw_ti", plane.SPHSW_VARIANT), ("sphsw_ti", "hancock"),
                            ("pyclaw", plane.PYCLAW_VARIANT)):
        curve = _by(rows, solver, variant)
        assert [r["n"] for r in curve] == [16, 32] and all(r["status"] == "ok" for r in curve)
        errors = [r["error"] for r in curve]
        assert all(math.isfinite(e) and e > 0 for e in errors) and errors[1] < errors[0], curve
        assert all(r["error"] == r["L1"] for r in curve)            # the dam break: L1(h)
        assert all(math.isfinite(r["error_self"]) for r in curve)   # the second reference ran
        assert all(r["warm_s"] > 0 and r["steps"] > 0 for r in curve)
        assert all(r["reference"] == "pyclaw order=2 sw_aug_2D 128x128" for r in curve)
    refs = {r["solver"]: r for r in rows if r["variant"] == "reference"}
    assert set(refs) == {"sphsw_ti", "pyclaw"}
    assert all(r["n"] == 4 * 32 and r["lattice"] == "128x128" for r in refs.values())
    assert 0 < refs["sphsw_ti"]["error"] < _by(rows, "sphsw_ti", "default")[-1]["error"]
    # time to accuracy: pyclaw reaches its own error at the middle size in its own time there
    acc = {r["variant"]: r for r in res["accuracy"]}
    assert set(acc) == {plane.SPHSW_VARIANT, "hancock", plane.PYCLAW_VARIANT}
    middle = _by(rows, "pyclaw", plane.PYCLAW_VARIANT)[1]
    peer = acc[plane.PYCLAW_VARIANT]
    assert peer["target"] == middle["error"]
    assert peer["time_s"] == pytest.approx(middle["warm_s"])
    assert peer["ratio_to_pyclaw2"] == 1.0
    for variant in (plane.SPHSW_VARIANT, "hancock"):
        assert acc[variant]["time_s"] > 0 and "target: pyclaw at n=32" in acc[variant]["error"]
    # the Hancock rows are runs with its integrator: half the default's steps at the same CFL
    for default, hancock in zip(_by(rows, "sphsw_ti", plane.SPHSW_VARIANT),
                                _by(rows, "sphsw_ti", "hancock")):
        assert hancock["steps"] < 0.75 * default["steps"], (default, hancock)
    assert all("final" not in r for r in rows)


@pytest.mark.heavy
def test_without_pyclaw_the_plane_rows_are_sphsw_against_its_own_4x_run(tmp_path, monkeypatch,
                                                                         short):
    monkeypatch.setitem(sys.modules, "clawpack", None)     # import clawpack -> ImportError
    result = driver.run_bench(tmp_path, problems=["dam_break_2d"], plane_sizes=[16, 32], repeats=1,
                              throughput=False, skips=False, echo=None, progress=False)
    rows = result["plane"]
    assert {r["solver"] for r in rows} == {"sphsw_ti"}
    curve = _by(rows, "sphsw_ti", plane.SPHSW_VARIANT)
    assert [r["n"] for r in curve] == [16, 32] and curve[1]["error"] < curve[0]["error"]
    assert all(r["reference"] == "sphsw_ti default 128x128" for r in rows)
    assert [r["lattice"] for r in rows if r["variant"] == "reference"] == ["128x128"]
    assert any("pyclaw missing" in n for n in result["notes"])
    header = (tmp_path / "plane.csv").read_text().splitlines()[0].split(",")
    assert header == plane.COLUMNS
    acc = [r for r in result["accuracy"] if r["problem"] == "dam_break_2d"]
    assert sorted(r["variant"] for r in acc) == sorted(plane.SPHSW_VARIANTS)
    assert all("target: sphsw_ti at n=32" in r["error"] for r in acc)
    assert all(math.isnan(r["ratio_to_pyclaw2"]) for r in acc)
    assert "the plane (2D)" in driver.summary(result)


@pytest.mark.heavy
@pytest.mark.skipif(not _claw(), reason="pyclaw not installed")
def test_quick_plane_bench_on_leveque_measures_the_perturbation(tmp_path, short):
    rows = plane.run(["leveque_2d"], quick=True, repeats=1, log_dir=tmp_path)["rows"]
    curve = _by(rows, "sphsw_ti", plane.SPHSW_VARIANT)
    assert [r["lattice"] for r in curve] == ["16x8", "32x16"]
    for r in curve + _by(rows, "pyclaw", plane.PYCLAW_VARIANT):
        assert 0.0 < r["L1"] < r["error"], r      # relative to a pulse of 0.01: far above L1(H)
