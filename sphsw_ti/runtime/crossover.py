"""Where the time loop switches from many steps per serial launch to one parallel launch per
step: below ``serial_below()`` particles the serial loop wins (a parallel dispatch costs about
90 µs on a CPU). The default, 2e4, was measured on the 2-core machine this was written on;
``sphsw bench`` measures the machine it runs on and records it in ``SERIAL_BELOW_FILE`` (keyed
by host name and core count), which is read once, on first use, never at import."""
from __future__ import annotations

import functools
import json
import os
import platform
from pathlib import Path

DEFAULT_SERIAL_BELOW = 20_000


def serial_below_file() -> Path:
    return Path(os.environ.get("SPHSW_CACHE", Path.home() / ".cache" / "sphsw_ti")) / "serial_below.json"


def _machine() -> str:
    return f"{platform.node()}/{os.cpu_count()}"


@functools.lru_cache(maxsize=1)
def serial_below() -> int:
    """The crossover ``sphsw bench`` recorded for this machine, else ``DEFAULT_SERIAL_BELOW``."""
    try:
        return int(json.loads(serial_below_file().read_text())[_machine()])
    except (OSError, ValueError, KeyError, TypeError):
        return DEFAULT_SERIAL_BELOW


def record_serial_below(n: int):
    """Keep ``n`` as this machine's crossover (read by the next process)."""
    path = serial_below_file()
    try:
        table = json.loads(path.read_text())
    except (OSError, ValueError):
        table = {}
    table[_machine()] = int(n)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(table, indent=1))


def loop_for(n: int, gpu: bool, loop: str) -> str:
    """The time loop that runs: ``loop``, or for ``"auto"`` parallel on a GPU or from
    ``serial_below()`` particles on, else serial."""
    if loop != "auto":
        return loop
    return "parallel" if gpu or n >= serial_below() else "serial"
