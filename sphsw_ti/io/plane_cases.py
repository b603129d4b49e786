"""2D case files (TOML): a plane problem on the Cartesian lattice of ``Simulation2D``.

    description = "Thacker's paraboloid"
    problem = "thacker_paraboloid"       # plane_problems.PROBLEMS, or "module:function"
    domain = [[0.0, 4.0], [0.0, 4.0]]    # [[x0, x1], [y0, y1]]: marks a 2D case (default the
                                         # problem's)
    n = [100, 100]                       # [nx, ny] (default the problem's)
    t_end = 2.0                          # optional where the problem has one
    output_times = [0.5, 1.0]            # optional, as in 1D
    bc = "wall"                          # one side for all, or a table of sides:
    # bc = {left = "wall", right = "transmissive", bottom = {discharge = 0.5}, top = {height = 0.8}}
    # (a value may be in time: {height = [[0.0, 0.5], [60.0, 0.7]]} or {height = "tide.csv"};
    # on a gap only: {discharge = "hydro.csv", segment = [0.4, 0.6]} or
    # {transmissive = true, segment = [0.0, 0.3]}, a wall elsewhere)
    mask = "obstacles.png"               # optional: an image of obstacles over the domain,
                                         # next to the case file (dark pixels are solid)
    [parameters]                         # the problem's keyword arguments
    r0 = 0.8
    [solver]                             # sphsw_ti.Options as in 1D (the plane builds the rest
    order = 2                            # balance, integrators euler/ssprk2/ssprk3), and
    diagonal = 0.0                       # Simulation2D's diagonal share of the gradient
    [topography]                         # optional: a measured bed (and initial h or H, hu, hv)
    file = "bed.npz"                     # next to the case file: plane_profiles.py's forms
    [gauges]                             # optional: t, h, hu, hv, H at the particle nearest
    points = [[1.0, 2.0], [3.0, 2.0]]    # each point (x, y); every = seconds or every_steps = k
                                         # (default: at the output times)
    [particles]                          # optional: particles anywhere instead of the lattice,
    file = "points.csv"                  # one of: a file of x, y rows next to the case file,
    # positions = [[0.5, 0.5], ...]      # the points themselves, or jitter = 0.3 (seed = 1):
                                         # the lattice of n, each particle moved by up to that
                                         # share of a spacing per axis (walls, periodic sides)

A case is 2D when its ``domain`` is a pair of ranges, its ``n`` a list, or its problem a plane
problem. Sides (``bc``) are ``"wall"``, ``"periodic"`` (both sides of an axis),
``"transmissive"``, ``{discharge = q}``, ``{height = h}`` or both (constants or in time; ``q``
per unit width along +x on the left and right sides, +y on the bottom and top; with
``segment = [a, b]`` on the particles whose coordinate along the side lies in ``[a, b]``, a
wall elsewhere; ``{transmissive = true, segment = [a, b]}`` an open gap; ``discharge_along =
[[s, factor], ...]`` / ``height_along`` scale the side's value along it, linearly in ``s``); a side left out of
the table is a wall. Every key is checked on load and an unknown one is refused by name; the 1D
keys with no meaning here are refused with the reason (``[particles] resolution``: a 1D
table; ``[gauges] x``: gauges in the plane are points). ``[friction]``, ``rain`` and
``infiltration`` take the 1D forms (``sources.specs``), checked on the lattice on load.
"""
from __future__ import annotations

import dataclasses
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from ..plane.lattice import PlaneLattice
from ..plane.obstacles import solid_mask
from ..plane.particles import MAX_PARTICLES_2D, check_positions
from ..plane.simulation import Simulation2D, parse_sides
from ..run.options import Options
from ..run.scene import Sources
from ..validation import magnitude_limit, plane_profile
from . import budget, plane_problems, plane_profiles, problems
from .case_keys import (CaseError, _number, data_folder, file_digest, gauge_timing,
                        make_setup, run_times, tables)

TOP_KEYS = {"description", "problem", "domain", "n", "t_end", "output_times", "bc", "mask",
            "parameters", "solver", "friction", "rain", "infiltration", "topography", "gauges",
            "particles"}
