"""Cloth and balloon constraints: shear, bending, enclosed volume and tearing.

Stretch is the plain distance constraint (distance.py) over the mesh edges. Everything here
is a ScalarConstraint (XPBD in every solver mode) except the volume, which is one constraint
over a whole closed surface and is solved directly (one constraint: Jacobi, Gauss-Seidel and
the global solve are the same update).
"""
import numpy as np
import taichi as ti

from .. import runtime
from ..launch import kernel
from .base import Constraint, ScalarConstraint
from .distance import distance_constraint

EPS = 1e-12


# ---------------------------------------------------------------------- shear
@ti.func
def triangle_shear(p, q):
    # Strain-based shear (Mueller et al. 2014, "Strain Based Dynamics"): F = [p1-p0, p2-p0] Dm^-1
    # maps the triangle's rest material axes u, v to f_u, f_v; shear strain is f_u . f_v
    # (0 while the axes stay perpendicular). q = Dm^-1 by columns (a0, a1, b0, b1).
    d1, d2 = p[1, :] - p[0, :], p[2, :] - p[0, :]
    fu = q[0] * d1 + q[1] * d2
    fv = q[2] * d1 + q[3] * d2
    g1 = q[0] * fv + q[2] * fu
    g2 = q[1] * fv + q[3] * fu
    return fu.dot(fv), ti.Matrix.rows([-g1 - g2, g1, g2])


class TriangleShear(ScalarConstraint):
    """Per triangle (i, j, k): the in-plane shear strain stays 0 (right angle between the rest
    material axes). Compliance [1/N]; the stats report max |f_u . f_v|."""

    arity = 3
    param_count = 4
    residual_key = "max_shear"
    mean_key = "mean_shear"
    evaluate = staticmethod(triangle_shear)

    @staticmethod
    def rest_params(x, triangles):
        """Dm^-1 of each triangle, with u along its first edge, v perpendicular in its plane."""
        e1 = x[triangles[:, 1]] - x[triangles[:, 0]]
        e2 = x[triangles[:, 2]] - x[triangles[:, 0]]
        u = e1 / np.linalg.norm(e1, axis=1, keepdims=True)
        n = np.cross(e1, e2)
        v = np.cross(n / np.linalg.norm(n, axis=1, keepdims=True), u)
        dm = np.stack([np.stack([np.einsum("ij,ij->i", u, e1), np.einsum("ij,ij->i", u, e2)], 1),
                       np.stack([np.einsum("ij,ij->i", v, e1), np.einsum("ij,ij->i", v, e2)], 1)],
                      axis=1)                      # (m, 2, 2): rows u, v; columns e1, e2
        inv = np.linalg.inv(dm)
        return np.stack([inv[:, 0, 0], inv[:, 1, 0], inv[:, 0, 1], inv[:, 1, 1]], axis=1)


# ---------------------------------------------------------------------- tethers
@ti.func
def tether(p, q):
    # Unilateral: |x - anchor| <= rest (long-range attachment, Kim et al. 2012). Slack when
    # shorter, so it only stops over-stretch away from the pins.
    C, grad = distance_constraint(p, q)
    if C < 0:
        C = 0.0
        grad *= 0.0
    return C, grad


class Tethers(ScalarConstraint):
    """Long-range attachments: particle i stays within the rest distance of its pin (Kim,
    Chentanez & Mueller 2012). They let a pinned cloth hang without the over-stretch that few
    iterations leave in long constraint chains. The stats report max excess / rest."""

    arity = 2
    param_count = 1
    residual_key = "max_tether_excess"
    mean_key = "mean_tether_excess"
    unilateral = True
    evaluate = staticmethod(tether)

    @staticmethod
    @ti.func
    def error(C, q):
        return C / q[0] if q[0] > 0 else C


