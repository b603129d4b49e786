"""Pinned figures of every bundled case, package defaults, n = 400: a change of accuracy (a 2x
loss fails at +-3%) or an unexplained change of the numbers is noticed here.

Every value below was measured with

    PYTHONPATH=. python tests/test_regression.py

which prints the figure this test asserts for each case (measured on 2026-12-13 with the
package defaults: order 2, kappa 2, MC (minmod at moving bores), HLL, cfl 0.9, f64, CPU,
balance="auto" (since issue 22; the rest balance before), and
``integrator="auto"``:
MUSCL–Hancock on the cases that start wet everywhere, SSP-RK2 on those that start with dry
areas — ritter, thacker, dressler, sampson, rain_on_slope). Re-measure after an intended change
of the scheme and say why the numbers moved in the commit.

The switch of the wet cases from SSP-RK2 to MUSCL–Hancock (half the steps, one stage each:
2-3x less time) moved them at n = 400 (the SSP-RK2 value in the comment): better on stoker
(-19%), bump_subcritical (-9.1%) and bump_transcritical_shock (-3.3%); **worse** (a finding) on
macdonald_transcritical (+6.7%: the steady state of a one-stage update depends on dt); within
2% on the others. The bore limiter (minmod on the particles that straddle a moving bore, which
removes MC's post-shock oscillation) moved stoker by +6.2% (worse, a finding), the others by
at most 1.8%. Limiting X there too and leaving out jumps of the bed under a smooth surface
(issue 22, docs/fully_well_balanced.md §8) moved bump_transcritical_shock by -3.8%, thacker by
-4.2%, macdonald_transcritical by -1.1%, sampson back to its value before the bore limiter
(-0.02%), the others by less than 0.03%. The default balance="auto" (issue 22: it converges at
bed steps) moved bump_transcritical_shock by -0.73%, thacker by +0.31% and sampson by +0.27%
(worse, findings), macdonald_subcritical / supercritical by +0.03% / +0.01%, the river's volume
by +0.03%; stoker, ritter, dressler, rain_on_slope, bump_subcritical, bump_transcritical and
macdonald_transcritical keep their figures to the 7 digits pinned (Stoker's are the same bits:
a flat bed takes the rest balance's flat path). Re-measured 2026-12-24.
"""
import numpy as np
import pytest

from sphsw_ti import cases
from sphsw_ti.io import runner
N = 400
REL = 0.03

# case: L1(h) against the exact solution at the final output time (package defaults, n = 400)
PINNED_L1 = {
    # 3.155737e-05 before the characteristic open ends (docs/open_boundaries.md), 3.361723e-05
    # with them (6.5% worse, a finding); 3.8% better again with the order-2 continued ghosts
    # 2.938383e-05 before MUSCL–Hancock's unclipped midpoints (docs/scheme_notes.md §2e)
    "bump_subcritical": 2.258082e-05,     # 3.233943e-05 with SSP-RK2
    "bump_transcritical": 3.495052e-05,   # 3.985427e-05 with SSP-RK2; 4.040864e-05 clipped
    # 3.613605e-04 before the open ends, 3.607438e-04 with them; +0.15% with the continued ghosts
    # 3.492406e-04 before the bore limiter
    # 3.498604e-04 with the clipped midpoints and minmod at moving bores (+0.08% now)
    # 3.501333e-04 with balance="rest" (the default before balance="auto")
    "bump_transcritical_shock": 3.475726e-04,     # 3.612893e-04 with SSP-RK2
    "ritter": 7.878314e-04,
    # 1.308988e-03 before the bore limiter (minmod on the particles at the moving bore): 6.2%
    # worse, a finding (its direct run to t = 3 without the case's output times: 1.298e-3
    # against 1.306e-3; the TV excess over the exact solution 3.0% either way)
    # 1.390021e-03 before the unclipped midpoints, which need no bore limiter (10% better)
    "stoker": 1.250566e-03,          # 1.616999e-03 with SSP-RK2
    # 1.129544e-04 before the pair-fraction bound over tall bottoms (docs/tall_topography.md):
    # 23% worse at n = 400, a finding
    # 1.392136e-04 before the bore limiter; 1.386745e-04 before its surface test and its X
    # 1.328941e-04 with balance="rest" (+0.31 % with auto, a finding)
    "thacker": 1.333091e-04,
    "dressler": 4.235392e-03,       # against the asymptotic solution (its own error dominates)
    # before the characteristic open ends: 1.910962e-03, 6.266506e-03, 1.493076e-03; with them
    # (flat ghosts): 9.249124e-04, 7.485225e-04, 9.534468e-04; the order-2 open ends continue
    # the steady profile (boundary.continue_ghost, docs/open_boundaries.md §9):
    # with SSP-RK2: 1.124662e-05, 1.456206e-05, 4.009362e-04
    # 1.115085e-05 and 1.466350e-05 with balance="rest" (+0.03 % and +0.01 % with auto)
    "macdonald_subcritical": 1.115408e-05,
    "macdonald_supercritical": 1.466553e-05,
    # mostly the jump; 4.276137e-04 before the bore limiter (+1.8%: the jump moves into place)
    # 4.341474e-04 before the unclipped midpoints without the bore limiter
    "macdonald_transcritical": 4.244143e-04,
    # 2.631085e-03 with the first form of the tall-bottom bound; 2.521324e-03 before the bore
    # limiter
    # 2.521812e-03 with balance="rest" (+0.27 % with auto, a finding)
    "sampson": 2.528674e-03,
}
LAKE_AT_REST_L1 = 1e-15          # measured 5.3e-17: the lake at rest is kept to round-off
# LeVeque's perturbation has no exact solution: the crest max(H) - 1 of the waves at t_end
# (0.01 initially; numerical diffusion lowers it, so an accuracy loss shows here)
LEVEQUE_CREST = 5.714294e-03          # 5.741052e-03 with SSP-RK2; 5.641447e-03 clipped; 5.714282e-03 rest
# rain on a slope has no closed-form depth: the last particle's discharge hu at t_end (the
# outflow at steady state is rate x length = 0.05, tested in test_friction.py); 5.000000e-02
# with flat open-end ghosts (the particle at x = L - dx/2 carries R x = 4.99375e-02): its error
# 1.25e-3 -> 4.09e-3 of R L (a finding) while the mean error falls 1.26e-4 -> 8.2e-5
RAIN_OUTFLOW = 5.014193e-02
# the river reach has no exact solution: the water in the reach at t_end (m^2, sum h dx)
# at n = 400 (the case runs n = 2000); 5.864730e+04 frictionless, with Manning n = 0.033 (and its
# backwater initial surface) the reach holds more water
RIVER_VOLUME = 8.518734e+04           # 8.516341e+04 with SSP-RK2; 8.516301e+04 with balance="rest"


