"""Time integrators for force-driven scenes (Scene(integrator=NAME)): particles moved by
force fields (fields.py) and damped springs (Scene.add_springs), as in the lecture
(../shared/seed-particle-systems.txt). One interface: Integrator.predict(h) advances the
particles' x and v by h; each scheme is one method named in INTEGRATORS. It is the prediction
step of the one substep loop (solver.py): the grid, stabilization, every constraint group and
the velocity update run after it as in any scene.

  forward_euler     x1 = x0 + h v0,            v1 = v0 + h a(x0, v0)             order 1
  symplectic_euler  v1 = v0 + h a(x0, v0),     x1 = x0 + h v1                    order 1
  verlet            velocity Verlet: x1 = x0 + h v0 + h^2/2 a0,
                    v1 = v0 + h/2 (a0 + a(x1, v0 + h a0))                        order 2
  rk4               classical Runge-Kutta on (x, v)                              order 4
  backward_euler    M (v1 - v0) = h f(x1, v1), x1 = x0 + h v1                     order 1
  newmark           Newmark-beta, average acceleration (beta 1/4, gamma 1/2):
                    M (v1 - v0) = h/2 (f0 + f(x1, v1)), x1 = x0 + h/2 (v0 + v1)  order 2

The two implicit schemes solve for v1 by Newton's method (Baraff & Witkin 1998): each step
J dv = -R with J = M - h theta (C + h theta K), K = df/dx and C = df/dv of the springs
(each spring's K with its transverse part clamped at zero, so J stays positive definite),
solved by conjugate gradients without forming J. Field forces enter R only (explicitly).
Pinned particles (inverse mass 0) never move.
"""
import numpy as np
import taichi as ti

from . import runtime
from .fields import Drag, ForceField, Gravity

INTEGRATORS = ("forward_euler", "symplectic_euler", "verlet", "rk4", "backward_euler",
               "newmark")
ORDER = dict(forward_euler=1, symplectic_euler=1, verlet=2, rk4=4, backward_euler=1,
             newmark=2)
# h omega up to which each explicit scheme keeps an undamped oscillation bounded: the
# symplectic ones are stable below 2, RK4 below 2 sqrt(2) on the imaginary axis. Forward
# Euler grows the energy by (1 + (h omega)^2) every step at any h (no entry: no step is
# stable), and the implicit schemes are stable at any h (no entry: no bound).
STABLE_H_OMEGA = dict(symplectic_euler=2.0, verlet=2.0, rk4=2.8)
SAFETY = 0.9


def check_integrator(name, what="integrator"):
    """name if it is one of INTEGRATORS, else a ValueError naming it (as `what`)."""
    if name not in INTEGRATORS:
        raise ValueError(f"{what}={name!r}: expected one of {', '.join(INTEGRATORS)}")
    return name


@ti.kernel
def _clear(a: ti.types.ndarray()):
    for i in range(a.shape[0]):
        a[i] = ti.Vector([0.0, 0.0, 0.0])


@ti.kernel
def _spring_sum(x: ti.types.ndarray(), v: ti.types.ndarray(), pairs: ti.types.ndarray(),
                spring: ti.types.ndarray(), inv_mass: ti.types.ndarray(),
                out: ti.types.ndarray(), acceleration: ti.i32):
    """out = the springs' forces, or with `acceleration` M^-1 times them (one launch:
    clear, accumulate, scale). Spring rows: stiffness k [N/m], damping c [N s/m], rest
    length L [m]."""
    for i in range(out.shape[0]):
        out[i] = ti.Vector([0.0, 0.0, 0.0])
    for s in range(pairs.shape[0]):
        i, j = pairs[s, 0], pairs[s, 1]
        d = x[j] - x[i]
        l = d.norm()
        n = d / l if l > 1e-12 else ti.Vector([0.0, 0.0, 0.0])
        fi = (spring[s, 0] * (l - spring[s, 2]) + spring[s, 1] * (v[j] - v[i]).dot(n)) * n
        out[i] += fi
        out[j] -= fi
    if acceleration:
        for i in range(out.shape[0]):
            out[i] *= inv_mass[i]


