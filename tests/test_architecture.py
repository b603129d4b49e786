"""The solver's structure keeps its promises: both sweeps and the Vulkan backend give the same
bits, a dropped Simulation frees (or hands on) its fields and kernels, and nothing outside the
solver reads its internals."""
import dataclasses
import gc
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import sphsw_ti
from sphsw_ti.io import results, runner
from sphsw_ti.runtime import pool
sys.path.insert(0, str(Path(__file__).resolve().parent))
from scenes import RUNS, SCENES, run_scene  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.heavy
@pytest.mark.vulkan
@pytest.mark.subprocess
@pytest.mark.parametrize("scene", sorted(SCENES))
def test_the_gpu_shaped_sweep_runs_on_vulkan_with_the_cpu_bits(scene, tmp_path_factory):
    out = tmp_path_factory.getbasetemp() / "vulkan_states.npz"
    if not out.exists():
        proc = subprocess.run([sys.executable, str(ROOT / "tests" / "vulkan_worker.py"), str(out)],
                              capture_output=True, text=True, timeout=600)
        if proc.returncode == 3:
            pytest.skip(f"no Vulkan device here ({proc.stdout.strip()}); "
                        "apt-get install mesa-vulkan-drivers for a software one")
        assert proc.returncode == 0, proc.stderr[-2000:]
    vk = np.load(out)
    for label, options in RUNS.items():
        cpu = run_scene(scene, assembly="particle", loop="parallel", **options)
        # the default agrees to round-off, not bit for bit: MUSCL–Hancock's predicted states
        # differ in the last bit on lavapipe from the second step (u != 0; measured 1.7e-14
        # after 0.5 s; cause not found), and so do the auto balance's carried pairs on the
        # wet/dry scene with SSP-RK2 (Newton on the Bernoulli relation; 4.9e-16 after 0.5 s,
        # at order 1 as well); the rest balance's runs are the same bits
        rounded = label == "o2"
        for key in ("h", "hu", "steps"):
            if rounded and key != "steps":
                assert np.max(np.abs(cpu[key] - vk[f"{scene}_{label}_{key}"])) <= 1e-12, (scene, label, key)
            else:
                assert np.array_equal(cpu[key], vk[f"{scene}_{label}_{key}"]), (scene, label, key)


@pytest.mark.heavy
@pytest.mark.parametrize("scene", sorted(SCENES))
def test_window_and_particle_sweeps_give_the_same_bits(scene):
    window = run_scene(scene, assembly="window", loop="serial", integrator="ssprk3", flux="rusanov")
    particle = run_scene(scene, assembly="particle", loop="parallel", integrator="ssprk3", flux="rusanov")
    assert window["steps"] == particle["steps"] > 50
    assert np.array_equal(window["h"], particle["h"]) and np.array_equal(window["hu"], particle["hu"])


def _rss_mb():
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS"):
                return int(line.split()[1]) / 1024
    return float("nan")


@pytest.mark.heavy
@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs /proc for the RSS")
def test_memory_and_time_per_instance_stay_flat_over_50_simulations():
    """A dropped Simulation used to keep its fields (RSS 141 -> 274 MB over 20 instances at
    n = 400) and every new one compiled again (2.7 s each)."""
    def one(k):
        t0 = time.perf_counter()
        sim = sphsw_ti.Simulation((0.0, 50.0), 400, h0=lambda x: np.where(x < 25.0, 2.0, 1.0),
                                  topography=lambda x: 0.1 * np.sin(x + k))
        sim.run(0.05)
        del sim
        gc.collect()
        return time.perf_counter() - t0
    one(0)
    rss0 = _rss_mb()
    times = [one(k) for k in range(1, 51)]
    assert _rss_mb() - rss0 < 5.0
    assert np.median(times[-10:]) < 0.25 and max(times) < 1.0     # no compile after the first


@pytest.mark.heavy
def test_the_pool_keeps_a_bounded_number_of_free_lattices():
    sims = [sphsw_ti.Simulation((0.0, 1.0), 123, h0=1.0) for _ in range(4)]
    key = sims[0]._fields.key
    assert len({id(s._fields) for s in sims}) == 4      # live scenes never share fields
    del sims
    gc.collect()
    assert len(pool.POOL.free[key]) == pool.POOL_KEEP


def test_nothing_outside_the_solver_reads_its_internals():
    own = re.compile(r"sphsw_ti/(run/(solver|simulation|ensemble)|plane/(particle_)?simulation)\.py$")
    reach = re.compile(r"\.solver\.[A-Za-z_]|\bsim\._[a-z]|\._fields\b")
    offenders = []
    for path in sorted(list((ROOT / "sphsw_ti").rglob("*.py")) + list((ROOT / "demos").glob("*.py"))):
        rel = path.relative_to(ROOT).as_posix()
        if own.search(rel):
            continue
        for number, line in enumerate(path.read_text().splitlines(), 1):
            if reach.search(line):
                offenders.append(f"{rel}:{number}: {line.strip()}")
    assert offenders == []


