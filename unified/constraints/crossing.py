"""Continuous collision of fast particles with cloth: C(x) = s (x - a) . n - r >= 0 for every
cloth triangle (a, b, c) with normal n that the particle's substep motion x_prev -> x
crosses, s the side it started on (Bridson, Fedkiw & Anderson 2002, "Robust treatment of
collisions, contact and friction for cloth animation", sec. 7: swept tests against moving
triangles; here the triangles are taken where they are now, since the particles this is for
outrun the cloth by far). The segment-triangle test is Moller & Trumbore 1997.

Particle contacts see only particles that overlap at some pass of a substep, so a particle
that moves more than its radius r in one substep can step over a cloth (the documented
v h < r rule): a 100 m/s shot passed straight through a hammock. Each pass this group
sweeps every particle that moved more than r in the substep against every triangle of
every cloth it collides with (the phase rule of the contacts; never its own cloth, never
material points) and puts it back at the first crossing, r off the cloth on the side it
came from; the contacts then meet it there, and the cloth takes the blow. A cloth that can
tear is left out (its triangles come and go). The stats count the particles stopped so far
(`stopped`, reset when read).
"""
import numpy as np
import taichi as ti

from .. import runtime
from ..launch import kernel
from ..particles import GROUP_MASK, MPM, collides
from .base import Constraint


@kernel
def _sweep(x: ti.types.ndarray(), x_prev: ti.types.ndarray(), inv_mass: ti.types.ndarray(),
           phase: ti.types.ndarray(), tri: ti.types.ndarray(), tri_phase: ti.types.ndarray(),
           count: ti.types.ndarray(), r: float, serial: ti.template()):
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        p0, p1 = x_prev[i], x[i]
        d = p1 - p0
        if inv_mass[i] > 0 and (phase[i] & MPM) == 0 and d.norm_sqr() > r * r:
            first, hit, side = 2.0, ti.Vector([0.0, 0.0, 0.0]), ti.Vector([0.0, 0.0, 0.0])
            for t in range(tri.shape[0]):
                ids = tri[t]
                # never its own cloth (so never a vertex of the triangle)
                if (phase[i] & GROUP_MASK) != (tri_phase[t] & GROUP_MASK) and \
                        collides(phase[i], tri_phase[t]):
                    a = x[ids[0]]
                    e1, e2 = x[ids[1]] - a, x[ids[2]] - a
                    pv = d.cross(e2)
                    det = e1.dot(pv)
                    if ti.abs(det) > 1e-20:
                        inv = 1.0 / det
                        tv = p0 - a
                        u = tv.dot(pv) * inv
                        qv = tv.cross(e1)
                        v = d.dot(qv) * inv
                        s = e2.dot(qv) * inv
                        if u >= 0 and v >= 0 and u + v <= 1 and 0 <= s < first:
                            n = e1.cross(e2).normalized()
                            if tv.dot(n) < 0:
                                n = -n
                            first, hit, side = s, p0 + s * d, n
            if first <= 1.0:
                x[i] = hit + r * side
                ti.atomic_add(count[0], 1)


class ClothCrossings(Constraint):
    """See the module docstring. `triangles`: (m, 3) particle ids of every cloth's surface
    that cannot tear; the world adds the group when a scene has such cloth."""

    name = "cloth_crossings"
    captured = True

    def __init__(self, triangles, radius):
        self.triangles = np.asarray(triangles, dtype=np.int32).reshape(-1, 3)
        self.radius = float(radius)

    def attach(self, world):
        ps = world.particles
        self.tri = ti.Vector.ndarray(3, ti.i32, len(self.triangles))
        self.tri.from_numpy(self.triangles)
        self.tri_phase = ti.ndarray(ti.i32, len(self.triangles))
        self.tri_phase.from_numpy(ps.phase.to_numpy()[self.triangles[:, 0]].astype(np.int32))
        self.count = ti.ndarray(ti.i32, 1)
        self.count.fill(0)
        self.serial = runtime.serial(ps.count)

    def project(self, world, h):
        ps = world.particles
        _sweep(ps.x, ps.x_prev, ps.inv_mass, ps.phase, self.tri, self.tri_phase, self.count,
               self.radius, self.serial)

    def reset(self, world):
        self.count.fill(0)

    def residual(self, world):
        stopped = int(self.count.to_numpy()[0])
        self.count.fill(0)
        return {"stopped": float(stopped)}
