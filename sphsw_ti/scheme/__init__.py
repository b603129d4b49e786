"""The pair scheme: two-point fluxes, reconstruction and limiters, and the well-balanced pair
and source terms of each balance (``base.PairScheme`` is the interface)."""
from .auto import AutoBalance
from .moving import MovingBalance
from .rest import RestBalance

BALANCES = {"rest": RestBalance, "moving": MovingBalance, "auto": AutoBalance}


def pair_scheme(choices, fields):
    """The pair scheme of the solver's compile-time ``choices`` (``Choices``, ``run/solver.py``) on
    ``fields``: the balance it names; on a flat bed the rest balance's flat path for every
    balance (at order 1 the moving balance's reconstruction is the identity there; at order 2
    it is not, and ``Scene.flags`` never compiles ``flat`` for it; ``auto`` takes the rest pair
    on every pair of a flat bed)."""
    balance = "rest" if choices.flat else choices.balance
    return BALANCES[balance](choices, fields)
