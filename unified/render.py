"""GGUI drawing of a World: a window when there is a display, an offscreen one otherwise
(the camera: camera.py).

Imported only when a window or a capture is asked for, so a plain simulation never touches
GGUI or Vulkan. Particles are coloured by group (or phase, speed, density: COLOR_MODES);
cloth and balloons are drawn as shaded two-sided surfaces (their particles only if asked
for); fluid as its free surface (fluid_surface.py), see-through in captures; the scene
stands on an endless checkered ground with contact shadows (ground.py); static colliders are
drawn too (a box container as its edges, a sphere as one big sphere) and so are pins.
"""
import math
import os
import time
import warnings

import numpy as np
import taichi as ti

from . import quaternion
from .camera import OrbitCamera, fit_window, screen_size
from .controls import COLOR_MODES, CONTROLS, FLUID_MODES
from .constraints.colliders import BOX, PLANE, SPHERE
from .geometry import TriangleMesh, capsule_mesh
from .ground import Ground
from .shadows import DISC_SIDES, Shadows, put

VULKAN_HINT = ("GGUI needs Vulkan. On a machine without a GPU install Mesa's software Vulkan: "
               "apt-get install -y mesa-vulkan-drivers (as root), or run `make setup`.")


class RenderError(RuntimeError):
    pass


FLUID_RAMP = np.array([(0.05, 0.20, 0.60), (0.15, 0.50, 0.90), (0.55, 0.85, 1.00),
                       (0.97, 0.98, 1.00)], dtype=np.float32)


SPEED_RAMP = np.array([(0.15, 0.20, 0.55), (0.15, 0.55, 0.75), (0.45, 0.80, 0.35),
                       (0.98, 0.80, 0.20), (0.90, 0.25, 0.15)], dtype=np.float32)
# Colours of --color phase: what kind of matter a particle is.
PHASE_COLORS = {"fluid": (0.20, 0.45, 0.85), "particles": (0.88, 0.68, 0.38),
                "cloth": (0.80, 0.30, 0.35), "balloon": (0.85, 0.25, 0.45),
                "rigid": (0.35, 0.65, 0.40), "rod": (0.55, 0.40, 0.75),
                "chain": (0.45, 0.45, 0.50), "mpm": (0.95, 0.85, 0.55)}
WATER = (0.22, 0.52, 0.85)
WATER_OPACITY = 0.7      # how much of what lies under the surface it hides
PIN = (0.15, 0.15, 0.18)
POLE = (0.55, 0.50, 0.45)
SEGMENT = (0.25, 0.25, 0.28)


def ramp(t, colors):
    """Colours (n, 3) for values t (clipped to [0, 1]) along a ramp of colours."""
    t = np.clip(np.asarray(t, dtype=np.float32), 0.0, 1.0) * (len(colors) - 1)
    k = np.minimum(t.astype(int), len(colors) - 2)
    f = (t - k)[:, None]
    return (1 - f) * colors[k] + f * colors[k + 1]


def fluid_colormap(t):
    """Colours (n, 3) for values t (clipped to [0, 1]) along a deep-blue-to-white ramp."""
    return ramp(t, FLUID_RAMP)


def grain_variation(n, seed=0, spread=0.12):
    """(n, 1) brightness factors around 1, one per grain, so a flow of sand shows its
    grains."""
    return 1.0 + np.random.default_rng(seed).uniform(-spread, spread, (n, 1))


@ti.kernel
def _with_alpha(rgb: ti.template(), rgba: ti.template(), n: ti.i32, alpha: ti.f32):
    for i in range(n):
        rgba[i] = ti.Vector([rgb[i][0], rgb[i][1], rgb[i][2], alpha])


