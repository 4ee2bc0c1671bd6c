"""Cosserat rods (Kugelstadt & Schoemer 2016, "Position and Orientation Based Cosserat Rods"),
solved with XPBD compliance in the shared loop.

A rod is a chain of particles (its centreline) and, per segment between particles a and b of
rest length l, an orientation quaternion q whose third director d3 = R(q) e3 should follow
the segment. All rods of a scene are one group; its per-segment arrays exist only in scenes
with rods.

Stretch-shear, per segment (3 components, dimensionless):
    C = (x_b - x_a) / l - d3.
With an orientation change written as a small rotation vector theta (d3 += theta x d3), the
Jacobians are -I/l, I/l and [d3]x, so the system matrix is
    K = (w_a + w_b) / l^2 I + w_perp (I - d3 d3^T) + alpha~,
diagonal in (d3, perpendicular) and inverted exactly; compliance alpha = c / l with c =
1 / (E A) along d3 (stretch) and 1 / (G A) across it (shear).
Bend-twist, per pair of adjacent segments (3 components, 1/m): the Darboux vector
    Omega = (2 / l_bar) Im(conj(q_a) q_b)  against its rest value (sign-flipped to the closer
of +-Omega_0, since q and -q are one rotation), in the frame of segment a: components 1, 2
bend, 3 twists. With theta_a, theta_b world rotation vectors, dOmega = M R_a^T (theta_b -
theta_a) / l_bar with M = Re(r) I - [Im(r)]x, r = conj(q_a) q_b, so K = M D M^T / l_bar^2 +
alpha~ (a 3x3 solve), D the sum of the segments' inverse inertias on the frame axes
(1 / I_perp, 1 / I_perp, 1 / I_axis), alpha_k = c_k / l_bar, c = 1 / (E I), 1 / (E I),
1 / (G J).
Orientation updates are applied as exact rotations (exp(theta) q, then normalised), so
quaternions keep unit length. Each substep predicts q <- exp(h omega) q as in the paper
(rotary inertia, the default), and at its end omega = the predicted spin + 2 log(q
conj(q_predicted)) / h. With rotary_inertia=False the orientations carry no spin from one
substep to the next; their inertia still weighs every correction, so it acts as a rotational
drag of about I / h that grows as the step shrinks: a soft cantilever (E = 1 MPa) then stops
swinging within two periods at 20 x 4 instead of ringing at its natural frequency. Under the
Gauss-Seidel passes the spin made curved rods unstable (a knocked helix flew apart at 20 x 1);
solved directly (rod_direct.py) it is stable at 10 x 1 (benchmarks/bench_rods.py).

A clamped end is a clamp frame: a segment row of length 0 (no stretch-shear, no particles of
its own, orientation fixed or driven) joined to the end segment by a bend-twist pair of half
its length, the Voronoi share of the end point. The clamp then holds the rod at its end
point; fixing the end segment's own orientation instead held it at the segment's middle, a
beam l/2 shorter (tip deflection (1 - 1/2n)^4 of Euler-Bernoulli: 0.92 at 25 segments).

Segments of even index are solved, then those of odd index (no two in a batch share a
particle or an orientation), and the same for bend-twist pairs: Gauss-Seidel in two parallel
batches, or one serial sweep on a small CPU scene.
"""
import numpy as np
import taichi as ti

from .. import quaternion, runtime
from ..launch import kernel
from ..linalg import put_at, quat_at, vec3_at
from .base import Constraint
from ..quaternion import quat_mul, quat_to_matrix, rotation_quat, unit

# Per segment: rest length, q (4), q_prev (4), omega (3), inverse inertia (3, frame axes),
# compliance per unit length (shear, stretch), lambda (3), fixed flag, the predicted q (4).
S_L, S_Q, S_QP, S_W, S_WI, S_C, S_LAM, S_FIX, S_QX, S_COUNT = 0, 1, 5, 9, 12, 15, 17, 20, 21, 25
# Per bend-twist pair: rest Darboux (3), l_bar, compliance per unit length (3), lambda (3).
P_OM, P_L, P_C, P_LAM, P_COUNT = 0, 3, 4, 7, 10


@ti.func
def _conj(q):
    return ti.Vector([q[0], -q[1], -q[2], -q[3]])