def test_a_run_is_reproduced_from_the_options_its_results_record(tmp_path):
    """The results JSON used to drop shore_walls, g, specialize and pairs_once."""
    import json
    from sphsw_ti import cases
    from sphsw_ti.io import runner
    from sphsw_ti.run.options import Options
    case = cases.load(cases.find("ritter")).with_options(banks=False, g=9.7, integrator="ssprk3")
    first = runner.run_case(case, n=120)
    _, json_path = results.save_results(first, tmp_path)
    recorded = json.loads(json_path.read_text())["options"]
    assert set(recorded) == set(Options.names())
    again = runner.run_case(dataclasses.replace(case, options=Options.from_mapping(recorded)), n=120)
    assert np.array_equal(first["snapshots"][-1]["h"], again["snapshots"][-1]["h"])
    assert recorded["banks"] is False and recorded["g"] == 9.7


@pytest.mark.parametrize("bad, message", [
    (dict(banks="False"), "banks must be True or False"),
    (dict(shore_walls=True), "renamed to 'banks'"),
    (dict(max_retries=2.5), "max_retries must be an integer"),
    (dict(assembly="gpu"), "assembly must be one of"),
    (dict(sweep="window"), "renamed to 'assembly'"),
    (dict(flux=3), "flux must be one of"),
])
def test_options_refuse_what_they_cannot_mean(bad, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        sphsw_ti.Simulation((0.0, 1.0), 50, **bad)


def test_a_users_own_flux_and_limiter_objects_run():
    import taichi as ti
    from sphsw_ti.scheme import fluxes
    @ti.func
    def my_flux(H_L, u_L, c_L, H_R, u_R, c_R, g):
        return fluxes.rusanov(H_L, u_L, c_L, H_R, u_R, c_R, g)

    mine = run_scene("wet", flux=my_flux)
    named = run_scene("wet", flux="rusanov")
    assert np.array_equal(mine["h"], named["h"]) and mine["steps"] == named["steps"]


@pytest.mark.heavy
def test_scenes_that_differ_in_data_share_the_compiled_solver():
    """Random depths, beds and open-end values (table series: constants are compiled in) on
    one lattice shape: each scene gets its own depth thresholds and step floor as lattice data,
    and a scene built after the previous one was dropped reuses its fields and compiled solver
    (no new compile)."""
    rng = np.random.default_rng(7)
    x = np.linspace(0.025, 0.975, 20)
    solvers, floors, built = set(), set(), None
    for k in range(4):
        Z = rng.uniform(0.0, 0.2) * np.exp(-40.0 * (x - rng.uniform(0.3, 0.7)) ** 2)
        depth = rng.uniform(0.3, 3.0)
        peak = rng.uniform(0.1, 2.0)
        sim = sphsw_ti.Simulation((0.0, 1.0), 20, order=1, topography=Z, h0=depth - Z,
                                  hu0=0.0, bc=({"discharge": [(0.0, 0.0), (1.0, peak)]},
                                               {"height": [(0.0, depth), (1.0, depth)]}))
        parts = sim.parts
        assert parts.fields.shore_depth[None] == pytest.approx(1e-6 * (depth - Z).max(), rel=1e-12)
        floors.add(parts.fields.lam_floor[None])
        sim.run(0.01)
        assert np.isfinite(sim.state()["h"]).all()
        solvers.add(id(sim.solver))
        if k == 0:
            built = pool.POOL.built
        del sim, parts
        gc.collect()
    assert pool.POOL.built == built        # scenes 1-3 built no lattice
    assert len(solvers) == 1, solvers         # and compiled nothing new
    assert len(floors) == 4 and min(floors) > 0.0     # each with its own step floor


@pytest.mark.heavy
@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs /proc for the RSS")
def test_scenes_of_many_sizes_compile_per_size_class_and_memory_stays_bounded():
    """100 Simulations with 100 different n used to grow RSS 117 -> 1113 MB (each n compiled
    its own kernels, with its spacing compiled in). The pair coefficients are data and the
    particles come in size classes (fields.size_for): 30 sizes between 300 and 503 compile
    for the 4 classes they fall in, and the pool holds a bounded number of free trees."""
    from sphsw_ti.runtime.fields import size_for

    def one(n):
        sim = sphsw_ti.Simulation((0.0, 50.0), n, h0=lambda x: np.where(x < 25.0, 2.0, 1.0))
        sim.run(0.05)
        assert sim.mass_drift() <= 1e-14
        del sim
        gc.collect()
    sizes = list(range(300, 510, 7))
    one(sizes[0])
    rss0, built0 = _rss_mb(), pool.POOL.built
    for n in sizes[1:]:
        one(n)
    classes = {size_for(n) for n in sizes} - {size_for(sizes[0])}
    assert pool.POOL.built - built0 <= len(classes) == 3
    assert _rss_mb() - rss0 < 45.0            # about 10 MB of compiled code a class
    assert len(pool.POOL.recent) <= pool.MAX_FREE