SOURCE_KEYS = ("friction", "rain", "infiltration")
PARTICLE_FORMS = ("file", "positions", "jitter")     # [particles]: exactly one of these
PARTICLE_KEYS = {*PARTICLE_FORMS, "seed"}
MAX_JITTER = 0.5
MAX_PARTICLE_FILE_BYTES = 8 * 2 ** 20    # 50 000 rows of two numbers fit many times over
GAUGE_KEYS = {"points", "every", "every_steps"}
PLANE_BALANCES = ("auto", "rest")                     # what Simulation2D builds (its checks)
PLANE_INTEGRATORS = ("auto", "euler", "ssprk2", "ssprk3")
REQUIRED = ("description", "problem")


def is_plane(data) -> bool:
    """Whether a case's tables describe a 2D case: ``domain = [[x0, x1], [y0, y1]]``,
    ``n = [nx, ny]``, or a plane problem."""
    domain = data.get("domain")
    return (isinstance(domain, list) and bool(domain) and isinstance(domain[0], list)) or \
        isinstance(data.get("n"), list) or plane_problems.is_plane_problem(data.get("problem"))


@dataclass
class PlaneCase:
    dimension: ClassVar[int] = 2
    name: str
    description: str
    problem: str
    domain: tuple             # ((x0, x1), (y0, y1))
    n: tuple                  # (nx, ny)
    t_end: float
    output_times: list
    bc: object
    parameters: dict = field(default_factory=dict)
    options: Options = field(default_factory=Options)
    diagonal: float = 0.0     # [solver] diagonal: Simulation2D's diagonal pairs' share
    source: object = None
    friction: object = None
    rain: object = None
    infiltration: object = None
    profile: object = None    # a plane_profiles.PlaneProfile from [topography] file
    mask: str = None          # an image of the obstacles (its path), from mask = "file.png"
    gauges: dict = None       # {"points": [(x, y), ...], "every": s or None, "every_steps": k}
    particles: dict = None    # [particles]: {"positions": (N, 2)} or {"jitter": a, "seed": k}
    base: str = None
    data: dict = None
    digest: str = None
    files: dict = None
    allow_code: bool = False
    force: bool = False

    def setup(self) -> plane_problems.PlaneSetup:
        return plane_problems.make(self.problem, self.parameters, self.options.g,
                                   self.options.dtype, allow_code=self.allow_code)

    def exact_status(self, setup=None) -> tuple[bool, str]:
        """``(applies, why)``: whether the problem's exact solution is this case's (not where
        a file replaces the bed, obstacles are added, or the sides, domain or sources
        differ)."""
        s = self.setup() if setup is None else setup
        if s.exact is None:
            return False, f"problem {self.problem!r} has no exact solution"
        if self.profile is not None:
            return False, "its [topography] file replaces the problem's bed and initial state"
        if self.mask is not None:
            return False, "its mask adds obstacles"
        if parse_sides(self.bc, base=self.base) != parse_sides(s.bc if s.bc is not None else "wall"):
            return False, "its bc differs from the problem's"
        if s.domain is not None and self.domain != _pairs(s.domain):
            return False, "its domain differs from the problem's"
        for key in SOURCE_KEYS:
            if getattr(self, key) is not None and getattr(self, key) != getattr(s, key):
                return False, f"its {key} differs from the problem's"
        return True, "the problem's exact solution"

    def with_options(self, **changes) -> "PlaneCase":
        return dataclasses.replace(self, options=self.options.replace(**changes))

    def lattice_n(self, n=None) -> tuple:
        """The run's ``(nx, ny)``: the case's; a pair as given; one number ``N``: ``nx = N``
        and ``ny`` keeping the case's ratio ``ny / nx`` (at least 1)."""
        if n is None:
            return self.n
        if isinstance(n, (tuple, list)):
            if len(n) != 2:
                raise CaseError(f"{self.source or self.name}: n must be [nx, ny], got {n!r}")
            return int(n[0]), int(n[1])
        return int(n), max(1, round(n * self.n[1] / self.n[0]))

    def check_memory(self, n=None, snapshots=None):
        snapshots = len({*self.output_times, self.t_end}) if snapshots is None else snapshots
        try:
            budget.check_run_memory(self.lattice_n(n), snapshots, force=self.force)
        except ValueError as exc:
            raise CaseError(f"{self.source or self.name}: {exc}") from None

    def check_lattice(self, n=None) -> PlaneLattice:
        return check_lattice(self.source or self.name, self.domain, self.lattice_n(n), self.options)

    def scene(self, setup=None) -> dict:
        """The ``Simulation2D`` keywords of the scene: the bed and initial state (the
        problem's, or the file's where it has them), ``bc``, ``diagonal`` and the sources the
        case or its problem asks for."""
        s = self.setup() if setup is None else setup
        out = {**s.scene(), "bc": self.bc, "diagonal": self.diagonal}
        if self.profile is not None:
            out["topography"] = self.profile.topography
            if self.profile.has("h") or self.profile.has("H"):
                out["h0"] = self.profile.h0
            for key in ("hu", "hv"):
                if self.profile.has(key):
                    out[f"{key}0"] = (lambda k: lambda X, Y: self.profile.sample(k, X, Y))(key)
        if self.mask is not None:
            out["mask"] = self.mask
        for key in SOURCE_KEYS:                 # the case's, else its problem's
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        return out

    def positions(self, n=None):
        """The case's particles anywhere (``[particles]``) as an ``(N, 2)`` array, or None on
        the lattice: a file's or the table's points (``n`` may not change them), or the
        lattice of ``n`` (``lattice_n``) jittered by ``jitter`` spacings (seeded)."""
        if self.particles is None:
            return None
        if "positions" in self.particles:
            if n is not None:
                raise CaseError(f"{self.source or self.name}: its [particles] are given points; "
                                f"n (--n) cannot change them (use [particles] jitter for a "
                                f"lattice of n)")
            return self.particles["positions"]
        nx, ny = self.lattice_n(n)
        if nx * ny > MAX_PARTICLES_2D:      # before the points are made
            raise CaseError(f"{self.source or self.name}: n = [{nx}, {ny}] jitters {nx * ny} "
                            f"particles; particles anywhere take at most {MAX_PARTICLES_2D}")
        return jittered_lattice(self.domain, (nx, ny), self.particles["jitter"],
                                self.particles["seed"])

    def simulation(self, n=None) -> Simulation2D:
        """The ``Simulation2D`` of this case, optionally at another ``n`` (a pair, or one
        number: ``lattice_n``), its lattice and memory checked first; on the case's particles
        anywhere where it has ``[particles]``."""
        points = self.positions(n)
        n = self.lattice_n(n)
        self.check_lattice(n)
        self.check_memory(n if points is None else (points.shape[0], 1))
        where = {} if points is None else {"positions": points}
        try:
            return Simulation2D(self.domain, n, options=self.options, bc_base=self.base,
                                **where, **self.scene())
        except ValueError as exc:
            raise CaseError(f"{self.source or self.name}: {exc}") from None


