"""A tiny smoke run of sphsw bench: CSV columns and the PNG plots are written."""
import csv

from sphsw_ti import bench


def test_bench_smoke(tmp_path):
    result = bench.run_bench(tmp_path, problems=["stoker"], sizes=[100, 200],
                             variant_names=["base"], peer=False, throughput_sizes=[1000],
                             repeats=1, echo=None, progress=False, skips=False)
    with open(tmp_path / "work_precision.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == bench.WP_COLUMNS
    assert [int(r["n"]) for r in rows] == [100, 200]
    assert all(r["status"] == "ok" and float(r["L1"]) > 0 and float(r["warm_s"]) > 0 for r in rows)
    with open(tmp_path / "throughput.csv") as fh:
        tp = list(csv.DictReader(fh))
    assert list(tp[0]) == bench.TP_COLUMNS and len(tp) == 8     # 2 schemes x f64/f32 x 2 loops
    assert all(float(r["particle_steps_per_s"]) > 0 for r in tp)
    with open(tmp_path / "memory.csv") as fh:
        mem = list(csv.DictReader(fh))
    assert float(mem[0]["bytes_per_particle"]) > 0
    assert (tmp_path / "work_precision_stoker.png").stat().st_size > 0
    assert (tmp_path / "throughput.png").stat().st_size > 0
    assert "time to L1" in bench.summary(result)


def test_time_to_accuracy_interpolates_log_log():
    t, how = bench.time_to_accuracy([(1.0, 1e-2), (100.0, 1e-4)])
    assert how == "interpolated" and abs(t - 10.0) < 1e-9
    t, how = bench.time_to_accuracy([(1.0, 1e-1), (10.0, 1e-2)])
    assert how == "extrapolated" and abs(t - 100.0) < 1e-6


def test_skip_point_times_both_paths_and_compares_their_bits():
    row = bench.skip_point("fixed_dt", 1000, "serial", repeats=1)
    assert row["same_bits"] is True
    assert row["general_s"] > 0 and row["specialized_s"] > 0 and row["speedup"] > 0