# ---------------------------------------------------------------------- bending
@ti.func
def dihedral_angle(p):
    """Signed bend angle of the hinge (x0, x1 | x2, x3) and its gradient (4 x 3): 0 when the
    triangles (x0, x1, x2) and (x1, x0, x3) are coplanar, positive folding x2 and x3 along
    their normals (gradient as in Bridson et al. 2003)."""
    e = p[1, :] - p[0, :]
    le = e.norm()
    na = e.cross(p[2, :] - p[0, :])
    nb = (p[3, :] - p[0, :]).cross(e)
    la2, lb2 = na.norm_sqr(), nb.norm_sqr()
    theta = 0.0
    grad = ti.Matrix.zero(float, 4, 3)
    if le > EPS and la2 > EPS * EPS and lb2 > EPS * EPS:
        eh = e / le
        theta = ti.atan2(na.cross(nb).dot(eh), na.dot(nb))
        ga, gb = na / la2, nb / lb2
        g2, g3 = -le * ga, -le * gb
        g0 = (p[2, :] - p[1, :]).dot(eh) * ga + (p[3, :] - p[1, :]).dot(eh) * gb
        g1 = -(p[2, :] - p[0, :]).dot(eh) * ga - (p[3, :] - p[0, :]).dot(eh) * gb
        grad = ti.Matrix.rows([-g0, -g1, g2, g3])
    return theta, grad


@ti.func
def dihedral_bending(p, q):
    theta, grad = dihedral_angle(p)
    return theta - q[0], grad


class DihedralBending(ScalarConstraint):
    """Per hinge (i, j, k, l): the angle between triangles (i, j, k) and (j, i, l) keeps its
    rest value q0 [rad] (Mueller et al. 2007, sec. 4.2, with a signed atan2 angle so the fold
    direction is kept and the flat rest state has a smooth gradient). Compliance [rad/(N m)]."""

    arity = 4
    param_count = 1
    residual_key = "max_bend"
    mean_key = "mean_bend"
    evaluate = staticmethod(dihedral_bending)

    @staticmethod
    def rest_params(x, hinges):
        return np.array([_dihedral_np(x[h]) for h in hinges]).reshape(-1, 1)


def _dihedral_np(p):
    e = p[1] - p[0]
    na, nb = np.cross(e, p[2] - p[0]), np.cross(p[3] - p[0], e)
    return float(np.arctan2(np.dot(np.cross(na, nb), e / np.linalg.norm(e)), np.dot(na, nb)))


@ti.func
def isometric_bending(p, q):
    # Isometric bending (Bergou et al. 2006; as a PBD constraint, Bender et al. 2014): with
    # cotangent weights K from the rest state, m = sqrt(3 / (A0 + A1)) sum_k K_k x_k is the
    # hinge's mean-curvature vector (0 when flat); C = |m| - |m_rest|, so the XPBD energy
    # C^2 / (2 alpha) is the quadratic bending energy of the paper for a flat rest state.
    m = ti.Vector([0.0, 0.0, 0.0])
    for k in ti.static(range(4)):
        m += q[k] * p[k, :]
    lm = m.norm()
    n = m / lm if lm > EPS else ti.Vector([0.0, 0.0, 0.0])
    return lm - q[4], ti.Matrix.rows([q[k] * n for k in ti.static(range(4))])


class IsometricBending(ScalarConstraint):
    """Per hinge: the isometric quadratic bending model (Bender et al. 2014). params: the four
    scaled cotangent weights and |m| at rest. Compliance [m/N]: 1 / bending stiffness."""

    arity = 4
    param_count = 5
    residual_key = "max_bend"
    mean_key = "mean_bend"
    evaluate = staticmethod(isometric_bending)

    @staticmethod
    def rest_params(x, hinges):
        def cot(a, b):
            return np.dot(a, b) / max(np.linalg.norm(np.cross(a, b)), EPS)
        out = []
        for h in hinges:
            x0, x1, x2, x3 = x[h]
            e0, e1, e2, e3, e4 = x1 - x0, x2 - x0, x3 - x0, x2 - x1, x3 - x1
            c01, c02, c03, c04 = cot(e0, e1), cot(e0, e2), cot(-e0, e3), cot(-e0, e4)
            area = 0.5 * (np.linalg.norm(np.cross(e0, e1)) + np.linalg.norm(np.cross(e0, e2)))
            k = np.sqrt(3.0 / area) * np.array([c03 + c04, c01 + c02, -c01 - c03, -c02 - c04])
            out.append([*k, np.linalg.norm(k @ x[h])])
        return np.array(out, dtype=float).reshape(-1, 5)


