"""A flood through a breach: a river's hydrograph pours through a 40 m gap in the left dike onto
a dry floodplain with houses, under Manning friction, in the 3D view.

Look at: the water enters through the gap only (the rest of the left side is a wall), spreads as
a fan, splits around the houses (masked particles: walls) and fills the low ground towards the
right, where it leaves through the open side (transmissive, continuing its edge). The run prints, at the end, each gauge's peak
depth and when it came, and the booked volumes (the inflow is the hydrograph's integral times
the gap's width; the mass balance closes to round-off).

    python demos/flood_breach.py                          # live window
    python demos/flood_breach.py --offscreen out/breach --gif
"""
import numpy as np

import sphsw_ti
from sphsw_ti.viz.plane_view import PlaneViewer
from sphsw_ti.viz.viewer import demo_main

DOMAIN = ((0.0, 400.0), (0.0, 200.0))
HYDROGRAPH = [(0.0, 0.0), (60.0, 2.5), (240.0, 0.5), (600.0, 0.0)]   # (t s, q m^2/s) at the gap
HOUSES = ((150.0, 60.0), (170.0, 130.0), (230.0, 95.0), (280.0, 150.0), (300.0, 50.0))
GAUGES = [(100.0, 100.0), (250.0, 120.0), (380.0, 60.0)]


def floodplain(x, y):
    """The plain falls 1:400 to the right and 1:200 to the bottom, with a shallow channel."""
    return 1.0 - x / 400.0 - (y - 100.0) / 200.0 * 0.5 - 0.4 * np.exp(-((y - 60.0) / 15.0) ** 2)


def houses(x, y):
    """10 m x 10 m squares."""
    return np.any([(np.abs(x - a) < 5.0) & (np.abs(y - b) < 5.0) for a, b in HOUSES], axis=0)


def make(show_window, n=(160, 80)):
    sim = sphsw_ti.Simulation2D(
        DOMAIN, n, topography=floodplain, h0=0.0, mask=houses, friction={"manning": 0.035},
        bc={"left": {"discharge": HYDROGRAPH, "segment": (80.0, 120.0)}, "right": "transmissive"},
        far_field="edge")
    return PlaneViewer(sim, show_window=show_window, title="a flood through a breach",
                       wet_depth=1e-3)


def report(sim, gauges):
    """Each gauge's peak depth and its time; the booked volumes."""
    rows = gauges.arrays()
    for k, (x, y) in enumerate(zip(rows["x"], rows["y"])):
        j = int(np.argmax(rows["h"][:, k]))
        print(f"gauge ({x:.0f}, {y:.0f}) m: peak depth {rows['h'][j, k]:.3f} m at t = "
              f"{rows['t'][j]:.0f} s")
    booked = sim.mass_balance()
    print(f"in through the breach {booked['inflow_left']:.1f} m^3, out at the right "
          f"{-booked['inflow_right']:.1f} m^3, on the plain {sim.mass():.1f} m^3, "
          f"residual {booked['residual']:.1e}")


GAUGED = {}             # the gauges, recorded before every offscreen frame, and the scene


class EveryFrame:
    """A viewer script that runs ``gauge`` before every frame (``Viewer.record``)."""

    def __contains__(self, frame):
        return True

    def __getitem__(self, frame):
        return gauge


def gauge(viewer):
    if "gauges" not in GAUGED:
        GAUGED["gauges"], GAUGED["sim"] = sphsw_ti.PlaneGauges(viewer.sim, GAUGES), viewer.sim
    GAUGED["gauges"].record(viewer.sim)


if __name__ == "__main__":
    code = demo_main(make, description=__doc__.splitlines()[0], frames=60, duration=600.0,
                     script=EveryFrame())
    if code == 0 and "sim" in GAUGED:          # offscreen: the gauges and the volumes
        GAUGED["gauges"].record(GAUGED["sim"])
        report(GAUGED["sim"], GAUGED["gauges"])
    raise SystemExit(code)
