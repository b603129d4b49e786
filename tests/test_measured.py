"""Measured topography from a file, gauges, case-level boundary tables and the river case."""
import json

import numpy as np
import pytest

from sphsw_ti import cases
from sphsw_ti.io import profiles as measured
from sphsw_ti.io import results, runner
from sphsw_ti.runtime.pool import POOL

BASE = '''description = "a measured channel"
problem = "open_channel"
domain = [0.0, 100.0]
n = 50
t_end = 5.0
bc = [{discharge = "q.csv"}, {height = 1.0}]
[topography]
file = "bed.csv"
[gauges]
x = [10.0, 50.0, 90.0]
'''


def _write(tmp_path, bed="x,Z,H,hu\n0,0.2,1.0,0.5\n50,0.1,1.0,0.5\n100,0.0,1.0,0.5\n",
           q="t,q\n0,0.5\n5,1.0\n", text=BASE):
    (tmp_path / "bed.csv").write_text(bed)
    (tmp_path / "q.csv").write_text(q)
    path = tmp_path / "c.toml"
    path.write_text(text)
    return path


def test_a_measured_bed_is_sampled_linearly_at_the_particles_for_random_profiles(tmp_path):
    for seed in range(5):
        rng = np.random.default_rng(seed)
        xs = np.r_[0.0, np.sort(rng.uniform(0, 100, 20)), 100.0]
        Z = rng.uniform(0, 0.5, xs.size)
        rows = "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(xs, Z))
        prof = measured.load(tmp_path / "b.csv", text="x,Z\n" + rows + "\n")
        x = np.linspace(0.5, 99.5, 100)
        assert np.array_equal(prof.topography(x), np.interp(x, xs, Z))
        np.savez(tmp_path / "b.npz", x=xs, Z=Z, h=1.0 - Z)
        prof2 = measured.load(str(tmp_path / "b.npz"))
        assert np.array_equal(prof2.h0(x), np.maximum(np.interp(x, xs, 1.0 - Z), 0))


@pytest.mark.heavy
def test_a_case_reads_its_bed_and_hydrograph_and_records_gauges(tmp_path):
    case = cases.load(_write(tmp_path))
    sim = case.simulation()
    st = sim.state()
    assert np.allclose(st["Z"], np.interp(st["x"], [0, 50, 100], [0.2, 0.1, 0.0]))
    assert np.allclose(st["h"] + st["Z"], 1.0) and np.allclose(st["hu"], 0.5)
    res = runner.run_case(case, sim=sim)
    g = res["gauges"]
    assert g["h"].shape == (2, 3) and g["t"].tolist() == [0.0, 5.0]
    assert np.allclose(g["H"][-1], np.interp(g["x"], st["x"], sim.state()["h"] + sim.state()["Z"]))
    assert res["mass_balance"]["relative"] <= 1e-12 and res["boundary_flux"]["left"]["in"] > 0
    npz, js = results.save_results(res, tmp_path / "out")
    z = np.load(npz)
    assert z["gauge_H"].shape == (2, 3)
    rows = (tmp_path / "out" / "c_gauges.csv").read_text().splitlines()
    assert rows[0] == "gauge,x,t,h,hu,H" and len(rows) == 1 + 2 * 3
    summary = json.loads(js.read_text())
    assert summary["gauges"]["records"] == 2 and "residual" in summary["mass_balance"]


@pytest.mark.heavy
def test_gauges_every_k_steps_give_the_bits_of_one_run(tmp_path):
    text = BASE.replace('x = [10.0, 50.0, 90.0]\n', 'x = [10.0, 50.0, 90.0]\nevery_steps = 7\n')
    case = cases.load(_write(tmp_path, text=text))
    res = runner.run_case(case)
    plain = case.simulation().run(5.0)
    assert np.array_equal(res["snapshots"][-1]["h"], plain.state()["h"])
    assert len(res["gauges"]["t"]) == 2 + (res["steps"] - 1) // 7


@pytest.mark.parametrize("bed, q, extra, match", [
    ("x,Z\n10,0\n100,0\n", None, "", r"covers x in \[10, 100\].*domain \[0, 100\]"),
    ("x,Z\n0,0\n0,1\n100,0\n", None, "", "x must be strictly increasing"),
    ("x,Z,w\n0,0,1\n100,0,1\n", None, "", "unknown column 'w'"),
    ("x,Z\n0,0\n100,nan\n", None, "", "column Z must be finite"),
    (None, "t,q\n0,1\n0,2\n", "", "table times must be strictly increasing"),
    (None, "t,q\n0,1\n1,nan\n", "", r"discharge is not finite \(NaN or Inf\) at t=1"),
    (None, None, "[gauges]x=[500.0]", "duplicate|outside the domain"),
])
def test_bad_case_data_is_refused_naming_it(tmp_path, bed, q, extra, match):
    kw = {}
    if bed is not None:
        kw["bed"] = bed
    if q is not None:
        kw["q"] = q
    text = BASE if not extra else BASE.split("[gauges]")[0] + "[gauges]\nx = [500.0]\n"
    built = POOL.built
    with pytest.raises(cases.CaseError, match=match):
        cases.load(_write(tmp_path, text=text, **kw))
    assert POOL.built == built


def test_negative_depth_and_unknown_key_in_a_case_bc_are_named(tmp_path):
    text = BASE.replace('{height = 1.0}', '{height = [[0.0, 1.0], [1.0, -2.0]]}')
    with pytest.raises(cases.CaseError, match=r"bc \(right\) height table: height must be > 0"):
        cases.load(_write(tmp_path, text=text))
    text = BASE.replace('{height = 1.0}', '{stage = 1.0}')
    with pytest.raises(cases.CaseError, match="unknown key 'stage'"):
        cases.load(_write(tmp_path, text=text))


@pytest.mark.heavy
def test_the_river_case_is_bundled_with_its_data_and_balances(tmp_path):
    case = cases.load(cases.find("river"))
    assert case.profile is not None and len(case.gauges["x"]) == 5
    res = runner.run_case(case, t_end=600.0)
    assert res["mass_balance"]["relative"] <= 1e-12
    assert np.all(np.isfinite(res["gauges"]["H"]))
