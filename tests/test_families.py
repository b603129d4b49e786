"""The family table's pieces: the general exact step dam break (against the wet-wet one where
that applies, and the jump conditions of each of its waves on random members), the bump
generalization (Goutal–Maurel's defaults, random bumps), and one small run of the table."""
import math

import numpy as np
import pytest

from sphsw_ti.bench import families
from sphsw_ti.equations import exact

G = 9.81


def _step_members(count, seed):
    return families.members(families.FAMILIES["steps"], count, seed)


def test_general_step_dam_break_is_the_wet_one_where_that_applies():
    rng = np.random.default_rng(5)
    x = np.linspace(-5, 5, 1001)
    checked = 0
    for _ in range(40):
        hr, dz = rng.uniform(0.1, 0.6), rng.uniform(-0.3, 0.3)
        try:
            ref = exact.step_dam_break(x, 0.6, 1.0, hr, dz)
        except ValueError:
            continue
        got = exact.step_dam_break_general(x, 0.6, 1.0, hr, dz)
        assert np.array_equal(ref[0], got[0]) and np.array_equal(ref[1], got[1])
        checked += 1
    assert checked >= 10


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_each_wave_of_the_general_step_dam_break_satisfies_its_jump_relation(seed):
    """Energy and discharge across the step; Rankine–Hugoniot at each shock; the Riemann
    invariants through each rarefaction; on random members of every kind."""
    for p in _step_members(8, seed):
        hl, hr, dz = p["h_left"], p["h_right"], p["z_step"]
        st = exact.step_dam_break_general_states(hl, hr, dz)
        q1, q2 = st["h1"] * st["u1"], st["h2"] * st["u2"]
        assert q1 == pytest.approx(q2, rel=1e-12)
        E1 = st["u1"] ** 2 / 2 + G * st["h1"]
        E2 = st["u2"] ** 2 / 2 + G * (st["h2"] + dz)
        assert E1 == pytest.approx(E2, rel=1e-10)
        # the 1-rarefaction from the left water at rest
        assert st["u1"] + 2 * math.sqrt(G * st["h1"]) == pytest.approx(2 * math.sqrt(G * hl))
        if st["kind"] == "sub":
            continue
        if st["kind"].endswith("_dry"):
            assert st["s"] is None and st["J"] > 0
            continue
        h3, u3, s = st["h3"], st["u3"], st["s"]
        # the 2-shock into water at rest: mass and momentum
        assert s * (h3 - hr) == pytest.approx(h3 * u3, rel=1e-10)
        assert s * h3 * u3 == pytest.approx(h3 * u3 ** 2 + G * (h3 ** 2 - hr ** 2) / 2, rel=1e-9)
        if st["kind"].endswith("_shock"):
            s1, h2, u2 = st["s1"], st["h2"], st["u2"]
            assert s1 > 0
            assert s1 * (h3 - h2) == pytest.approx(h3 * u3 - h2 * u2, rel=1e-9)
            assert s1 * (h3 * u3 - h2 * u2) == pytest.approx(
                h3 * u3 ** 2 - h2 * u2 ** 2 + G * (h3 ** 2 - h2 ** 2) / 2, rel=1e-9)
        else:
            assert u3 + 2 * math.sqrt(G * h3) == pytest.approx(st["J"], rel=1e-12)


def test_the_step_family_draws_every_kind():
    kinds = {exact.step_dam_break_general_states(p["h_left"], p["h_right"], p["z_step"])["kind"]
             for p in _step_members(40, 22)}
    assert {"sub", "choked_dry", "critical_edge_dry"} <= kinds
    assert any(k.startswith("choked_") and k != "choked_dry" for k in kinds)
    assert any(k.startswith("critical_edge_") and k != "critical_edge_dry" for k in kinds)


def test_random_bumps_are_steady_solutions_with_their_jump():
    """bump_steady over random bumps: q constant, the head constant on each branch, and the
    jump's depths conjugate (Bélanger)."""
    for p in families.members(families.FAMILIES["jumps"], 5, 3):
        A, c, w = p["amplitude"], p["center"], p["half_width"]
        x = np.linspace(0, 25, 5001)
        h, hu = exact.bump_steady(x, p["q"], p["h_out"], G, A, c, w)
        Z = exact.bump_topography(x, A, c, w)
        E = h + p["q"] ** 2 / (2 * G * h * h) + Z
        xs = p["x_jump"]
        up, down = x < xs - 1e-9, x > xs + 1e-9
        assert np.ptp(E[up]) < 1e-12 and np.ptp(E[down]) < 1e-12
        h1 = exact.bump_steady(np.array([xs - 1e-9]), p["q"], p["h_out"], G, A, c, w)[0][0]
        h2 = exact.bump_steady(np.array([xs + 1e-9]), p["q"], p["h_out"], G, A, c, w)[0][0]
        fr2 = p["q"] ** 2 / (G * h1 ** 3)
        assert h2 == pytest.approx(0.5 * h1 * (math.sqrt(1 + 8 * fr2) - 1), rel=1e-6)


@pytest.mark.heavy
def test_the_table_runs_a_family_and_reports_order_and_steps():
    rows = families.run_families(["steps"], draws=1, seed=22, ns=(100, 200),
                                 scheme_names=["default"], peer=False)
    assert [r["n"] for r in rows] == [100, 200]
    assert all(np.isfinite(r["error"]) and r["error"] < 0.02 and r["steps"] > 0 for r in rows)
    assert rows[1]["error"] < rows[0]["error"]
    text = families.family_table(rows)
    assert "| default | " in text and "n = 200" in text
    with pytest.raises(ValueError, match="unknown scheme 'nope'"):
        families.run_families(["steps"], draws=1, ns=(100,), scheme_names=["nope"], peer=False)


@pytest.mark.parametrize("draws, ns, message", [
    (3, (10 ** 9,), "each n must be an integer in [6, 100000], got 1000000000"),
    (3, (5,), "each n must be an integer in [6, 100000], got 5"),
    (3, (200.5,), "each n must be an integer in [6, 100000], got 200.5"),
    (10 ** 7, (200,), "draws must be an integer in [1, 1000], got 10000000"),
    (0, (200,), "draws must be an integer in [1, 1000], got 0"),
    (3, (), "ns must name at least one particle count")])
def test_the_table_refuses_sizes_before_it_allocates(draws, ns, message):
    with pytest.raises(ValueError) as err:
        families.run_families(["steps"], draws=draws, ns=ns, peer=False)
    assert str(err.value) == message
