"""The substep loop. It holds no physics: it only calls the groups' interface (base.py).

One frame = `substeps` substeps of h = dt / substeps; each substep:
  1. v += h g (external forces)            2. x_prev = x; x += h v (predict)
  3. rebuild the NeighborGrid if any group needs neighbours
  4. every group's begin_substep, then `stabilization_iterations` x every group's stabilize,
     then every group's after_stabilize
  5. `iterations` x every group's project, in order
  6. v = (x - x_prev) / h                  7. every group's end_substep
"""
import time

import taichi as ti

from . import runtime


@ti.kernel
def _predict(x: ti.types.ndarray(), x_prev: ti.types.ndarray(), v: ti.types.ndarray(),
             inv_mass: ti.types.ndarray(), gravity: ti.types.ndarray(), h: float,
             damping: float, serial: ti.template()):
    g = gravity[0]
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        x_prev[i] = x[i]
        if inv_mass[i] > 0:
            v[i] = (v[i] + h * g) * (1.0 - ti.min(damping * h, 1.0))
            x[i] += h * v[i]
        else:
            v[i] = ti.Vector([0.0, 0.0, 0.0])


@ti.kernel
def _update_velocity(x: ti.types.ndarray(), x_prev: ti.types.ndarray(), v: ti.types.ndarray(),
                     inv_h: float, serial: ti.template()):
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        v[i] = (x[i] - x_prev[i]) * inv_h


@ti.kernel
def _apply_jacobi(x: ti.types.ndarray(), x_prev: ti.types.ndarray(), dx: ti.types.ndarray(),
                  dn: ti.types.ndarray(), omega: float, also_prev: ti.template(),
                  serial: ti.template()):
    # Averaged Jacobi (Macklin et al. 2014, sec. 4.2): x += omega * sum(dx) / n, then clear.
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        if dn[i] > 0:
            d = omega * dx[i] / dn[i]
            x[i] += d
            if ti.static(also_prev):
                x_prev[i] += d
            dx[i] = ti.Vector([0.0, 0.0, 0.0])
            dn[i] = 0.0


class Solver:
    def __init__(self, world):
        self.world = world
        self.timers = None      # dict of phase -> seconds when profiling
        self.serial = runtime.serial(world.particles.count)

    def apply_jacobi(self, also_prev=False):
        ps = self.world.particles
        _apply_jacobi(ps.x, ps.x_prev, ps.dx, ps.dn, self.world.sor, also_prev, self.serial)

    def substep(self, h):
        w = self.world
        ps, groups = w.particles, w.active_groups()
        t = self._timer()
        _predict(ps.x, ps.x_prev, ps.v, ps.inv_mass, w.gravity_vec, h, w.damping, self.serial)
        t = self._mark("integrate", t)
        if w.grid is not None:
            w.grid.build(ps.x)
            t = self._mark("grid", t)
        for g in groups:
            g.begin_substep(w, h)
        for _ in range(w.stabilization_iterations):
            for g in groups:                # colliders come last: nothing is left in them
                g.stabilize(w, h)
        for g in groups:
            g.after_stabilize(w, h)
        t = self._mark("begin", t)
        for _ in range(w.iterations):
            for g in groups:
                g.project(w, h)
                t = self._mark(g.name, t)
        _update_velocity(ps.x, ps.x_prev, ps.v, 1.0 / h, self.serial)
        t = self._mark("integrate", t)
        for g in groups:
            g.end_substep(w, h)
        self._mark("end", t)

    # Profiling (benchmarks only): sync and time each phase.
    def _timer(self):
        if self.timers is None:
            return None
        ti.sync()
        return time.perf_counter()

    def _mark(self, phase, t0):
        if t0 is None:
            return None
        ti.sync()
        now = time.perf_counter()
        self.timers[phase] = self.timers.get(phase, 0.0) + now - t0
        return now
