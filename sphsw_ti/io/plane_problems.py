"""Named problems in the plane (issue 24): the bed, the initial state, the problem's own domain,
lattice, sides and times, and (where one exists) the exact solution, for 2D case files.

The plane's counterpart of ``problems.py``: ``make(name, parameters, g)`` returns a
:class:`PlaneSetup`, whose profiles are callables of the particles' ``(x, y)`` (``(nx, ny)``
arrays) as ``Simulation2D`` takes them. A case may override the problem's ``domain``, ``n``,
``bc``, ``t_end`` and ``output_times``; ``problem = "module:function"`` names a factory of your
own returning a ``PlaneSetup`` (with ``allow_code``, as in 1D).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from ..equations import exact
from . import problems

Profile2D = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class PlaneSetup:
    topography: Profile2D
    h0: Profile2D
    hu0: Profile2D
    hv0: Profile2D
    exact: Optional[Callable] = None        # (x, y, t) -> (h, hu, hv)
    domain: Optional[tuple] = None          # ((x0, x1), (y0, y1)); a case may override
    n: Optional[tuple] = None               # (nx, ny)
    bc: object = None                       # a side spec or {left, right, bottom, top}
    t_end: Optional[float] = None
    output_times: Optional[tuple] = None
    friction: Optional[dict] = None         # {law: coefficient} (sources.specs)
    rain: object = None
    infiltration: Optional[float] = None
    far_field: object = None                # what transmissive sides open onto (Simulation2D)
    shore: Optional[Callable] = None        # (x, y, t) -> signed distance to the exact shoreline

    def scene(self) -> dict:
        """The ``Simulation2D`` keywords of this setup: its bed, initial state, sides (walls
        where it names none), far field and sources."""
        return dict(topography=self.topography, h0=self.h0, hu0=self.hu0, hv0=self.hv0,
                    bc=self.bc if self.bc is not None else "wall", far_field=self.far_field,
                    friction=self.friction, rain=self.rain, infiltration=self.infiltration)


def _zero(x, y):
    return np.zeros_like(x)


def _still(Z, H0):
    """``h = max(H0 - Z, 0)``: a lake at rest at surface ``H0`` over the bed ``Z(x, y)``."""
    return lambda x, y: np.maximum(H0 - Z(x, y), 0.0)


def _positive(name, value, low=0.0):
    if not value > low:
        raise ValueError(f"parameter {name!r} must be > {low:g}, got {value!r}")


ISLANDS = ((0.5, 0.5, 1.2, 0.02), (1.4, 0.4, 1.1, 0.03), (1.0, 0.75, 0.6, 0.05))


def islands_topography(x, y, scale=1.0):
    """Three Gaussian hills ``z exp(-((x - a)^2 + (y - b)^2) / w)`` on ``[0, 2] x [0, 1]``
    (``ISLANDS``: peaks 1.2 and 1.1, emerged below ``H0 = 1``, and 0.6, submerged), times
    ``scale``."""
    return scale * sum(z * np.exp(-((x - a) ** 2 + (y - b) ** 2) / w) for a, b, z, w in ISLANDS)


def lake_at_rest_islands(H0=1.0, scale=1.0, g=9.81):
    """Water at rest at surface ``H0`` over three hills, two of them emerged islands at the
    defaults (``islands_topography``), between walls; exact: it stays at rest
    (``docs/plane.md`` §2)."""
    def Z(x, y):
        return islands_topography(x, y, scale)

    def exact_at(x, y, t):
        h = np.maximum(H0 - Z(x, y), 0.0)
        return h, np.zeros_like(h), np.zeros_like(h)
    return PlaneSetup(Z, _still(Z, H0), _zero, _zero, exact_at, domain=((0.0, 2.0), (0.0, 1.0)),
                      n=(80, 40), bc="wall", t_end=2.0, output_times=(0.5, 1.0, 1.5, 2.0))


def thacker_paraboloid(a=1.0, r0=0.8, h0=0.1, L=4.0, g=9.81):
    """Thacker's (1981) radially symmetric oscillation in the paraboloid on ``[0, L]^2``
    (SWASHES 4.2.2; ``exact.thacker_paraboloid``), between walls; by default one period
    ``2 pi a / sqrt(8 g h0)``, output every quarter."""
    for name, value in (("a", a), ("h0", h0), ("L", L), ("r0", r0)):
        _positive(name, value)
    if r0 >= a:
        raise ValueError(f"parameter 'r0' must be < a={a!r} (the water's radius at rest inside "
                         f"the bowl's rim), got {r0!r}")
    if a >= 0.5 * L:
        raise ValueError(f"parameter 'a' must be < L/2={0.5 * L!r} (the bowl's rim inside the "
                         f"box), got {a!r}")
    period = exact.thacker_paraboloid_period(a, h0, g)

    def exact_at(x, y, t):
        return exact.thacker_paraboloid(x, y, t, a, r0, h0, L, g)
    return _in_the_paraboloid(exact_at, a, h0, L, period,
                              lambda x, y, t: exact.thacker_paraboloid_shore(x, y, t, a, r0, h0, L, g))


def thacker_planar_paraboloid(a=1.0, h0=0.1, eta=0.5, L=4.0, g=9.81):
    """Thacker's (1981) planar surface rotating in the paraboloid on ``[0, L]^2`` (SWASHES
    4.2.1; ``exact.thacker_planar_paraboloid``): a disc of water of radius ``a`` whose centre
    circles the bowl's at distance ``eta``, between walls; by default one period
    ``2 pi a / sqrt(2 g h0)``, output every quarter."""
    for name, value in (("a", a), ("h0", h0), ("L", L), ("eta", eta)):
        _positive(name, value)
    if a + eta >= 0.5 * L:
        raise ValueError(f"parameters 'a' + 'eta' must be < L/2={0.5 * L!r} (the water's disc "
                         f"inside the box), got a={a!r}, eta={eta!r}")
    period = exact.thacker_planar_paraboloid_period(a, h0, g)

    def exact_at(x, y, t):
        return exact.thacker_planar_paraboloid(x, y, t, a, h0, eta, L, g)
    return _in_the_paraboloid(exact_at, a, h0, L, period,
                              lambda x, y, t: exact.thacker_planar_paraboloid_shore(x, y, t, a, h0, eta, L, g))


def _in_the_paraboloid(exact_at, a, h0, L, period, shore):
    """A Thacker solution in ``exact.thacker_paraboloid_topography`` on ``[0, L]^2``: its
    initial state from ``exact_at`` at t = 0, 100 x 100, walls, one period by quarters."""
    return PlaneSetup(lambda x, y: exact.thacker_paraboloid_topography(x, y, a, h0, L),
                      lambda x, y: exact_at(x, y, 0.0)[0], lambda x, y: exact_at(x, y, 0.0)[1],
                      lambda x, y: exact_at(x, y, 0.0)[2], exact_at,
                      domain=((0.0, L), (0.0, L)), n=(100, 100), bc="wall", t_end=period,
                      output_times=tuple(period * k / 4 for k in range(1, 5)), shore=shore)


def circular_dam_break(h_in=1.0, h_out=0.1, radius=0.55, bump=0.3, width=0.1, g=9.81):
    """Depth ``h_in`` inside ``r < radius``, ``h_out`` outside, at rest over the bump
    ``Z = bump exp(-r^2 / width)`` on ``[-1, 1]^2`` between walls, to t = 0.3
    (``experiments/plane_vs_clawpack.py``, the scene of the Clawpack comparison)."""
    for name, value in (("radius", radius), ("width", width)):
        _positive(name, value)
    for name, value in (("h_in", h_in), ("h_out", h_out)):
        if value < 0:
            raise ValueError(f"parameter {name!r} must be >= 0, got {value!r}")
    return PlaneSetup(lambda x, y: bump * np.exp(-(x ** 2 + y ** 2) / width),
                      lambda x, y: np.where(x ** 2 + y ** 2 < radius ** 2, h_in, h_out).astype(float),
                      _zero, _zero, domain=((-1.0, 1.0), (-1.0, 1.0)), n=(100, 100), bc="wall",
                      t_end=0.3, output_times=(0.1, 0.2, 0.3))


def leveque_2d(H0=1.0, amplitude=0.01, x_left=0.05, x_right=0.15, g=9.81):
    """LeVeque (1998, J. Comput. Phys. 146, §7): a small pulse on a lake at rest over the
    elliptical hump ``Z = 0.8 exp(-5 (x - 0.9)^2 - 50 (y - 0.5)^2)`` on ``[0, 2] x [0, 1]``:
    ``H = H0 + amplitude`` in ``x_left < x < x_right``, ``H0`` elsewhere, transmissive sides
    that continue their edge's state (``far_field = "edge"``, the extrapolation of LeVeque's
    and Clawpack's runs: the pulse runs on across the bottom and top sides, the sea at rest
    beyond the left and right ones), output at t = 0.12, 0.24, 0.36, 0.48."""
    if not x_left < x_right:
        raise ValueError(f"parameter 'x_left' must be < x_right={x_right!r}, got {x_left!r}")

    def Z(x, y):
        return 0.8 * np.exp(-5.0 * (x - 0.9) ** 2 - 50.0 * (y - 0.5) ** 2)

    def h(x, y):
        pulse = np.where((x > x_left) & (x < x_right), amplitude, 0.0)
        return np.maximum(H0 + pulse - Z(x, y), 0.0)
    return PlaneSetup(Z, h, _zero, _zero, domain=((0.0, 2.0), (0.0, 1.0)), n=(200, 100),
                      bc="transmissive", t_end=0.48, output_times=(0.12, 0.24, 0.36, 0.48),
                      far_field="edge")


def partial_dam_break(h_up=10.0, h_down=5.0, x_dam=100.0, thickness=10.0, breach_low=95.0,
                      breach_high=170.0, crest=15.0, L=200.0, g=9.81):
    """The classic asymmetric breach (Fennema & Chaudhry 1990; a 200 m x 200 m box): a dam
    ``thickness`` thick centred on ``x = x_dam`` across the box, breached over ``breach_low <
    y < breach_high`` (75 m), water ``h_up`` upstream and ``h_down`` (0: dry) downstream, to
    t = 7.2 s. The dam is an emerged ridge of bed of height ``crest > h_up``: the banks of the
    scheme make emerged bed a wall. Walls upstream and along the sides, transmissive
    downstream."""
    for name, value in (("thickness", thickness), ("L", L)):
        _positive(name, value)
    if not 0.0 <= h_down <= h_up:
        raise ValueError(f"parameter 'h_down' must lie in [0, h_up={h_up!r}], got {h_down!r}")
    if not crest > h_up:
        raise ValueError(f"parameter 'crest' must be > h_up={h_up!r} (the dam must stand out of "
                         f"the water to act as a wall), got {crest!r}")
    if not 0.0 <= breach_low < breach_high <= L:
        raise ValueError(f"parameters 'breach_low' < 'breach_high' must lie in [0, L={L!r}], "
                         f"got {breach_low!r}, {breach_high!r}")
    if not thickness / 2 < x_dam < L - thickness / 2:
        raise ValueError(f"parameter 'x_dam' must keep the dam inside (thickness/2, L - "
                         f"thickness/2) = ({thickness / 2!r}, {L - thickness / 2!r}), got {x_dam!r}")

    def Z(x, y):
        dam = (np.abs(x - x_dam) <= 0.5 * thickness) & ~((y > breach_low) & (y < breach_high))
        return np.where(dam, crest, 0.0)

    def h(x, y):
        return np.where(Z(x, y) > 0.0, 0.0, np.where(x < x_dam, h_up, h_down))
    return PlaneSetup(Z, h, _zero, _zero, domain=((0.0, L), (0.0, L)), n=(100, 100),
                      bc={"left": "wall", "right": "transmissive", "bottom": "wall", "top": "wall"},
                      t_end=7.2, output_times=(2.4, 4.8, 7.2))


MOUNDS = ((30.0, 6.0, 1.0, 0.125), (30.0, 24.0, 1.0, 0.125), (47.5, 15.0, 3.0, 0.3))


def three_mounds_topography(x, y):
    """``max(0, z_k - s_k sqrt((x - a_k)^2 + (y - b_k)^2))`` over the three cones ``MOUNDS``
    (Kawahara & Umetsu 1986; Brufau, García-Navarro & Vázquez-Cendón 2002): heights 1, 1, 3
    at (30, 6), (30, 24), (47.5, 15)."""
    cones = [z - s * np.sqrt((x - a) ** 2 + (y - b) ** 2) for a, b, z, s in MOUNDS]
    return np.maximum(0.0, np.maximum.reduce(cones))


def three_mounds(h_dam=1.875, x_dam=16.0, manning=0.018, g=9.81):
    """A dam break onto a dry bed with three mounds in a closed 75 m x 30 m box
    (``three_mounds_topography``): ``h_dam`` behind ``x = x_dam``, dry beyond, walls, to
    t = 30 s, with the source's Manning friction ``n = 0.018`` (``manning = 0``: none)."""
    if manning < 0:
        raise ValueError(f"parameter 'manning' must be >= 0, got {manning!r}")
    _positive("h_dam", h_dam)
    return PlaneSetup(three_mounds_topography,
                      lambda x, y: np.where(x < x_dam, np.maximum(h_dam - three_mounds_topography(x, y), 0.0), 0.0),
                      _zero, _zero, domain=((0.0, 75.0), (0.0, 30.0)), n=(150, 60), bc="wall",
                      t_end=30.0, output_times=(6.0, 12.0, 24.0, 30.0),
                      friction={"manning": manning} if manning > 0 else None)


