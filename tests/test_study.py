"""``sphsw sweep``: parameter specs and designs, a Stoker sweep whose errors stay within the
single run's bound (and equal its bits), bad input refused with no partial table, and Dask: a
LocalCluster sweep with one worker killed mid-run gives the in-process table, retries marked."""
import dataclasses
import functools
import os
import signal
import socket

import numpy as np
import pytest

from sphsw_ti import cases
from sphsw_ti.cli import commands as cli
from sphsw_ti.io import runner
from sphsw_ti.study import sweep as study
# L1(h) bound of the single Stoker run at n = 400 (tests/test_convergence.py, second order)
STOKER_L1_BOUND = 2.4e-3
FLOAT_KEYS = ("t", "steps", "rejections", "mass_drift", "L1", "Linf")


def test_param_specs():
    assert study.parse_param("h_left=1.5,2,2.5").values == (1.5, 2, 2.5)
    assert study.parse_param("flux=hll,rusanov").values == ("hll", "rusanov")
    r = study.parse_param("h_left=1.5:2.5:5")
    assert study.values_of(r, None) == [1.5, 1.75, 2.0, 2.25, 2.5]      # both ends
    d = study.parse_param("cfl=uniform(0.5,0.9,4)")
    a = study.values_of(d, np.random.default_rng(3))
    assert a == study.values_of(d, np.random.default_rng(3)) and all(0.5 <= v <= 0.9 for v in a)
    for bad, text in (("h_left=", "empty"), ("h_left=1,,2", "empty value"),
                      ("h_left=1:2:1", "k >= 2"), ("h_left=1:2:x", "count k"),
                      ("h_left=beta(1,2,3)", "unknown distribution"), ("1x=2", "NAME=VALUES"),
                      ("h_left=normal(1,-1,3)", "sigma > 0")):
        with pytest.raises(study.StudyError, match=text):
            study.parse_param(bad)


def test_designs():
    ps = [study.parse_param("a=1,2,3"), study.parse_param("b=0:1:2")]
    grid = study.design(ps)
    assert grid == [{"a": a, "b": b} for a in (1, 2, 3) for b in (0.0, 1.0)]
    rnd = study.design(ps + [study.parse_param("c=normal(0,1)")], samples=50, seed=7)
    assert len(rnd) == 50 and rnd == study.design(ps + [study.parse_param("c=normal(0,1)")],
                                                  samples=50, seed=7)
    assert {p["a"] for p in rnd} == {1, 2, 3} and all(0.0 <= p["b"] <= 1.0 for p in rnd)
    assert rnd != study.design(ps + [study.parse_param("c=normal(0,1)")], samples=50, seed=8)
    with pytest.raises(study.StudyError, match="count k"):
        study.design([study.parse_param("c=normal(0,1)")])
    with pytest.raises(study.StudyError, match="given twice"):
        study.design([study.parse_param("a=1"), study.parse_param("a=2")])


def test_stoker_sweep_within_single_run_bound(tmp_path):
    """h_left over [1.5, 2.5] at the case's n = 400 (with two gauges): every member's L1
    within the single run's bound, the h_left = 2 member the bits of the single run (state,
    errors, steps, gauges), mass kept; table and states written by the CLI."""
    path = tmp_path / "stoker_gauged.toml"
    path.write_text(cases.find("stoker").read_text()
                    + "[gauges]\nx = [20.0, 30.0]\nevery = 0.5\n")
    rc = cli.main(["sweep", str(path), "--param", "h_left=1.5:2.5:5", "--out", str(tmp_path),
                   "--no-progress"])
    assert rc == 0
    rows = _read_table(tmp_path / "stoker_gauged_sweep.csv")
    assert [float(r["h_left"]) for r in rows] == [1.5, 1.75, 2.0, 2.25, 2.5]
    assert all(r["status"] == "ok" and r["retried"] == "0" for r in rows)
    l1 = np.array([float(r["L1"]) for r in rows])
    assert np.all(l1 <= STOKER_L1_BOUND), l1
    assert np.all(np.array([float(r["mass_drift"]) for r in rows]) < 1e-13)
    single = runner.run_case(cases.load(path))
    assert float(rows[2]["L1"]) == single["errors"][-1]["L1"]
    assert int(rows[2]["steps"]) == single["steps"]
    data = np.load(tmp_path / "stoker_gauged_sweep.npz")
    assert data["h"].shape == (5, len(single["snapshots"]), 400)
    assert np.array_equal(data["h"][2, -1], single["snapshots"][-1]["h"])
    assert np.array_equal(data["param_h_left"], [1.5, 1.75, 2.0, 2.25, 2.5])
    g = single["gauges"]
    assert np.array_equal(data["gauge_h"][2], g["h"]) and np.array_equal(data["gauge_t"][2], g["t"])
    assert float(rows[2]["gauge1_h_max"]) == g["h"][:, 1].max()
    # the dam break raises the water downstream: the gauge peaks grow with h_left
    assert np.all(np.diff([float(r["gauge1_h_max"]) for r in rows]) > 0)


