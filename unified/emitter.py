"""Fluid emitters: a nozzle that releases layers of fluid particles over time.

The particle set is sized once at build, so an emitter owns all the particles it will ever
release. Until released they are parked: inv_mass 0 (the solver, contacts and colliders skip
them; the fluid ignores them), spread one per grid column far below the scene so they cost the
neighbour search nothing and are never anyone's neighbour. A layer is a disc of particles on a
square lattice of the fluid spacing, perpendicular to the direction, released at the nozzle
speed; layers follow every `interval` seconds (by default one spacing of travel, a continuous
stream).
"""
import numpy as np
import taichi as ti

from . import runtime
from .constraints.base import Constraint
from .constraints.colliders import BOX, PLANE, SPHERE


@ti.kernel
def _release(x: ti.types.ndarray(), x_prev: ti.types.ndarray(), v: ti.types.ndarray(),
             step: ti.types.ndarray(), inv_mass: ti.types.ndarray(), disc: ti.types.ndarray(),
             start: ti.i32,
             sx: float, sy: float, sz: float, vx: float, vy: float, vz: float, w: float,
             h: float):
    ti.loop_config(serialize=True)
    for k in range(disc.shape[0]):
        i = start + k
        vel = ti.Vector([vx, vy, vz])
        x[i] = disc[k] + ti.Vector([sx, sy, sz])
        x_prev[i] = x[i] - h * vel
        step[i] = x[i] - x_prev[i]     # released as if predicted: v stays vel
        v[i] = vel
        inv_mass[i] = w


@ti.kernel
def _park(inv_mass: ti.types.ndarray(), start: ti.i32, count: ti.i32):
    for k in range(count):
        inv_mass[start + k] = 0.0


def disc_points(center, direction, radius, spacing):
    """Lattice points of `spacing` on the disc of `radius` around `center`, normal `direction`."""
    d = direction / np.linalg.norm(direction)
    e1 = np.cross(d, [1.0, 0.0, 0.0] if abs(d[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(d, e1)
    k = int(np.floor(radius / spacing))
    pts = [center + spacing * (a * e1 + b * e2) for a in range(-k, k + 1)
           for b in range(-k, k + 1) if (a * a + b * b) * spacing ** 2 <= radius ** 2 + 1e-12]
    return np.asarray(pts)


class FluidEmitter(Constraint):
    """Releases `layers` discs of particles start.. from `position` [m] along `direction` at
    `speed` [m/s], one every `interval` [s] from time `begin` [s]."""

    name = "emitter"

    def __init__(self, start, disc, position, direction, speed, interval, begin, layers, mass):
        self.start, self.disc_host = start, disc
        self.position, self.speed = position, speed
        self.direction = direction / np.linalg.norm(direction)
        self.interval, self.begin, self.layers = interval, begin, layers
        self.inv_mass = 1.0 / mass
        self.count = len(disc) * layers
        self.t, self.released, self._work = 0.0, 0, 0.0

    @property
    def emitted(self):
        """How many of the emitter's particles are out (the first `emitted` of its handle)."""
        return self.released * len(self.disc_host)

    def attach(self, world):
        self._check_inside(world.colliders)
        self.disc = ti.Vector.ndarray(3, runtime.real(), len(self.disc_host))
        self.disc.from_numpy(self.disc_host.astype(runtime.np_real()))
        world.particles.set_initial(self.start, self._parking(world))
        self.reset(world)

    def _check_inside(self, colliders):
        p = self.position
        boxes = [c for c in colliders if c["kind"] == BOX]
        inside_box = any(np.all(p[[0, 2]] > c["a"][[0, 2]]) and np.all(p[[0, 2]] < c["b"][[0, 2]])
                         and p[1] > c["a"][1] and (c["s"] != 0 or p[1] < c["b"][1])
                         for c in boxes)
        below = [c for c in colliders if c["kind"] == PLANE and np.dot(p - c["a"], c["b"]) <= 0]
        in_sphere = [c for c in colliders if c["kind"] == SPHERE and
                     np.linalg.norm(p - c["a"]) <= c["s"]]
        if (boxes and not inside_box) or below or in_sphere:
            raise ValueError(f"{self.name}: position {p.tolist()} is outside every container "
                             f"(or inside a solid collider): its fluid could never stay in the "
                             f"scene")

    def _parking(self, world):
        n = self.count
        g = world.grid
        cell = g.cell_size * 1.01
        nx, nz = int(g.dims[0]), int(g.dims[2])
        k = np.arange(n)
        col, layer = k % (nx * nz), k // (nx * nz)
        return np.stack([g.origin[0] + (col // nz + 0.5) * g.cell_size,
                         g.origin[1] - 10.0 - layer * cell,
                         g.origin[2] + (col % nz + 0.5) * g.cell_size], axis=1)

    def begin_substep(self, world, h):
        self.t += h
        ps = world.particles
        nd = len(self.disc_host)
        while self.released < self.layers:
            t_emit = self.begin + self.released * self.interval
            if t_emit > self.t + 1e-12:
                break
            shift = self.direction * self.speed * (self.t - t_emit)
            vel = self.direction * self.speed
            _release(ps.x, ps.x_prev, ps.v, ps.step, ps.inv_mass, self.disc,
                     self.start + self.released * nd, *shift.tolist(), *vel.tolist(),
                     self.inv_mass, h)
            self.released += 1
            # what the layer brings in: its kinetic energy and gravity's potential (parked,
            # with inv_mass 0, it counted for nothing)
            x = self.disc_host + shift
            self._work += (0.5 * nd * float(vel @ vel) - float((x @ world.gravity).sum())) / \
                self.inv_mass

    def reset(self, world):
        self.t, self.released, self._work = 0.0, 0, 0.0
        _park(world.particles.inv_mass, self.start, self.count)

    def work(self, world):
        return self._work

    def residual(self, world):
        return {"emitted": float(self.emitted)}