def jittered_lattice(domain, n, jitter, seed) -> np.ndarray:
    """The cell centres of the ``n = (nx, ny)`` lattice of ``domain``, each moved by a
    uniform draw of up to ``jitter`` spacings per axis (``numpy.random.default_rng(seed)``):
    ``(nx ny, 2)`` in the lattice's order (``i`` major)."""
    (x0, x1), (y0, y1) = domain
    nx, ny = n
    dx, dy = (x1 - x0) / nx, (y1 - y0) / ny
    X, Y = np.meshgrid(x0 + (np.arange(nx) + 0.5) * dx, y0 + (np.arange(ny) + 0.5) * dy,
                       indexing="ij")
    points = np.column_stack([X.ravel(), Y.ravel()])
    rng = np.random.default_rng(seed)
    return points + jitter * rng.uniform(-1.0, 1.0, points.shape) * np.array([dx, dy])


def _particles(path, table, base, files, domain):
    """``[particles]``: exactly one of ``file`` (x, y rows, comma or space separated, ``#``
    comments; its digest recorded), ``positions`` (a list of ``[x, y]``) or ``jitter`` (with
    ``seed``, default 0); the points checked as ``Simulation2D`` checks them."""
    if not isinstance(table, dict):
        raise CaseError(f"{path}: [particles] must be a table (file, positions or jitter)")
    if "resolution" in table:
        raise CaseError(f"{path}: [particles] resolution is the 1D table [[x, r], ...]; in a 2D "
                        f"case give file, positions or jitter (Simulation2D's resolution= is "
                        f"a function, API only: case files run no code)")
    unknown = sorted(set(table) - PARTICLE_KEYS)
    forms = [key for key in PARTICLE_FORMS if key in table]
    if unknown or len(forms) != 1:
        raise CaseError(f"{path}: [particles] needs exactly one of {list(PARTICLE_FORMS)} (and "
                        f"seed with jitter){'; unknown key ' + repr(unknown[0]) if unknown else ''}")
    if forms[0] == "jitter":
        jitter = _number(path, "[particles] jitter", table["jitter"])
        if not 0.0 <= jitter < MAX_JITTER:
            raise CaseError(f"{path}: [particles] jitter must lie in [0, {MAX_JITTER}) spacings, "
                            f"got {jitter!r}")
        seed = _number(path, "[particles] seed", table.get("seed", 0), int)
        if seed < 0:
            raise CaseError(f"{path}: [particles] seed must be a non-negative integer, got {seed}")
        return {"jitter": jitter, "seed": seed}
    if "seed" in table:
        raise CaseError(f"{path}: [particles] seed goes with jitter only")
    if forms[0] == "file":
        name = table["file"]
        if not isinstance(name, str):
            raise CaseError(f"{path}: [particles] file must be a file name, got {name!r}")
        target = base / name
        try:
            files["particles"] = {"path": name, "sha256": file_digest(target)}
            if target.stat().st_size > MAX_PARTICLE_FILE_BYTES:
                raise ValueError(f"{target}: {target.stat().st_size} bytes; a particle file may "
                                 f"have at most {MAX_PARTICLE_FILE_BYTES}")
            text = target.read_text()
            points = np.loadtxt(io.StringIO(text.replace(",", " ")), ndmin=2)
        except (OSError, ValueError, UnicodeDecodeError) as exc:
            why = exc if isinstance(exc, ValueError) else f"{target}: cannot read ({exc})"
            raise CaseError(f"{path}: [particles] file {why}") from None
    else:
        points = table["positions"]
    try:
        return {"positions": check_positions(points, domain)}
    except ValueError as exc:
        raise CaseError(f"{path}: [particles] {exc}") from None