def tide_bay_topography(x, y, depth=10.0, length=4000.0, width=2000.0, mouth=800.0):
    """A beach rising linearly from ``-depth`` at ``x = 0`` to ``+2`` at ``x = length``, and
    beyond ``x = length / 2`` two headlands 5 m high that leave a bay ``mouth`` wide around
    ``y = width / 2``."""
    Z = -depth + (depth + 2.0) * x / length
    headland = (x > 0.5 * length) & (np.abs(y - 0.5 * width) > 0.5 * mouth)
    return np.where(headland, 5.0, Z)


def tide_bay(depth=10.0, amplitude=0.5, period=1800.0, mouth=800.0, manning=0.025, g=9.81):
    """A tide entering a bay (``tide_bay_topography`` on 4 km x 2 km): the sea at rest at
    ``H = 0`` over the beach, then on the left side the sea's depth in time, ``depth +
    amplitude sin(2 pi t / period)`` (the 1D characteristic rule of a height side), walls
    elsewhere, Manning friction; one period. Its water through the left side is booked
    (``mass_balance()["inflow_left"]``)."""
    for name, value in (("depth", depth), ("period", period), ("mouth", mouth)):
        _positive(name, value)
    if not 0.0 <= amplitude < depth:
        raise ValueError(f"parameter 'amplitude' must be in [0, depth={depth!r}), got {amplitude!r}")
    if manning < 0:
        raise ValueError(f"parameter 'manning' must be >= 0, got {manning!r}")

    def Z(x, y):
        return tide_bay_topography(x, y, depth, mouth=mouth)

    def sea(t):
        return depth + amplitude * np.sin(2.0 * np.pi * np.asarray(t) / period)
    return PlaneSetup(Z, _still(Z, 0.0), _zero, _zero, domain=((0.0, 4000.0), (0.0, 2000.0)),
                      n=(100, 50), bc={"left": {"height": sea}}, t_end=period,
                      output_times=tuple(period * k / 4 for k in range(1, 5)),
                      friction={"manning": manning} if manning > 0 else None)


PROBLEMS: dict[str, Callable[..., PlaneSetup]] = {
    f.__name__: f for f in (lake_at_rest_islands, thacker_paraboloid, thacker_planar_paraboloid,
                            circular_dam_break, leveque_2d, partial_dam_break, three_mounds,
                            tide_bay)
}


def make(name: str, parameters: dict, g: float, dtype: str = "f64", *,
         allow_code: bool = False) -> PlaneSetup:
    """Build plane problem ``name`` (``PROBLEMS`` or ``"module:function"`` with
    ``allow_code``), its parameters checked as ``problems.make`` checks the line's."""
    factory = problems.resolve(name, allow_code=allow_code, known=PROBLEMS)
    return problems.build(factory, name, parameters, g, dtype, kind=PlaneSetup)


def is_plane_problem(name) -> bool:
    return isinstance(name, str) and name in PROBLEMS