def test_every_bundled_case_is_pinned():
    pinned = set(PINNED_L1) | {"lake_at_rest_bump", "leveque_perturbation", "rain_on_slope",
                               "river"}
    assert {path.stem for path in cases.bundled()} == pinned


def final(name):
    return runner.run_case(cases.load(cases.find(name)), n=N)


def leveque_crest(result):
    st = result["snapshots"][-1]
    return float(np.max(st["h"] + st["Z"]) - 1.0)


@pytest.mark.heavy
@pytest.mark.parametrize("name", sorted(PINNED_L1))
def test_l1_error_is_the_pinned_value(name):
    l1 = final(name)["errors"][-1]["L1"]
    assert l1 == pytest.approx(PINNED_L1[name], rel=REL), (name, l1)


def test_lake_at_rest_bump_stays_at_rest():
    assert final("lake_at_rest_bump")["errors"][-1]["L1"] <= LAKE_AT_REST_L1


def rain_outflow(result):
    return float(result["snapshots"][-1]["hu"][-1])


@pytest.mark.heavy
def test_rain_on_slope_outflow_is_the_pinned_value():
    outflow = rain_outflow(final("rain_on_slope"))
    assert outflow == pytest.approx(RAIN_OUTFLOW, rel=REL), outflow


def river_volume(result):
    st = result["snapshots"][-1]
    return float(np.sum(st["h"]) * (st["x"][1] - st["x"][0]))


@pytest.mark.heavy
def test_river_volume_is_the_pinned_value():
    volume = river_volume(final("river"))
    assert volume == pytest.approx(RIVER_VOLUME, rel=REL), volume


@pytest.mark.heavy
def test_leveque_perturbation_crest_is_the_pinned_value():
    crest = leveque_crest(final("leveque_perturbation"))
    assert crest == pytest.approx(LEVEQUE_CREST, rel=REL), crest


if __name__ == "__main__":
    import sphsw_ti
    sphsw_ti.init("cpu")
    for name in sorted(path.stem for path in cases.bundled()):
        result = final(name)
        if name == "leveque_perturbation":
            print(f"{name}: max(H) - 1 = {leveque_crest(result):.6e}")
        elif name == "rain_on_slope":
            print(f"{name}: outflow hu = {rain_outflow(result):.6e}")
        elif name == "river":
            print(f"{name}: volume = {river_volume(result):.6e}")
        else:
            print(f"{name}: L1(h) = {result['errors'][-1]['L1']:.6e} at t = "
                  f"{result['errors'][-1]['t']}")