@ti.kernel
def _field_add(field: ti.template(), x: ti.types.ndarray(), v: ti.types.ndarray(),
               inv_mass: ti.types.ndarray(), out: ti.types.ndarray(), t: float,
               acceleration: ti.i32):
    """out += the field's force on each free particle (times M^-1 with `acceleration`)."""
    for i in range(x.shape[0]):
        if inv_mass[i] > 0:
            f = field.force(x[i], v[i], 1.0 / inv_mass[i], t)
            out[i] += f * inv_mass[i] if acceleration else f


@ti.kernel
def _field_work(f: ti.types.ndarray(), v0: ti.types.ndarray(), v: ti.types.ndarray(),
                inv_mass: ti.types.ndarray(), dt: float, work: ti.types.ndarray()):
    """work[0] += dt f . (v0 + v) / 2 over the free particles (Integrator.field_work)."""
    total = 0.0         # a reduction (thread-local sums), not an atomic add per particle
    for i in range(v.shape[0]):
        if inv_mass[i] > 0:
            total += 0.5 * dt * f[i].dot(v0[i] + v[i])
    work[0] += total


@ti.kernel
def _euler(x: ti.types.ndarray(), v: ti.types.ndarray(), a: ti.types.ndarray(),
           inv_mass: ti.types.ndarray(), h: float, symplectic: ti.i32):
    """Forward Euler (x with the old v) or symplectic Euler (x with the new v)."""
    for i in range(x.shape[0]):
        if inv_mass[i] > 0:
            v_old = v[i]
            v[i] += h * a[i]
            x[i] += h * (v[i] if symplectic else v_old)


@ti.kernel
def _jacobian_product(x: ti.types.ndarray(), pairs: ti.types.ndarray(),
                      spring: ti.types.ndarray(), inv_mass: ti.types.ndarray(),
                      p: ti.types.ndarray(), out: ti.types.ndarray(), cv: float, cx: float):
    """out = M p - cv C p - cx K p over the free particles (out = 0 on pinned ones)."""
    for i in range(p.shape[0]):
        out[i] = p[i] / inv_mass[i] if inv_mass[i] > 0 else ti.Vector([0.0, 0.0, 0.0])
    for s in range(pairs.shape[0]):
        i, j = pairs[s, 0], pairs[s, 1]
        d = x[j] - x[i]
        l = d.norm()
        if l > 1e-12:
            n = d / l
            k, c, rest = spring[s, 0], spring[s, 1], spring[s, 2]
            dp = p[j] - p[i]
            # K_s = k (n n^T + max(1 - L/l, 0) (I - n n^T)); f_i = K_s (x_j - x_i) + ...
            along = n.dot(dp) * n
            Kdp = k * (along + ti.max(1.0 - rest / l, 0.0) * (dp - along))
            g = cx * Kdp + cv * c * along         # (cx K + cv C) applied to dp, at i
            if inv_mass[i] > 0:
                out[i] -= g
            if inv_mass[j] > 0:
                out[j] += g


@ti.kernel
def _dot(a: ti.types.ndarray(), b: ti.types.ndarray(), inv_mass: ti.types.ndarray()) -> float:
    s = 0.0
    for i in range(a.shape[0]):
        if inv_mass[i] > 0:
            s += a[i].dot(b[i])
    return s


@ti.kernel
def _combine(out: ti.types.ndarray(), a: ti.types.ndarray(), s: float, b: ti.types.ndarray(),
             inv_mass: ti.types.ndarray(), scale_b_by_inv_mass: ti.i32):
    """out = a + s b (b times the inverse mass when asked: a force becomes an acceleration);
    pinned particles keep a."""
    for i in range(out.shape[0]):
        w = inv_mass[i]
        if w > 0:
            out[i] = a[i] + s * (b[i] * w if scale_b_by_inv_mass else b[i])
        else:
            out[i] = a[i]


class Springs:
    """Damped springs between particle pairs: f_i = (k (l - L) + c (v_j - v_i).n) n."""

    def __init__(self, pairs, stiffness, damping, rest):
        self.pairs = np.asarray(pairs, dtype=np.int32).reshape(-1, 2)
        n = len(self.pairs)
        self.rows = np.stack([np.broadcast_to(np.asarray(stiffness, float), n),
                              np.broadcast_to(np.asarray(damping, float), n),
                              np.broadcast_to(np.asarray(rest, float), n)], axis=1)

    def potential(self, x):
        l = np.linalg.norm(x[self.pairs[:, 1]] - x[self.pairs[:, 0]], axis=1)
        return float(0.5 * (self.rows[:, 0] * (l - self.rows[:, 2]) ** 2).sum())


