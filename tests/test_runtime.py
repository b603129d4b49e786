"""Backends are never chosen silently: auto prefers a real GPU, else the CPU; an explicit
backend that cannot start, or that differs from the one already running, is an error."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import taichi as ti

import sphsw_ti
from sphsw_ti.runtime import shims
from sphsw_ti.runtime.fields import SceneValue

ROOT = Path(__file__).resolve().parent.parent


def _python(code):
    return subprocess.run([sys.executable, "-c", f"import sys; sys.path.insert(0, {str(ROOT)!r}); {code}"],
                          capture_output=True, text=True, timeout=300)


@pytest.mark.vulkan
@pytest.mark.subprocess
def test_auto_never_picks_a_software_vulkan():
    """With lavapipe installed, auto used to run on it 6.6x slower than the CPU."""
    proc = _python("import sphsw_ti; print(sphsw_ti.init('auto'))")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] in ("x64", "arm64", "cuda")


@pytest.mark.subprocess
def test_cuda_without_a_gpu_is_an_error_naming_it():
    proc = _python("import sphsw_ti\n"
                   "try:\n    print('ran on', sphsw_ti.init('cuda'))\n"
                   "except ValueError as e:\n    print('error:', e)")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout.strip().splitlines()[-1]
    if out != "ran on cuda":           # a machine with a CUDA GPU runs it
        assert out.startswith("error:") and "arch='cuda'" in out and "no cuda device" in out


def test_another_backend_than_the_running_one_is_refused():
    assert sphsw_ti.runtime.backend.current_arch() == "x64"
    with pytest.raises(ValueError, match="arch='cuda': Taichi already runs on 'x64'"):
        sphsw_ti.Simulation((0.0, 1.0), 50, arch="cuda")
    assert sphsw_ti.Simulation((0.0, 1.0), 50, arch="auto").backend == "x64"


class _Fields:
    """A scene's fields: the data a SceneValue reads."""

    def __init__(self):
        self.depth = ti.field(ti.f64, ())


@ti.data_oriented
class _Probe:
    """Reads a 0-d field through a SceneValue, as the pair schemes read theirs."""

    depth = SceneValue()

    def __init__(self, fields):
        self.scene = fields
        self.out = ti.field(ti.f32, (3,))

    @ti.kernel
    def probe(self, x: ti.f32):
        self.out[0] = shims.like(x, 0.1)                   # 0.1 rounded to f32
        self.out[1] = shims.cast_like(self.depth * 3.0, x)   # a scene value in x's type
        self.out[2] = 1.0 if ti.static(shims.inside_kernel()) else 0.0


def test_each_shim_of_taichis_private_api_works(capsys):
    """runtime/shims.py is the one place Taichi's private API is used: each shim here, so an
    upgrade that breaks one fails this test, not a kernel."""
    assert shims.is_initialized() and shims.arch_name() == "x64"
    assert not shims.inside_kernel()
    fields = _Fields()
    fields.depth[None] = 0.25
    s = _Probe(fields)
    assert s.depth == 0.25                       # outside a kernel: the number
    s.probe(1.0)
    out = s.out.to_numpy()
    assert out[0] == np.float32(0.1) and out[1] == np.float32(0.75) and out[2] == 1.0
    shims.print_taichi_header()
    assert "Taichi" in capsys.readouterr().out