@ti.func
def _turn(seg: ti.template(), s, theta):
    if seg[s, S_FIX] == 0:
        q = quat_mul(rotation_quat(theta), quat_at(seg, s, S_Q))
        put_at(seg, s, S_Q, q / q.norm(), 4)


@ti.func
def _stretch_shear(x: ti.template(), inv_mass: ti.template(), sid: ti.template(),
                   seg: ti.template(), s, inv_h2, reset):
    if seg[s, S_L] > 0:         # clamp frames (length 0) have no stretch-shear
        a, b = sid[s, 0], sid[s, 1]
        l = seg[s, S_L]
        q = quat_at(seg, s, S_Q)
        d3 = quat_to_matrix(q) @ ti.Vector([0.0, 0.0, 1.0])
        C = (x[b] - x[a]) / l - d3
        if reset != 0:
            put_at(seg, s, S_LAM, ti.Vector([0.0, 0.0, 0.0]), 3)
        lam = vec3_at(seg, s, S_LAM)
        wa, wb = inv_mass[a], inv_mass[b]
        wq = seg[s, S_WI] * (1.0 - seg[s, S_FIX])
        base = (wa + wb) / (l * l)
        a_shear, a_stretch = seg[s, S_C] / l * inv_h2, seg[s, S_C + 1] / l * inv_h2
        # Split into the part along d3 (stretch) and across it (shear); K is diagonal there.
        rhs = -C
        rhs_par = rhs.dot(d3) - a_stretch * lam.dot(d3)
        lam_perp = lam - lam.dot(d3) * d3
        rhs_perp = (rhs - rhs.dot(d3) * d3) - a_shear * lam_perp
        k_par, k_perp = base + a_stretch, base + wq + a_shear
        dl = ti.Vector([0.0, 0.0, 0.0])
        if k_par > 1e-12:
            dl += rhs_par / k_par * d3
        if k_perp > 1e-12:
            dl += rhs_perp / k_perp
        put_at(seg, s, S_LAM, lam + dl, 3)
        x[a] -= wa / l * dl
        x[b] += wb / l * dl
        _turn(seg, s, wq * dl.cross(d3))


@ti.func
def closer_to_rest(rel, rest, lb):
    """q and -q are one rotation: the sign of rel = conj(q_a) q_b closer to the rest rotation
    r0 (as 4-vectors). Comparing only the imaginary parts with +-rest, as in the paper, takes
    a bend against a curved rest shape for the rest shape mirrored, and pushes it on."""
    r0v = 0.5 * lb * rest
    r0w = ti.sqrt(ti.max(1.0 - r0v.norm_sqr(), 0.0))
    sign = 1.0
    if rel[0] * r0w + rel[1] * r0v[0] + rel[2] * r0v[1] + rel[3] * r0v[2] < 0:
        sign = -1.0
    return sign * rel


@ti.func
def _pair_error(seg: ti.template(), pid: ti.template(), pair: ti.template(), p):
    """Bend-twist pair p's C = Omega - Omega_0, with rel = conj(q_a) q_b (its sign closer to
    the rest rotation) and q_a."""
    qa, qb = quat_at(seg, pid[p, 0], S_Q), quat_at(seg, pid[p, 1], S_Q)
    lb = pair[p, P_L]
    rest = vec3_at(pair, p, P_OM)
    rel = closer_to_rest(quat_mul(_conj(qa), qb), rest, lb)
    return 2.0 / lb * ti.Vector([rel[1], rel[2], rel[3]]) - rest, rel, qa


