"""Taichi start-up: one ``ti.init`` per process, shared by every simulation.

``arch``: ``"cpu"``; ``"cuda"`` or ``"vulkan"`` (an error where that backend cannot start:
Taichi itself would fall back to the CPU without a word); ``"auto"``: CUDA where a CUDA GPU
exists, else the CPU (a software Vulkan such as lavapipe is never chosen by ``auto``: it runs
this scheme several times slower than the CPU backend). Once started, the process keeps its
backend: asking for another one is an error that names both.
"""
from __future__ import annotations

import taichi as ti

from . import shims

ARCHS = ("cpu", "cuda", "vulkan", "auto")
CPU_BACKENDS = ("x64", "arm64")
GPU_BACKENDS = ("cuda", "vulkan", "metal", "opengl", "gles", "amdgpu", "dx11", "dx12")


def is_initialized() -> bool:
    return shims.is_initialized()


def current_arch() -> str | None:
    """Taichi's name of the running backend (``x64``, ``cuda``, ``vulkan``...), or None."""
    return shims.arch_name() if is_initialized() else None


def is_gpu(backend: str) -> bool:
    return backend in GPU_BACKENDS


def _matches(arch: str, backend: str) -> bool:
    if arch == "cpu":
        return backend in CPU_BACKENDS
    if arch == "auto":
        return backend in CPU_BACKENDS or backend == "cuda"
    return backend == arch


def init(arch: str = "cpu", **options) -> str:
    """Start Taichi on ``arch`` unless it is already running; returns the backend in use.

    ``fast_math`` is off: the scheme's exact identities (mass balance, the lake at rest) rely
    on IEEE arithmetic being evaluated as written. ``advanced_optimization`` is off: Taichi's
    own IR passes quadrupled the compile time of a scene for the same bits and a mixed effect
    on speed; LLVM still optimizes the kernels.
    """
    if arch not in ARCHS:
        raise ValueError(f"arch must be one of {sorted(ARCHS)}, got {arch!r}")
    if is_initialized():
        backend = current_arch()
        if not _matches(arch, backend):
            raise ValueError(f"arch={arch!r}: Taichi already runs on {backend!r} in this process "
                             f"(one backend per process); start a new process for {arch!r}")
        return backend
    options.setdefault("default_fp", ti.f64)
    options.setdefault("fast_math", False)
    options.setdefault("advanced_optimization", False)
    options.setdefault("log_level", ti.WARN)
    wanted = {"cpu": ti.cpu, "cuda": ti.cuda, "vulkan": ti.vulkan, "auto": ti.cuda}[arch]
    ti.init(arch=wanted, **options)
    backend = current_arch()
    if not _matches(arch, backend) or (arch in ("cuda", "vulkan") and backend != arch):
        ti.reset()
        if arch != "auto":
            raise ValueError(f"arch={arch!r}: no {arch} device could be started here "
                             f"(Taichi fell back to {backend!r}); use arch='cpu' or 'auto'")
        ti.init(arch=ti.cpu, **options)
        backend = current_arch()
    return backend
