import re

import numpy as np
import pytest

from sphsw_ti.discretization.kernels import KERNELS
from sphsw_ti.discretization.lattice import lattice_gradient


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_kernel_is_normalized_even_with_odd_derivative(name):
    k = KERNELS[name]
    r = np.linspace(-1.0, 1.0, 400001)
    assert np.trapezoid(k.W(r, 1.0), r) == pytest.approx(1.0, abs=1e-8)
    assert np.allclose(k.W(r, 1.0), k.W(-r, 1.0))
    assert np.allclose(k.dW(r, 1.0), -k.dW(-r, 1.0))
    assert abs(np.trapezoid(k.dW(r, 1.0), r)) < 1e-10
    # derivative matches a finite difference of W
    rr = np.linspace(-0.9, 0.9, 37)
    fd = (k.W(rr + 1e-6, 1.0) - k.W(rr - 1e-6, 1.0)) / 2e-6
    assert np.allclose(k.dW(rr, 1.0), fd, atol=1e-5)


@pytest.mark.parametrize("kappa, moment", [(2, 0.53), (3, 0.85), (4, 0.992), (6, 1.04), (8, 1.02)])
def test_bell_lattice_moment_matches_scheme_note(kappa, moment):
    assert lattice_gradient("bell", kappa, 0.01).moment == pytest.approx(moment, abs=0.006)


@pytest.mark.parametrize("name", sorted(KERNELS))
@pytest.mark.parametrize("kappa", [1.5, 2.0, 3.0, 4.5])
def test_renormalized_gradient_is_exact_on_linear_functions(name, kappa):
    dx = 0.037
    grad = lattice_gradient(name, kappa, dx)
    # sum_k c_k (f(x + k dx/2) - f(x - k dx/2)) for f(x) = 3x must give 3 (midpoint pair values)
    value = sum(c * 3.0 * k * dx for k, c in enumerate(grad.coefficients, start=1))
    assert value == pytest.approx(3.0, rel=1e-12)
    assert all(c > 0 for c in grad.coefficients)
    assert grad.reach == int(np.ceil(kappa)) - 1


def test_three_point_limit_has_unit_cfl_sum():
    # with kappa <= 2 only nearest neighbours count: the scheme is a 3-point FV scheme
    grad = lattice_gradient("bell", 2.0, 0.1)
    assert grad.reach == 1 and grad.abs_sum * 0.1 == pytest.approx(1.0)


@pytest.mark.parametrize("bad", [1.0, 0.5, -3.0, float("nan"), 17.0])
def test_bad_kappa(bad):
    with pytest.raises(ValueError, match=re.escape("kappa must be in (1, 16], got ")):
        lattice_gradient("bell", bad, 0.1)