def _segment_mesh(a, b, radius):
    """A capsule of `radius` from point a to point b."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    d = axis / length
    e1 = np.cross(d, [0.0, 0, 1] if abs(d[2]) < 0.9 else [1.0, 0, 0])
    e1 /= np.linalg.norm(e1)
    frame = np.stack([d, e1, np.cross(d, e1)])
    m = capsule_mesh(radius, length)
    return TriangleMesh(0.5 * (a + b) + m.vertices @ frame, m.triangles)


def _padded(rows, length):
    """(length, 3) float32: `rows` and zeros after them (a field is filled whole)."""
    out = np.zeros((length, 3), np.float32)
    out[:len(rows)] = rows
    return out


# Taichi's own normal generation for meshes (taichi/ui/scene.py, gen_normals_kernel) loops
# over a float bound and warns about the cast on every run; the cast is exact there.
warnings.filterwarnings("ignore", message="Casting range_for boundary values",
                        module="taichi")
IMGUI_INI = "imgui.ini"     # GGUI's ImGui saves its window layout there, in the working dir


class Renderer:
    def __init__(self, world, res=(1280, 720), camera=None, show_window=False,
                 title="unified", background=(0.93, 0.94, 0.96), fluid="surface", color=None,
                 shadows=True, follow=False, position=(100, 100)):
        """fluid: 'surface' or 'particles'; color: None (each body as its scene chose) or
        one of COLOR_MODES for all; shadows: the ground's contact shadows; follow: the
        camera keeps its direction and moves to keep every particle in frame; position:
        the window's top-left corner on the screen."""
        if fluid not in FLUID_MODES:
            raise ValueError(f"fluid={fluid!r}: expected one of {', '.join(FLUID_MODES)}")
        if color is not None and color not in COLOR_MODES:
            raise ValueError(f"color={color!r}: expected one of {', '.join(COLOR_MODES)}")
        self.world, self.fluid_mode, self.color_mode = world, fluid, color
        self.res = tuple(int(v) for v in res)
        self._stray_ini = None if os.path.exists(IMGUI_INI) else os.path.abspath(IMGUI_INI)
        try:
            self.window = ti.ui.Window(title, self.res, show_window=show_window, vsync=True,
                                      pos=tuple(position))
        except Exception as e:  # Taichi raises RuntimeError with a Vulkan message
            raise RenderError(f"cannot open a GGUI window ({e}). {VULKAN_HINT}") from None
        self.show_window = show_window
        # GGUI's mesh shader reads an instance transform even for a plain mesh, from a buffer
        # it never writes, and multiplies it by 0; where that memory held a NaN (freed data:
        # some processes, some frames) the whole mesh vanished from the frame. Every mesh is
        # drawn as one instance of this identity, so the buffer is written.
        self._identity = ti.Matrix.field(4, 4, ti.f32, 1)
        self._identity.from_numpy(np.eye(4, dtype=np.float32)[None])
        self.canvas = self.window.get_canvas()
        self.scene = self.window.get_scene()
        self.cam = ti.ui.Camera()
        self.background = background
        self.camera = (OrbitCamera(**camera) if isinstance(camera, dict) else camera) or \
            OrbitCamera.framing(*world.bounds)
        self.ground = Ground.of(world)
        self.shadows = bool(shadows) and self.ground is not None
        self.coarse = False     # the window sets it while the camera moves
        self.follow, self._followed = bool(follow), None
        self._segment_field = None
        self._colors()
        self._colliders()
        self._meshes()
        self._rigid_meshes()
        self._rods()
        self._fluid_surface()
        self._shadows()
        self._poles()

    def _colors(self):
        n = self.world.particles.count
        colors = np.zeros((n, 3), dtype=np.float32)
        for h in self.world.bodies.values():
            if self.color_mode == "phase":
                colors[h.slice] = PHASE_COLORS.get(h.kind, h.color)
            elif h.colors is not None and self.color_mode is None:
                colors[h.slice] = h.colors
            else:
                colors[h.slice] = h.color
            if h.kind == "particles" and h.count > 50:
                colors[h.slice] *= grain_variation(h.count, h.start)
        colors = np.clip(colors, 0, 1).astype(np.float32)
        if getattr(self, "color_field", None) is None:    # once: set_color comes back here
            # GGUI draws particles from fields: handed ndarrays, its copy kernel took a new
            # template argument on every call and was transformed again each time (about 5
            # ms per call, several calls a frame). The ndarray copy is the surfaces' paint.
            self.centers = ti.Vector.field(3, ti.f32, n)
            self.color_field = ti.Vector.field(3, ti.f32, n)
            self.color = ti.Vector.ndarray(3, ti.f32, n)
        self._store_colors(colors)
        self._color_host, self._color_base = colors, colors.copy()
        if self.color_mode in ("group", "phase"):
            self.fluid_handles = []
        else:       # coloured each frame: by speed or density
            self.fluid_handles = [h for h in self.world.bodies.values() if h.kind == "fluid" and
                                  (h.color_by or self.color_mode == "density")]
        lo, hi = self.world.bounds
        # Speeds are coloured against the free-fall speed over the scene's height.
        self.speed_scale = max(float(np.sqrt(2 * np.linalg.norm(self.world.gravity) *
                                             (hi[1] - lo[1]))), 0.1)

    def _store_colors(self, colors):
        """The particles' colours (n, 3) into the field GGUI draws and the surfaces' ndarray."""
        self.color_field.from_numpy(colors)
        self.color.from_numpy(colors)

    def _meshes(self):
        """Cloth and balloon surfaces: one GGUI mesh over all particles, shaded with per-vertex
        normals recomputed each frame; torn triangles are dropped."""
        handles = list(self.world.bodies.values())
        self.mesh_handles = [h for h in handles if h.triangles is not None]
        self.particle_handles = [h for h in handles if h.show_particles or
                                 (h.triangles is None and h.rigid_mesh is None)]
        self.triangles = None
        if not self.mesh_handles:
            return
        n = self.world.particles.count
        self.triangles = np.concatenate([h.triangles for h in self.mesh_handles]).astype(np.int32)
        self.mesh_vertices = ti.Vector.field(3, ti.f32, n)
        self.mesh_normals = ti.Vector.field(3, ti.f32, n)
        self.mesh_colors = ti.Vector.field(3, ti.f32, n)
        self.mesh_colors.from_numpy(self.color.to_numpy())
        self.mesh_indices = ti.field(ti.i32, 3 * len(self.triangles))
        self._torn_seen = None
        self._update_indices()

    def _rigid_meshes(self):
        """Rigid bodies drawn as their shapes' surfaces, moved by their poses each frame."""
        self.rigid_handles = [h for h in self.world.bodies.values() if h.rigid_mesh is not None]
        if not self.rigid_handles:
            return
        verts, normals, tris, owner_colors, owner, offset = [], [], [], [], [], 0
        for h in self.rigid_handles:
            m = h.rigid_mesh
            if h.rigid_flat:    # each face its own vertices, so its normal is not averaged
                m = TriangleMesh(m.vertices[m.triangles.reshape(-1)],
                                 np.arange(3 * len(m.triangles)).reshape(-1, 3))
            a, b, c = (m.vertices[m.triangles[:, k]] for k in range(3))
            face = np.cross(b - a, c - a)
            n = np.zeros_like(m.vertices)
            for k in range(3):
                np.add.at(n, m.triangles[:, k], face)
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
            verts.append(m.vertices)
            normals.append(n)
            tris.append(m.triangles + offset)
            owner_colors.append(np.tile(h.color, (len(m.vertices), 1)))
            owner.append(np.full(len(m.vertices), h.rigid_body))
            offset += len(m.vertices)
        self.rigid_rest = np.concatenate(verts)
        self.rigid_rest_normals = np.concatenate(normals)
        self.rigid_owner = np.concatenate(owner)
        self.rigid_vertices = ti.Vector.field(3, ti.f32, offset)
        self.rigid_normals = ti.Vector.field(3, ti.f32, offset)
        self.rigid_colors = ti.Vector.field(3, ti.f32, offset)
        self.rigid_group_colors = np.concatenate(owner_colors).astype(np.float32)
        self._rigid_colors()
        self.rigid_tris = np.concatenate(tris).astype(np.int32)
        idx = self.rigid_tris.reshape(-1)
        self.rigid_indices = ti.field(ti.i32, len(idx))
        self.rigid_indices.from_numpy(idx)

    def _rigid_colors(self):
        colors = self.rigid_group_colors
        if self.color_mode == "phase":
            colors = np.tile(np.float32(PHASE_COLORS["rigid"]), (len(colors), 1))
        self.rigid_colors.from_numpy(colors)

    def set_color(self, mode):
        """Colour by another mode (None, or one of COLOR_MODES) from the next draw on."""
        if mode is not None and mode not in COLOR_MODES:
            raise ValueError(f"color={mode!r}: expected one of {', '.join(COLOR_MODES)}")
        self.color_mode = mode
        self._colors()
        if self.triangles is not None:
            self.mesh_colors.from_numpy(self._color_host)
        if self.rigid_handles:
            self._rigid_colors()
        if self.surface is not None and mode != "density":
            self.fluid_handles = []
        self._surface_key = None        # repaint the surfaces

    def _rods(self):
        """Rods drawn as chains of spheres (one at each particle and one between), and a
        Cosserat rod's twist as a dark stripe of small spheres along its director d1."""
        self.rod_handles = [h for h in self.world.bodies.values() if h.kind == "rod"]
        if not self.rod_handles:
            return
        self.rod_segments = np.concatenate([np.stack([h.indices[:-1], h.indices[1:]], axis=1)
                                            for h in self.rod_handles])
        n = len(self.rod_segments)
        self.rod_middles = ti.Vector.field(3, ti.f32, n)
        self.rod_middle_colors = ti.Vector.field(3, ti.f32, n)
        self.rod_middle_colors.from_numpy(np.concatenate(
            [np.tile(h.color, (h.count - 1, 1)) for h in self.rod_handles]).astype(np.float32))
        # Cosserat rods: which drawn segments they are, and their rows in the rods group.
        striped = [h for h in self.rod_handles if h.rod is not None]
        self.rod_striped = np.concatenate([np.full(h.count - 1, h.rod is not None)
                                           for h in self.rod_handles])
        if striped:
            group = self.rod_group = striped[0].rod
            spans = {r["name"]: r["segments"] for r in group.rods}
            self.rod_rows = np.concatenate([np.arange(spans[h.name].start, spans[h.name].stop)
                                            for h in striped])
            self.rod_stripes = ti.Vector.field(3, ti.f32, len(self.rod_rows))
            self.rod_stripe_radius = min(h.draw_radius for h in striped)

    def _draw_rods(self, x):
        middles = 0.5 * (x[self.rod_segments[:, 0]] + x[self.rod_segments[:, 1]])
        self.rod_middles.from_numpy(middles.astype(np.float32))
        offset = 0
        for h in self.rod_handles:
            self.scene.particles(self.rod_middles, radius=self._sprite(h.draw_radius),
                                 per_vertex_color=self.rod_middle_colors, index_offset=offset,
                                 index_count=h.count - 1)
            offset += h.count - 1
        if self.rod_striped.any():
            d1 = quaternion.to_matrix(self.rod_group.orientations()[self.rod_rows])[:, :, 0]
            r = self.rod_stripe_radius
            self.rod_stripes.from_numpy((middles[self.rod_striped] + 0.75 * r * d1)
                                        .astype(np.float32))
            self.scene.particles(self.rod_stripes, radius=self._sprite(0.45 * r),
                                 color=(0.15, 0.15, 0.18))

    def _update_rigid_meshes(self):
        c, q, _, _ = self.world.group("rigid").states()
        R = quaternion.to_matrix(q)[self.rigid_owner]
        self._rigid_host = (c[self.rigid_owner] + np.einsum(
            "vij,vj->vi", R, self.rigid_rest)).astype(np.float32)
        self.rigid_vertices.from_numpy(self._rigid_host)
        self.rigid_normals.from_numpy(np.einsum("vij,vj->vi", R, self.rigid_rest_normals)
                                      .astype(np.float32))

    def _update_indices(self):
        torn = tuple(h.tearing.torn if h.tearing else 0 for h in self.mesh_handles)
        if torn == self._torn_seen:
            return
        self._torn_seen = torn
        tris = []
        for h in self.mesh_handles:
            t = h.triangles.astype(np.int32)
            if h.tearing and h.tearing.torn:
                keep = h.intact_triangles()
                t = np.where(keep[:, None], t, t[:, :1])     # a torn triangle: zero area
            tris.append(t)
        self.visible_triangles = np.concatenate(tris)
        self.mesh_indices.from_numpy(self.visible_triangles.reshape(-1))

    def _update_meshes(self, x):
        self._update_indices()
        t = self.visible_triangles
        a, b, c = x[t[:, 0]], x[t[:, 1]], x[t[:, 2]]
        face = np.cross(b - a, c - a)
        normals = np.zeros_like(x)
        for k in range(3):
            np.add.at(normals, t[:, k], face)
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        normals /= np.where(length > 0, length, 1.0)
        self.mesh_vertices.from_numpy(x)
        self.mesh_normals.from_numpy(normals.astype(np.float32))

    def _update_colors(self):
        """Colours that change each frame. --color velocity: every particle from dark blue
        at rest to red at the free-fall speed over the scene's height. Fluid by its own
        choice: by speed (deep blue at rest to white at that speed) or by density (white
        where sparse, at the surface, to deep blue)."""
        v = self.world.particles.velocities()
        if self.color_mode == "velocity":
            self._color_host[:] = ramp(np.linalg.norm(v, axis=1) / self.speed_scale,
                                       SPEED_RAMP)
            if self.triangles is not None:
                self.mesh_colors.from_numpy(self._color_host)
            if self.rigid_handles:
                self._rigid_speed_colors()
        else:
            for h in self.fluid_handles:
                if h.color_by == "speed" and self.color_mode != "density":
                    t = np.linalg.norm(v[h.slice], axis=1) / self.speed_scale
                else:
                    t = (1.05 - h.fluid.rho.to_numpy()[h.slice]) / 0.45
                self._color_host[h.slice] = fluid_colormap(t)
        self._store_colors(self._color_host)

    def _rigid_speed_colors(self):
        c, q, v, w = self.world.group("rigid").states()
        arm = self.rigid_vertices.to_numpy() - c[self.rigid_owner]
        speed = np.linalg.norm(v[self.rigid_owner] + np.cross(w[self.rigid_owner], arm), axis=1)
        self.rigid_colors.from_numpy(ramp(speed / self.speed_scale, SPEED_RAMP))

    def _colliders(self):
        """Static colliders: a plane as a large quad (the ground as its tiles instead), a box
        container as its edges and its floor, a sphere as one big sphere."""
        lo, hi = self.world.bounds
        size = 2.0 * float(np.max(hi - lo)) + 1.0
        quads, lines, self.spheres = [], [], []
        g = self.ground
        for c in self.world.colliders:
            on_ground = g is not None and abs(g.height(c["a"][None])[0]) < 1e-6
            if c["kind"] == PLANE and not (on_ground and np.dot(c["b"], g.normal) > 0.95):
                n = c["b"]
                t = np.cross(n, [1, 0, 0] if abs(n[0]) < 0.9 else [0, 1, 0])
                t /= np.linalg.norm(t)
                b = np.cross(n, t)
                center = c["a"] + np.dot(0.5 * (lo + hi) - c["a"], t) * t + np.dot(
                    0.5 * (lo + hi) - c["a"], b) * b
                quads += [center + size * (sx * t + sy * b) for sx, sy in
                          ((-1, -1), (1, -1), (1, 1), (-1, -1), (1, 1), (-1, 1))]
            elif c["kind"] == BOX:
                a, b = c["a"], c["b"]
                corners = [np.array([(a, b)[i >> k & 1][k] for k in range(3)]) for i in range(8)]
                for i in range(8):
                    for k in range(3):
                        j = i | (1 << k)
                        if j != i:
                            lines += [corners[i], corners[j]]
                if not on_ground:       # on the ground the tiles are its floor
                    quads += [corners[i] for i in (0, 1, 5, 0, 5, 4)]
            elif c["kind"] == SPHERE:
                self.spheres.append((c["a"], c["s"]))
        self.quads = self._vectors(quads)
        self.lines = self._vectors(lines)
        self.sphere_centers = self._vectors([s[0] for s in self.spheres])
        self.tiles = None if g is None else g.tiles(self.background, self.camera.distance)

    def _fluid_surface(self):
        """Fluid drawn as its free surface (fluid_surface.py) instead of particles, and so
        is the material point phase (one surface per colour, opaque)."""
        from .fluid_surface import FluidSurface
        fluids = [h for h in self.world.bodies.values() if h.kind == "fluid"]
        self.surface, self._surface_key, self.solid_surfaces = None, None, []
        self._water = None
        if self.fluid_mode != "surface":
            return
        if fluids:
            self.surface = FluidSurface(fluids, self.world.bounds)
            if self.color_mode != "density":    # the surface is water-coloured or painted
                self.fluid_handles = []
        by_color = {}
        for h in self.world.bodies.values():
            if h.kind == "mpm":
                by_color.setdefault(tuple(h.color), []).append(h)
        self.solid_surfaces = [(FluidSurface(hs, self.world.bounds), color)
                               for color, hs in by_color.items()]
        self.particle_handles = [h for h in self.particle_handles
                                 if h.kind not in ("fluid", "mpm")]

    def _shadows(self):
        """The ground and every shadow on it as one mesh (see _draw_ground), and a field for
        pins (dark knobs on fixed particles)."""
        n = self.world.particles.count
        self.pin_kinds = ("chain", "cloth", "balloon", "rod")    # not markers (orbit)
        self.pins = ti.Vector.field(3, ti.f32, n)
        self.ground_mesh = None
        if self.tiles is None:
            return
        verts, tris = len(self.tiles[0]), len(self.tiles[2])
        if self.shadows:
            casters = n + (len(self.rod_segments) if self.rod_handles else 0) + \
                len(self.spheres)
            self.shadow_writer = Shadows(self.ground, casters)
            verts += casters * (DISC_SIDES + 1)
            tris += casters * DISC_SIDES
            if self.triangles is not None:
                verts, tris = verts + n, tris + len(self.triangles)
            if self.rigid_handles:
                verts += len(self.rigid_rest)
                tris += len(self.rigid_tris)
            verts += 1024       # the poles' shadows (made after this)
            tris += 2048
        self.ground_mesh = (ti.Vector.field(3, ti.f32, verts), ti.Vector.field(3, ti.f32, verts),
                            self._vectors(np.tile(self.ground.normal, (verts, 1))),
                            ti.field(ti.i32, 3 * tris))
        self._ground_layout = None

    @staticmethod
    def _vectors(points):
        # GGUI's mesh and lines take fields; these exist only while something is rendered.
        if len(points) == 0:
            return None
        arr = ti.Vector.field(3, ti.f32, len(points))
        arr.from_numpy(np.asarray(points, dtype=np.float32))
        return arr

    def _mesh(self, vertices, **kw):
        self.scene.mesh_instance(vertices, transforms=self._identity, **kw)

    def _sprite(self, radius):
        """The radius to give GGUI for a sphere of `radius` [m]: GGUI sizes particle sprites
        by the window's width where its projection uses the height, so at 16:9 they came
        out 1.78 times too big (a 0.2 m collider sphere hid the rope draped over it)."""
        return float(radius) * self.res[1] / self.res[0]

    def _poles(self):
        """A pole under each body pinned along a vertical line (the flag's edge): a capsule
        from the ground to just above the top pin, and its shadow; and a stream's nozzle:
        a capsule whose tip is the outlet."""
        self.pole, self.pole_shadow = None, None
        g = self.ground
        fixed = self.world.particles.inv_mass.to_numpy() == 0
        x = self.world.particles.x.to_numpy()
        meshes = []
        for h in self.world.bodies.values():
            nozzle = getattr(h.emitter, "nozzle", None)
            if nozzle is not None:
                outlet, d, radius = nozzle
                rim = 1.25 * radius
                meshes.append(_segment_mesh(outlet - 4 * radius * d, outlet - rim * d, rim))
                continue
            pins = x[h.start + np.nonzero(fixed[h.slice])[0]] if h.kind in self.pin_kinds \
                else np.zeros((0, 3))
            if len(pins) < 3 or g is None:
                continue
            center = pins.mean(axis=0)
            _, sv, vt = np.linalg.svd(pins - center)
            r = h.draw_radius or self.world.radius
            off_line = sv[1] / np.sqrt(len(pins))
            if off_line > r or abs(np.dot(vt[0], g.normal)) < 0.95:
                continue
            top = pins[np.argmax(g.height(pins))] + 3 * r * g.normal
            bottom = top - g.height(top[None])[0] * g.normal
            meshes.append(_segment_mesh(bottom, top, max(1.5 * r, 0.006)))
        if not meshes:
            return
        verts = np.concatenate([m.vertices for m in meshes])
        offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
        tris = np.concatenate([m.triangles + o for m, o in zip(meshes, offsets)])
        self.pole = self._vectors(verts)
        self.pole_indices = ti.field(ti.i32, tris.size)
        self.pole_indices.from_numpy(tris.reshape(-1).astype(np.int32))
        if self.shadows and g is not None:
            p, h = g.project(verts)
            self.pole_shadow = (p[:1024], g.shade(h)[:1024], tris[np.all(tris < 1024, axis=1)])

    def out_of_frame(self):
        """The share of the scene's particles that lie outside this view's image (those an
        emitter has not released yet are not drawn, and count as in frame)."""
        x = self.world.particles.x.to_numpy()
        if self.follow:
            self._follow(x)
        ids = self._released()
        if len(ids) == 0:
            return 0.0
        _, inside = self.camera.project(x[ids], self.res)
        return float((~inside).sum() / len(x))

    def _casters(self, x):
        """(centres, radii) of every sphere that casts a shadow disc: the bodies drawn as
        particles, fluid (under its surface too), rod segments' middles, collider spheres."""
        centres, radii = [], []
        drawn = {h.name for h in self.particle_handles}
        for h in self.world.bodies.values():
            if h.name in drawn or h.kind in ("fluid", "mpm"):
                count = h.released
                centres.append(x[h.start:h.start + count])
                radii.append(np.full(count, h.draw_radius or self.world.radius))
        if self.rod_handles:
            centres.append(self.rod_middles.to_numpy())
            radii.append(np.concatenate([np.full(h.count - 1, h.draw_radius)
                                         for h in self.rod_handles]))
        centres.append(np.array([c for c, _ in self.spheres]).reshape(-1, 3))
        radii.append(np.array([r for _, r in self.spheres]))
        return np.concatenate(centres), np.concatenate(radii)

    def _lay_out_ground(self):
        """Uploads what stays put in the ground's mesh: the tiles (once), then with shadows
        the triangles of the meshes' flattened copies (again when a cloth tears) and the
        poles' shadows. Returns where the discs begin: (vertex, index)."""
        vertices, colors, _, indices = self.ground_mesh
        tv, tc, tt = self.tiles
        if self._ground_layout is None:
            put(vertices, tv)
            put(colors, tc)
            put(indices, tt.reshape(-1))
        v, i = len(tv), tt.size
        if self.shadows:
            if self.triangles is not None:
                put(indices, (self.visible_triangles + v).reshape(-1), i)
                v, i = v + self.world.particles.count, i + self.visible_triangles.size
            if self.rigid_handles:
                put(indices, (self.rigid_tris + v).reshape(-1), i)
                v, i = v + len(self.rigid_rest), i + self.rigid_tris.size
            if self.pole_shadow is not None:
                p, c, t = self.pole_shadow
                put(vertices, p, v)
                put(colors, c, v)
                put(indices, (t + v).reshape(-1), i)
                v, i = v + len(p), i + t.size
        torn = self.visible_triangles if self.triangles is not None else None
        self._ground_layout = (torn, v, i)
        return v, i

    def _draw_ground(self, x):
        """The ground's tiles and the shadows on them, in one mesh: one draw. The shadows'
        vertices are written on the device each frame (shadows.py): the meshes' laid flat
        after the tiles, the discs last."""
        vertices, colors, normals, indices = self.ground_mesh
        layout = self._ground_layout
        if layout is None or (self.triangles is not None and
                              layout[0] is not self.visible_triangles):
            v, i = self._lay_out_ground()
        else:
            v, i = layout[1:]
        if self.shadows:
            w, at = self.shadow_writer, len(self.tiles[0])
            if self.triangles is not None:
                w.flatten(x, vertices, colors, at)
                at += len(x)
            if self.rigid_handles:
                w.flatten(self._rigid_host, vertices, colors, at)
            centres, radii = self._casters(x)
            k = w.discs(centres, radii, vertices, colors, indices, v, i,
                        room=(vertices.shape[0] - v) // (DISC_SIDES + 1))
            v, i = v + k * (DISC_SIDES + 1), i + 3 * k * DISC_SIDES
        self._mesh(vertices, indices=indices, normals=normals, per_vertex_color=colors,
                   two_sided=True, vertex_count=v, index_count=i)

    def _draw_segments(self):
        """The lines the constraint groups ask for (Constraint.segments): strings,
        tethers, a moving box's edges."""
        segs = [s for s in (g.segments(self.world) for g in self.world.groups) if s is not None]
        if not segs:
            return
        segs = [s if isinstance(s, tuple) else (s, None) for s in segs]
        points = np.concatenate([p for p, _ in segs]).reshape(-1, 3).astype(np.float32)
        coloured = any(c is not None for _, c in segs)
        if self._segment_field is None or self._segment_field.shape[0] < len(points):
            size = max(2 * len(points), 64)
            self._segment_field = ti.Vector.field(3, ti.f32, size)
            self._segment_colors = ti.Vector.field(3, ti.f32, size)
        self._segment_field.from_numpy(_padded(points, self._segment_field.shape[0]))
        colors = None
        if coloured:        # each segment's colour at both of its ends
            rgb = np.concatenate([np.repeat(np.broadcast_to(
                SEGMENT if c is None else c, (len(p), 3)), 2, axis=0) for p, c in segs])
            self._segment_colors.from_numpy(_padded(rgb.astype(np.float32),
                                                    self._segment_colors.shape[0]))
            colors = self._segment_colors
        self.scene.lines(self._segment_field, width=2.0, color=SEGMENT, per_vertex_color=colors,
                         vertex_count=len(points))

    def _draw_pins(self, x):
        """Fixed particles of cloth, chains, rods and particle sets, as dark knobs."""
        fixed = self.world.particles.inv_mass.to_numpy() == 0
        ids, draws = [], []
        for h in self.world.bodies.values():
            if h.kind in self.pin_kinds:
                mine = h.start + np.nonzero(fixed[h.slice])[0]
                if 0 < len(mine) < h.count:     # all fixed: held (sticks), not pinned
                    draws.append((sum(map(len, ids)), len(mine),
                                  1.6 * (h.draw_radius or self.world.radius)))
                    ids.append(mine)
        if draws:
            self.pins.from_numpy(_padded(x[np.concatenate(ids)], self.pins.shape[0]))
        for offset, count, radius in draws:
            self.scene.particles(self.pins, radius=self._sprite(radius), color=PIN,
                                 index_offset=offset, index_count=count)

    def _update_surfaces(self, x):
        key = (self.world.frame, self.world.time, self.coarse)
        if key != self._surface_key:
            # An explicit --color paints the surfaces with the particles' colours.
            colors = self.color if self.color_mode is not None else None
            for s in [self.surface] + [s for s, _ in self.solid_surfaces]:
                if s is not None:
                    s.update(self.world.particles.x, x, coarse=self.coarse, colors=colors)
            self._surface_key = key

    def _follow(self, x):
        key = (self.world.frame, self.world.time)
        if key == self._followed:
            return
        self._followed = key
        ids = self._released()
        if len(ids):
            pts = x[ids]
            self.camera.follow(pts.min(axis=0), pts.max(axis=0), self.res[0] / self.res[1])

    def _released(self):
        """Ids of the particles drawn: all but those an emitter has not released yet."""
        return np.concatenate([np.arange(h.start, h.start + h.released)
                               for h in self.world.bodies.values()])

    def draw(self):
        """Draw the current state."""
        self.canvas.set_background_color(self.background)
        host = self.world.particles.x.to_numpy().astype(np.float32)
        if self.follow:
            self._follow(host)
        self.camera.apply(self.cam)
        self.scene.set_camera(self.cam)
        self.scene.ambient_light((0.35, 0.35, 0.35))
        p = self.camera.position()
        self.scene.point_light(tuple(p + np.array([0.0, 2.0 * self.camera.distance, 0.0])),
                               (0.9, 0.9, 0.9))
        x = self.centers
        x.from_numpy(host)
        # Fill every field first, then draw (a draw may read its field when it is called).
        if self.triangles is not None:
            self._update_meshes(host)
        if self.rigid_handles:
            self._update_rigid_meshes()
        if self.fluid_handles or self.color_mode == "velocity":
            self._update_colors()
        if self.quads is not None:
            self._mesh(self.quads, color=(0.78, 0.80, 0.84), two_sided=True)
        if self.lines is not None:
            self.scene.lines(self.lines, width=2.0, color=(0.35, 0.38, 0.45))
        for k, (_, radius) in enumerate(self.spheres):
            self.scene.particles(self.sphere_centers, radius=self._sprite(radius),
                                 color=(0.6, 0.62, 0.66), index_offset=k, index_count=1)
        if self.triangles is not None:
            self._mesh(self.mesh_vertices, indices=self.mesh_indices,
                       normals=self.mesh_normals, per_vertex_color=self.mesh_colors,
                       two_sided=True)
        if self.rigid_handles:
            self._mesh(self.rigid_vertices, indices=self.rigid_indices,
                       normals=self.rigid_normals, per_vertex_color=self.rigid_colors)
        if self.rod_handles:
            self._draw_rods(host)
        if self.ground_mesh is not None:
            self._draw_ground(host)
        if self.pole is not None:
            self._mesh(self.pole, indices=self.pole_indices, color=POLE)
        self._draw_pins(host)
        self._draw_segments()
        for h in self.particle_handles:
            count = h.released
            if count:
                self.scene.particles(x, radius=self._sprite(h.draw_radius or self.world.radius),
                                     per_vertex_color=self.color_field, index_offset=h.start,
                                     index_count=count)
        if self.surface is not None or self.solid_surfaces:
            self._update_surfaces(host)
        painted = self.color_mode is not None
        for s, color in self.solid_surfaces:
            if s.index_count:
                self._mesh(s.vertices, indices=s.indices, normals=s.normals, color=color,
                           per_vertex_color=s.vertex_colors if painted else None,
                           vertex_count=s.vertex_count, index_count=s.index_count)
        if self.surface is not None and self.surface.index_count:
            self._draw_water(self.surface, painted)
        self.canvas.scene(self.scene)
        self._legend()

    def _legend(self):
        """The labelled bodies (Handle.label), each in its colour, top right."""
        labelled = [h for h in self.world.bodies.values() if h.label]
        if not labelled:
            return
        lines = [(f"* {h.label}", tuple(float(c) for c in h.color)) for h in labelled]
        width = (7 * max(len(t) for t, _ in lines) + 24) / self.res[0]
        height = (18 * len(lines) + 30) / self.res[1]
        gui = self.window.get_gui()
        with gui.sub_window("legend", 0.99 - width, 0.01, width, height):
            for text, color in lines:
                gui.text(text, color=color)

    def _draw_water(self, s, painted):
        """The fluid surface, see-through: only its nearest layer is blended over what lies
        under it, at WATER_OPACITY. A first pass at alpha 0 leaves the colours as they are
        and writes the surface's depth; the second, at WATER_OPACITY, then passes the depth
        test (less or equal) on that layer only. (In one pass, a far side drawn before the
        near side would be blended under it too.)"""
        if self._water is None:
            self._water = [ti.Vector.field(4, ti.f32, s.vertices.shape[0]) for _ in range(2)]
            self._water[0].fill(0.0)
            self._water_painted = None
        if painted:         # the particles' colours change every frame
            _with_alpha(s.vertex_colors, self._water[1], s.vertex_count, WATER_OPACITY)
        elif self._water_painted is not False:      # one colour: written once
            self._water[1].fill(ti.Vector([*WATER, WATER_OPACITY]))
        self._water_painted = painted
        for colors in self._water:
            self._mesh(s.vertices, indices=s.indices, normals=s.normals, per_vertex_color=colors,
                       vertex_count=s.vertex_count, index_count=s.index_count)

    def frame(self):
        """Draw the current state and return it as an image (for captures)."""
        self.draw()
        return self.image()

    def image(self):
        """The current frame as uint8 (height, width, 3). Call draw() first."""
        buf = self.window.get_image_buffer_as_numpy()         # (width, height, 4) in [0, 1]
        rgb = np.flip(np.transpose(buf[:, :, :3], (1, 0, 2)), axis=0)
        return np.ascontiguousarray(np.clip(rgb * 255 + 0.5, 0, 255).astype(np.uint8))

    def close(self):
        """Destroy the window. ImGui then writes imgui.ini into the working directory;
        remove it unless it was there before, so a run leaves only the files asked for."""
        if self.window is None:
            return
        self.window.destroy()
        self.window = None
        if self._stray_ini and os.path.exists(self._stray_ini):
            os.remove(self._stray_ini)

    def save(self, path):
        import imageio.v3 as iio
        iio.imwrite(path, self.image())


def interactive(world, res=(1280, 720), camera=None, title="unified", max_frames=None,
                on_frame=None, **view):
    """A real-time window (controls.py lists its keys; H shows them). on_frame() runs after
    each frame's step (the command line's stats line and export). view: the Renderer's
    fluid, color and shadows. While the camera moves, the fluid surface is built on a grid
    twice as coarse, so the window keeps up."""
    res, pos = fit_window(res, screen_size())
    r = Renderer(world, res, camera, show_window=True, title=title, position=pos, **view)
    win = r.window
    last, paused, shots, fps, show_help = None, False, 0, 0.0, False
    modes = (None,) + COLOR_MODES
    t_last = time.perf_counter()
    try:
        while win.running and (max_frames is None or world.frame < max_frames):
            for e in win.get_events(ti.ui.PRESS):
                if e.key == ti.ui.SPACE:
                    paused = not paused
                elif e.key in ("r", "R"):
                    world.reset()
                elif e.key in ("s", "S"):
                    path = f"{world.name}_{shots:03d}.png"
                    r.save(path)
                    shots += 1
                    print(f"saved {path}")
                elif e.key in ("c", "C"):
                    r.set_color(modes[(modes.index(r.color_mode) + 1) % len(modes)])
                elif e.key in ("h", "H"):
                    show_help = not show_help
                elif e.key in ("=", "+"):
                    r.camera.zoom(0.9)
                    r.follow = False        # the user frames it now
                elif e.key == "-":
                    r.camera.zoom(1.1)
                    r.follow = False
                elif e.key == ti.ui.ESCAPE:
                    win.running = False
            cursor = np.array(win.get_cursor_pos())
            dragging = win.is_pressed(ti.ui.LMB) or win.is_pressed(ti.ui.RMB)
            if last is not None:
                d = cursor - last
                if win.is_pressed(ti.ui.LMB):
                    r.camera.orbit(-3.0 * d[0], -3.0 * d[1])
                elif win.is_pressed(ti.ui.RMB):
                    r.camera.zoom(math.exp(-2.0 * d[1]))
                    r.follow = False
            last = cursor
            r.coarse = dragging
            if not paused:
                world.step(stats=False)
                if on_frame:
                    on_frame()
            now = time.perf_counter()
            fps = 0.9 * fps + 0.1 / max(now - t_last, 1e-6)
            t_last = now
            r.draw()
            gui = win.get_gui()
            with gui.sub_window("unified", 0.01, 0.01, 0.3, 0.16):
                gui.text(f"{fps:5.1f} frames/s{'   (paused)' if paused else ''}")
                gui.text(f"{world.particles.count} particles, colour: {r.color_mode or 'scene'}")
                gui.text(f"t = {world.time:.2f} s, frame {world.frame}   (H: help)")
            if show_help:
                with gui.sub_window("keys and mouse", 0.01, 0.2, 0.42, 0.36):
                    for key, what in CONTROLS:
                        gui.text(f"{key:<18} {what}")
            win.show()
    finally:
        r.close()
