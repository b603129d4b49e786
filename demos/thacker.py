"""Thacker's planar surface in a parabolic bowl: two moving shorelines, wetting and drying.

Look at: the tilted flat free surface rocking from side to side with period T (2.006 s); both
shorelines climb and retreat along the dry banks (the dots are the wet particles). After each
period the surface is back where it started. The receding water leaves real films (h up to
1e-4 m) on the banks; this demo draws water only where h > 1 mm so the shorelines stand out.

    python demos/thacker.py                   # live window
    python demos/thacker.py --offscreen out/thacker --gif
"""
from sphsw_ti import cases
from sphsw_ti.viz.viewer import Viewer, demo_main

PERIOD = cases.load(cases.find("thacker")).t_end     # the case's t_end is one period

def make(show_window):
    sim = cases.load(cases.find("thacker")).simulation(400)
    v = Viewer(sim, show_window=show_window, title="Thacker's bowl", particles=True, wet_depth=1e-3,
               steps_per_frame=None if show_window else 4)
    v.extra_hud = lambda w: [[f"t / T = {w.sim.t / PERIOD:.3f}   (T = {PERIOD:.4f} s)"]]
    return v


if __name__ == "__main__":
    raise SystemExit(demo_main(make, description=__doc__.splitlines()[0], frames=120,
                               duration=cases.load(cases.find("thacker")).t_end))
