"""Taichi start-up: one ``ti.init`` per process, shared by every simulation."""
from __future__ import annotations

import taichi as ti

ARCHS = {"cpu": "cpu", "cuda": "cuda", "vulkan": "vulkan", "auto": "gpu"}


def is_initialized() -> bool:
    return ti.lang.impl.get_runtime().prog is not None


def current_arch() -> str | None:
    """Taichi's name of the running backend (``x64``, ``cuda``, ``vulkan``...), or None."""
    return ti.lang.impl.current_cfg().arch.name if is_initialized() else None


def init(arch: str = "cpu", **options) -> str:
    """Start Taichi on ``arch`` unless it is already running; returns the backend in use.

    ``fast_math`` is off: the scheme's exact identities (mirror-wall mass balance, the lake at
    rest) rely on IEEE arithmetic being evaluated as written. ``advanced_optimization`` is off:
    Taichi's own IR passes quadrupled the compile time of a scene (order 2, SSP-RK2: 6.4 s ->
    1.6 s to build and run the first step) for the same bits and a mixed effect on speed
    (order 2 SSP-RK2 +6%, order 1 Euler -8% at n = 1e6); LLVM still optimizes the kernels.
    """
    if arch not in ARCHS:
        raise ValueError(f"arch must be one of {sorted(ARCHS)}, got {arch!r}")
    if not is_initialized():
        options.setdefault("default_fp", ti.f64)
        options.setdefault("fast_math", False)
        options.setdefault("advanced_optimization", False)
        options.setdefault("log_level", ti.WARN)
        ti.init(arch=getattr(ti, ARCHS[arch]), **options)
    return current_arch()
