"""Stress runs (sphsw_ti.stress): a fast subset here, the full sweeps behind -m slow."""
import pytest

from sphsw_ti.bench import stress
ORDERS = stress.orders()


def _explain(results):
    return [(r.get("seed", r.get("scene")), stress._why(r)) for r in results if not r["ok"]]


@pytest.mark.heavy
def test_random_scenes_fast():
    results = stress.random_scenes(range(1, 31), configs=stress.RANDOM_CONFIGS[2:3])
    assert len(results) == 30
    assert not _explain(results)


@pytest.mark.slow
@pytest.mark.parametrize("order", ORDERS)
def test_random_scenes_240_seeds(order):
    results = stress.random_scenes(range(1, 241), order=order)
    assert not _explain(results)


def test_cfl_sweep_fast():
    scenes = {k: v for k, v in stress.cfl_scenes().items() if k == "dry_bed_topography"}
    sweep = stress.cfl_sweep("ssprk2", scenes=scenes, cfls=(0.5, 0.9))
    assert sweep["largest_stable_cfl"] == 0.9, sweep["first_failure"]


@pytest.mark.slow
@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("integrator", stress.INTEGRATORS)
def test_cfl_sweep(integrator, order):
    sweep = stress.cfl_sweep(integrator, order)
    # every integrator is SSP with coefficient >= 1 on the Euler step: cfl 0.9 must hold
    assert sweep["largest_stable_cfl"] >= 0.9, sweep["first_failure"]


# 2e4 steps, measured |H - H0| 4.4e-16 (wet) / 3.4e-15 (emerged), |hu| 3.5e-15 / 1.2e-15,
# mass drift 0 / 2.3e-15 (the emerged lake's drift was 2.9e-16 before the mirror-symmetric
# upwind tie of scheme/rest.py); the bounds are about 10x the measured
LAKE_SURFACE, LAKE_HU, LAKE_MASS = 4e-14, 4e-14, 2e-14


@pytest.mark.heavy
def test_lake_at_rest_wet_fast():
    r = stress.lake_at_rest(20_000)
    assert r["surface_dev"] <= LAKE_SURFACE and r["hu_max"] <= LAKE_HU, r
    assert r["mass_drift"] <= LAKE_MASS, r


@pytest.mark.heavy
def test_lake_at_rest_emerged_fast():
    # without shore walls (the default before): |H - H0| 4.8e-3, |hu| 3.6e-3 after 2e4 steps
    r = stress.lake_at_rest(20_000, emerged=True)
    assert r["dry_particles"] > 0
    assert r["surface_dev"] <= LAKE_SURFACE and r["hu_max"] <= LAKE_HU, r
    assert r["mass_drift"] <= LAKE_MASS, r


@pytest.mark.slow
@pytest.mark.parametrize("order", ORDERS)
def test_lake_at_rest_1e6_steps(order):
    r = stress.lake_at_rest(1_000_000, order=order)
    assert r["steps"] == 1_000_000
    assert r["surface_dev"] <= 1e-10 and r["hu_max"] <= 1e-10 and r["mass_drift"] <= 1e-10


@pytest.mark.heavy
def test_thin_film_f64():
    assert not _explain(stress.thin_film(dtype="f64"))


@pytest.mark.slow
def test_thin_film_f32():
    assert not _explain(stress.thin_film(dtype="f32"))


@pytest.mark.heavy
def test_high_froude():
    assert not _explain(stress.high_froude())


@pytest.mark.heavy
def test_inflow_into_dry_channel():
    r = stress.dry_channel_inflow()
    assert r["ok"], r


def test_failures_names_each_failed_check_of_every_section():
    """``sphsw stress`` exits non-zero on any failure: a CFL sweep and the long lake at rest
    carried no ``ok`` flag, so their failures were ignored."""
    report = {"cfl": [{"integrator": "ssprk2", "order": 2, "largest_stable_cfl": 0.5, "ok": False}],
              "lake": [{"steps": 10, "emerged": True, "order": 1, "surface_dev": 1e-3,
                        "hu_max": 0.0, "mass_drift": 0.0, "ok": False}],
              "inflow": [{"q": 0.5, "slope": 0.0, "ok": True}]}
    lines = stress.failures(report)
    assert len(lines) == 2
    assert lines[0].startswith("cfl") and "0.5 < 0.9" in lines[0]
    assert lines[1].startswith("lake") and "1.00e-03" in lines[1]
    assert stress.failures({"inflow": [{"ok": True}]}) == []