class Integrator:
    """The prediction of a force-driven world; see the module docstring. The solver's loop
    runs the scene's groups (contacts, colliders, cloth, fluids, rigid bodies) after it and
    adds their correction to the integrator's velocity (v += dx / h), so force-driven
    particles bounce off walls and take part in everything else."""

    captured = False        # forces depend on the time, and implicit schemes read back dots

    def __init__(self, world, integrator, fields, springs, newton_iterations=1,
                 cg_tolerance=None, cg_max_iterations=500):
        check_integrator(integrator)
        self.world, self.integrator, self.fields = world, integrator, list(fields)
        self.newton_iterations = newton_iterations
        if cg_tolerance is None:            # relative residual; f32 cannot go much lower
            cg_tolerance = 1e-10 if runtime.real() == ti.f64 else 1e-5
        self.cg_tolerance, self.cg_max_iterations = cg_tolerance, cg_max_iterations
        n, real = world.particles.count, runtime.real()
        pairs = np.concatenate([s.pairs for s in springs]) if springs else np.zeros((0, 2))
        rows = np.concatenate([s.rows for s in springs]) if springs else np.zeros((0, 3))
        self.springs = list(springs)
        self.pairs = ti.ndarray(ti.i32, (max(len(pairs), 1), 2))
        self.spring = ti.ndarray(real, (max(len(rows), 1), 3))
        if len(pairs):
            self.pairs.from_numpy(pairs.astype(np.int32))
            self.spring.from_numpy(rows.astype(runtime.np_real()))
        else:                       # one inert spring (k = 0) so the arrays exist
            self.pairs.from_numpy(np.zeros((1, 2), np.int32))
            self.spring.fill(0)
        vec = lambda: ti.Vector.ndarray(3, real, n)      # noqa: E731
        self.x0, self.v0, self.f, self.a0 = vec(), vec(), vec(), vec()
        self.xs, self.vs, self.dx, self.dv = vec(), vec(), vec(), vec()
        self.r, self.p, self.q, self.d = vec(), vec(), vec(), vec()
        self.time = 0.0
        self.cg_iterations = 0          # in the last step, for the report
        # The fields with no potential do work the stats count (field_work): their force at
        # each step's start, and the velocity then (left out: drag, which only takes).
        self.working = [f for f in self.fields
                        if type(f).potential is ForceField.potential and not isinstance(f, Drag)]
        self.others = [f for f in self.fields if f not in self.working]
        self.fw, self.vw = (vec(), vec()) if self.working else (None, None)
        self.work = ti.ndarray(real, 1)         # [J] since the start
        self.work.fill(0.0)
        self._step = getattr(self, "_" + integrator)

    def max_step(self):
        """The longest substep [s] at which this scheme stays stable on the scene's springs
        (np.inf for the implicit schemes or without springs): SAFETY x STABLE_H_OMEGA /
        omega_max, omega_max^2 bounded by Gershgorin's circles of M^-1/2 K M^-1/2, max over
        particles i of sum over its springs of k (w_i + sqrt(w_i w_j)). Field forces are left
        out (their stiffness is not known)."""
        limit = STABLE_H_OMEGA.get(self.integrator)
        if limit is None or not self.springs:
            return np.inf
        w = self.world.particles.inv_mass.to_numpy().astype(float)
        pairs = np.concatenate([s.pairs for s in self.springs])
        k = np.concatenate([s.rows[:, 0] for s in self.springs])
        wi, wj = w[pairs[:, 0]], w[pairs[:, 1]]
        cross = np.sqrt(wi * wj)
        rows = np.zeros(len(w))
        np.add.at(rows, pairs[:, 0], k * (wi + cross))
        np.add.at(rows, pairs[:, 1], k * (wj + cross))
        omega = float(np.sqrt(rows.max()))
        return SAFETY * limit / omega if omega > 0 else np.inf

    # ---------------------------------------------------------------- forces
    def forces(self, x, v, t, out, acceleration=False, fields=None):
        """out = f(x, v, t), or a = M^-1 f with `acceleration` (of the springs and `fields`,
        all of the scene's by default)."""
        inv = self.world.particles.inv_mass
        _spring_sum(x, v, self.pairs, self.spring, inv, out, int(acceleration))
        for field in self.fields if fields is None else fields:
            _field_add(field, x, v, inv, out, t, int(acceleration))
        return out

    def energy(self):
        """Kinetic energy plus the springs' and conservative fields' potential energy [J]."""
        ps = self.world.particles
        v, m = ps.velocities(), self._masses()
        return 0.5 * float((m[:, None] * v * v).sum()) + self.stored_energy(gravity=True)

    def _masses(self):
        w = self.world.particles.inv_mass.to_numpy()
        return np.where(w > 0, 1.0 / np.where(w > 0, w, 1.0), 0.0)

    def stored_energy(self, gravity=False):
        """The springs' and the conservative fields' potential energy [J], gravity's left
        out unless `gravity` (the stats count it as potential_energy): what the stats'
        energy adds in a force-driven scene."""
        x, m = self.world.particles.positions(), self._masses()
        e = sum(s.potential(x) for s in self.springs)
        for field in self.fields:
            if gravity or not isinstance(field, Gravity):
                pot = field.potential(x, m)
                e += pot if pot is not None else 0.0
        return float(e)

    def field_work(self):
        """The work [J] the fields with no potential (Wind, Vortex, Turbulence, your own)
        have done since the start, drag left out (it only takes energy). The Euler schemes
        take the force once, at the step's start, and the impulse h f then gives a particle
        exactly h f . (v0 + v1) / 2 of kinetic energy: that is their step's work (the
        balance then holds to round-off; with gravity it swings by gravity's own error,
        h m g . (v1 - v0) / 2 a step, which telescopes). The others take the power at both
        ends, h (f0 . v0 + f1 . v1) / 2, the trapezoidal rule (second order)."""
        return float(self.work.to_numpy()[0])

    def reset(self):
        self.time = 0.0
        self.work.fill(0.0)

    # ---------------------------------------------------------------- the step
    def predict(self, h):
        """Advance x and v of every free particle by h under the forces alone."""
        ps = self.world.particles
        euler = self.integrator in ("forward_euler", "symplectic_euler")
        if self.working:
            self._working_force(self.time)
            _combine(self.vw, ps.v, 0.0, ps.v, ps.inv_mass, 0)
        self._step(h)
        if self.working:
            if euler:
                _field_work(self.fw, self.vw, ps.v, ps.inv_mass, h, self.work)
            else:
                _field_work(self.fw, self.vw, self.vw, ps.inv_mass, 0.5 * h, self.work)
                self._working_force(self.time + h)
                _field_work(self.fw, ps.v, ps.v, ps.inv_mass, 0.5 * h, self.work)
        self.time += h

    def _working_force(self, t):
        """fw = the force of the fields with no potential on the particles as they are."""
        ps = self.world.particles
        _clear(self.fw)
        for field in self.working:
            _field_add(field, ps.x, ps.v, ps.inv_mass, self.fw, t, 0)

    def _accel(self, x, v, t, out):
        return self.forces(x, v, t, out, acceleration=True)

    def _euler_step(self, h, symplectic):
        ps = self.world.particles
        if self.working:        # their force at the step's start is fw already (predict)
            a = self.forces(ps.x, ps.v, self.time, self.a0, True, self.others)
            _combine(a, a, 1.0, self.fw, ps.inv_mass, 1)
        else:
            a = self._accel(ps.x, ps.v, self.time, self.a0)
        _euler(ps.x, ps.v, a, ps.inv_mass, h, symplectic)

    def _forward_euler(self, h):
        self._euler_step(h, 0)

    def _symplectic_euler(self, h):
        self._euler_step(h, 1)

    def _verlet(self, h):
        ps = self.world.particles
        a0 = self._accel(ps.x, ps.v, self.time, self.a0)
        _combine(self.v0, ps.v, 0.0, ps.v, ps.inv_mass, 0)
        _combine(ps.x, ps.x, h, ps.v, ps.inv_mass, 0)
        _combine(ps.x, ps.x, 0.5 * h * h, a0, ps.inv_mass, 0)
        _combine(self.vs, ps.v, h, a0, ps.inv_mass, 0)              # for velocity forces
        a1 = self._accel(ps.x, self.vs, self.time + h, self.d)
        _combine(ps.v, self.v0, 0.5 * h, a0, ps.inv_mass, 0)
        _combine(ps.v, ps.v, 0.5 * h, a1, ps.inv_mass, 0)

    def _rk4(self, h):
        ps = self.world.particles
        inv, t = ps.inv_mass, self.time
        _combine(self.x0, ps.x, 0.0, ps.x, inv, 0)
        _combine(self.v0, ps.v, 0.0, ps.v, inv, 0)
        _combine(self.xs, self.x0, 0.0, self.x0, inv, 0)      # the stage's state (xs, vs)
        _combine(self.vs, self.v0, 0.0, self.v0, inv, 0)
        _clear(self.dx)
        _clear(self.dv)
        # (time of the stage, its weight, where the next stage lies as a fraction of h)
        for at, weight, nxt in ((0.0, 1.0, 0.5), (0.5, 2.0, 0.5), (0.5, 2.0, 1.0),
                                (1.0, 1.0, None)):
            a = self._accel(self.xs, self.vs, t + at * h, self.a0)
            _combine(self.dx, self.dx, weight, self.vs, inv, 0)
            _combine(self.dv, self.dv, weight, a, inv, 0)
            if nxt is not None:
                _combine(self.q, self.v0, nxt * h, a, inv, 0)
                _combine(self.xs, self.x0, nxt * h, self.vs, inv, 0)
                _combine(self.vs, self.q, 0.0, self.q, inv, 0)
        _combine(ps.x, self.x0, h / 6.0, self.dx, inv, 0)
        _combine(ps.v, self.v0, h / 6.0, self.dv, inv, 0)

    def _backward_euler(self, h):
        self._implicit(h, theta=1.0)

    def _newmark(self, h):
        self._implicit(h, theta=0.5)

    def _implicit(self, h, theta):
        """Solve M (v1 - v0) = h (theta f(x1, v1) + (1 - theta) f0) with
        x1 = x0 + h (theta v1 + (1 - theta) v0) by Newton's method and CG."""
        ps = self.world.particles
        inv, t = ps.inv_mass, self.time
        _combine(self.x0, ps.x, 0.0, ps.x, inv, 0)
        _combine(self.v0, ps.v, 0.0, ps.v, inv, 0)
        if theta < 1.0:
            self.forces(self.x0, self.v0, t, self.a0)               # f0 (kept as a force)
        self.cg_iterations = 0
        for _ in range(self.newton_iterations):
            # x1 from the current v1 (ps.v), then the residual R = M (v1 - v0) - h (...)
            _combine(ps.x, self.x0, h * (1 - theta), self.v0, inv, 0)
            _combine(ps.x, ps.x, h * theta, ps.v, inv, 0)
            self.forces(ps.x, ps.v, t + h, self.f)
            _combine(self.d, ps.v, -1.0, self.v0, inv, 0)           # v1 - v0
            _jacobian_product(ps.x, self.pairs, self.spring, inv, self.d, self.r, 0.0, 0.0)
            _combine(self.r, self.r, -h * theta, self.f, inv, 0)      # M dv - h theta f1
            if theta < 1.0:
                _combine(self.r, self.r, -h * (1 - theta), self.a0, inv, 0)
            # J delta = -R, J = M - h theta C - (h theta)^2 K
            delta = self._cg(-1.0, h * theta, (h * theta) ** 2)
            _combine(ps.v, ps.v, 1.0, delta, inv, 0)
        _combine(ps.x, self.x0, h * (1 - theta), self.v0, inv, 0)
        _combine(ps.x, ps.x, h * theta, ps.v, inv, 0)

    def _cg(self, sign, cv, cx):
        """Conjugate gradients for J delta = sign * r (r holds R); returns delta (in dv)."""
        ps = self.world.particles
        inv, x = ps.inv_mass, ps.x
        _clear(self.dv)
        _combine(self.r, self.dv, sign, self.r, inv, 0)              # r = b - J 0 = sign R
        _combine(self.p, self.r, 0.0, self.r, inv, 0)
        rr = _dot(self.r, self.r, inv)
        bb = rr
        for _ in range(self.cg_max_iterations):
            if rr <= self.cg_tolerance ** 2 * max(bb, 1e-300):
                break
            _jacobian_product(x, self.pairs, self.spring, inv, self.p, self.q, cv, cx)
            alpha = rr / _dot(self.p, self.q, inv)
            _combine(self.dv, self.dv, alpha, self.p, inv, 0)
            _combine(self.r, self.r, -alpha, self.q, inv, 0)
            rr_new = _dot(self.r, self.r, inv)
            _combine(self.p, self.r, rr_new / rr, self.p, inv, 0)
            rr = rr_new
            self.cg_iterations += 1
        return self.dv