def _pairs(domain) -> tuple:
    return tuple(tuple(float(v) for v in axis) for axis in domain)


def check_lattice(path, domain, n, options) -> PlaneLattice:
    """The case's lattice (``PlaneLattice.build``: each axis as the 1D lattice is checked);
    ``CaseError`` names ``domain`` or ``n``."""
    try:
        return PlaneLattice.build(domain, n, options.kernel, options.kappa, options.order)
    except ValueError as exc:
        raise CaseError(f"{path}: {exc}") from None


def _domain(path, data, setup, problem) -> tuple:
    if "domain" not in data:
        if setup.domain is None:
            raise CaseError(f"{path}: missing key 'domain' (problem {problem!r} has no default "
                            f"domain); give domain = [[x0, x1], [y0, y1]]")
        return _pairs(setup.domain)
    domain = data["domain"]
    if not (isinstance(domain, list) and len(domain) == 2 and all(
            isinstance(axis, list) and len(axis) == 2 for axis in domain)):
        raise CaseError(f"{path}: domain must be [[x0, x1], [y0, y1]] in a 2D case, got {domain!r:.80}")
    out = tuple(tuple(_number(path, "domain", v) for v in axis) for axis in domain)
    for name, (a, b) in zip("xy", out):
        if not (math.isfinite(a) and math.isfinite(b) and b > a):
            raise CaseError(f"{path}: domain along {name} must be finite [a, b] with b > a, "
                            f"got [{a!r}, {b!r}]")
    return out