@ti.func
def _bend_twist(seg: ti.template(), pid: ti.template(), pair: ti.template(), p, inv_h2,
                reset):
    sa, sb = pid[p, 0], pid[p, 1]
    lb = pair[p, P_L]
    C, rel, qa = _pair_error(seg, pid, pair, p)
    if reset != 0:
        put_at(pair, p, P_LAM, ti.Vector([0.0, 0.0, 0.0]), 3)
    lam = vec3_at(pair, p, P_LAM)
    wa = vec3_at(seg, sa, S_WI) * (1.0 - seg[sa, S_FIX])
    wb = vec3_at(seg, sb, S_WI) * (1.0 - seg[sb, S_FIX])
    # dOmega = M R_a^T (theta_b - theta_a) / l_bar with M = rel_w I - [rel_v]x (exact to
    # first order, also for curved rest shapes where rel is far from the identity).
    M = ti.Matrix([[rel[0], rel[3], -rel[2]], [-rel[3], rel[0], rel[1]],
                   [rel[2], -rel[1], rel[0]]])
    alpha = ti.Vector([pair[p, P_C + k] for k in ti.static(range(3))]) / lb * inv_h2
    # Both segments' inverse inertias in frame a: diag(w_a) + R diag(w_b) R^T, R = R(rel).
    Rr = quat_to_matrix(rel)
    Wb = Rr @ ti.Matrix([[wb[0], 0.0, 0.0], [0.0, wb[1], 0.0], [0.0, 0.0, wb[2]]]) @ \
        Rr.transpose()
    K = M @ (ti.Matrix([[wa[0], 0.0, 0.0], [0.0, wa[1], 0.0], [0.0, 0.0, wa[2]]]) + Wb) @ \
        M.transpose() / (lb * lb)
    for k in ti.static(range(3)):
        K[k, k] += alpha[k]
    if K.determinant() > 1e-30:
        dl = K.inverse() @ (-C - alpha * lam)
        put_at(pair, p, P_LAM, lam + dl, 3)
        g = M.transpose() @ dl
        Ra = quat_to_matrix(qa)
        _turn(seg, sb, Ra @ (Wb @ g) / lb)
        _turn(seg, sa, -(Ra @ (wa * g)) / lb)


@kernel
def _predict(seg: ti.types.ndarray(), h: float, spin: float, serial: ti.template()):
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for s in range(seg.shape[0]):
        q = quat_at(seg, s, S_Q)
        put_at(seg, s, S_QP, q, 4)
        if seg[s, S_FIX] == 0 and spin != 0:
            put_at(seg, s, S_Q, unit(quat_mul(rotation_quat(spin * h * vec3_at(seg, s, S_W)), q)), 4)
        put_at(seg, s, S_QX, quat_at(seg, s, S_Q), 4)