def test_a_2d_sweep_is_its_members_runs(tmp_path):
    """A sweep of a 2D case (``run_plane_batch``): each member the bits of ``sphsw run`` of
    its case (state, errors, steps, gauges at points), the shoreline column of Thacker's
    problem, and a member that cannot run (a fixed dt above the positivity bound) marked
    failed with the reason while the others run on."""
    path = tmp_path / "bowl.toml"
    path.write_text(cases.find("thacker_planar_paraboloid").read_text().replace(
        "n = [100, 100]", "n = [24, 24]\nt_end = 0.2\noutput_times = [0.1, 0.2]")
        + "[gauges]\npoints = [[2.0, 2.0], [2.6, 2.2]]\nevery = 0.1\n")
    rc = cli.main(["sweep", str(path), "--param", "eta=0.3,0.5", "--param", "dt=0.0004,0.5",
                   "--out", str(tmp_path), "--no-progress"])
    assert rc == 1                                   # a member failed
    rows = _read_table(tmp_path / "bowl_sweep.csv")
    assert [r["status"] for r in rows[::2]] == ["ok", "ok"]
    for r in rows[1::2]:
        assert r["status"].startswith("failed: ValueError: dt=0.5 is above the positivity bound")
    data = np.load(tmp_path / "bowl_sweep.npz")
    assert data["h"].shape == (4, 2, 24, 24) and data["hv"].shape == (4, 2, 24, 24)
    assert np.all(np.isnan(data["h"][1])) and data["gauge_points"].shape == (2, 2)
    case = cases.load(path)
    single = runner.run_plane_case(dataclasses.replace(
        case, parameters={**case.parameters, "eta": 0.5}, options=case.options.replace(dt=0.0004)))
    assert rows[2]["status"] == "ok" and int(rows[2]["steps"]) == single["steps"]
    for k, st in enumerate(single["snapshots"]):
        for name in ("h", "hu", "hv"):
            assert np.array_equal(data[name][2, k], st[name])
    assert float(rows[2]["L1"]) == single["errors"][-1]["L1"]
    assert float(rows[2]["shoreline"]) == single["errors"][-1]["shoreline"]
    assert np.array_equal(data["gauge_h"][2], single["gauges"]["h"])
    assert float(rows[2]["gauge1_h_max"]) == single["gauges"]["h"][:, 1].max()
    assert float(rows[2]["mass_drift"]) <= 1e-13


@pytest.mark.parametrize("params, text", [
    (["eta=0.5,-1"], r"member 1 \(eta=-1\): .*parameter 'eta' must be > 0"),
    (["balance=rest,moving"], r"member 1 \(balance='moving'\): .*balance='moving' is not built in the plane"),
    (["etta=1"], r"unknown parameter 'etta' for case 'thacker_planar_paraboloid'; allowed: problem "
                 r"parameters \['a', 'h0', 'eta', 'L'\]"),
])
def test_bad_2d_sweeps_run_no_member(tmp_path, params, text, monkeypatch):
    monkeypatch.setattr(study, "run_batch", _must_not_run)
    with pytest.raises(study.StudyError, match=text):
        study.sweep("thacker_planar_paraboloid", params, out=tmp_path / "o", progress=False)
    assert not (tmp_path / "o").exists()


def _read_table(path):
    import csv
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("params, kw, text", [
    (["h_lft=1,2"], {}, "unknown parameter 'h_lft' for case 'stoker'; allowed: problem"),
    (["h_left="], {}, "the value list of 'h_left' is empty"),
    (["h_left=2,-1,1"], {}, r"member 1 \(h_left=-1\): h0 must be >= 0"),
    (["h_left=2", "flux=hll,godunov"], {}, r"member 1 \(h_left=2, flux='godunov'\): flux must"),
])
def test_bad_input_no_table(tmp_path, params, kw, text, monkeypatch):
    monkeypatch.setattr(study, "run_batch", _must_not_run)
    with pytest.raises(study.StudyError, match=text):
        study.sweep("stoker", params, out=tmp_path / "o", progress=False, **kw)
    assert not (tmp_path / "o").exists()
    args = ["sweep", "stoker", "--out", str(tmp_path / "o"), "--no-progress"]
    for p in params:
        args += ["--param", p]
    assert cli.main(args) == 2 and not (tmp_path / "o").exists()


