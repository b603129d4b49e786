import pytest

import sphsw_ti


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    """One Taichi runtime for the whole session (ti.init on the CPU, f64, no fast-math)."""
    return sphsw_ti.init("cpu")
