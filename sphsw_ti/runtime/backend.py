"""Taichi start-up: one ``ti.init`` per process, shared by every simulation.

``arch``: ``"cpu"``; ``"cuda"`` or ``"vulkan"`` (an error where that backend cannot start:
Taichi itself would fall back to the CPU without a word); ``"auto"``: CUDA where a CUDA GPU
exists, else the CPU (a software Vulkan such as lavapipe is never chosen by ``auto``: it runs
this scheme several times slower than the CPU backend). Once started, the process keeps its
backend: asking for another one is an error that names both.
"""
from __future__ import annotations

import os
import time

import taichi as ti

from . import shims

ARCHS = ("cpu", "cuda", "vulkan", "auto")
CPU_BACKENDS = ("x64", "arm64")
GPU_BACKENDS = ("cuda", "vulkan", "metal", "opengl", "gles", "amdgpu", "dx11", "dx12")
_LOG_LEVEL = [ti.WARN]      # the level set through ``init``/``set_log_level``


def set_log_level(level):
    """Taichi's log level, remembered so that code that mutes Taichi for a moment
    (``viz.render``) restores this one, not its own default."""
    _LOG_LEVEL[0] = level
    ti.set_logging_level(level)


def log_level():
    return _LOG_LEVEL[0]


STALE_LOCK_S = 60.0          # a cache lock older than this was left by a killed process


def offline_cache_path(options=None) -> str:
    """Where Taichi keeps its offline cache: ``offline_cache_file_path`` if given, else
    ``TI_OFFLINE_CACHE_FILE_PATH``, else Taichi's default ``~/.cache/taichi/ticache``."""
    given = (options or {}).get("offline_cache_file_path") or os.environ.get(
        "TI_OFFLINE_CACHE_FILE_PATH")
    return os.path.abspath(os.path.expanduser(given or os.path.join("~", ".cache", "taichi",
                                                                      "ticache")))


def clear_stale_cache_lock(path=None, max_age=STALE_LOCK_S) -> bool:
    """Remove the offline cache's ``ticache.lock`` when it is older than ``max_age`` seconds.

    Taichi 1.7 locks its cache by creating that file (``O_EXCL``), tries 5 times 50 ms apart,
    and otherwise skips the cache with "Lock .../ticache.lock failed. Please run 'ti cache
    clean'". Loading or saving the cache's index holds the lock for well under a second, so
    an old lock file is one a killed process left, and would make every later process skip
    the cache (and say so); returns whether one was removed."""
    lock = os.path.join(path or offline_cache_path(), "ticache.lock")
    try:
        if time.time() - os.stat(lock).st_mtime > max_age:
            os.unlink(lock)
            return True
    except OSError:
        pass
    return False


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


def cuda_driver_present() -> bool:
    """Whether the CUDA driver library loads. Without it ``ti.init(arch=ti.cuda)`` falls back
    to the CPU, and the ``ti.reset()`` that undoes that fallback crashed the process at exit
    about one run in six (SIGSEGV after the error was printed), so no CUDA start is tried."""
    import ctypes
    for name in ("libcuda.so.1", "libcuda.so", "nvcuda.dll"):
        try:
            ctypes.CDLL(name)
            return True
        except OSError:
            continue
    return False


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
    _LOG_LEVEL[0] = options["log_level"]
    clear_stale_cache_lock(offline_cache_path(options))
    if arch == "cuda" and not cuda_driver_present():
        raise ValueError(f"arch='cuda': no cuda device could be started here (no CUDA driver "
                         f"library); use arch='cpu' or 'auto'")
    if arch == "auto" and not cuda_driver_present():
        arch = "cpu"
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
