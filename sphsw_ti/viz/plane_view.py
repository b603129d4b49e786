"""The plane's live 3D view: a ``Simulation2D`` stepped and drawn by GGUI (a window, or
offscreen on Vulkan), the matplotlib picture (``plane_plots.plane_figure``) without Vulkan.

The scene: the terrain as a mesh, vertices at ``(x, y, e Z)`` coloured brown, lighter
higher; the free surface as a mesh over it at ``e (Z + h)``, coloured by depth or by speed
``sqrt(u^2 + v^2)``, its dry vertices sunk just below the bed (hidden). ``e`` is the vertical
exaggeration, by default the one that draws the relief at ``RELIEF_SHARE`` of the box's
larger side (at least 1). One kernel fills the vertices, normals and colours from the
simulation's fields; lattices above ``vertex_budget`` particles are subsampled (every
``stride``-th particle along each axis, the last row and column kept); on particles anywhere
every particle is a vertex of the particles' Delaunay triangles (``_ParticleMesh``).

Stepping, the HUD figures, ``record``, ``bench`` and ``loop`` are the 1D ``Viewer``'s. Keys:
space pause, r reset, s save, + / - steps per frame, [ / ] CFL, v depth/speed colours, p
particles, arrows orbit, z / x zoom in / out, c camera home, q or Esc quit. Mouse: drag to
orbit (right button: zoom), click on the surface to add water (right button: remove); the
handlers are plain functions of a ``PlaneViewer`` so tests can call them.
"""
import math
from dataclasses import dataclass

import numpy as np
import taichi as ti

from ..validation import choice, finite_number, integer
from .plane_plots import DEPTH_COLOURS, particle_triangles, plane_figure
from .render import BACKGROUND, GROUND, RES, FrameTarget, hud_window
from .viewer import Viewer, hump
from .viewer import on_key as viewer_on_key

VERTEX_BUDGET = 96 * 96      # vertices per surface; larger lattices are subsampled
RELIEF_SHARE = 0.25          # automatic exaggeration: the relief at this share of the box
COLOR_BY = ("depth", "speed")
SPEED_COLOURS = ((0.05, 0.2, 0.5), (0.2, 0.65, 0.85), (0.88, 0.97, 1.0))   # still to fast
FOV = 40.0                   # vertical field of view, degrees
AMBIENT, LIGHT = 0.45, 0.55  # light shares: ambient, and a point light high above the scene
LIFT = 1e-3                  # wet films drawn at least this share of the relief above the bed
DRAG_START = 0.01            # cursor travel (window fraction) that makes a press a drag
PITCH_RANGE = (5.0, 90.0)


@dataclass
class Orbit:
    """A camera on a sphere around ``target`` (world coordinates): ``yaw`` the eye's azimuth
    seen from the target (degrees, 0 along +x), ``pitch`` its elevation (90: straight down),
    ``distance`` from the target, ``fov`` the vertical field of view (degrees)."""
    target: tuple
    distance: float
    yaw: float = -60.0
    pitch: float = 45.0
    fov: float = FOV

    def basis(self):
        """``eye, forward, right, up``: the eye's position and the view's unit axes."""
        yaw, pitch = math.radians(self.yaw), math.radians(self.pitch)
        cy, sy, cp, sp = math.cos(yaw), math.sin(yaw), math.cos(pitch), math.sin(pitch)
        out = np.array([cp * cy, cp * sy, sp])
        up = np.array([-sp * cy, -sp * sy, cp])
        forward = -out
        return np.asarray(self.target, float) + self.distance * out, forward, np.cross(forward, up), up

    def ray(self, cursor, aspect):
        """``(origin, direction)``: the unit ray from the eye through ``cursor`` (window
        fractions, y up) of a picture ``aspect`` = width / height wide."""
        eye, forward, right, up = self.basis()
        tan = math.tan(0.5 * math.radians(self.fov))
        d = forward + (2.0 * cursor[0] - 1.0) * tan * aspect * right + (2.0 * cursor[1] - 1.0) * tan * up
        return eye, d / np.linalg.norm(d)

    def turn(self, dyaw=0.0, dpitch=0.0):
        self.yaw = (self.yaw + dyaw) % 360.0
        self.pitch = min(max(self.pitch + dpitch, PITCH_RANGE[0]), PITCH_RANGE[1])

    def apply(self, camera):
        """Set a GGUI ``Camera`` to this view."""
        eye, forward, _, up = self.basis()
        camera.position(*eye)
        camera.lookat(*(eye + forward))
        camera.up(*up)
        camera.fov(self.fov)
        camera.z_near(1e-3 * self.distance)
        camera.z_far(1e3 * self.distance)


