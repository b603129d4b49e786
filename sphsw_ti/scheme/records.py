"""Named records of a pair scheme: a particle's state, its limited slopes, a pair's values and
a particle's pair sums, each a Taichi struct type with named members.

A scheme declares its records (``Record(real, ("h", "H", ...))``) and reads and writes them by
name (``state.h``, ``pair.mass``). The assembly keeps them in register matrices while it sweeps
(a window of pair values, the states of a stencil); it moves them as rows with ``pack`` and
``unpack`` and never reads a slot, so no slot carries a meaning the assembly knows.
"""
import taichi as ti


@ti.data_oriented
class Record:
    """A struct type of real members ``names`` (``type``), and its packing into a vector."""

    def __init__(self, real, names):
        self.real = real
        self.names = tuple(names)
        self.size = len(self.names)
        self.type = ti.types.struct(**{name: real for name in self.names})

    @ti.func
    def pack(self, record):
        """The members of ``record`` in order, as a vector."""
        return ti.Vector([record.entries[name] for name in ti.static(self.names)], dt=self.real)

    @ti.func
    def unpack(self, vector):
        """The record whose members are ``vector``'s entries, in order."""
        return self.type(**{name: vector[j] for j, name in enumerate(ti.static(self.names))})

    @ti.func
    def row(self, matrix: ti.template(), j: ti.template()):
        """The record stored as row ``j`` (compile-time) of a register matrix."""
        return self.type(**{name: matrix[j, c] for c, name in enumerate(ti.static(self.names))})

    @ti.func
    def zero(self):
        return self.type(**{name: 0.0 for name in ti.static(self.names)})