BENDING_MODELS = {"dihedral": DihedralBending, "isometric": IsometricBending}


# ---------------------------------------------------------------------- volume
@kernel
def _volume_pass(x: ti.types.ndarray(), x_prev: ti.types.ndarray(),
                 inv_mass: ti.types.ndarray(), tri: ti.types.ndarray(),
                 grad: ti.types.ndarray(), state: ti.types.ndarray(), spin: ti.types.ndarray(),
                 start: ti.i32, target: float, alpha_h: float, reset: ti.i32, apply: ti.i32,
                 gas: float, ambient: float, inv_h2: float, serial: ti.template()):
    # V = sum over triangles (a, b, c) of a . (b x c) / 6 about a reference point (exact for a
    # closed surface, and keeps f32 round-off small); dV/dx_a = (b x c) / 6 summed over the
    # triangles at a. apply 1: one XPBD update, dl = (-(V - target) - alpha~ lambda) /
    # (sum w |dV|^2 + alpha~); 0: measure V only; 2: add the gas's work this substep, its
    # pressure lambda / h^2 (the force on the skin is lambda / h^2 dV/dx) times the volume
    # it gained since the last such call (state[5]). state = (lambda, V, sum w |grad|^2, gas
    # target, gas alpha~, V when the work was last added, the work [J]).
    # Ideal gas (gas = n R T > 0): at the substep's first pass the gas law p = nRT / V is
    # linearised at the volume then, p ~ p(V_k) - k (V - V_k) with k = p(V_k) / V_k, so the
    # gas is the compliant constraint C = V - (V_k + (p(V_k) - ambient) / k), alpha = 1 / k:
    # an implicit step of the gas energy, stable however stiff the gas (its force
    # (p - ambient) dV/dx is far too stiff for an explicit step at a balloon's scale).
    ref = x[start]
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(grad.shape[0]):
        grad[i] = ti.Vector([0.0, 0.0, 0.0])
    vol = 0.0
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for t in range(tri.shape[0]):
        ids = tri[t]
        a, b, c = x[ids[0]] - ref, x[ids[1]] - ref, x[ids[2]] - ref
        vol += a.dot(b.cross(c)) / 6.0
        grad[ids[0] - start] += b.cross(c) / 6.0
        grad[ids[1] - start] += c.cross(a) / 6.0
        grad[ids[2] - start] += a.cross(b) / 6.0
    denom = 0.0
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(grad.shape[0]):
        denom += inv_mass[i + start] * grad[i].norm_sqr()
    if reset != 0:
        state[0] = 0.0
        if gas > 0 and vol > 0:
            p = gas / vol
            state[3] = vol + (p - ambient) * vol / p
            state[4] = vol / p * inv_h2
    state[1], state[2] = vol, denom
    if apply == 2:
        state[6] += state[0] * inv_h2 * (vol - state[5])
        state[5] = vol
    goal, alpha = target, alpha_h
    if gas > 0:
        goal, alpha = state[3], state[4]
    dl = 0.0
    if apply == 1 and denom + alpha > 1e-30:
        dl = (-(vol - goal) - alpha * state[0]) / (denom + alpha)
        state[0] += dl
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(grad.shape[0]):
        j = i + start
        if dl != 0 and inv_mass[j] > 0:
            spin[0] += (x[j] - x_prev[j]).cross(dl * grad[i])     # sum m D x dx (_remove_spin)
            x[j] += inv_mass[j] * dl * grad[i]