def samples(n, stride):
    """Indices ``0, stride, 2 stride, ...`` below ``n``, and ``n - 1`` last."""
    idx = np.arange(0, n, stride)
    return idx if idx[-1] == n - 1 else np.append(idx, n - 1)


def stride_for(shape, budget) -> int:
    """The smallest stride whose ``samples`` along both axes make at most ``budget``
    vertices (``budget >= 4``: the corners)."""
    nx, ny = shape
    stride = max(1, math.floor(math.sqrt(nx * ny / budget)))
    while len(samples(nx, stride)) * len(samples(ny, stride)) > budget:
        stride += 1
    return stride


@ti.func
def _colour_map(t, c0, c1, c2):
    t = ti.min(ti.max(t, 0.0), 1.0)
    out = c0 + 2.0 * t * (c1 - c0)
    if t > 0.5:
        out = c1 + (2.0 * t - 1.0) * (c2 - c1)
    return out


@ti.func
def _vertex(mesh: ti.template(), z, d, q, e, speed):
    """One particle's terrain colour, water height and water colour (``mesh``'s scales):
    the ground lighter higher; water at ``e (Z + h)`` coloured by depth (``speed`` 0) or
    speed ``q / h`` (1), a dry particle's ``gap`` below the bed."""
    ground = ti.Vector(GROUND)
    shade = 0.8 + 0.35 * ti.min(ti.max((z - mesh.z_lo) / mesh.z_span, 0.0), 1.0)
    zw = e * (z - mesh.gap)
    t = 0.0
    if d > mesh.wet:
        zw = e * ti.max(z + d, z + mesh.gap)
        t = d / mesh.h_ref
        if speed:
            t = q / d / mesh.u_ref
    col = _colour_map(t, ti.Vector(DEPTH_COLOURS[0]), ti.Vector(DEPTH_COLOURS[1]),
                      ti.Vector(DEPTH_COLOURS[2]))
    if speed:
        col = _colour_map(t, ti.Vector(SPEED_COLOURS[0]), ti.Vector(SPEED_COLOURS[1]),
                          ti.Vector(SPEED_COLOURS[2]))
    return ti.min(ground * shade, 1.0), zw, col


def _surfaces(mesh, view, triangles):
    """A mesh's vertex, normal and colour fields (``mesh.M`` terrain vertices, then as many
    water vertices), its indices (``triangles`` of the terrain, then the same of the water)
    and ``view``'s scales (``_vertex``)."""
    M = mesh.M
    mesh.vertices = ti.Vector.field(3, ti.f32, 2 * M)
    mesh.normals = ti.Vector.field(3, ti.f32, 2 * M)
    mesh.colours = ti.Vector.field(3, ti.f32, 2 * M)
    mesh.indices = ti.field(ti.i32, 2 * triangles.size)
    mesh.indices.from_numpy(np.concatenate([triangles, triangles + M]).astype(np.int32))
    mesh.wet, mesh.h_ref, mesh.u_ref = view.wet_depth, view.h_ref, view.u_ref
    mesh.z_lo, mesh.z_span = view.z_range[0], max(view.z_range[1] - view.z_range[0], 1e-30)
    mesh.gap = LIFT * view.relief