def _must_not_run(*args, **kwargs):
    raise AssertionError("bad input must be refused before any member runs")


@pytest.mark.dask
def test_unreachable_scheduler_no_table(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(study, "run_batch", _must_not_run)
    address = f"tcp://127.0.0.1:{_free_port()}"
    with pytest.raises(study.StudyError, match=f"cannot reach the Dask scheduler at '{address}'"):
        study.sweep("stoker", ["h_left=1.5,2"], scheduler=address, out=tmp_path / "o",
                    progress=False, connect_timeout=1.0)
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------ Dask
def _dying_batch(member_cases, indices, capacity, queue, batch, *, victim, marker):
    """``study.dask_batch``, but the worker running batch ``victim`` kills itself (SIGKILL)
    after its ensemble's first launch, once (``marker`` records it)."""
    if batch == victim and not os.path.exists(marker):
        open(marker, "w").close()
        return study.dask_batch(member_cases, indices, capacity, queue, batch,
                                progress=lambda f: os.kill(os.getpid(), signal.SIGKILL))
    return study.dask_batch(member_cases, indices, capacity, queue, batch)


def _same_table(a, b):
    for ra, rb in zip(a["rows"], b["rows"]):
        for key in ("member", "status", "batch", *FLOAT_KEYS, *a["names"]):
            assert repr(ra[key]) == repr(rb[key]), (ra["member"], key, ra[key], rb[key])
    for name in ("h", "hu", "hv", "errors", "Z"):
        if name in a["arrays"] or name in b["arrays"]:       # hv: 2D sweeps
            assert np.array_equal(a["arrays"][name], b["arrays"][name], equal_nan=True), name


def _cluster_sweep(count, batch, tmp_path, kill):
    distributed = pytest.importorskip("distributed")
    import cloudpickle
    case = cases.load(cases.find("stoker"))
    points = study.design([study.parse_param(f"h_left=1.5:2.5:{count}")])
    local = study.run_sweep(case, points, batch=batch)
    client = study.connect(workers=2)
    try:
        task = study.dask_batch
        if kill:
            import sys
            cloudpickle.register_pickle_by_value(sys.modules[__name__])
            task = functools.partial(_dying_batch, victim=1, marker=str(tmp_path / "killed"))
        remote = study.run_sweep(case, points, batch=batch, client=client, task=task)
    finally:
        client.close()
        client.cluster.close()
    return case, points, local, remote


@pytest.mark.heavy
@pytest.mark.dask
def test_cluster_sweep_survives_a_killed_worker(tmp_path):
    """2 workers, 4 batches; the worker running batch 1 is killed mid-run: the table is
    complete, batch 1's members (only) are marked retried, and it is the in-process table."""
    case, points, local, remote = _cluster_sweep(8, 2, tmp_path, kill=True)
    assert (tmp_path / "killed").exists()
    assert all(r["status"] == "ok" for r in remote["rows"])
    assert [r["retried"] for r in remote["rows"]] == [0, 0, 1, 1, 0, 0, 0, 0]
    _same_table(local, remote)


@pytest.mark.dask
@pytest.mark.slow
def test_cluster_200_members_match_in_process(tmp_path):
    _, _, local, remote = _cluster_sweep(200, 25, tmp_path, kill=False)
    assert len(remote["rows"]) == 200 and not any(r["retried"] for r in remote["rows"])
    _same_table(local, remote)


@pytest.mark.heavy
@pytest.mark.dask
def test_a_2d_cluster_sweep_is_the_in_process_one():
    """Thacker's planar paraboloid (24 x 24) over four eta, one member a batch, on 2 Dask
    workers: the in-process table and states, bit for bit."""
    pytest.importorskip("distributed")
    case = dataclasses.replace(cases.load(cases.find("thacker_planar_paraboloid")), n=(24, 24),
                               t_end=0.5, output_times=[0.25, 0.5])
    points = study.design([study.parse_param("eta=0.3,0.4,0.5,0.6")])
    local = study.run_sweep(case, points, batch=1)
    client = study.connect(workers=2)
    try:
        remote = study.run_sweep(case, points, batch=1, client=client)
    finally:
        client.close()
        client.cluster.close()
    assert all(r["status"] == "ok" for r in remote["rows"])
    _same_table(local, remote)
