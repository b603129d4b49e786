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


def run_on_vulkan(script, out):
    """Run ``script`` (Python source that writes its arrays to ``sys.argv[1]`` and exits 3
    without a Vulkan device) in a fresh process from the repository; skip where it exits 3,
    else its ``np.load(out)``."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import numpy as np
    root = Path(__file__).resolve().parent.parent
    proc = subprocess.run([sys.executable, "-c", script, str(out)], capture_output=True,
                          text=True, timeout=600, cwd=root,
                          env={**os.environ, "PYTHONPATH": str(root)})
    if proc.returncode == 3:
        pytest.skip(f"no Vulkan device here ({proc.stdout.strip()})")
    assert proc.returncode == 0, proc.stderr[-2000:]
    return np.load(out)


THACKER_ON_VULKAN = """
import sys, numpy as np, sphsw_ti
from sphsw_ti.equations import exact
sys.path.insert(0, "tests")
try:
    sphsw_ti.init("vulkan")
except ValueError as exc:
    print(exc); sys.exit(3)
{setup}
sim = sphsw_ti.Simulation2D(((0, 4), (0, 4)), arch="vulkan",
                            topography=exact.thacker_paraboloid_topography,
                            h0=lambda x, y: exact.thacker_paraboloid(x, y, 0.0)[0], **where)
sim.run(0.5)
st = sim.state()
np.savez(sys.argv[1], h=st["h"], hu=st["hu"], hv=st["hv"], steps=st["steps"],
         residual=sim.mass_balance()["residual"])
"""


def check_thacker_on_vulkan(tmp_path, setup, where):
    """Thacker's paraboloid to t = 0.5 on lavapipe (``setup``: code that defines ``where``,
    the particles' arguments) against the CPU's run with ``where``: the same steps, the
    state to 1e-13, the mass to round-off."""
    from sphsw_ti.equations import exact
    import numpy as np
    vk = run_on_vulkan(THACKER_ON_VULKAN.format(setup=setup), tmp_path / "vk.npz")
    sim = sphsw_ti.Simulation2D(((0, 4), (0, 4)), topography=exact.thacker_paraboloid_topography,
                                h0=lambda x, y: exact.thacker_paraboloid(x, y, 0.0)[0],
                                **where).run(0.5)
    st = sim.state()
    assert int(vk["steps"]) == st["steps"]
    for key in ("h", "hu", "hv"):
        assert np.abs(vk[key] - st[key]).max() <= 1e-13
    assert abs(float(vk["residual"])) <= 1e-14 * sim.initial_mass