@ti.data_oriented
class _PlaneMesh:
    """Vertex, normal and colour fields of both surfaces (``M`` terrain vertices, then ``M``
    water vertices) and the triangle indices; ``fill`` computes them from the fields."""

    def __init__(self, view):
        ia, ib, px, py = view.ia, view.ib, view.px, view.py
        self.mx, self.my = mx, my = len(ia), len(ib)
        self.M = mx * my
        self.ia, self.ib = ti.field(ti.i32, mx), ti.field(ti.i32, my)
        self.px, self.py = ti.field(ti.f32, mx), ti.field(ti.f32, my)
        for f, v in ((self.ia, ia), (self.ib, ib)):
            f.from_numpy(v.astype(np.int32))
        for f, v in ((self.px, px), (self.py, py)):
            f.from_numpy(v.astype(np.float32))
        a, b = np.meshgrid(np.arange(mx - 1), np.arange(my - 1), indexing="ij")
        v00 = (a * my + b).ravel()
        quads = np.stack([v00, v00 + my, v00 + my + 1, v00, v00 + my + 1, v00 + 1], 1).ravel()
        _surfaces(self, view, quads)

    @ti.kernel
    def fill(self, h: ti.template(), hu: ti.template(), hv: ti.template(), Z: ti.template(),
             e: ti.f64, speed: ti.i32):
        """Vertices at ``e Z`` and ``e (Z + h)`` (dry: ``gap`` below the bed), colours by depth
        (``speed`` 0) or speed (1), normals from the vertex grid's central differences."""
        for a, b in ti.ndrange(self.mx, self.my):
            i, j = self.ia[a], self.ib[b]
            z, d = ti.cast(Z[i, j], ti.f64), ti.cast(h[i, j], ti.f64)
            q = ti.sqrt(ti.cast(hu[i, j], ti.f64) ** 2 + ti.cast(hv[i, j], ti.f64) ** 2)
            k = a * self.my + b
            x, y = self.px[a], self.py[b]
            ground, zw, col = _vertex(self, z, d, q, e, speed)
            self.vertices[k] = ti.Vector([x, y, ti.f32(e * z)])
            self.colours[k] = ti.cast(ground, ti.f32)
            self.vertices[self.M + k] = ti.Vector([x, y, ti.f32(zw)])
            self.colours[self.M + k] = ti.cast(col, ti.f32)
        for s, a, b in ti.ndrange(2, self.mx, self.my):
            a0, a1 = ti.max(a - 1, 0), ti.min(a + 1, self.mx - 1)
            b0, b1 = ti.max(b - 1, 0), ti.min(b + 1, self.my - 1)
            base = s * self.M
            zx = (self.vertices[base + a1 * self.my + b].z - self.vertices[base + a0 * self.my + b].z) \
                / (self.px[a1] - self.px[a0])
            zy = (self.vertices[base + a * self.my + b1].z - self.vertices[base + a * self.my + b0].z) \
                / (self.py[b1] - self.py[b0])
            self.normals[base + a * self.my + b] = ti.Vector([-zx, -zy, 1.0]).normalized()


@ti.data_oriented
class _ParticleMesh:
    """``_PlaneMesh`` on particles anywhere: a vertex per particle (``M``, then ``M`` water
    vertices), the particles' Delaunay triangles (``particle_triangles``), normals the
    area-weighted mean of the faces' about each vertex."""

    def __init__(self, view):
        self.M = M = view.px.size
        self.px, self.py = ti.field(ti.f32, M), ti.field(ti.f32, M)
        self.px.from_numpy(view.px.astype(np.float32))
        self.py.from_numpy(view.py.astype(np.float32))
        tri = view.triangles
        self.T = T = tri.shape[0]
        self.corners = ti.Vector.field(3, ti.i32, T)
        self.corners.from_numpy(tri.astype(np.int32))
        _surfaces(self, view, tri.ravel())

    @ti.kernel
    def fill(self, h: ti.template(), hu: ti.template(), hv: ti.template(), Z: ti.template(),
             e: ti.f64, speed: ti.i32):
        """``_PlaneMesh.fill`` at every particle."""
        for k in range(self.M):
            z, d = ti.cast(Z[k], ti.f64), ti.cast(h[k], ti.f64)
            q = ti.sqrt(ti.cast(hu[k], ti.f64) ** 2 + ti.cast(hv[k], ti.f64) ** 2)
            ground, zw, col = _vertex(self, z, d, q, e, speed)
            self.vertices[k] = ti.Vector([self.px[k], self.py[k], ti.f32(e * z)])
            self.colours[k] = ti.cast(ground, ti.f32)
            self.vertices[self.M + k] = ti.Vector([self.px[k], self.py[k], ti.f32(zw)])
            self.colours[self.M + k] = ti.cast(col, ti.f32)
            self.normals[k] = ti.Vector([0.0, 0.0, 0.0])
            self.normals[self.M + k] = ti.Vector([0.0, 0.0, 0.0])
        for s, t in ti.ndrange(2, self.T):
            c = self.corners[t] + s * self.M
            face = (self.vertices[c[1]] - self.vertices[c[0]]).cross(
                self.vertices[c[2]] - self.vertices[c[0]])
            if face.z < 0.0:
                face = -face
            for m in ti.static(range(3)):
                self.normals[c[m]] += face
        for k in range(2 * self.M):
            n = self.normals[k]
            if n.norm() > 0.0:
                self.normals[k] = n.normalized()
            else:
                self.normals[k] = ti.Vector([0.0, 0.0, 1.0])


