"""Issue 22 item 1 on seeded random members of the steps family (``bench.families``): dam
breaks over up- and down-steps of 5-60 % of the upstream depth onto wet and dry beds. The
default converges to the energy-conserving solution (``exact.step_dam_break_general``), where
``balance="rest"`` converged to a jump relation that loses energy at the step (order 0.36 and
up to 19x Clawpack at n = 3200, ``docs/families.md``)."""
import math

import pytest

from sphsw_ti.bench import families

STEPS = families.FAMILIES["steps"]


def _l1(p, n, **options):
    scene = STEPS.scene(p)
    x, h, hu, Z, t, history, _ = families._run_sphsw(scene, n, options, 0.0)
    return STEPS.errors(p, x, h, hu, Z, t, history)["error"]


@pytest.mark.heavy
@pytest.mark.parametrize("seed", [22, 5])
def test_the_default_converges_at_bed_steps(seed):
    # measured, n = 400 -> 1600, per member: orders 0.85 to 1.03 (seed 22), 0.98 to 1.12 (seed 5)
    for p in families.members(STEPS, 4, seed):        # up/down x wet/dry
        coarse, fine = _l1(p, 400), _l1(p, 1600)
        order = math.log(coarse / fine) / math.log(4.0)
        print(f"\n{p}: L1 {coarse:.3e} -> {fine:.3e}, order {order:.2f}")
        assert order >= 0.8, (p, coarse, fine, order)
