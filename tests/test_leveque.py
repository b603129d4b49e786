"""LeVeque's small perturbation of a lake at rest over a bump (case leveque_perturbation, t = 0.2,
n = 400): the relative L1 error of the perturbation, ``sum |H - H_ref| / sum |H_ref - H0|``,
against the cell means of Clawpack order 2 (``sw_aug_1D``) at n = 6400, for both balances of
the default scheme (MUSCL–Hancock with MC on this wet scene), at most Clawpack order 2's at
n = 400 in the same run. Measured (against n = 12800, ``experiments/fully_well_balanced.py
leveque``): rest 0.1030, moving 0.0962, Clawpack 0.1068."""
import numpy as np
import pytest

from sphsw_ti import cases
from sphsw_ti.bench import reference
from sphsw_ti.bench import scenes as bench_scenes
from sphsw_ti.io import runner
pytest.importorskip("clawpack")


@pytest.mark.slow
@pytest.mark.peer
def test_leveque_perturbation_error_at_most_clawpack_order_2():
    from sphsw_ti.bench.peer import pyclaw_run
    n, n_ref = 400, 6400
    x, h, _, Z = pyclaw_run("leveque", n, 2)
    claw = reference.leveque_errors(x, h + Z, n_ref)["error"]
    base = cases.load(cases.find("leveque_perturbation"))
    for balance in ("rest", "moving"):
        res = runner.run_case(base.with_options(balance=balance), n=n)
        st = res["snapshots"][-1]
        assert res["integrator"] == "hancock"
        err = reference.leveque_errors(st["x"], st["h"] + st["Z"], n_ref)["error"]
        assert 0.0 < err <= claw, (balance, err, claw)
    assert np.isfinite(claw) and claw < 0.2
