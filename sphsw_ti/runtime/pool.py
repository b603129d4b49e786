"""The pool of free field trees: a dropped scene's fields (and the solvers compiled on them)
go to the next scene of the same shape, so a program that builds many ``Simulation`` objects
neither grows without bound nor compiles each time (the particles come in size classes,
``fields.size_for``, so nearby ``n`` share a shape).

Bounds: at most ``keep`` free trees per shape, at most ``max_free`` free trees and
``max_free_bytes`` of them in all; beyond either the least recently released tree is
destroyed (its fields freed; Taichi keeps the code compiled for it, about 10 MB a shape, which
the size classes bound)."""
from __future__ import annotations

import threading
from collections import OrderedDict

from .fields import SceneFields

POOL_KEEP = 2
MAX_FREE = 8
MAX_FREE_BYTES = 1 << 29          # 512 MB of free fields in all


class FieldPool:
    """Free field trees by shape; ``acquire`` reuses one or builds one (``make(**shape)``),
    ``release`` returns it."""

    def __init__(self, keep: int = POOL_KEEP, make=SceneFields, max_free: int = MAX_FREE,
                 max_free_bytes: int = MAX_FREE_BYTES):
        self.keep, self.make = keep, make
        self.max_free, self.max_free_bytes = max_free, max_free_bytes
        self.free: dict[tuple, list] = {}
        self.recent: OrderedDict = OrderedDict()      # id -> tree, least recently released first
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
                self.recent.pop(id(fields), None)
                fields.clear_run_state()
                return fields
        self.built += 1
        fields = self.make(**shape)
        fields.key = key
        return fields

    def release(self, fields):
        doomed = []
        with self.lock:
            free = self.free.setdefault(fields.key, [])
            if len(free) < self.keep:
                free.append(fields)
                self.recent[id(fields)] = fields
            else:
                doomed.append(fields)
            while self.recent and (len(self.recent) > self.max_free
                                   or sum(f.bytes for f in self.recent.values()) > self.max_free_bytes):
                _, oldest = self.recent.popitem(last=False)
                self.free[oldest.key].remove(oldest)
                doomed.append(oldest)
        for f in doomed:
            f.destroy()

    def free_bytes(self) -> int:
        with self.lock:
            return sum(f.bytes for f in self.recent.values())


POOL = FieldPool()
