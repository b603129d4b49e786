import pytest

import sphsw_ti


def pytest_collection_modifyitems(items):
    """A test that needs GGUI (the ``ggui`` fixture, directly or through another) is a ``window``
    test: the marker follows the need, so ``-m "not window"`` leaves out exactly those."""
    for item in items:
        if "ggui" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.window)


@pytest.fixture(scope="session", autouse=True)
def taichi_cpu():
    """One Taichi runtime for the whole session (ti.init on the CPU, f64, no fast-math)."""
    return sphsw_ti.init("cpu")


@pytest.fixture(scope="session")
def ggui():
    """Skips a test that needs GGUI when no Vulkan device exists (every GGUI test uses this)."""
    from sphsw_ti.viz import render
    if not render.ggui_available():
        pytest.skip(f"GGUI needs Vulkan, none here ({render.ggui_reason()}); "
                    "apt-get install mesa-vulkan-drivers for a software one")
    return True


@pytest.fixture()
def refuse_build(monkeypatch):
    """Makes building a solver or acquiring fields fail: bad input must be refused before."""
    from sphsw_ti.runtime import pool
    from sphsw_ti.run import solver
    def refuse(*args, **kwargs):
        raise AssertionError("the solver must not be built from invalid input")
    monkeypatch.setattr(solver, "Solver", refuse)
    # on the class: undoing a patch of the instance leaves the method as an instance attribute,
    # which would hide every later patch of FieldPool.acquire (test_fuzz's)
    monkeypatch.setattr(pool.FieldPool, "acquire", refuse)
