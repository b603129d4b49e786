"""MUSCL–Hancock (``integrator="hancock"``, the order-2 default on scenes that start wet) keeps
what SSP-RK2 keeps: the lake at rest with wet and dry areas, mass to round-off, ``h >= 0``
(checked per attempt, a rejected attempt redone without the predictor), both sweeps' bits, and
order 2 on a smooth problem, at twice the step (docs/scheme_notes.md §2d)."""
import numpy as np
import pytest

import sphsw_ti
from sphsw_ti.bench import scenes as bench_scenes
from sphsw_ti.io import runner
N = 200


def random_bed(rng, amplitude):
    """A random bed on [0, 10]: four sine modes of random wavenumber, phase and sign."""
    modes = [(rng.integers(1, 7), rng.normal() * amplitude, rng.uniform(0, 2 * np.pi))
             for _ in range(4)]
    return lambda x: amplitude * 2 + sum(a * np.sin(k * x * 2 * np.pi / 10 + p) for k, a, p in modes)


@pytest.mark.heavy
@pytest.mark.parametrize("balance", ["rest", "moving"])
def test_lake_at_rest_over_random_beds_wet_and_dry(balance):
    rng = np.random.default_rng({"rest": 11, "moving": 12}[balance])
    for dry in (False, True, True):
        bed = random_bed(rng, 0.6 if dry else 0.3)
        x = np.linspace(0, 10, 1001)
        H0 = float(np.median(bed(x))) if dry else float(bed(x).max()) + 0.2
        sim = sphsw_ti.Simulation((0.0, 10.0), N, topography=bed, bc="wall", balance=balance,
                                  h0=lambda x: np.maximum(H0 - bed(x), 0.0), integrator="hancock")
        assert (sim.state()["h"] == 0).any() == dry
        sim.run(1e9, max_steps=400)
        st = sim.state()
        wet = st["h"] > 0
        assert np.max(np.abs(st["h"][wet] + st["Z"][wet] - H0)) <= 4e-15 * H0
        assert np.max(np.abs(st["hu"])) <= 1e-14 and sim.rejections == 0


@pytest.mark.parametrize("balance, flux, rejected", [("rest", "hll", False),
                                                     ("moving", "rusanov", True)])
def test_dam_break_onto_a_dry_slope_conserves_mass_and_stays_positive(balance, flux, rejected):
    # measured: no rejection with (rest, hll); rejected attempts with (moving, rusanov),
    # each redone without the predictor at half the step; nothing clipped in either
    bed = lambda x: 0.4 * np.exp(-((x - 6.0) / 1.0) ** 2) + 0.05 * x
    sim = sphsw_ti.Simulation((0.0, 10.0), 2 * N, topography=bed, bc="wall", balance=balance,
                              flux=flux, integrator="hancock",
                              h0=lambda x: np.where(x < 3.0, 1.0, 0.0))
    m0 = sim.mass()
    for t in (0.5, 1.0, 2.0, 4.0, 8.0):
        sim.run(t)
        assert sim.state()["h"].min() >= 0.0
    assert abs(sim.mass() - m0) <= 1e-14 * m0
    assert sim.clipped_mass == 0.0
    assert (sim.rejections > 0) == rejected


@pytest.mark.heavy
def test_window_and_particle_sweeps_and_loops_give_the_same_bits():
    rng = np.random.default_rng(5)
    bed = random_bed(rng, 0.4)
    states = []
    for sweep, loop in (("window", "serial"), ("particle", "parallel"), ("window", "parallel")):
        sim = sphsw_ti.Simulation((0.0, 10.0), N, topography=bed, bc="wall", integrator="hancock",
                                  assembly=sweep, loop=loop,
                                  h0=lambda x: np.maximum(np.where(x < 4.0, 1.6, 0.9) - bed(x), 0.0))
        sim.run(0.5)
        st = sim.state()
        states.append(np.concatenate([st["h"], st["hu"], [st["steps"]]]))
    assert np.array_equal(states[0], states[1]) and np.array_equal(states[0], states[2])


@pytest.mark.heavy
def test_smooth_wave_second_order_at_twice_the_step():
    """The bench's periodic wave: order >= 1.8 from n = 64 to 256, half SSP-RK2's steps and a
    smaller error (measured L1 7.6e-6, 1.5e-6, 4.5e-7 against 6.6e-5, 1.5e-5, 3.8e-6)."""
    case = bench_scenes.WAVE_CASE
    runs = [runner.run_case(case.with_options(integrator="hancock"), n=n) for n in (64, 128, 256)]
    errors = [r["errors"][-1]["L1"] for r in runs]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert orders.mean() >= 1.8 and orders.min() >= 1.6, orders
    rk2 = runner.run_case(case.with_options(integrator="ssprk2"), n=128)
    assert errors[1] < rk2["errors"][-1]["L1"] and 2 * runs[1]["steps"] <= rk2["steps"] + 1


def test_auto_picks_hancock_where_the_scene_starts_wet():
    wet = sphsw_ti.Simulation((0.0, 1.0), 50, h0=1.0)
    dry = sphsw_ti.Simulation((0.0, 1.0), 50, h0=lambda x: np.where(x < 0.5, 1.0, 0.0))
    first = sphsw_ti.Simulation((0.0, 1.0), 50, h0=1.0, order=1)
    assert wet.integrator == "hancock" and dry.integrator == "ssprk2"
    assert first.integrator == "ssprk2"
    with pytest.raises(ValueError, match="integrator='hancock' needs order=2"):
        sphsw_ti.Simulation((0.0, 1.0), 50, h0=1.0, order=1, integrator="hancock")
