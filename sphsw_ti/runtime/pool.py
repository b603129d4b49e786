"""The pool of free field trees: a dropped scene's fields (and the solvers compiled on them)
go to the next scene of the same shape, so a program that builds many ``Simulation`` objects
neither grows without bound nor compiles each time. At most ``keep`` free trees are kept per
shape; the rest are destroyed."""
from __future__ import annotations

import threading

from .fields import SceneFields

POOL_KEEP = 2


class FieldPool:
    """Free field trees by shape; ``acquire`` reuses one or builds one (``make(**shape)``),
    ``release`` returns it."""

    def __init__(self, keep: int = POOL_KEEP, make=SceneFields):
        self.keep, self.make = keep, make
        self.free: dict[tuple, list] = {}
        self.lock = threading.Lock()
        self.built = 0

    @staticmethod
    def key_of(shape: dict) -> tuple:
        return tuple(sorted(shape.items(), key=lambda kv: kv[0]))

    def acquire(self, **shape):
        key = self.key_of(shape)
        with self.lock:
            free = self.free.get(key)
            if free:
                fields = free.pop()
                fields.clear_run_state()
                return fields
        self.built += 1
        fields = self.make(**shape)
        fields.key = key
        return fields

    def release(self, fields):
        with self.lock:
            free = self.free.setdefault(fields.key, [])
            if len(free) < self.keep:
                free.append(fields)
                return
        fields.destroy()


POOL = FieldPool()
