"""GGUI drawing of a World: a window when there is a display, an offscreen one otherwise.

Imported only when a window or a capture is asked for, so a plain simulation never touches
GGUI or Vulkan. Particles are coloured by group; cloth and balloons are drawn as shaded
two-sided surfaces (their particles only if asked for); static colliders are drawn too (a
plane as a large quad, a box container as its edges, a sphere as one big sphere).
"""
import math
import os
import time
import warnings

import numpy as np
import taichi as ti

from . import quaternion, runtime
from .constraints.colliders import BOX, PLANE, SPHERE
from .geometry import TriangleMesh

VULKAN_HINT = ("GGUI needs Vulkan. On a machine without a GPU install Mesa's software Vulkan: "
               "apt-get install -y mesa-vulkan-drivers (as root), or run `make setup`.")


class RenderError(RuntimeError):
    pass


FLUID_RAMP = np.array([(0.05, 0.20, 0.60), (0.15, 0.50, 0.90), (0.55, 0.85, 1.00),
                       (0.97, 0.98, 1.00)], dtype=np.float32)


def fluid_colormap(t):
    """Colours (n, 3) for values t (clipped to [0, 1]) along a deep-blue-to-white ramp."""
    t = np.clip(np.asarray(t, dtype=np.float32), 0.0, 1.0) * (len(FLUID_RAMP) - 1)
    k = np.minimum(t.astype(int), len(FLUID_RAMP) - 2)
    f = (t - k)[:, None]
    return (1 - f) * FLUID_RAMP[k] + f * FLUID_RAMP[k + 1]


class OrbitCamera:
    """A camera orbiting `lookat` at `distance`, from yaw/pitch angles [rad]."""

    def __init__(self, position, lookat, up=(0, 1, 0), fov=45.0):
        self.lookat = np.asarray(lookat, dtype=float)
        offset = np.asarray(position, dtype=float) - self.lookat
        self.distance = max(float(np.linalg.norm(offset)), 1e-6)
        self.yaw = math.atan2(offset[0], offset[2])
        self.pitch = math.asin(np.clip(offset[1] / self.distance, -1, 1))
        self.up, self.fov = tuple(up), float(fov)

    @classmethod
    def framing(cls, lower, upper, fov=45.0):
        """A camera that sees the whole box [lower, upper] from the front, a little above."""
        lower, upper = np.asarray(lower, float), np.asarray(upper, float)
        center = 0.5 * (lower + upper)
        radius = max(0.5 * float(np.linalg.norm(upper - lower)), 1e-3)
        distance = 1.1 * radius / math.sin(math.radians(fov) / 2)
        direction = np.array([0.45, 0.4, 0.8])
        direction /= np.linalg.norm(direction)
        return cls(center + distance * direction, center, fov=fov)

    def position(self):
        cp = math.cos(self.pitch)
        return self.lookat + self.distance * np.array(
            [cp * math.sin(self.yaw), math.sin(self.pitch), cp * math.cos(self.yaw)])

    def orbit(self, d_yaw, d_pitch):
        self.yaw += d_yaw
        self.pitch = float(np.clip(self.pitch + d_pitch, -1.5, 1.5))

    def zoom(self, factor):
        self.distance = float(np.clip(self.distance * factor, 1e-3, 1e4))

    def apply(self, cam):
        cam.position(*self.position())
        cam.lookat(*self.lookat)
        cam.up(*self.up)
        cam.fov(self.fov)


# Taichi's own normal generation for meshes (taichi/ui/scene.py, gen_normals_kernel) loops
# over a float bound and warns about the cast on every run; the cast is exact there.
warnings.filterwarnings("ignore", message="Casting range_for boundary values",
                        module="taichi")
IMGUI_INI = "imgui.ini"     # GGUI's ImGui saves its window layout there, in the working dir