@ti.func
def _mass_centre(x: ti.template(), inv_mass: ti.template(), sums: ti.template(), start,
                 count, serial: ti.template()):
    """The centre of mass of particles start..start+count, summed in sums[0:4] (mass, mass
    moment). Top-level loops: call at a kernel's top level."""
    for k in range(4):
        sums[k] = 0.0
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(count):
        m = 1.0 / ti.max(inv_mass[start + i], 1e-30)
        sums[0] += m
        for k in ti.static(range(3)):
            sums[1 + k] += m * x[start + i][k]
    return ti.Vector([sums[1], sums[2], sums[3]]) / sums[0]


@kernel
def _remove_spin(x: ti.types.ndarray(), v: ti.types.ndarray(), inv_mass: ti.types.ndarray(),
                 spin: ti.types.ndarray(), sums: ti.types.ndarray(), start: ti.i32,
                 count: ti.i32, inv_h: float, serial: ti.template()):
    """v += omega x (x - c), omega = I^-1 S / h: takes back out the angular momentum -S / h
    that the substep's sequential corrections inside the body put in (VolumeConstraint)."""
    for k in range(4, 10):
        sums[k] = 0.0
    c = _mass_centre(x, inv_mass, sums, start, count, serial)
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(count):      # the inertia tensor about c: xx, yy, zz, xy, yz, zx
        m = 1.0 / ti.max(inv_mass[start + i], 1e-30)
        r = x[start + i] - c
        sums[4] += m * (r[1] * r[1] + r[2] * r[2])
        sums[5] += m * (r[2] * r[2] + r[0] * r[0])
        sums[6] += m * (r[0] * r[0] + r[1] * r[1])
        sums[7] -= m * r[0] * r[1]
        sums[8] -= m * r[1] * r[2]
        sums[9] -= m * r[2] * r[0]
    inertia = ti.Matrix([[sums[4], sums[7], sums[9]], [sums[7], sums[5], sums[8]],
                         [sums[9], sums[8], sums[6]]])
    omega = inertia.inverse() @ spin[0] * inv_h
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(count):
        v[start + i] += omega.cross(x[start + i] - c)
    spin[0] = ti.Vector([0.0, 0.0, 0.0])


AMBIENT = 101_325.0     # [Pa] the air outside a balloon, by default


@kernel
def _breathe(x: ti.types.ndarray(), x_prev: ti.types.ndarray(), step: ti.types.ndarray(),
             inv_mass: ti.types.ndarray(), skin: ti.types.ndarray(),
             skin_data: ti.types.ndarray(), state: ti.types.ndarray(),
             sums: ti.types.ndarray(), spin: ti.types.ndarray(), start: ti.i32, count: ti.i32,
             inv_h2: float, serial: ti.template()):
    """One Newton step of the substep's implicit energy along the balloon's breathing mode,
    x_i = c + (1 + e)(x_i - c) (see VolumeConstraint). skin_data[k] = (rest, compliance)."""
    c = _mass_centre(x, inv_mass, sums, start, count, serial)
    grad, hess = 0.0, 0.0
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(count):       # inertia: sum m (x - x~) . r, sum m |r|^2 (x~ = x_prev + step)
        j = start + i
        if inv_mass[j] > 0:
            r = x[j] - c
            grad += (x[j] - x_prev[j] - step[j]).dot(r) / inv_mass[j]
            hess += r.norm_sqr() / inv_mass[j]
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for e in range(skin.shape[0]):     # skin edges: dC/de = L
        length = (x[skin[e][0]] - x[skin[e][1]]).norm()
        alpha = ti.max(skin_data[e, 1] * inv_h2, 1e-9)
        grad += (length - skin_data[e, 0]) * length / alpha
        hess += length * length / alpha
    vol = state[1]          # the gas, as linearised for this substep: dV/de = 3 V
    alpha_v = ti.max(state[4], 1e-30)
    grad += (vol - state[3]) * 3.0 * vol / alpha_v
    hess += 9.0 * vol * vol / alpha_v
    de = -grad / hess
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(count):
        j = start + i
        if inv_mass[j] > 0:
            spin[0] += (x[j] - x_prev[j]).cross(de * (x[j] - c)) / inv_mass[j]
            x[j] += de * (x[j] - c)
    vol_new = vol * (1.0 + de) ** 3
    state[0] = -(vol_new - state[3]) / alpha_v      # the gas's multiplier, consistent again
    state[1] = vol_new


