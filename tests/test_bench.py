"""A tiny smoke run of sphsw bench: CSV columns and the PNG plots are written, and the figures
in them are consistent with each other (timings cannot be pinned, but they can be checked)."""
import csv
from pathlib import Path

import numpy as np
import pytest

from sphsw_ti.bench import driver as bench
from sphsw_ti.bench import reference
from sphsw_ti.bench import scenes as bench_scenes
# About 10x the fastest measured on these 2 cores (the poster's scheme at n = 1e6: 110 M
# particle-steps/s): a timing above it means the timed call did not run the steps.
FASTEST = 1e9


def read(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.mark.heavy
def test_bench_smoke(tmp_path, monkeypatch):
    # smoke, not measurement: one throughput scheme (4 configurations, not 8) and few steps
    monkeypatch.setattr(bench, "THROUGHPUT_SCHEMES", {"poster": bench.POSTER})
    for module in (bench, bench_scenes):     # the driver and the scenes each count steps
        monkeypatch.setattr(module, "_throughput_steps", lambda n, target_s=1.0, est_rate=3e7: 200)
    result = bench.run_bench(tmp_path, problems=["stoker"], sizes=[100, 200],
                             variant_names=["base"], peer=False, throughput_sizes=[1000],
                             repeats=1, echo=None, progress=False, skips=False,
                             crossover=False, frame_rate=False, profile=False)
    rows = read(tmp_path / "work_precision.csv")
    assert list(rows[0]) == bench.WP_COLUMNS
    assert [int(r["n"]) for r in rows] == [100, 200]
    assert all(r["status"] == "ok" for r in rows)
    l1 = [float(r["L1"]) for r in rows]
    # measured 4.7068e-3, 2.3263e-3 (MUSCL-Hancock, the default on this wet scene, unclipped
    # midpoints, MC everywhere); 5.4608e-3, 2.7226e-3 with the clipped midpoints and minmod at
    # the moving bore; 5.9999e-3, 3.0496e-3 with SSP-RK2 and MC
    assert l1 == pytest.approx([4.71e-3, 2.33e-3], rel=0.03), l1
    for r in rows:
        steps, n = int(r["steps"]), int(r["n"])
        assert steps > 0 and n * steps / float(r["warm_s"]) < FASTEST, r
        assert float(r["jit_s"]) == pytest.approx(
            max(float(r["build_s"]) + float(r["first_run_s"]) - float(r["warm_s"]), 0.0),
            rel=1e-4, abs=1e-6)
    tp = read(tmp_path / "throughput.csv")
    assert list(tp[0]) == bench.TP_COLUMNS and len(tp) == 4     # poster x f64/f32 x 2 loops
    assert {(r["dtype"], r["loop"]) for r in tp} == {(d, lp) for d in ("f64", "f32")
                                                     for lp in ("serial", "parallel")}
    for r in tp:
        rate = float(r["particle_steps_per_s"])
        assert int(r["steps"]) == 200
        assert rate == pytest.approx(int(r["n"]) * 200 / float(r["warm_s"]), rel=1e-4)
        assert 1e4 < rate < FASTEST, r
    mem = read(tmp_path / "memory.csv")
    # forward Euler in place: h, hu, Z, no stage buffer (README: 24 B a particle in f64)
    per = {r["dtype"]: float(r["bytes_per_particle"]) for r in mem}
    assert per["f64"] == pytest.approx(24.0, rel=0.05) and per["f32"] == pytest.approx(12.0, rel=0.05)
    assert (tmp_path / "work_precision_stoker.png").stat().st_size > 0
    assert (tmp_path / "throughput.png").stat().st_size > 0
    assert "time to accuracy" in bench.summary(result)
    tta = read(tmp_path / "time_to_accuracy.csv")
    assert list(tta[0]) == bench.TTA_COLUMNS
    assert [(r["error"], float(r["target"])) for r in tta] == [("L1(h)", 1e-3), ("L1(h)", 1e-4)]
    assert float(tta[0]["time_s"]) > 0.0 and tta[0]["how"] == "extrapolated"   # 6.0e-3 -> 3.05e-3


def test_accuracy_table_ratios_are_to_clawpack_order_2_per_target():
    """Times interpolated log-log per target, divided by Clawpack order 2's on the same problem."""
    rows = [{"problem": "p", "solver": s, "variant": v, "n": n, "warm_s": t, "error": e,
             "status": "ok"}
            for s, v, pts in (("sphsw_ti", "base", [(1.0, 1e-2), (100.0, 1e-4)]),
                              ("pyclaw", "order=2 f-wave", [(2.0, 1e-2), (20.0, 1e-4)]),
                              ("pyclaw", "order=1 f-wave", [(1.0, 1e-1), (10.0, 1e-2)]))
            for n, (t, e) in zip((100, 200), pts)]
    table = {(r["solver"], r["variant"], r["target"]): r for r in bench.accuracy_table(rows)}
    assert table[("sphsw_ti", "base", 1e-3)]["time_s"] == pytest.approx(10.0)
    assert table[("sphsw_ti", "base", 1e-4)]["time_s"] == pytest.approx(100.0)
    # Clawpack order 2: 1e-3 at sqrt(2 * 20) s, 1e-4 at 20 s
    assert table[("sphsw_ti", "base", 1e-3)]["ratio_to_pyclaw2"] == pytest.approx(10.0 / 40.0 ** 0.5)
    assert table[("sphsw_ti", "base", 1e-4)]["ratio_to_pyclaw2"] == pytest.approx(5.0)
    assert table[("pyclaw", "order=2 f-wave", 1e-3)]["ratio_to_pyclaw2"] == pytest.approx(1.0)
    # per-problem targets: measure_of names each problem's error and targets
    table = bench.accuracy_table(rows, lambda problem: ("relative", (0.01, 1e-3)))
    assert {(r["error"], r["target"]) for r in table} == {("relative", 0.01), ("relative", 1e-3)}
    base = {r["target"]: r["time_s"] for r in table if r["variant"] == "base"}
    assert base[0.01] == pytest.approx(1.0) and base[1e-3] == pytest.approx(10.0)


def test_time_to_accuracy_interpolates_log_log():
    t, how = bench.time_to_accuracy([(1.0, 1e-2), (100.0, 1e-4)])
    assert how == "interpolated" and abs(t - 10.0) < 1e-9
    t, how = bench.time_to_accuracy([(1.0, 1e-1), (10.0, 1e-2)])
    assert how == "extrapolated" and abs(t - 100.0) < 1e-6


@pytest.mark.heavy
def test_skip_point_times_both_paths_and_compares_their_bits(monkeypatch):
    monkeypatch.setattr(bench_scenes, "_throughput_steps", lambda n, target_s=1.0, est_rate=3e7: 2000)
    row = bench.skip_point("fixed_dt", 1000, "serial", repeats=1)
    assert row["same_bits"] is True and row["steps"] == 2000
    work = row["n"] * row["steps"]
    assert work / row["general_s"] < FASTEST and work / row["specialized_s"] < FASTEST, row
    assert row["speedup"] == pytest.approx(row["general_s"] / row["specialized_s"])
    # the same work either way (measured 0.99x / 1.10x): far from a broken timer's ratio
    assert 0.5 < row["speedup"] < 2.0, row


@pytest.mark.peer
@pytest.mark.slow
def test_wave_reference_converges_and_the_peer_runs_it_periodic():
    """The smooth wave's errors fall at second order for both solvers (the reference is the
    package's own fine solution: a wrong one would stall the errors of the peer)."""
    from sphsw_ti.bench.peer import peer_available, pyclaw_point
    # n = 50 is before the asymptotic range: 8.54e-6 -> 3.30e-6 is order 1.37 (1.49 with the
    # clipped Hancock midpoints; this slow test had not been run since that changed)
    ours = [bench.sphsw_point("wave", n, dict(bench.BASELINE), repeats=1)["L1"] for n in (100, 200, 400)]
    assert np.all(np.log2(np.array(ours[:-1]) / ours[1:]) >= 1.8), ours   # measured 2.43, 1.92
    if peer_available(".")[0]:
        claw = [pyclaw_point("wave", n, 2, reference.problem_errors, repeats=1)["L1"] for n in (50, 100, 200)]
        assert np.all(np.log2(np.array(claw[:-1]) / claw[1:]) >= 1.7), claw   # measured 1.77, 2.06


@pytest.mark.slow
def test_frame_rate_point_parses_the_live_view_bench(ggui):
    row = bench_scenes.frame_rate_point(200, frames=5)
    assert row["status"] == "ok", row
    assert row["fps"] > 0 and row["steps_per_frame"] >= 1 and row["steps_per_s"] > 0


# ----------------------------------------------------------------------------- issue 11's problems
def _claw():
    from sphsw_ti.bench.peer import peer_available
    return peer_available(".")[0]


def test_quick_variants_hold_both_balances():
    names = [name for name, _ in bench.variants(quick=True)]
    assert "base" in names and "balance=moving" in names and len(set(names)) == len(names)


def test_cell_means_are_block_means_and_keep_the_integral():
    rng = np.random.default_rng(11)
    v = rng.random(120)
    assert np.allclose(reference.cell_means(v, (0.0, 2.0), 30), v.reshape(30, 4).mean(axis=1))
    m = reference.cell_means(v, (0.0, 2.0), 7)            # 7 does not divide 120
    assert m.sum() * 2.0 / 7 == pytest.approx(v.sum() * 2.0 / 120, rel=1e-13)
    assert v.min() <= m.min() and m.max() <= v.max()


@pytest.mark.heavy
def test_leveque_error_is_zero_on_its_reference_and_relative_to_the_perturbation(monkeypatch):
    monkeypatch.setattr(reference, "LEVEQUE_REFERENCE_N", 400)   # cheap; the bench's is 12800
    monkeypatch.setattr(reference, "_leveque_reference", {})
    ref = reference.leveque_reference()
    assert ref["n"] == 400 and ref["solver"].startswith("pyclaw" if _claw() else "sphsw_ti")
    H0 = bench_scenes._case("leveque").parameters["H0"]
    for n in (400, 100):
        x = (np.arange(n) + 0.5) * 2.0 / n
        Href = ref["H"].reshape(n, -1).mean(axis=1)
        assert reference.leveque_errors(x, Href)["error"] == pytest.approx(0.0, abs=1e-12)
        dH = 1e-4 * np.random.default_rng(n).standard_normal(n)
        got = reference.leveque_errors(x, Href + dH)
        assert got["error"] == pytest.approx(np.abs(dH).sum() / np.abs(Href - H0).sum(), rel=1e-9)
        assert got["L1"] == pytest.approx(np.abs(dH).mean(), rel=1e-9)
    # the hump where it started (t = 0) is far from the two waves of t = 0.2: error > 1
    setup = bench_scenes._case("leveque").setup()
    H_start = setup.h0(x) + setup.topography(x)
    assert reference.problem_errors("leveque", x, setup.h0(x), setup.topography(x), 0.2)["error"] > 1.0
    with pytest.raises(ValueError, match="centres"):
        reference.leveque_errors(x + 0.001, H_start)


def test_step_error_is_against_the_exact_step_solution():
    from sphsw_ti import exact
    case = bench_scenes._case("step")
    setup, x = case.setup(), np.linspace(-4.99, 4.99, 500)
    assert np.array_equal(setup.topography(x), np.where(x >= 0.0, 0.2, 0.0))
    assert np.array_equal(setup.h0(x), np.where(x >= 0.0, 0.3, 1.0))
    h = exact.step_dam_break(x, 1.0, 1.0, 0.3, 0.2)[0]
    assert reference.problem_errors("step", x, h, setup.topography(x), 1.0)["L1"] == 0.0
    # the flat dam break of the same depths is not the step's solution
    flat = exact.dam_break(x, 1.0, 1.0, 0.3, 0.0)[0]
    err = reference.problem_errors("step", x, flat, setup.topography(x), 1.0)
    assert err["L1"] > 1e-2 and err["error"] == err["L1"]


@pytest.mark.peer
def test_peer_solvers_augmented_on_the_step_unchanged_elsewhere():
    if not _claw():
        pytest.skip("clawpack not installed")
    from sphsw_ti.bench.peer import _fwave_solver_name
    names = {p: _fwave_solver_name(p) for p in bench.PROBLEMS}
    assert names == {"stoker": "shallow_bathymetry_fwave_1D", "wave": "shallow_bathymetry_fwave_1D",
                     "bump": "shallow_bathymetry_fwave_1D", "bump_sub": "shallow_bathymetry_fwave_1D",
                     "thacker": "sw_aug_1D", "step": "sw_aug_1D", "leveque": "sw_aug_1D"}


@pytest.mark.heavy
def test_quick_bench_on_the_step_and_leveque_sets_both_balances_beside_clawpack(tmp_path, monkeypatch):
    monkeypatch.setattr(reference, "LEVEQUE_REFERENCE_N", 800)
    monkeypatch.setattr(reference, "_leveque_reference", {})
    # order 1, forward Euler: the same plumbing at a quarter of order 2's compile time
    monkeypatch.setattr(bench, "BASELINE", {**bench.BASELINE, "order": 1, "integrator": "euler"})
    result = bench.run_bench(tmp_path, quick=True, problems=["step", "leveque"], sizes=[40, 80],
                             variant_names=["base", "balance=rest", "balance=moving"], throughput=False,
                             skips=False, repeats=1, echo=None, progress=False)
    rows = read(tmp_path / "work_precision.csv")
    assert list(rows[0]) == bench.WP_COLUMNS and all(r["status"] == "ok" for r in rows)
    solvers = {(r["problem"], r["solver"], r["variant"].split()[0]) for r in rows}
    expected = {(p, "sphsw_ti", v) for p in ("step", "leveque")
                for v in ("base", "balance=rest", "balance=moving")}
    if _claw():
        expected |= {(p, "pyclaw", f"order={o}") for p in ("step", "leveque") for o in (1, 2)}
    assert solvers == expected
    for r in rows:
        L1, error = float(r["L1"]), float(r["error"])
        if r["problem"] == "step":
            assert error == L1 and 1e-4 < L1 < 0.1, r
        else:       # relative to a perturbation of 0.01: far above L1(H)
            assert 0.0 < L1 < error < 2.0, r
    table = {(r["problem"], r["target"]): r for r in bench.balance_table(result["accuracy"],
                                                                         result["balances"])}
    assert set(table) == {("step", "0.001"), ("step", "0.0001"), ("leveque", "0.1"),
                          ("leveque", "0.03")}
    for r in table.values():
        assert r["auto_s"] != "-" and r["rest_s"] != "-" and r["moving_s"] != "-", r
        assert (r["pyclaw2_s"] != "-") == _claw(), r
    assert "auto, rest and moving balance" in bench.summary(result)


def test_docs_benchmarks_is_the_report_of_the_committed_bench_run(tmp_path, monkeypatch):
    """docs/benchmarks.md is generated, never edited: it is what ``sphsw report docs/bench`` writes,
    every number taken from the CSVs (a row of each CSV appears as a table row)."""
    from sphsw_ti.bench import report
    root = Path(__file__).resolve().parent.parent
    monkeypatch.chdir(root)
    text = report.markdown("docs/bench")
    assert text == (root / "docs" / "benchmarks.md").read_text()
    first = (root / "docs" / "bench" / "time_to_accuracy.csv").read_text().splitlines()[1].split(",")
    assert f"| {first[0]} | {first[1]} | {first[2]} |" in text
    with pytest.raises(ValueError, match="no CSV of a sphsw bench run"):
        report.markdown(tmp_path)