def _n(path, data, setup, problem) -> tuple:
    if "n" not in data:
        if setup.n is None:
            raise CaseError(f"{path}: missing key 'n' (problem {problem!r} has no default "
                            f"lattice); give n = [nx, ny]")
        return tuple(int(v) for v in setup.n)
    n = data["n"]
    if not (isinstance(n, list) and len(n) == 2):
        raise CaseError(f"{path}: n must be [nx, ny] in a 2D case, got {n!r:.80}")
    out = tuple(_number(path, "n", v, int) for v in n)
    if min(out) < 1:
        raise CaseError(f"{path}: n must be [nx, ny] with positive integers, got {n!r}")
    return out


def _solver(path, solver) -> tuple[Options, float]:
    """The ``[solver]`` table: ``Options`` and ``diagonal``; the balances and integrators
    the plane does not build are refused by name."""
    solver = dict(solver)
    diagonal = solver.pop("diagonal", 0.0)
    try:
        options = Options.from_mapping(solver, "[solver]")
        diagonal = _number(path, "[solver] diagonal", diagonal)
    except (TypeError, ValueError) as exc:
        raise CaseError(f"{path}: {exc}") from None
    if not 0.0 <= diagonal <= 0.9:
        raise CaseError(f"{path}: [solver] diagonal must lie in [0, 0.9], got {diagonal!r}")
    for key, allowed in (("balance", PLANE_BALANCES), ("integrator", PLANE_INTEGRATORS)):
        if getattr(options, key) not in allowed:
            raise CaseError(f"{path}: [solver] {key} = {getattr(options, key)!r} is not built "
                            f"in the plane; allowed: {list(allowed)}")
    return options, diagonal


def _bc(path, bc, limit, base):
    try:
        sides = parse_sides(bc, base=base)
    except ValueError as exc:
        raise CaseError(f"{path}: {exc}") from None
    for side, spec in sides.items():
        for key, value in (("discharge", spec.q), ("height", spec.h)):
            if value is not None and abs(value) > limit:
                raise CaseError(f"{path}: bc {side} {key} = {value!r} must lie within "
                                f"+-{limit:.3g} (the fluxes overflow beyond)")
    return bc


def _gauges(path, table, domain, t_end, times):
    unknown = sorted(set(table) - GAUGE_KEYS) if isinstance(table, dict) else ["(not a table)"]
    if "x" in unknown:
        raise CaseError(f"{path}: [gauges] x is the 1D form; a 2D case's gauges are points = "
                        f"[[x, y], ...]")
    if unknown or "points" not in table:
        raise CaseError(f"{path}: [gauges] needs points = [[x, y], ...] and may have every or "
                        f"every_steps{'; unknown key ' + repr(unknown[0]) if unknown else ''}")
    points = table["points"]
    if not (isinstance(points, list) and points and all(
            isinstance(p, list) and len(p) == 2 for p in points)):
        raise CaseError(f"{path}: [gauges] points must be a non-empty list of [x, y] pairs")
    points = [tuple(_number(path, "[gauges] points", v) for v in p) for p in points]
    for p in points:
        if not all(a <= v <= b for v, (a, b) in zip(p, domain)):
            raise CaseError(f"{path}: [gauges] point ({p[0]:g}, {p[1]:g}) is outside the domain "
                            f"{domain}")
    every, every_steps = gauge_timing(path, table, t_end, times, len(points))
    return {"points": points, "every": every, "every_steps": every_steps}


def _topography(path, table, base, files):
    if not isinstance(table, dict) or set(table) != {"file"} or not isinstance(table["file"], str):
        raise CaseError(f"{path}: [topography] must hold one key, file = \"bed.npz\"")
    target = base / table["file"]
    try:
        files["topography"] = {"path": table["file"], "sha256": file_digest(target)}
        return plane_profiles.load(target)
    except (OSError, ValueError) as exc:
        why = exc if isinstance(exc, ValueError) else f"{target}: cannot read ({exc})"
        raise CaseError(f"{path}: [topography] {why}") from None


def _mask(path, name, base, files):
    """``mask = "obstacles.png"``: an image next to the case file (``plane.obstacles``: its
    dark pixels solid), its digest recorded; the path ``Simulation2D`` reads."""
    if not isinstance(name, str):
        raise CaseError(f"{path}: mask must be the name of an image file (dark pixels are "
                        f"solid), got {name!r}")
    target = base / name
    try:
        files["mask"] = {"path": name, "sha256": file_digest(target)}
    except (OSError, ValueError) as exc:
        why = exc if isinstance(exc, ValueError) else f"{target}: cannot read ({exc})"
        raise CaseError(f"{path}: mask {why}") from None
    return str(target)


