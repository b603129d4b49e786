"""Dam break (Stoker): water 2 m deep behind a dam at x = 25 m, 1 m in front, walls at both ends.

Look at: the rarefaction running left into the deep water, the bore (shock) running right, and
the flat middle state between them (h = 1.45 m); later both waves reflect off the walls. The HUD
mass drift stays at round-off. Keys as in ``sphsw view``; click to drop extra water.

    python demos/dam_break.py                 # live window
    python demos/dam_break.py --offscreen out/dam_break --gif
"""
from sphsw_ti import cases
from sphsw_ti.viz.viewer import Viewer, demo_main


def make(show_window):
    sim = cases.load(cases.find("stoker")).simulation(800)
    return Viewer(sim, show_window=show_window, title="dam break (Stoker)", steps_per_frame=None)


if __name__ == "__main__":
    raise SystemExit(demo_main(make, description=__doc__.splitlines()[0], frames=90,
                               duration=cases.load(cases.find("stoker")).t_end))