class VolumeConstraint(Constraint):
    """The gas inside a closed surface. The surface's particles are start..start+n.

    model "target_volume" (the default): the volume is held at pressure(t) x its rest volume
    (Macklin et al. 2014, sec. 8.1: C = V(x) - k V_rest), pressure a ratio or a function of
    the time [s] (see `ramp`), compliance [m^3/N]; the skin's stiffness does not matter.
    model "ideal_gas": pressure(t) is the overpressure [Pa] of the gas at the rest volume,
    so it holds n R T = (ambient + pressure) V_rest and pushes with (n R T / V - ambient)
    on the skin, which stretches until its tension balances that: a stiff skin inflates
    less than a soft one, and a skin with no stiffness lets the gas expand to ambient
    pressure, V = (1 + pressure / ambient) V_rest (Boyle's law, isothermal).

    The skin's edges and the gas fight over one global mode, the balloon's breathing, which
    Gauss-Seidel sweeps of the edges barely reach (each edge projects along itself, so a
    uniformly stretched sphere stays stretched: a near-rigid skin, compliance 1e-7, let the
    gas almost double its volume at 1 atm). So each pass of the ideal gas ends with one
    Newton step of the substep's implicit energy (inertia, skin edges, gas) along that mode,
    x_i = c + (1 + e)(x_i - c): a two-level (coarse-mode) correction that leaves the
    solution unchanged and only makes the passes reach it."""

    MODELS = ("target_volume", "ideal_gas")

    def __init__(self, triangles, start, count, rest_volume, pressure=1.0, compliance=0.0,
                 name="volume", model="target_volume", ambient=AMBIENT, skin=None):
        if model not in self.MODELS:
            raise ValueError(f"model={model!r}: expected one of {', '.join(self.MODELS)}")
        self.triangles = np.asarray(triangles, dtype=np.int64)
        self.start, self.n, self.rest_volume = int(start), int(count), float(rest_volume)
        self.pressure = pressure
        self.model, self.ambient = model, float(ambient)
        self.compliance = float(compliance)
        # skin: (pairs (m, 2), rest (m,), compliance (m,)) of the membrane's stretch edges,
        # for the breathing-mode step of the ideal gas (see the class docstring).
        self.skin = skin
        self.name = name
        self.time = 0.0
        self.burst_time = None

    def target_pressure(self, t):
        return float(self.pressure(t)) if callable(self.pressure) else float(self.pressure)

    def attach(self, world):
        real = runtime.real()
        self.tri = ti.Vector.ndarray(3, ti.i32, len(self.triangles))
        self.tri.from_numpy(self.triangles.astype(np.int32))
        self.grad = ti.Vector.ndarray(3, real, self.n)
        self.state = ti.ndarray(real, 7)
        self._breathes = self.model == "ideal_gas" and self.skin is not None
        if self._breathes:
            pairs, rest, comp = self.skin
            self.skin_ids = ti.Vector.ndarray(2, ti.i32, len(pairs))
            self.skin_ids.from_numpy(np.asarray(pairs, dtype=np.int32))
            self.skin_data = ti.ndarray(real, (len(pairs), 2))
            self.skin_data.from_numpy(np.stack([rest, comp], 1).astype(runtime.np_real()))
            self.sums = ti.ndarray(real, 5)
        self.serial = runtime.serial(len(self.triangles))
        self.time = world.time
        self._attach_spin(world, real)
        self._start_work(world)
        # A constant pressure makes the same launches every substep; a schedule (ramp) is
        # evaluated in Python each substep.
        self.captured = not callable(self.pressure)

    def _attach_spin(self, world, real):
        """The gas and the skin are forces inside the body: they cannot turn it. Their
        corrections, made one after another, do: a correction dx of a particle that has
        already moved D in the substep adds -m D x dx / h to the angular momentum of the
        velocities (dx alone keeps sum m x x dx = 0, the constraint being unchanged by
        rotation), and the hard gas and the near-inextensible skin make millimetre moves
        against each other every pass, in the sweep's order: a pressured balloon in zero
        gravity spun up by itself, and one on a floor rolled away (issue 18). So every
        Gauss-Seidel group whose particles all lie in the body adds up S = sum m D x dx
        (ScalarConstraint.spin), and end_substep takes -S / h back out as a rigid spin
        (_remove_spin). A body with pinned particles is held from outside, and keeps it."""
        self.spin = ti.Vector.ndarray(3, real, 1)
        self.spin.fill(0)
        self.spin_sums = ti.ndarray(real, 10)
        lo, hi = self.start, self.start + self.n
        self._free = bool(np.all(world.particles.inv_mass.to_numpy()[lo:hi] > 0))
        for g in world.groups:
            idx = getattr(g, "indices", None)
            if isinstance(g, ScalarConstraint) and g.count and idx.min() >= lo and \
                    idx.max() < hi:
                g.spin = self.spin

    def reset(self, world):
        self.time, self.enabled = 0.0, True
        self.spin.fill(0)
        self._start_work(world)

    def _start_work(self, world):
        """No work done yet, counted from the volume now (the built or reset skin)."""
        self.state.fill(0)
        self._add_work(world, 1.0)

    def _add_work(self, world, h):
        ps = world.particles
        _volume_pass(ps.x, ps.x_prev, ps.inv_mass, self.tri, self.grad, self.state,
                     self.spin, self.start, 0.0, 0.0, 0, 2, 0.0, 0.0, 1.0 / (h * h), self.serial)

    def gas_amount(self, t):
        """n R T [J] of the ideal gas at time t (0 in the target-volume model)."""
        if self.model != "ideal_gas":
            return 0.0
        return (self.ambient + self.target_pressure(t)) * self.rest_volume

    def begin_substep(self, world, h):
        self.time += h
        self._reset = 1
        self._target = self.target_pressure(self.time) * self.rest_volume
        self._gas = self.gas_amount(self.time)

    def project(self, world, h):
        ps = world.particles
        _volume_pass(ps.x, ps.x_prev, ps.inv_mass, self.tri, self.grad, self.state, self.spin,
                     self.start, self._target, self.compliance / (h * h), self._reset, 1,
                     self._gas, self.ambient, 1.0 / (h * h), self.serial)
        self._reset = 0
        if self._breathes:
            _breathe(ps.x, ps.x_prev, ps.step, ps.inv_mass, self.skin_ids, self.skin_data,
                     self.state, self.sums, self.spin, self.start, self.n, 1.0 / (h * h),
                     self.serial)

    def end_substep(self, world, h):
        if self._free:
            ps = world.particles
            _remove_spin(ps.x, ps.v, ps.inv_mass, self.spin, self.spin_sums, self.start,
                         self.n, 1.0 / h, self.serial)
        if self.model == "target_volume":
            self._add_work(world, h)

    def volume(self, world):
        ps = world.particles
        _volume_pass(ps.x, ps.x_prev, ps.inv_mass, self.tri, self.grad, self.state,
                     self.spin, self.start, 0.0, 0.0, 0, 0, 0.0, 0.0, 0.0, self.serial)
        return float(self.state.to_numpy()[1])

    def gas_pressure(self, world):
        """The gas's overpressure [Pa] now (ideal gas: n R T / V - ambient)."""
        return self.gas_amount(world.time) / self.volume(world) - self.ambient

    def residual(self, world):
        p = self.target_pressure(world.time)
        out = {"volume_ratio": self.volume(world) / self.rest_volume}
        if self.model == "ideal_gas":
            out["gas_pressure"] = self.gas_pressure(world)
        else:
            out["target_ratio"] = p
        return out

    def work(self, world):
        """The work [J] the gas has done on the scene. A target-volume gas is a source: the
        sum over substeps of its pressure times the volume it gained, p dV (end_substep),
        so a ramp inflating the balloon brings energy in and a gas squeezed and let go
        gives back what it took (counted from the volume at build or reset; a skin moved
        between substeps counts its volume change at the last substep's pressure). An
        ideal gas is a store, not a source: its energy, ambient (V - V*) - n R T ln(V / V*),
        is left out of the balance, as is the share of its skin's tension that the
        breathing step carries; so it is said to do no work, and a scheduled one's work is
        not measured (None)."""
        if self.model == "ideal_gas":
            return None if callable(self.pressure) else 0.0
        return float(self.state.to_numpy()[6])


