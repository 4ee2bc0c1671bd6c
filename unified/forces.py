"""Force models that act through the constraint interface: a group's begin_substep adds
h a to the velocities and h^2 a to the just-predicted positions and to the predicted step
(ParticleSet.step), which is exactly the same as including the acceleration a in the
prediction (solver.py, step 1).
"""
import numpy as np
import taichi as ti

from . import runtime
from .launch import kernel
from .constraints.base import Constraint


@kernel
def _aerodynamics(x: ti.types.ndarray(), v: ti.types.ndarray(), step: ti.types.ndarray(),
                  inv_mass: ti.types.ndarray(),
                  tri: ti.types.ndarray(), wx: float, wy: float, wz: float,
                  coef: ti.types.ndarray(), gravity: ti.types.ndarray(),
                  work: ti.types.ndarray(), h: float, serial: ti.template()):
    # Per triangle, with u = v_triangle - wind, unit normal n, area A (coef = 0.5 rho C_d A,
    # 0.5 rho C_l A per unit area):
    #   drag F_d = -0.5 rho C_d A |u| (u.n) n         (pressure drag, normal to the surface)
    #   lift F_l = -0.5 rho C_l A |u| (u.n) (n - (n.u^) u^)   (across the flow)
    # a third of F goes to each corner.
    wind = ti.Vector([wx, wy, wz])      # scalars: a gust costs no upload per substep
    cd, cl = coef[0], coef[1]
    g = gravity[0]
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for t in range(tri.shape[0]):
        ids = tri[t]
        a, b, c = x[ids[0]], x[ids[1]], x[ids[2]]
        cross = (b - a).cross(c - a)
        twice_area = cross.norm()
        if twice_area > 1e-12:
            n = cross / twice_area
            u = (v[ids[0]] + v[ids[1]] + v[ids[2]]) / 3.0 - wind
            speed = u.norm()
            q = -0.25 * twice_area * speed * u.dot(n)      # -0.5 A |u| (u.n)
            f = q * cd * n
            if speed > 1e-9:
                uh = u / speed
                f += q * cl * (n - n.dot(uh) * uh)
            for k in ti.static(range(3)):
                dv = h * inv_mass[ids[k]] * f / 3.0
                if inv_mass[ids[k]] > 0:    # the air's work, m dv . (v + dv / 2 - h g): the
                    # kinetic energy it adds and gravity's potential of the moved position
                    work[0] += (h * f / 3.0).dot(v[ids[k]] + 0.5 * dv - h * g)
                v[ids[k]] += dv
                x[ids[k]] += h * dv
                step[ids[k]] += h * dv


class Aerodynamics(Constraint):
    """Drag and lift on the triangles of a cloth from the air's relative velocity.

    wind: air velocity [m/s], a 3-vector or a function of time returning one (gusts);
    drag, lift: coefficients C_d, C_l; air_density rho [kg/m^3].
    """

    def __init__(self, triangles, wind=(0.0, 0.0, 0.0), drag=1.0, lift=0.5, air_density=1.2,
                 name="aerodynamics"):
        self.triangles = np.asarray(triangles, dtype=np.int64)
        self.wind, self.name = wind, name
        for what, value in (("drag", drag), ("lift", lift), ("air_density", air_density)):
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{what}={value!r}: must be >= 0")
        self.drag, self.lift, self.air_density = float(drag), float(lift), float(air_density)
        if not callable(wind):
            self._wind_value(0.0)
        self.time = 0.0

    def _wind_value(self, t):
        w = np.asarray(self.wind(t) if callable(self.wind) else self.wind, dtype=float)
        if w.shape != (3,) or not np.all(np.isfinite(w)):
            raise ValueError(f"wind: expected a finite 3-vector, got {w.tolist()}")
        return w

    def attach(self, world):
        self.tri = ti.Vector.ndarray(3, ti.i32, len(self.triangles))
        self.tri.from_numpy(self.triangles.astype(np.int32))
        self.coef = ti.ndarray(runtime.real(), 2)
        self.coef.from_numpy(np.array([self.air_density * self.drag,
                                       self.air_density * self.lift], dtype=runtime.np_real()))
        self._wind = self._wind_value(0.0).tolist()
        self.serial = runtime.serial(len(self.triangles))
        self._work = ti.ndarray(runtime.real(), 1)     # [J] since attach or reset
        self._work.fill(0.0)
        self.time = world.time
        self.captured = not callable(self.wind)     # gusts change from substep to substep

    def reset(self, world):
        self.time = 0.0
        self._work.fill(0.0)

    def work(self, world):
        return float(self._work.to_numpy()[0])

    def begin_substep(self, world, h):
        self.time += h
        if callable(self.wind):
            self._wind = self._wind_value(self.time).tolist()
        ps = world.particles
        _aerodynamics(ps.x, ps.v, ps.step, ps.inv_mass, self.tri, *self._wind, self.coef,
                      world.gravity_vec, self._work, h, self.serial)