class PlaneRenderer(FrameTarget):
    """The 3D picture of a ``Simulation2D`` (``FrameTarget``: GGUI or matplotlib, ``res``,
    ``show_window``, ``title``). ``color_by``: ``"depth"`` or ``"speed"``; ``exaggeration``:
    the vertical scale (None: automatic); ``vertex_budget``: the most vertices per surface;
    water where ``h > wet_depth``; ``particles``: the wet (sampled) particles as dots.
    ``camera`` is the ``Orbit``; ``pick(cursor)`` the ``(x, y)`` under a cursor."""

    def __init__(self, sim, *, res=RES, color_by="depth", exaggeration=None,
                 vertex_budget=VERTEX_BUDGET, wet_depth=0.0, particles=False, backend="auto",
                 show_window=False, title="sphsw"):
        self.color_by = choice("color_by", color_by, COLOR_BY)
        vertex_budget = integer("vertex_budget", vertex_budget, low=4)
        self.wet_depth = finite_number("wet_depth", wet_depth, low=0.0, low_open=False)
        self.sim, self.particles = sim, particles
        self.irregular = len(sim.shape) == 1       # particles anywhere: (N,) arrays
        if self.irregular:                         # every particle a vertex (at most 50 000)
            (x0, x1), (y0, y1) = sim.domain
            self.centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1))
            self.stride = 1
            self.px, self.py = sim.x - self.centre[0], sim.y - self.centre[1]
            self.triangles = particle_triangles(sim.x, sim.y, sim.solid)
            self.spacing = math.sqrt(float(np.mean(sim.volumes)))
            self._nearest = None
        else:
            nx, ny = sim.shape
            self.stride = stride_for((nx, ny), vertex_budget)
            self.ia, self.ib = samples(nx, self.stride), samples(ny, self.stride)
            (x0, x1), (y0, y1) = sim.lattice.domain
            self.centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1))
            self.px = sim.x[self.ia, 0] - self.centre[0]
            self.py = sim.y[0, self.ib] - self.centre[1]
            self.px[[0, -1]] = x0 - self.centre[0], x1 - self.centre[0]
            self.py[[0, -1]] = y0 - self.centre[1], y1 - self.centre[1]
            self.spacing = min(sim.dx, sim.dy)
        self.span = max(x1 - x0, y1 - y0)
        st = sim.state()
        Z = st["Z"] - sim.z_datum                               # the fields' datum (>= 0)
        self.z_range = (float(Z.min()), float(Z.max()))
        self.relief = float(max((Z + st["h"]).max(), Z.max()) - Z.min()) or 1.0
        self.h_ref = float(st["h"].max()) or 1.0
        self.u_ref = math.sqrt(sim.options.g * self.h_ref)
        self.auto_exaggeration = max(1.0, RELIEF_SHARE * self.span / self.relief)
        self.exaggeration = self.auto_exaggeration if exaggeration is None else \
            finite_number("exaggeration", exaggeration, low=0.0)
        self.home()
        self.hud_rect = None     # where GGUI drew the HUD last: (x0, x1, y0, y1), y up
        super().__init__(res=res, backend=backend, show_window=show_window, title=title)

    # ---------------------------------------------------------------- camera
    def home(self):
        """The camera back to its start: the whole box in view, from the south-west above."""
        radius = 0.5 * math.hypot(*(np.ptp(self.px), np.ptp(self.py), self.exaggeration * self.relief))
        mid = 0.5 * self.exaggeration * (self.z_range[0] + self.z_range[0] + self.relief)
        self.camera = Orbit((0.0, 0.0, mid), 1.0 * radius / math.tan(0.5 * math.radians(FOV)))

    def set_exaggeration(self, e):
        """A new vertical scale ``e > 0``; the camera's target follows the scene's middle."""
        self.exaggeration = finite_number("exaggeration", e, low=0.0)
        mid = 0.5 * self.exaggeration * (self.z_range[0] + self.z_range[0] + self.relief)
        self.camera.target = (self.camera.target[0], self.camera.target[1], mid)

    def pick(self, cursor):
        """The ``(x, y)`` (the simulation's coordinates) where the ray through ``cursor``
        (window fractions, y up) first meets the drawn surface (``Z + h`` where wet, else
        ``Z``, times the exaggeration, at the nearest particle), or None if it misses."""
        sim, e = self.sim, self.exaggeration
        st = sim.state()
        Z = st["Z"] - sim.z_datum
        top = e * np.where(st["h"] > self.wet_depth, Z + st["h"], Z)
        origin, d = self.camera.ray(cursor, self.res[0] / self.res[1])
        margin = 1e-6 * (np.ptp(top) + self.span)     # past a flat lake's surface
        lo = np.array([self.px.min(), self.py.min(), e * Z.min() - margin])   # the bed too
        hi = np.array([self.px.max(), self.py.max(), top.max() + margin])
        with np.errstate(divide="ignore", invalid="ignore"):
            ta, tb = (lo - origin) / d, (hi - origin) / d
        t0 = np.nanmax(np.minimum(ta, tb))
        t1 = np.nanmin(np.maximum(ta, tb))
        t0 = max(t0, 0.0)
        if not t1 >= t0:
            return None
        if self.irregular:
            if self._nearest is None:
                from scipy.spatial import cKDTree
                self._nearest = cKDTree(np.column_stack([self.px, self.py]))
            across = int(math.sqrt(top.size))

            def under(t):        # the drawn surface at the nearest particle
                p = origin + np.multiply.outer(t, d)
                k = self._nearest.query(p[..., :2].reshape(-1, 2))[1].reshape(p.shape[:-1])
                return p[..., 2] <= top[k]
        else:
            nx, ny = sim.shape
            across = max(nx, ny)

            def under(t):
                p = origin + np.multiply.outer(t, d)
                i = np.clip(np.floor((p[..., 0] - lo[0]) / sim.dx), 0, nx - 1).astype(int)
                j = np.clip(np.floor((p[..., 1] - lo[1]) / sim.dy), 0, ny - 1).astype(int)
                return p[..., 2] <= top[i, j]

        ts = np.linspace(t0, t1, 4 * across + 2)
        below = under(ts)
        if not below.any():
            return None
        k = int(np.argmax(below))
        a, b = (ts[k - 1], ts[k]) if k else (ts[0], ts[0])
        for _ in range(40):
            m = 0.5 * (a + b)
            a, b = (a, m) if under(np.array([m]))[0] else (m, b)
        p = origin + b * d
        return (float(p[0] + self.centre[0]), float(p[1] + self.centre[1]))

    # ---------------------------------------------------------------- drawing
    def legend(self) -> str:
        what = (f"depth 0 .. {self.h_ref:.3g}" if self.color_by == "depth"
                else f"speed 0 .. {self.u_ref:.3g} (sqrt(g h_max))")
        return (f"water {what} ({'dark to light' if self.color_by == 'speed' else 'light to dark'}"
                f" blue), ground brown, vertical x{self.exaggeration:.3g}")

    def _make_geometry(self):
        return _ParticleMesh(self) if self.irregular else _PlaneMesh(self)

    def _lines(self, huds):
        lines = list(huds[0]) if huds and isinstance(huds[0], (list, tuple)) else list(huds or [])
        return lines + [self.legend()]

    def _draw_ggui(self, huds):
        window = self._ggui()
        geo, fld = self._geometry, self.sim.fields
        geo.fill(fld.h, fld.hu, fld.hv, fld.Z, self.exaggeration, int(self.color_by == "speed"))
        scene = window.get_scene()
        if not hasattr(self, "_camera"):
            self._camera = ti.ui.Camera()
        self.camera.apply(self._camera)
        scene.set_camera(self._camera)
        scene.ambient_light((AMBIENT,) * 3)
        eye = self.camera.basis()[0]
        scene.point_light(pos=(0.3 * eye[0], 0.3 * eye[1], 4.0 * self.span + eye[2]), color=(LIGHT,) * 3)
        scene.mesh(geo.vertices, indices=geo.indices, normals=geo.normals,
                   per_vertex_color=geo.colours, two_sided=True)
        if self.particles:
            scene.particles(geo.vertices, 0.15 * self.stride * self.spacing,
                            color=(0.85, 0.15, 0.1), index_offset=geo.M, index_count=geo.M)
        canvas = window.get_canvas()
        canvas.set_background_color(BACKGROUND)
        canvas.scene(scene)
        self.hud_rect = hud_window(window.get_gui(), self.title, self._lines(huds), self.res,
                                   hook=self.gui_hook)

    def _draw_mpl(self, huds):
        self._figure = fig = plane_figure(self.sim.state(), title=self.title,
                                          solid=getattr(self.sim, "solid", None))
        fig.suptitle("\n".join(self._lines(huds)), x=0.01, ha="left", fontsize=7,
                     family="monospace")


