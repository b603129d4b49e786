"""Budgets a run's inputs are checked against before anything is allocated: the memory ``n``
particles imply, and the gauge samples a run records.

Memory of a run (``run_bytes``), measured with ``/usr/bin/time -v`` on ``sphsw run`` of a
dam break (f64, MUSCL–Hancock): at n = 1e6 with two output times 371 MB peak against 142 MB at
n = 1000 (Python, numpy and Taichi themselves), and at n = 2e6 864 MB with five output times
against 506 MB with one. That is about 190 bytes a particle with one output time and 45 more for
each further one: the lattice, the bed and the
initial state on the host (with the temporaries of checking them), the Taichi fields
(``h, hu, Z`` and the stage buffers) and, per output time, the snapshot ``x, Z, h, hu`` and its
copy in the results file. ``PARTICLE_BYTES`` and ``SNAPSHOT_BYTES`` round these up.

In the plane (``sphsw run`` of a 1000 x 1000 circular dam break, f64, a few steps): 392 MB peak
with one output time, 650 MB with five, 65 bytes a cell for each further one (a state's ``x, y,
Z, h, hu, hv`` and the stacked ``h, hu, hv``): ``PLANE_SNAPSHOT_BYTES``; the 392 MB, less the
~140 MB of Python, numpy and Taichi, is about ``PLANE_PARTICLE_BYTES`` a cell.

A sweep (``sweep_bytes``) keeps per member its states at the output times and its row, and
runs its batches as ensembles: measured on ``sphsw sweep stoker`` (n = 400, three output
times), 2000 members took 122 MB more than 10 did, 61 kB a member; ``MEMBER_BYTES`` and
``MEMBER_SNAPSHOT_BYTES`` (per particle) and ``MEMBER_ROW_BYTES`` give 68 kB there.

A run whose estimate exceeds ``MAX_MEMORY`` is refused unless forced; forced or not, it may not
exceed the memory the machine has available (``available_memory``).
"""
from __future__ import annotations

from ..runtime.memory import PARTICLE_BYTES, PLANE_PARTICLE_BYTES, gigabytes as _gb
from ..runtime.memory import available as available_memory

MAX_MEMORY = 4e9                 # bytes a run may take unless forced
MAX_MEMORY_TEXT = "4 GB"
MEMBER_BYTES = 64               # per particle and member: its ensemble fields
SNAPSHOT_BYTES = 48              # per particle and further output time (45 measured)
PLANE_SNAPSHOT_BYTES = 72        # the same in the plane (65 measured, below)
MEMBER_SNAPSHOT_BYTES = 32      # per particle, member and output time: h, hu and their copies
MEMBER_ROW_BYTES = 4096         # its table row, case and design point
MAX_GAUGE_SAMPLES = 1_000_000    # records x gauges of one run
MAX_POSITIONS = 10_000_000       # particle positions a case's [particles] file may hold
GAUGE_RECORD_BYTES = 432         # a record's tuple and its three arrays, plus 8 a gauge each


def run_bytes(n: int, snapshots: int = 1, *, plane: bool = False) -> float:
    """Estimated peak bytes of a run of ``n`` particles keeping ``snapshots`` output states
    (``plane``: a ``Simulation2D`` run, ``PLANE_PARTICLE_BYTES`` and ``PLANE_SNAPSHOT_BYTES``)."""
    particle, snapshot = ((PLANE_PARTICLE_BYTES, PLANE_SNAPSHOT_BYTES) if plane
                          else (PARTICLE_BYTES, SNAPSHOT_BYTES))
    return float(n) * (particle + snapshot * max(int(snapshots) - 1, 0))


def sweep_bytes(members: int, n: int, snapshots: int, gauge_samples: float = 0.0) -> float:
    """Estimated peak bytes of a sweep of ``members`` at ``n`` particles keeping ``snapshots``
    output states and ``gauge_samples`` gauge samples each."""
    per = (n * (MEMBER_BYTES + MEMBER_SNAPSHOT_BYTES * snapshots) + MEMBER_ROW_BYTES
           + 32.0 * gauge_samples)
    return float(members) * per


def plane_sweep_bytes(members: int, n, snapshots: int, gauge_samples: float = 0.0) -> float:
    """The same for a sweep of 2D cases on ``n = (nx, ny)``: the members run one after the
    other (one scene's ``PLANE_PARTICLE_BYTES`` a cell at a time), each keeping ``h, hu,
    hv`` at its output times and its bed (float64: 8 bytes each), its row and gauges."""
    cells = float(n[0]) * float(n[1])
    per = cells * 8.0 * (3 * snapshots + 1) + MEMBER_ROW_BYTES + 32.0 * gauge_samples
    return float(members) * per + cells * PLANE_PARTICLE_BYTES


def check_memory(what: str, need: float, *, force: bool = False, hint: str = ""):
    """Refuse (``ValueError``) ``need`` bytes over ``MAX_MEMORY`` unless ``force``, and over the
    available memory in any case; ``what`` says what needs them (``"n=2e8 with 3 output
    times"``), ``hint`` what to lower."""
    available = available_memory()
    lower = f"; lower {hint}" if hint else ""
    if need > available:
        raise ValueError(f"{what} needs about {_gb(need)} of memory, more than the "
                         f"{_gb(available)} this machine has available{lower}")
    if need > MAX_MEMORY and not force:
        raise ValueError(f"{what} needs about {_gb(need)} of memory; the limit is "
                         f"{MAX_MEMORY_TEXT}{lower}, or pass --force (force=True) to use up to "
                         f"the {_gb(available)} available")


def check_run_memory(n, snapshots: int, *, force: bool = False, where: str = ""):
    """``check_memory`` of a run of ``n`` particles (a pair ``(nx, ny)``: a ``Simulation2D``
    run of ``nx ny``) with ``snapshots`` output times."""
    prefix = f"{where}: " if where else ""
    plane = isinstance(n, (tuple, list))
    count = n[0] * n[1] if plane else n
    shown = f"[{n[0]}, {n[1]}]" if plane else n
    check_memory(f"{prefix}n={shown} with {snapshots} output time{'s' if snapshots != 1 else ''}",
                 run_bytes(count, snapshots, plane=plane), force=force,
                 hint="n (--n) or the output times")


def gauge_records(t_end: float, every: float) -> float:
    """Records of gauges sampled ``every`` seconds up to ``t_end`` (and at the start)."""
    return t_end / every + 1.0


def check_gauges(records: float, gauges: int, *, where: str = "", key: str = "every"):
    """Refuse (``ValueError``) more than ``MAX_GAUGE_SAMPLES`` records x gauges."""
    samples = records * gauges
    if not samples <= MAX_GAUGE_SAMPLES:
        prefix = f"{where}: " if where else ""
        raise ValueError(f"{prefix}[gauges] {key} gives about {records:.3g} records x {gauges} "
                         f"gauge{'s' if gauges != 1 else ''} = {samples:.3g} samples; the limit "
                         f"is {MAX_GAUGE_SAMPLES:.0e}: raise [gauges] {key} or shorten t_end")
