"""Every use of Taichi's private API, each behind one function (tests/test_runtime.py has a test
per shim, so a Taichi upgrade that breaks one is found here, not deep in a kernel).

Taichi 1.7 has no public way to ask whether it is initialized, which backend runs, whether
Python is being traced inside a kernel, to subscript a field from a traced Python helper, or
to read an expression's type inside a ``ti.func``; these are those ways.
"""

import taichi as ti
from taichi.lang import impl as _impl


def is_initialized() -> bool:
    """Whether ``ti.init`` has run in this process (and ``ti.reset`` has not undone it)."""
    return _impl.get_runtime().prog is not None


def arch_name() -> str:
    """Taichi's name of the running backend: ``x64``, ``arm64``, ``cuda``, ``vulkan``..."""
    return _impl.current_cfg().arch.name


def inside_kernel() -> bool:
    """Whether Python runs while Taichi traces a kernel (a ``ti.func`` body being compiled)."""
    return _impl.inside_kernel()


def subscript(field, *index):
    """``field[index]`` as a kernel expression, from Python code run while a kernel is traced
    (``index`` empty: a 0-d field's ``field[None]``)."""
    return _impl.subscript(None, field, *(index if index else (None,)))


@ti.func
def like(x, value: ti.template()):
    """The compile-time constant ``value`` in ``x``'s type: a float literal would make f32
    arithmetic f64 (Taichi promotes to ``default_fp``)."""
    return ti.cast(value, x.ptr.get_rvalue_type())


@ti.func
def cast_like(value, x):
    """The run-time ``value`` cast to ``x``'s type."""
    return ti.cast(value, x.ptr.get_rvalue_type())


def print_taichi_header():
    """Taichi's version banner (``sphsw --verbose``), which importing it would print by default."""
    from taichi._lib.utils import _print_taichi_header
    _print_taichi_header()