class PlaneViewer(Viewer):
    """Steps a ``Simulation2D`` and draws it through a ``PlaneRenderer`` (made here unless
    given; ``res``, ``color_by``, ``exaggeration``, ``particles``, ``wet_depth``,
    ``vertex_budget``, ``title``, ``show_window`` go to it). ``steps_per_frame``: None picks
    them each frame (the 1D ``Viewer``'s budget). Water added by a click is a ``cos^2`` bump
    ``hump_height`` high, ``hump_width`` in radius."""

    def __init__(self, sim, *, res=RES, color_by="depth", steps_per_frame=None, title="sphsw",
                 show_window=True, exaggeration=None, particles=False, wet_depth=0.0,
                 vertex_budget=VERTEX_BUDGET, renderer=None, snapshot_dir="."):
        renderer = renderer or PlaneRenderer(
            sim, res=res, color_by=color_by, exaggeration=exaggeration, particles=particles,
            wet_depth=wet_depth, vertex_budget=vertex_budget, show_window=show_window,
            title=title)
        self._start(sim, renderer, steps_per_frame, snapshot_dir)
        self.hump_width = 0.06 * renderer.span
        self.hump_height = 0.25 * renderer.h_ref
        self._press = None      # a held mouse button: [button, cursor at press, last, dragged]

    def mass_drift(self) -> float:
        """``|residual|`` of ``sim.mass_balance()`` (inflows, clipping and the water added by
        hand accounted), relative to the mass there should be."""
        mb = self.sim.mass_balance()
        ref = mb["now"] - mb["residual"]
        return abs(mb["residual"]) / (ref if ref > 0 else 1.0)

    def hud(self):
        s, sim = self.stats, self.sim
        count = " x ".join(str(k) for k in sim.shape)
        lines = [f"t = {sim.t:.5g}   steps = {sim.steps}   {count} particles"
                 + ("   [paused]" if self.paused else ""),
                 f"{s['steps_per_s']:.0f} steps/s   {s['fps']:.1f} fps   "
                 f"{self.steps_per_frame} steps/frame{' (auto)' if self.auto_steps else ''}   "
                 f"cfl {sim.options.cfl:.2f}",
                 f"mass drift {s['drift']:.2e}   added {self.added_mass:+.3g}"]
        if self.renderer.show_window:
            lines.append("space pause  r reset  s save  +/- steps  [/] cfl  v colours  q quit")
            lines.append("drag orbit (right: zoom)  arrows orbit  z/x zoom  c camera")
            lines.append("click: add water (right button: remove)")
        return lines

    def process_events(self, window):
        process_events(self, window)

    def controls(self, w):
        controls(self, w)