def ramp(start, end, duration, delay=0.0):
    """A pressure schedule: `start` until `delay` [s], then linearly to `end` over
    `duration` [s], then `end`."""
    start, end, duration, delay = float(start), float(end), float(duration), float(delay)

    def pressure(t):
        s = min(max((t - delay) / duration, 0.0), 1.0) if duration > 0 else float(t >= delay)
        return start + s * (end - start)
    return pressure


# ---------------------------------------------------------------------- tearing
@kernel
def _tear(x: ti.types.ndarray(), idx: ti.types.ndarray(), data: ti.types.ndarray(),
          threshold: float) -> ti.i32:
    torn = 0
    for j in range(idx.shape[0]):
        ids = idx[j]
        if ids[2] != 0:
            rest = data[j, 0]
            if (x[ids[0]] - x[ids[1]]).norm() > (1.0 + threshold) * rest:
                idx[j][2] = 0
                torn += 1
    return torn


class Tearing(Constraint):
    """Removes the distance constraints of `groups` whose strain exceeds `threshold` (checked
    once per substep), then the bending hinges across torn edges (hinge_edges maps each
    hinge of `bending` to its edge in groups[0], -1 for none); `on_tear(world)` runs at the first tear
    (a balloon bursts). After the first tear the threshold becomes `spread` x threshold:
    a torn membrane rips on at lower strain (the stress concentrates at the crack tips,
    which a coarse mesh cannot resolve). limp: at the first tear the bending lets go too (a
    burst balloon's rubber folds instead of keeping its round shape; World.reset restores
    it). The stats report how many edges are torn."""

    def __init__(self, groups, threshold, bending=None, hinge_edges=None, on_tear=None,
                 spread=1.0, name="tearing", limp=False):
        self.groups, self.initial_threshold = list(groups), float(threshold)
        self.threshold, self.spread = float(threshold), float(spread)
        self.bending, self.hinge_edges = bending, hinge_edges
        self.on_tear, self.name, self.limp = on_tear, name, bool(limp) and bending is not None
        self.torn = 0
        self.first_tear_time = None

    def attach(self, world):
        self.reset(world)

    def reset(self, world):
        self.torn = 0
        self.first_tear_time = None
        self.threshold = self.initial_threshold
        if self.limp:
            self.bending.enabled = True

    def _tear(self, world):
        x = world.particles.x
        return sum(int(_tear(x, g.idx, g.data, self.threshold)) for g in self.groups if g.count)

    def end_substep(self, world, h):
        new = self._tear(world)
        if not new:
            return
        if self.first_tear_time is None:
            self.first_tear_time = world.time + h
            self.threshold *= self.spread
            new += self._tear(world)
            if self.limp:
                self.bending.enabled = False
            if self.on_tear is not None:
                self.on_tear(world)
        self.torn += new
        if self.bending is not None and self.bending.count:
            edge_ok = np.append(self.groups[0].active_mask(), True)    # -1: not a stretch edge
            self.bending.set_active_mask(self.bending.active_mask() & edge_ok[self.hinge_edges])

    def residual(self, world):
        return {"torn_edges": float(self.torn)}
