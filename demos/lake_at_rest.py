"""Lake at rest with a small perturbation (LeVeque): what well-balancing buys.

Left: the well-balanced hybrid scheme. Right: the same flat-bottom fluxes with the naive source
term ``-g h_i (dZ/dx)_i`` (centred difference, given to the solver as a ``source`` hook). Both start from the free
surface H = 1 over the bump Z = 0.8 exp(-5 (x - 0.9)^2), with a 1 cm hump on 1.1 < x < 1.2.
Look at: on the left the hump splits into two clean waves crossing a flat lake; on the right the
bump itself drives spurious currents. With ``--amplitude 0`` (exactly at rest) the HUD shows, at
t = 0.6, max |u| 3e-15 and max |H - 1| 4e-16 on the left against 1e-3 m/s and 7e-5 m on the right
(measured, n = 400). The plot box is zoomed on the surface (0.7 < y < 1.03), so the bump's top
shows. The frames span 0.6 s of simulated time (``--duration``).

    python demos/lake_at_rest.py              # live window, side by side
    python demos/lake_at_rest.py --offscreen out/lake --gif
"""
import sys

import numpy as np
import taichi as ti

from sphsw_ti import Simulation, problems
from sphsw_ti.viz.render import Renderer, Scene, scene_of
from sphsw_ti.viz.viewer import Viewer, demo_main

N, DOMAIN = 400, (0.0, 2.0)


SLOPE = None                      # dZ/dx at the particles (a field made in make()), naive source
G_ACC = 9.81


@ti.func
def naive_source(i, h, u, H):
    """``dhu_i/dt = -g h_i (dZ/dx)_i``: the source term that does not balance the flux."""
    return 0.0, -G_ACC * h * SLOPE[i]


def make(show_window, amplitude=0.01):
    setup = problems.leveque_perturbation(amplitude=amplitude)
    wb = Simulation(DOMAIN, N, topography=setup.topography, h0=setup.h0, bc="wall")
    global SLOPE
    SLOPE = ti.field(ti.f64, N)
    SLOPE.from_numpy(np.gradient(setup.topography(wb.x), wb.dx))
    naive = Simulation(DOMAIN, N, topography=0.0, h0=setup.h0, bc="wall", g=G_ACC,
                       source=naive_source)
    ground = wb.fields          # the bump, drawn under the naive scheme's water too

    box = (0.0, 2.0, 0.7, 1.03)
    scenes = [scene_of(wb, "well-balanced"),
              Scene(naive.fields.h, ground.Z, N, DOMAIN[0], wb.dx, wb.z_datum, "naive source",
                    owner=naive)]
    renderer = Renderer(scenes, boxes=[box, box], show_window=show_window, title="lake at rest")
    v = Viewer(wb, renderer=renderer, steps_per_frame=None if show_window else 10)

    def follow(viewer, _steps):              # march the naive scheme to the same time
        naive.run(wb.t)

    def stats(viewer):
        lines, Z = [], setup.topography(wb.x)
        for sim in (wb, naive):
            st = sim.state()
            u = np.where(st["h"] > 0, st["hu"] / np.maximum(st["h"], 1e-300), 0.0)
            lines.append([f"max |u| = {np.abs(u).max():.2e}   max |H - 1| = "
                          f"{np.abs(st['h'] + Z - 1.0).max():.2e}"])
        return lines

    v.on_step, v.extra_hud = follow, stats
    return v


if __name__ == "__main__":
    amp = 0.01
    if "--amplitude" in sys.argv:
        k = sys.argv.index("--amplitude")
        amp = float(sys.argv[k + 1])
        del sys.argv[k:k + 2]
    raise SystemExit(demo_main(lambda show_window: make(show_window, amp),
                               description=__doc__.splitlines()[0], frames=80, duration=0.6))