def from_data(data, path, *, base=None, allow_code=False, digest=None, force=False) -> PlaneCase:
    """A 2D case from its tables (``cases.from_data`` sends the 2D ones here); ``CaseError``
    names the file and the bad key."""
    problem = data.get("problem")
    if isinstance(problem, str) and problem in problems.PROBLEMS:     # a 1D problem read as 2D
        forms = {"domain": "domain = [[x0, x1], [y0, y1]]", "n": "n = [nx, ny]"}
        marks = [key for key in forms if isinstance(data.get(key), list) and (
            key == "n" or (data[key] and isinstance(data[key][0], list)))]
        raise CaseError(f"{path}: problem {problem!r} is a 1D problem, but its "
                        f"{' and '.join(marks)} read as a 2D case's "
                        f"({', '.join(forms[k] for k in marks)}); a 1D case has n = <integer> "
                        f"and domain = [x0, x1]")
    unknown = sorted(set(data) - TOP_KEYS)
    if unknown:
        raise CaseError(f"{path}: unknown key {unknown[0]!r}; allowed in a 2D case: "
                        f"{sorted(TOP_KEYS)}")
    for key in REQUIRED:
        if key not in data:
            raise CaseError(f"{path}: missing key {key!r}")
    solver, parameters = tables(path, data)
    options, diagonal = _solver(path, solver)
    problem = str(data["problem"])
    setup = make_setup(path, plane_problems.make, problem, parameters, options, allow_code)
    domain, n = _domain(path, data, setup, problem), _n(path, data, setup, problem)
    t_end, times = run_times(path, data, setup, problem)
    lattice = check_lattice(path, domain, n, options)
    try:        # before any array of nx ny values is made
        budget.check_run_memory(n, len({*times, t_end}), force=force)
    except ValueError as exc:
        raise CaseError(f"{path}: {exc}") from None
    base = data_folder(path, base)
    limit = magnitude_limit(options.g, options.dtype)
    bc = _bc(path, data["bc"] if "bc" in data else (setup.bc if setup.bc is not None else "wall"),
             limit, base)
    files = {}
    profile = _topography(path, data["topography"], base, files) if "topography" in data else None
    gauges = _gauges(path, data["gauges"], domain, t_end, times) if "gauges" in data else None
    particles = _particles(path, data["particles"], base, files, domain) \
        if "particles" in data else None
    case = PlaneCase(name=Path(path.name).stem, description=str(data["description"]),
                     problem=problem, domain=domain, n=n, t_end=t_end, output_times=times, bc=bc,
                     parameters=parameters, options=options, diagonal=diagonal, source=path,
                     friction=data.get("friction"), rain=data.get("rain"),
                     infiltration=data.get("infiltration"), profile=profile,
                     mask=_mask(path, data["mask"], base, files) if "mask" in data else None,
                     gauges=gauges, particles=particles, base=str(base), data=data,
                     digest=digest, files=files, allow_code=allow_code, force=force)
    check_profiles(path, case.scene(setup), lattice, limit, options.g, case.positions())
    return case


def check_profiles(path, scene, lattice, limit, g, positions=None):
    """The scene's profiles and sources on the lattice (or at ``positions``, particles
    anywhere), checked as ``Simulation2D`` will check them (``validation.plane_profile``:
    finite, ``h0 >= 0``, within ``limit``; ``run.scene.Sources``), before Taichi."""
    X, Y = lattice.grid() if positions is None else (positions[:, 0].copy(),
                                                     positions[:, 1].copy())
    try:
        for name in ("topography", "h0", "hu0", "hv0"):
            plane_profile(name, scene[name], X, Y, low=0.0 if name == "h0" else None, limit=limit)
        Sources.parse((X, Y), g, limit=limit, **{key: scene.get(key) for key in SOURCE_KEYS})
        if scene.get("mask") is not None:
            solid_mask(scene["mask"], X, Y, lattice.domain)
    except ValueError as exc:
        raise CaseError(f"{path}: {exc}") from None