def add_water(viewer, x, y, *, remove=False, height=None, width=None) -> float:
    """Add (or remove) a ``cos^2`` bump of water centred at ``(x, y)`` through
    ``sim.set_state`` (booked as ``added``); removal stops at a depth of 0 and scales the
    discharges with the depth. Returns the mass change (also added to ``viewer.added_mass``)."""
    sim = viewer.sim
    height = viewer.hump_height if height is None else float(height)
    width = viewer.hump_width if width is None else float(width)
    st = sim.state()
    h_old, hu, hv = st["h"], st["hu"], st["hv"]
    bump = hump(np.hypot(sim.x - x, sim.y - y), 0.0, width, -abs(height) if remove else abs(height))
    h_new = np.maximum(h_old + bump, 0.0)
    shrink = h_new < h_old
    scale = h_new[shrink] / h_old[shrink]
    hu[shrink] *= scale
    hv[shrink] *= scale
    before = sim.mass_balance()["added"]
    sim.set_state(h_new, hu, hv)
    delta = sim.mass_balance()["added"] - before
    viewer.added_mass += delta
    return delta


def on_hud(renderer, cursor) -> bool:
    """Whether ``cursor`` lies on the HUD GGUI drew last."""
    if renderer.hud_rect is None:
        return False
    x0, x1, y0, y1 = renderer.hud_rect
    return x0 <= cursor[0] <= x1 and y0 <= cursor[1] <= y1


