"""Goutal–Maurel bump flows run to steady state (stop on the residual) against the exact solutions."""

import numpy as np
import pytest

from sphsw_ti import cases
def _steady(name, **solver):
    case = cases.load(cases.find(name)).with_options(**solver)
    sim = case.simulation(400)
    residual = sim.run_to_steady(tol=1e-9, t_max=300.0, interval=1.0)
    st = sim.state()
    h_exact = case.setup().exact(st["x"], st["t"])[0]
    q = case.parameters["q"]
    return residual, float(np.mean(np.abs(st["h"] - h_exact))), float(np.max(np.abs(st["hu"] - q)) / q)


# bounds 3x the measured L1 and about 2x the measured discharge deviation (2026-12-13; they
# were 2e-3 / 1e-3 and 1%, 50x and 38x above the L1 measured)
@pytest.mark.parametrize("name, options, l1_bound, hu_bound", [
    # SSP-RK2 + MC: measured t = 84, L1 3.99e-5, hu within 0.25%. The default (MUSCL-Hancock,
    # this scene starts wet) with MC ends in a limit cycle at the crest (residual 6.4e-6 at
    # t = 300, L1 4.04e-5); with van Albada it reaches the tolerance at t = 84 (L1 3.67e-5)
    ("bump_transcritical", {"integrator": "ssprk2"}, 1.2e-4, 0.005),
    ("bump_transcritical", {"limiter": "van_albada"}, 1.2e-4, 0.005),
    # MC and minmod end in a limit cycle at the crest here with either integrator (residual
    # 2e-4 to 2e-3); van Albada reaches the tolerance (measured with MUSCL-Hancock: t = 264,
    # L1 2.54e-5; with SSP-RK2: t = 270, L1 2.66e-5, hu within 0.11%)
    ("bump_subcritical", {"limiter": "van_albada"}, 8e-5, 0.0025),
])
@pytest.mark.heavy
def test_bump_flow_reaches_steady_state(name, options, l1_bound, hu_bound):
    residual, l1, hu_dev = _steady(name, **options)
    assert residual < 1e-9
    assert l1 <= l1_bound, l1
    assert hu_dev <= hu_bound, hu_dev      # discharge near q at every particle
