"""Sandbox: a valley with dry banks and a pond at the bottom; click to drop water into it.

Look at: a click (or drag) drops a smooth hump of water under the cursor; on a dry bank it runs
down as a thin sheet, hits the pond and sloshes; Shift-click or the right button takes water out.
The HUD mass drift is relative to the initial water plus what you added, so it stays at
round-off however much you pour. Offscreen, three scripted drops stand in for the clicks.

    python demos/sandbox.py                   # live window
    python demos/sandbox.py --offscreen out/sandbox --gif
"""
import numpy as np

import sphsw_ti
from sphsw_ti.viz.viewer import Viewer, add_water, demo_main


def valley(x):
    return 1.6 * ((x - 5.0) / 5.0) ** 2 + 0.15 * np.cos(1.7 * x)


def make(show_window):
    sim = sphsw_ti.Simulation((0.0, 10.0), 1000, topography=valley,
                              h0=lambda x: np.maximum(0.35 - valley(x), 0.0), bc="wall")
    box = (0.0, 10.0, -0.1, 2.2)          # fixed: room for the water you add
    v = Viewer(sim, show_window=show_window, title="sandbox", box=box,
               steps_per_frame=None if show_window else 12)
    v.hump_height, v.hump_width = 0.06, 0.4
    return v


def drop(x, height=0.5):
    return lambda v: add_water(v, x, height=height, width=0.5)


SCRIPT = {5: drop(1.5), 45: drop(8.2, 0.7), 90: drop(4.6, 0.4)}

if __name__ == "__main__":
    raise SystemExit(demo_main(make, description=__doc__.splitlines()[0], frames=140, script=SCRIPT,
                               duration=14.0))