@kernel
def _project(x: ti.types.ndarray(), inv_mass: ti.types.ndarray(), sid: ti.types.ndarray(),
             seg: ti.types.ndarray(), pid: ti.types.ndarray(), pair: ti.types.ndarray(),
             inv_h2: float, reset: ti.i32, n_pairs: ti.i32, serial: ti.template()):
    if ti.static(serial):
        ti.loop_config(serialize=True)
        for s in range(seg.shape[0]):
            _stretch_shear(x, inv_mass, sid, seg, s, inv_h2, reset)
        ti.loop_config(serialize=True)
        for p in range(n_pairs):
            _bend_twist(seg, pid, pair, p, inv_h2, reset)
    else:
        for parity in ti.static(range(2)):
            for k in range((seg.shape[0] + 1 - parity) // 2):
                _stretch_shear(x, inv_mass, sid, seg, 2 * k + parity, inv_h2, reset)
        for parity in ti.static(range(2)):
            for k in range((n_pairs + 1 - parity) // 2):
                _bend_twist(seg, pid, pair, 2 * k + parity, inv_h2, reset)


@kernel
def _angular_velocity(seg: ti.types.ndarray(), inv_h: float, spin: float,
                      serial: ti.template()):
    """omega = the predicted spin + 2 log(q conj(q_predicted)) / h: exact in f32 for a
    segment nothing corrected."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for s in range(seg.shape[0]):
        dq = quat_mul(quat_at(seg, s, S_Q), _conj(quat_at(seg, s, S_QX)))
        if dq[0] < 0:
            dq = -dq
        v = ti.Vector([dq[1], dq[2], dq[3]])
        n = v.norm()
        w = spin * vec3_at(seg, s, S_W)
        if n > 1e-12:
            w += 2.0 * ti.atan2(n, dq[0]) * inv_h * v / n
        put_at(seg, s, S_W, w, 3)


@kernel
def _drive_orientation(seg: ti.types.ndarray(), pid: ti.types.ndarray(),
                       pair: ti.types.ndarray(), s: ti.i32, w: float, x: float, y: float,
                       z: float, inv_h2: float, count: ti.i32, work: ti.types.ndarray()):
    """Turn segment s to (w, x, y, z) and add the work of the turn to work[0]: for each
    bend-twist pair at s, its last substep's force -lambda / h^2 (the energy's gradient in
    C, C / alpha, once converged) times the change dC the turn makes (the position-level
    work rule of a moving wall, for a turned end)."""
    before = _lambda_dot_error(seg, pid, pair, s, count)
    seg[s, S_Q], seg[s, S_Q + 1], seg[s, S_Q + 2], seg[s, S_Q + 3] = w, x, y, z
    work[0] += inv_h2 * (before - _lambda_dot_error(seg, pid, pair, s, count))


@ti.func
def _lambda_dot_error(seg: ti.template(), pid: ti.template(), pair: ti.template(), s,
                      count):
    """sum of lambda . C over the bend-twist pairs at segment s."""
    total = 0.0
    ti.loop_config(serialize=True)
    for p in range(count):
        if pid[p, 0] == s or pid[p, 1] == s:
            C, _rel, _qa = _pair_error(seg, pid, pair, p)
            total += vec3_at(pair, p, P_LAM).dot(C)
    return total


from .rod_direct import K_COUNT, _solve_rods  # noqa: E402 (it builds on this module's funcs)


class CosseratRods(Constraint):
    """Every Cosserat rod of the scene; see the module docstring. Rods are added with
    add_rod (segments, pairs, per-segment arrays as numpy) before the world is built."""

    name = "rods"
    captured = True

    def __init__(self, rotary_inertia=True, direct=True):
        self.rotary_inertia = rotary_inertia     # carry each segment's spin between substeps
        # direct: each pass solves every rod's system at once (rod_direct.py); False: the
        # Gauss-Seidel passes of this module (call World.recompile() after changing it).
        self.direct = direct
        self.seg_ids, self.seg_rows, self.pair_ids, self.pair_rows = [], [], [], []
        self.rods = []          # per rod: dict(name, segments slice, pairs slice)

    def add_rod(self, name, seg_ids, rows, pair_rows):
        """seg_ids: the two particles of each row (a clamp frame's row: its end particle
        twice); rows with S_L = 0 are clamp frames. Pairs join consecutive rows."""
        s0, p0 = len(self.seg_rows), len(self.pair_rows)
        n = len(rows)
        real = [k for k in range(n) if rows[k][S_L] > 0]
        f0 = sum(r[S_L] > 0 for r in self.seg_rows)
        self.seg_ids += [tuple(int(i) for i in ids) for ids in seg_ids]
        self.seg_rows += list(rows)
        self.pair_ids += [(s0 + k, s0 + k + 1) for k in range(n - 1)]
        self.pair_rows += list(pair_rows)
        # rows: this rod's rows in the group; segments: its segments among orientations()
        rod = dict(name=name, rows=slice(s0, s0 + n), segments=slice(f0, f0 + len(real)),
                   pairs=slice(p0, p0 + n - 1))
        self.rods.append(rod)
        return rod

    def attach(self, world):
        real = runtime.real()
        self._seg_initial = np.asarray(self.seg_rows, dtype=float)
        self.sid = ti.ndarray(ti.i32, (len(self.seg_ids), 2))
        self.sid.from_numpy(np.asarray(self.seg_ids, dtype=np.int32))
        self.seg = ti.ndarray(real, (len(self.seg_rows), S_COUNT))
        # A rod of one segment has no bend-twist pair: keep one inert row so arrays exist.
        pairs = np.asarray(self.pair_rows, dtype=float).reshape(-1, P_COUNT)
        pid = np.asarray(self.pair_ids, dtype=np.int32).reshape(-1, 2)
        self.pid = ti.ndarray(ti.i32, (max(len(pid), 1), 2))
        self.pair = ti.ndarray(real, (max(len(pairs), 1), P_COUNT))
        self._pair_initial = pairs
        if len(pid):
            self.pid.from_numpy(pid)
        self.serial = runtime.serial(len(self.seg_rows) + len(pairs))
        self._n_pairs = len(pairs)
        self._real = self._seg_initial[:, S_L] > 0
        table = np.array([[r["rows"].start, r["rows"].stop, r["pairs"].start]
                          for r in self.rods], dtype=np.int32)
        self.rod_table = ti.ndarray(ti.i32, table.shape)
        self.rod_table.from_numpy(table)
        self.scratch = ti.ndarray(real, (len(self.seg_rows), K_COUNT))
        self.serial_rods = runtime.serial(len(self.seg_rows))     # as every group: by work
        self.reset(world)

    def reset(self, world):
        npr = runtime.np_real()
        self.seg.from_numpy(self._seg_initial.astype(npr))
        if self._n_pairs:
            self.pair.from_numpy(self._pair_initial.astype(npr))
        else:
            self.pair.fill(0)

    def begin_substep(self, world, h):
        _predict(self.seg, h, 1.0 if self.rotary_inertia else 0.0, self.serial)
        self._first = True

    def project(self, world, h):
        ps = world.particles
        if self.direct:
            _solve_rods(ps.x, ps.inv_mass, self.sid, self.seg, self.pid, self.pair,
                        self.rod_table, self.scratch, 1.0 / (h * h), 1 if self._first else 0,
                        self.serial_rods)
            self._first = False
            return
        _project(ps.x, ps.inv_mass, self.sid, self.seg, self.pid, self.pair, 1.0 / (h * h),
                 1 if self._first else 0, self._n_pairs, self.serial)
        self._first = False

    def end_substep(self, world, h):
        _angular_velocity(self.seg, 1.0 / h, 1.0 if self.rotary_inertia else 0.0,
                          self.serial)

    # ------------------------------------------------------------------ measures (host)
    def orientations(self):
        """(segments, 4): every rod's segment orientations in order (clamp frames left out)."""
        return self.seg.to_numpy()[self._real, S_Q:S_Q + 4]

    def _darboux(self, q):
        """Omega l_bar and its rest value for every bend-twist pair at once, from the segment
        orientations q (segments, 4), rel's sign as in _bend_twist."""
        pid = np.asarray(self.pair_ids, dtype=int).reshape(-1, 2)
        rel = quaternion.multiply(quaternion.conjugate(q[pid[:, 0]]), q[pid[:, 1]])
        rest = self._pair_initial[:, P_OM:P_OM + 3] * self._pair_initial[:, P_L:P_L + 1]
        r0 = np.concatenate([np.sqrt(np.maximum(1 - (rest / 2) ** 2 @ np.ones(3), 0))[:, None],
                             rest / 2], axis=1)
        rel *= np.where((rel * r0).sum(axis=1, keepdims=True) < 0, -1.0, 1.0)
        return 2.0 * rel[:, 1:], rest

    def _host(self, world):
        """Positions and the segment rows, read back once for the host measures."""
        return world.particles.positions(), self.seg.to_numpy().astype(float)

    def measures(self, world, host=None):
        """Per rod: max stretch |l_now / l - 1|, max bend-twist error |Omega - Omega_0| l_bar
        [rad], and total twist [rad] (the sum of the twist components of Omega l_bar)."""
        x, seg = host or self._host(world)
        q = seg[:, S_Q:S_Q + 4]
        ids, real = np.asarray(self.seg_ids)[self._real], seg[self._real]
        stretch = np.abs(np.linalg.norm(x[ids[:, 1]] - x[ids[:, 0]], axis=1) / real[:, S_L] - 1)
        om, rest = self._darboux(q)
        err = np.linalg.norm(om - rest, axis=1)
        out = {}
        for rod in self.rods:
            p = rod["pairs"]
            out[rod["name"]] = dict(max_stretch=float(stretch[rod["segments"]].max()),
                                    max_bend_twist_error=float(err[p].max(initial=0.0)),
                                    total_twist=float(om[p, 2].sum()))
        return out

    def energies(self, world, host=None):
        """(elastic, spin) [J]. elastic: what the compliant stretch-shear and bend-twist
        components store, counted as ScalarConstraint counts it (|C| |f| / 2, f = lambda /
        h^2 the force of the last substep, at most C^2 / 2 alpha, alpha = c / l; before any
        substep C^2 / 2 alpha). spin: the segments' rotational kinetic energy, which the
        stats' kinetic energy (the particles') leaves out."""
        h = world.last_h
        inv_h2 = 1.0 / h ** 2 if h else 0.0

        def stored(C, lam, alpha):
            C, lam = np.abs(C), np.abs(lam)
            soft = alpha > 0
            model = np.where(soft, 0.5 * C ** 2 / np.where(soft, alpha, 1.0), 0.0)
            if inv_h2 == 0:
                return float(model.sum())
            force = 0.5 * C * lam * inv_h2
            return float(np.where(lam > 0, np.minimum(force, model), model).sum())
        x, seg = host or self._host(world)
        ids, real = np.asarray(self.seg_ids)[self._real], seg[self._real]
        R = quaternion.to_matrix(real[:, S_Q:S_Q + 4])
        d3, l = R[:, :, 2], real[:, S_L:S_L + 1]
        C = (x[ids[:, 1]] - x[ids[:, 0]]) / l - d3
        lam = real[:, S_LAM:S_LAM + 3]
        c_par, l_par = (C * d3).sum(1), (lam * d3).sum(1)
        c_perp = np.linalg.norm(C - c_par[:, None] * d3, axis=1)
        l_perp = np.linalg.norm(lam - l_par[:, None] * d3, axis=1)
        elastic = stored(c_par, l_par, real[:, S_C + 1] / l[:, 0]) + \
            stored(c_perp, l_perp, real[:, S_C] / l[:, 0])
        if self._n_pairs:
            pair = self.pair.to_numpy().astype(float)
            lb = pair[:, P_L:P_L + 1]
            om, rest = self._darboux(seg[:, S_Q:S_Q + 4])
            elastic += stored((om - rest) / lb, pair[:, P_LAM:P_LAM + 3],
                              pair[:, P_C:P_C + 3] / lb)
        free = seg[:, S_FIX] == 0
        w_body = np.einsum("nji,nj->ni", quaternion.to_matrix(seg[:, S_Q:S_Q + 4]),
                           seg[:, S_W:S_W + 3])
        inv_inertia = seg[:, S_WI:S_WI + 3]
        spin = 0.5 * np.where(free[:, None] & (inv_inertia > 0),
                              w_body ** 2 / np.where(inv_inertia > 0, inv_inertia, 1.0), 0.0)
        return elastic, float(spin.sum())

    def residual(self, world):
        """The worst stretch and bend-twist error over all rods, the summed twist, each
        rod's own three measures under per_rod, the stored elastic energy and the segments'
        spin energy [J] (energies)."""
        host = self._host(world)
        per_rod = self.measures(world, host)
        elastic, spin = self.energies(world, host)
        return dict(elastic_energy=elastic, spin_energy=spin,
                    max_stretch=max(v["max_stretch"] for v in per_rod.values()),
                    max_bend_twist_error=max(v["max_bend_twist_error"]
                                             for v in per_rod.values()),
                    total_twist=sum(v["total_twist"] for v in per_rod.values()),
                    per_rod=per_rod)


class RodDrivers(Constraint):
    """Rod ends turned by a function of time (add_rod's twist_end): after the rods' own
    prediction, each driven segment's orientation is set to drive(t). Its own group, run
    from Python every substep (the time lives in Python), so the rods stay recorded."""

    name = "rods.drivers"

    def __init__(self, rods):
        self.rods = rods
        self.drivers = []       # (segment, function of time -> quaternion)
        self.time = 0.0

    def attach(self, world):
        self.time = world.time
        self._work = ti.ndarray(runtime.real(), 1)
        self._work.fill(0)

    def reset(self, world):
        self.time = 0.0
        self._work.fill(0)

    def work(self, world):
        """The work [J] the turned ends have done on the rods: each turn's change of its
        bend-twist pairs' error times their last force (_drive_orientation)."""
        return float(self._work.to_numpy()[0])

    def begin_substep(self, world, h):
        self.time += h
        rods = self.rods
        for s, drive in self.drivers:
            q = np.asarray(drive(self.time), dtype=float)
            q = q / np.linalg.norm(q)
            _drive_orientation(rods.seg, rods.pid, rods.pair, int(s), *q.tolist(),
                               1.0 / (h * h), rods._n_pairs, self._work)
