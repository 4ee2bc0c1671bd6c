"""Custom constraints, written outside the engine (docs/EXTENDING.md walks through this
file): a scalar one, a tether that keeps each bead within a length of its anchor; a
non-scalar one, a box that keeps particles inside it while it moves and measures the work
its walls do (Constraint.work). A curtain of beads swings on its tethers while a cloud of
grains rides in the moving box; both draw themselves as lines (Constraint.segments). The
file also defines a force field, a swirl, for force-driven scenes (EXTENDING.md adds it to
one); this XPBD scene does not use it. The check asserts no energy balance: the packed
grains gain 0.22 J beyond the box's work (1.3% of what they release), in the contacts'
last pass, whose support of a lower grain does not keep momentum (docs/PERFORMANCE.md,
"Energy audit")."""
import numpy as np
import taichi as ti

import unified as u

name = "custom_constraint"
description = "user-written constraints: tethers, a moving box, a swirl field"
frames = 240
camera = dict(position=(0.0, 1.2, 2.6), lookat=(0.0, 0.8, 0.0))


# --- tether: a scalar constraint
class Tether(u.ScalarConstraint):
    """A particle stays within length L of a fixed anchor point: C = max(|x - a| - L, 0)."""

    arity, param_count = 1, 4               # one particle; params: anchor (3), L
    residual_key, mean_key = "max_excess", "mean_excess"

    @staticmethod
    @ti.func
    def evaluate(p, q):
        d = ti.Vector([p[0, 0] - q[0], p[0, 1] - q[1], p[0, 2] - q[2]])
        length = d.norm()
        C, n = 0.0, ti.Vector([0.0, 0.0, 0.0])
        if length > q[3]:                   # slack tethers do nothing
            C, n = length - q[3], d / length
        return C, ti.Matrix([[n[0], n[1], n[2]]])

    def segments(self, world):              # drawn as lines from anchor to bead
        x = world.positions()[self.indices[:, 0]]
        return np.stack([self.params[:, :3], x], axis=1)
# --- end tether


# --- moving box: a non-scalar constraint
@ti.kernel
def _keep_inside(x: ti.types.ndarray(), other: ti.types.ndarray(),
                 inv_mass: ti.types.ndarray(), first: ti.i32, count: ti.i32,
                 lo: ti.types.ndarray(), hi: ti.types.ndarray(), r: float,
                 moved: ti.types.ndarray(), inv_h2: float, work: ti.types.ndarray(),
                 stabilizing: ti.i32):
    back = moved[0] * stabilizing       # stabilizing: the box where the substep began
    for k in range(count):
        i = first + k
        if inv_mass[i] > 0:
            inside = ti.max(ti.min(x[i], hi[0] - back - r), lo[0] - back + r)
            dx = inside - x[i]
            if stabilizing:
                other[i] += dx          # x moves with its start position: no velocity added
            else:                       # the walls' work: their push m dx / h^2 times their move
                work[0] += dx.dot(moved[0]) * inv_h2 / inv_mass[i]
            x[i] = inside


class MovingBox(u.Constraint):
    """Keeps a body's particles inside a box of `size` whose centre follows center(t)."""

    def __init__(self, handle, size, center, name="moving_box"):
        self.first, self.count, self.name = handle.start, handle.count, name
        self.half, self.center, self.time = np.asarray(size, float) / 2, center, 0.0

    def attach(self, world):                # own arrays, made once at build
        self.lo, self.hi, self.moved = (ti.Vector.ndarray(3, u.runtime.real(), 1)
                                        for _ in range(3))
        self.done = ti.ndarray(u.runtime.real(), 1)
        self.radius, self.inv_mass = world.radius, world.particles.inv_mass
        self.reset(world)

    def begin_substep(self, world, h):      # move the box once per substep
        before = self.c
        self.time += h
        self.c = c = np.asarray(self.center(self.time), float)
        self.lo.from_numpy((c - self.half)[None].astype(u.runtime.np_real()))
        self.hi.from_numpy((c + self.half)[None].astype(u.runtime.np_real()))
        self.moved.from_numpy((c - before)[None].astype(u.runtime.np_real()))

    def stabilize(self, world, h):          # start positions pushed back inside
        self._pass(world.particles.x_prev, world.particles.x, h, 1)

    def project(self, world, h):            # one pass per solver iteration
        self._pass(world.particles.x, world.particles.x_prev, h, 0)

    def _pass(self, x, other, h, stabilizing):
        _keep_inside(x, other, self.inv_mass, self.first, self.count,
                     self.lo, self.hi, self.radius, self.moved, 1.0 / h ** 2, self.done,
                     stabilizing)

    def reset(self, world):
        self.time = 0.0
        self.c = np.asarray(self.center(0.0), float)    # the box's centre now
        self.done.fill(0.0)

    def work(self, world):                  # a driver: what its walls brought in [J]
        return float(self.done.to_numpy()[0])

    def residual(self, world):              # reaches the stats as residuals[name]
        x = world.positions()[self.first:self.first + self.count]
        out = np.abs(x - self.c) - (self.half - self.radius)
        return {"max_outside": float(max(out.max(), 0.0))}

    def segments(self, world):              # drawn as the box's twelve edges
        corners = np.array([[(-1) ** (i >> k & 1 ^ 1) for k in range(3)] for i in range(8)])
        corners = self.c + corners * self.half
        edges = [(i, i | 1 << k) for i in range(8) for k in range(3) if not i >> k & 1]
        return np.array([[corners[i], corners[j]] for i, j in edges])
# --- end moving box


# --- swirl: a force field (force-driven scenes)
@ti.data_oriented
class Swirl(u.ForceField):
    """A horizontal swirl about the y axis: f = m s (-z, 0, x)."""

    def __init__(self, strength):
        self.strength = strength

    @ti.func
    def force(self, x, v, m, t):
        return m * self.strength * ti.Vector([-x[2], 0.0, x[0]])
# --- end swirl


def build(beads=12, solver="gauss-seidel", substeps=8, iterations=4, **settings):
    """A row of `beads` beads on 0.4 m tethers from anchors 1.4 m up, released sideways, and
    a cloud of grains in a 0.3 m box moving in a circle."""
    scene = u.Scene(name=name, radius=0.02, substeps=substeps, iterations=iterations,
                    solver=solver, **settings)
    xs = np.linspace(-0.6, 0.6, beads)
    anchors = np.stack([xs, np.full(beads, 1.4), np.zeros(beads)], 1)
    curtain = scene.add_particles(anchors + [0.4, 0.0, 0.0], name="beads",
                                  color=(0.9, 0.55, 0.2))
    params = np.concatenate([anchors, np.full((beads, 1), 0.4)], axis=1)
    scene.add_constraint(Tether(curtain.indices[:, None], params, name="tethers"))
    grains = scene.add_particle_block((0.2, 0.4, -0.1), (0.4, 0.6, 0.1), name="grains",
                                      velocity=(0.0, 0.0, 0.6),     # where the box starts
                                      color=(0.3, 0.6, 0.9))
    scene.add_constraint(MovingBox(grains, (0.3, 0.3, 0.3), lambda t: (
        0.3 * np.cos(2 * t), 0.5, 0.3 * np.sin(2 * t)), name="moving_box"))
    scene.add_plane()
    return scene


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the scene"
    res = world.stats()["residuals"]
    assert res["tethers"]["max_excess"] < 0.01, "a tether stretched"
    assert res["moving_box"]["max_outside"] < 0.01, "a grain left the moving box"
