"""Extending the solver from outside the package, as docs/architecture.md shows: a flux of
your own, a limiter, a pointwise source term and a problem, each run through the public API and
held to the property it must keep."""
import numpy as np
import pytest
import taichi as ti

import sphsw_ti
from sphsw_ti import cases, problems
from sphsw_ti.io import runner


@ti.func
def local_lax_friedrichs(H_L, u_L, c_L, H_R, u_R, c_R, g):
    """Rusanov's flux written afresh: (f_L + f_R)/2 - a (U_R - U_L)/2."""
    a = ti.max(ti.abs(u_L) + c_L, ti.abs(u_R) + c_R)
    q_L, q_R = H_L * u_L, H_R * u_R
    F_H = 0.5 * (q_L + q_R) - 0.5 * a * (H_R - H_L)
    F_q = 0.5 * (q_L * u_L + 0.5 * g * H_L * H_L + q_R * u_R + 0.5 * g * H_R * H_R) \
        - 0.5 * a * (q_R - q_L)
    return F_H, F_q


@ti.func
def harmonic(a, b):
    """A van Leer (harmonic) limiter: 2ab / (a + b) where ab > 0."""
    out = a * 0
    if a * b > 0.0:
        out = 2.0 * a * b / (a + b)
    return out


@ti.func
def linear_drag(i, h, u, H):
    """A pointwise source: d(hu)/dt = -0.5 hu."""
    return 0.0, -0.5 * h * u


def _bump(x):
    return 0.4 * np.exp(-((x - 5.0) / 1.2) ** 2)


@pytest.mark.heavy
def test_a_flux_and_a_limiter_of_your_own_keep_mass_and_the_lake_at_rest():
    sim = sphsw_ti.Simulation((0.0, 10.0), 120, topography=_bump, h0=lambda x: 1.0 - _bump(x),
                              flux=local_lax_friedrichs, limiter=harmonic)
    sim.run(1.0)
    st = sim.state()
    assert np.max(np.abs(st["h"] + st["Z"] - 1.0)) <= 1e-14
    assert np.max(np.abs(st["hu"])) <= 1e-14
    dam = sphsw_ti.Simulation((0.0, 10.0), 120, topography=_bump,
                              h0=lambda x: np.where(x < 3.0, 1.5, 0.8) - _bump(x),
                              flux=local_lax_friedrichs, limiter=harmonic)
    dam.run(1.0)
    assert dam.mass_drift() <= 1e-14 and dam.steps > 10
    rusanov = sphsw_ti.Simulation((0.0, 10.0), 120, topography=_bump,
                                  h0=lambda x: np.where(x < 3.0, 1.5, 0.8) - _bump(x),
                                  flux="rusanov", limiter=harmonic)
    rusanov.run(1.0)
    # the same flux as the named one, so the same solution to round-off
    assert np.max(np.abs(rusanov.state()["h"] - dam.state()["h"])) <= 1e-12
    assert dam.options.to_dict()["flux"] == "local_lax_friedrichs"


def test_a_pointwise_source_of_your_own_decays_a_flow_at_its_rate():
    """Uniform flow on a flat periodic channel: hu(t) = hu0 exp(-t/2) (to the integrator's
    order; SSP-RK2 at this step: within 1e-5)."""
    sim = sphsw_ti.Simulation((0.0, 1.0), 40, h0=1.0, hu0=0.3, bc="periodic",
                              source=linear_drag, integrator="ssprk2")
    sim.run(1.0)
    hu = sim.state()["hu"]
    assert np.allclose(hu, 0.3 * np.exp(-0.5), rtol=1e-5, atol=0)
    assert np.ptp(hu) <= 1e-14


def uniform_channel(depth=1.0, velocity=0.5, length=4.0, g=9.81):
    """A problem of one's own: uniform flow through a periodic channel; exact: itself."""
    return problems.Setup(lambda x: np.zeros_like(x), lambda x: np.full_like(x, depth),
                          lambda x: np.full_like(x, depth * velocity),
                          lambda x, t: (np.full_like(x, depth), np.full_like(x, depth * velocity)),
                          domain=(0.0, length), bc=["periodic", "periodic"], t_end=1.0)


def test_a_problem_of_your_own_runs_from_a_case_file(tmp_path):
    problems.register(uniform_channel)
    path = tmp_path / "channel.toml"
    path.write_text('description = "uniform flow"\nproblem = "uniform_channel"\nn = 64\n'
                    '[parameters]\ndepth = 0.7\nvelocity = 1.1\n')
    case = cases.load(path)
    res = runner.run_case(case)
    assert res["exact"]["applies"] and res["errors"][-1]["L1"] <= 1e-14
    with pytest.raises(ValueError, match="bundled"):
        problems.register(uniform_channel, name="dam_break")


def test_a_case_file_cannot_run_code_unless_allowed(tmp_path):
    path = tmp_path / "exit.toml"
    path.write_text('description = "x"\nproblem = "os:_exit"\nn = 64\ndomain = [0.0, 1.0]\n'
                    't_end = 1.0\n[parameters]\nstatus = 7\n')
    with pytest.raises(cases.CaseError, match=r"names Python code \(module:function\)"):
        cases.load(path)