def click(viewer, cursor, *, remove=False, height=None, width=None) -> float:
    """Water added (removed) where the ray through ``cursor`` meets the surface (``add_water``
    with ``height``, ``width``); 0 on a miss or on the HUD. Returns the mass change."""
    if on_hud(viewer.renderer, cursor):
        return 0.0
    hit = viewer.renderer.pick(cursor)
    return 0.0 if hit is None else add_water(viewer, *hit, remove=remove, height=height,
                                             width=width)


def on_button(viewer, button, cursor, pressed) -> float:
    """A mouse button ``ti.ui.LMB`` / ``RMB`` pressed or released at ``cursor``: a release
    without a drag is a click (left adds water, right removes); returns the mass change."""
    if pressed:
        viewer._press = [button, tuple(cursor), tuple(cursor), False]
        return 0.0
    press, viewer._press = viewer._press, None
    if press is None or press[0] != button or press[3]:
        return 0.0
    return click(viewer, cursor, remove=button == ti.ui.RMB)


def on_drag(viewer, cursor):
    """The held button moved to ``cursor``: past ``DRAG_START`` it orbits (left: a full
    turn per window width, half a turn of pitch per height) or zooms (right: e^2 per height)."""
    press = viewer._press
    if press is None:
        return
    button, start, last, dragged = press
    if not dragged and math.hypot(cursor[0] - start[0], cursor[1] - start[1]) < DRAG_START:
        return
    dx, dy = cursor[0] - last[0], cursor[1] - last[1]
    camera = viewer.renderer.camera
    if button == ti.ui.LMB:
        camera.turn(-360.0 * dx, -180.0 * dy)
    else:
        camera.distance *= math.exp(2.0 * dy)
    press[2:] = [tuple(cursor), True]


TURN_KEYS = {ti.ui.LEFT: (-15.0, 0.0), ti.ui.RIGHT: (15.0, 0.0), ti.ui.UP: (0.0, 10.0),
             ti.ui.DOWN: (0.0, -10.0)}
ZOOM_KEYS = {"z": 0.8, "x": 1.25}


def on_key(viewer, key) -> str:
    """Apply GGUI key ``key``: the camera's and the plane's keys here, the rest as the 1D
    viewer's (``viewer.on_key``); returns what it did ('' if nothing)."""
    camera, sim = viewer.renderer.camera, viewer.sim
    if key in TURN_KEYS:
        camera.turn(*TURN_KEYS[key])
        return "turn"
    if key in ZOOM_KEYS:
        camera.distance *= ZOOM_KEYS[key]
        return "zoom"
    if key == "c":
        viewer.renderer.home()
        return "home"
    if key == "v":
        viewer.renderer.color_by = COLOR_BY[1 - COLOR_BY.index(viewer.renderer.color_by)]
        return viewer.renderer.color_by
    if key in ("]", "["):
        cfl = min(max(round(sim.options.cfl + (0.05 if key == "]" else -0.05), 2), 0.05), 1.0)
        sim.options = sim.options.replace(cfl=cfl)
        return "cfl"
    return viewer_on_key(viewer, key)


def process_events(viewer, window):
    """The events since the last frame (keys, mouse buttons), then a drag if one is held."""
    for event in window.get_events():
        if event.key in (ti.ui.LMB, ti.ui.RMB):
            on_button(viewer, event.key, window.get_cursor_pos(), event.type == ti.ui.PRESS)
        elif event.type == ti.ui.PRESS:
            on_key(viewer, event.key)
    on_drag(viewer, window.get_cursor_pos())


def controls(viewer, w):
    """The live window's HUD controls: steps per frame, automatic steps, speed colours and
    the vertical exaggeration (up to 4 times the automatic one)."""
    r = viewer.renderer
    spf = w.slider_int("steps/frame", viewer.steps_per_frame, 1, 400)
    if spf != viewer.steps_per_frame:
        viewer.steps_per_frame, viewer.auto_steps = max(1, spf), False
    viewer.auto_steps = w.checkbox("auto steps/frame", viewer.auto_steps)
    r.color_by = "speed" if w.checkbox("colour by speed", r.color_by == "speed") else "depth"
    e = w.slider_float("vertical x", r.exaggeration, 1.0, 4.0 * r.auto_exaggeration)
    if abs(e - r.exaggeration) > 1e-9 * r.exaggeration:
        r.set_exaggeration(max(e, 1e-3))