class Renderer:
    def __init__(self, world, res=(1280, 720), camera=None, show_window=False,
                 title="unified", background=(0.93, 0.94, 0.96)):
        self.world = world
        self.res = tuple(int(v) for v in res)
        self._stray_ini = None if os.path.exists(IMGUI_INI) else os.path.abspath(IMGUI_INI)
        try:
            self.window = ti.ui.Window(title, self.res, show_window=show_window, vsync=True)
        except Exception as e:  # Taichi raises RuntimeError with a Vulkan message
            raise RenderError(f"cannot open a GGUI window ({e}). {VULKAN_HINT}") from None
        self.show_window = show_window
        # With Mesa's software Vulkan one mesh draw of a frame is now and then missing from
        # it (the floor, or balloon_burst's balloon: on CI too), in some processes in nearly
        # half the frames (cause unknown). Submitting every mesh twice cuts the losses, and
        # frame() reads back again what still lost one (benchmarks/bench_capture.py counts
        # both).
        self.mesh_repeats = 2
        self._background_seen, self.rereads = None, 0     # see frame()
        self.canvas = self.window.get_canvas()
        self.scene = self.window.get_scene()
        self.cam = ti.ui.Camera()
        self.background = background
        self.camera = (OrbitCamera(**camera) if isinstance(camera, dict) else camera) or \
            OrbitCamera.framing(*world.bounds)
        self._colors()
        self._colliders()
        self._meshes()
        self._rigid_meshes()
        self._rods()

    def _colors(self):
        n = self.world.particles.count
        colors = np.zeros((n, 3), dtype=np.float32)
        for h in self.world.bodies.values():
            colors[h.slice] = h.color
        self.color = ti.Vector.ndarray(3, ti.f32, n)
        self.color.from_numpy(colors)
        self._color_host = colors
        self.fluid_handles = [h for h in self.world.bodies.values()
                              if h.kind == "fluid" and h.color_by]
        lo, hi = self.world.bounds
        # Speeds are coloured against the free-fall speed over the scene's height.
        self.speed_scale = max(float(np.sqrt(2 * np.linalg.norm(self.world.gravity) *
                                             (hi[1] - lo[1]))), 0.1)
        if runtime.real() == ti.f32:
            self.centers = None     # draw the particle positions directly
        else:
            self.centers = ti.Vector.ndarray(3, ti.f32, n)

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
        verts, normals, tris, colors, owner, offset = [], [], [], [], [], 0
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
            colors.append(np.tile(h.color, (len(m.vertices), 1)))
            owner.append(np.full(len(m.vertices), h.rigid_body))
            offset += len(m.vertices)
        self.rigid_rest = np.concatenate(verts)
        self.rigid_rest_normals = np.concatenate(normals)
        self.rigid_owner = np.concatenate(owner)
        self.rigid_vertices = ti.Vector.field(3, ti.f32, offset)
        self.rigid_normals = ti.Vector.field(3, ti.f32, offset)
        self.rigid_colors = ti.Vector.field(3, ti.f32, offset)
        self.rigid_colors.from_numpy(np.concatenate(colors).astype(np.float32))
        idx = np.concatenate(tris).reshape(-1).astype(np.int32)
        self.rigid_indices = ti.field(ti.i32, len(idx))
        self.rigid_indices.from_numpy(idx)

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
        self.rigid_vertices.from_numpy((c[self.rigid_owner] + np.einsum(
            "vij,vj->vi", R, self.rigid_rest)).astype(np.float32))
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

    def _update_fluid_colors(self):
        """Fluid coloured by speed (deep blue at rest to white at the free-fall speed of the
        scene's height) or by density (white where sparse, at the surface, to deep blue)."""
        v = self.world.particles.velocities()
        for h in self.fluid_handles:
            if h.color_by == "speed":
                t = np.linalg.norm(v[h.slice], axis=1) / self.speed_scale
            else:
                t = (1.05 - h.fluid.rho.to_numpy()[h.slice]) / 0.45
            self._color_host[h.slice] = fluid_colormap(t)
        self.color.from_numpy(self._color_host)

    def _colliders(self):
        lo, hi = self.world.bounds
        size = 2.0 * float(np.max(hi - lo)) + 1.0
        quads, lines, self.spheres = [], [], []
        for c in self.world.colliders:
            if c["kind"] == PLANE:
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
                quads += [corners[i] for i in (0, 1, 5, 0, 5, 4)]      # its floor
            elif c["kind"] == SPHERE:
                self.spheres.append((c["a"], c["s"]))
        self.quads = self._vectors(quads)
        self.lines = self._vectors(lines)
        self.sphere_centers = self._vectors([s[0] for s in self.spheres])

    @staticmethod
    def _vectors(points):
        # GGUI's mesh and lines take fields; these exist only while something is rendered.
        if not points:
            return None
        arr = ti.Vector.field(3, ti.f32, len(points))
        arr.from_numpy(np.asarray(points, dtype=np.float32))
        return arr

    def _mesh(self, vertices, **kw):
        for _ in range(self.mesh_repeats):
            self.scene.mesh(vertices, **kw)

    def _sprite(self, radius):
        """The radius to give GGUI for a sphere of `radius` [m]: GGUI sizes particle sprites
        by the window's width where its projection uses the height, so at 16:9 they came
        out 1.78 times too big (a 0.2 m collider sphere hid the rope draped over it)."""
        return float(radius) * self.res[1] / self.res[0]

    def draw(self):
        self.canvas.set_background_color(self.background)
        self.camera.apply(self.cam)
        self.scene.set_camera(self.cam)
        self.scene.ambient_light((0.35, 0.35, 0.35))
        p = self.camera.position()
        self.scene.point_light(tuple(p + np.array([0.0, 2.0 * self.camera.distance, 0.0])),
                               (0.9, 0.9, 0.9))
        if self.quads is not None:
            self._mesh(self.quads, color=(0.78, 0.80, 0.84), two_sided=True)
        if self.lines is not None:
            self.scene.lines(self.lines, width=2.0, color=(0.35, 0.38, 0.45))
        for k, (_, radius) in enumerate(self.spheres):
            self.scene.particles(self.sphere_centers, radius=self._sprite(radius),
                                 color=(0.6, 0.62, 0.66), index_offset=k, index_count=1)
        x, host = self.world.particles.x, None
        if self.centers is not None or self.triangles is not None:
            host = x.to_numpy().astype(np.float32)
            if self.centers is not None:
                self.centers.from_numpy(host)
                x = self.centers
            if self.triangles is not None:
                self._update_meshes(host)
                self._mesh(self.mesh_vertices, indices=self.mesh_indices,
                           normals=self.mesh_normals, per_vertex_color=self.mesh_colors,
                           two_sided=True)
        if self.rigid_handles:
            self._update_rigid_meshes()
            self._mesh(self.rigid_vertices, indices=self.rigid_indices,
                       normals=self.rigid_normals, per_vertex_color=self.rigid_colors)
        if self.rod_handles:
            self._draw_rods(host if host is not None else self.world.particles.x.to_numpy())
        if self.fluid_handles:
            self._update_fluid_colors()
        for h in self.particle_handles:
            count = h.emitter.emitted if h.emitter else h.count
            if count:
                self.scene.particles(x, radius=self._sprite(h.draw_radius or self.world.radius),
                                     per_vertex_color=self.color, index_offset=h.start,
                                     index_count=count)
        self.canvas.scene(self.scene)

    def frame(self, tries=4, tolerance=0.002):
        """Draw the current state and return it as an image (for captures).

        Even with every mesh submitted twice (see __init__), a frame of a scene with several
        meshes now and then comes back without one (3 frames in 200 of the showcase). A
        lost draw only uncovers background, so a frame whose background grew by more than
        `tolerance` of the image since the last frame is read back again (up to `tries`
        times, until two in a row agree) and the read-back showing the most is kept.
        `rereads` counts the extra read-backs."""
        background = np.round(np.asarray(self.background) * 255).astype(np.int16)
        step = 3                                    # count on every 3rd row and column
        slack = tolerance * (self.res[0] // step) * (self.res[1] // step)
        best, best_count, last = None, None, None
        for attempt in range(tries):
            self.draw()
            img = self.image()
            seen = img[::step, ::step].astype(np.int16)
            count = int((np.abs(seen - background).max(axis=2) <= 2).sum())
            if best is None or count < best_count:
                best, best_count = img, count
            if self._background_seen is not None and count <= self._background_seen + slack:
                break
            if attempt >= 2 and np.array_equal(img, last):
                break
            last = img
            self.rereads += attempt < tries - 1
        self._background_seen = best_count
        return best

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

    def warm_up(self, passes=3):
        # The first read-backs of a new offscreen window can be stale: render a few first.
        for _ in range(passes):
            self.draw()
            self.window.get_image_buffer_as_numpy()

    def save(self, path):
        import imageio.v3 as iio
        iio.imwrite(path, self.image())


def interactive(world, res=(1280, 720), camera=None, title="unified", max_frames=None,
                on_frame=None):
    """A real-time window: drag with the left mouse button to orbit, with the right to zoom
    (or +/-), space pauses, R resets, S saves a screenshot, Esc quits. on_frame() runs after
    each frame's step (the command line's stats line and export)."""
    r = Renderer(world, res, camera, show_window=True, title=title)
    win = r.window
    last, paused, shots, fps = None, False, 0, 0.0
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
                elif e.key in ("=", "+"):
                    r.camera.zoom(0.9)
                elif e.key == "-":
                    r.camera.zoom(1.1)
                elif e.key == ti.ui.ESCAPE:
                    win.running = False
            cursor = np.array(win.get_cursor_pos())
            if last is not None:
                d = cursor - last
                if win.is_pressed(ti.ui.LMB):
                    r.camera.orbit(-3.0 * d[0], -3.0 * d[1])
                elif win.is_pressed(ti.ui.RMB):
                    r.camera.zoom(math.exp(-2.0 * d[1]))
            last = cursor
            if not paused:
                world.step()
                if on_frame:
                    on_frame()
            now = time.perf_counter()
            fps = 0.9 * fps + 0.1 / max(now - t_last, 1e-6)
            t_last = now
            r.draw()
            gui = win.get_gui()
            with gui.sub_window("unified", 0.01, 0.01, 0.28, 0.14):
                gui.text(f"{fps:5.1f} frames/s{'   (paused)' if paused else ''}")
                gui.text(f"{world.particles.count} particles")
                gui.text(f"t = {world.time:.2f} s, frame {world.frame}")
            win.show()
    finally:
        r.close()
