"""Rigid bodies as particle clusters: shape matching (Mueller et al. 2005) in the shared loop.

All rigid bodies of a scene are one group. Per body b with particles i (masses m_i, rest
offsets r_i from the rest centre of mass, in the body frame):
    c = sum m_i x_i / M,   A = sum m_i (x_i - c) r_i^T   (sum m_i r_i = 0)
    R = the rotation of A (polar decomposition), goal g_i = c + R r_i, and x_i = g_i:
stiffness 1, so bodies stay rigid. The rotation is found by the iteration of Mueller, Bender,
Chentanez & Macklin 2016 ("A robust method to extract the rotational part of deformations"):
starting from the body's last quaternion q, repeatedly rotate q by
    omega = sum_k (R e_k) x a_k / (|sum_k (R e_k) . a_k| + eps)      (a_k columns of A),
which always returns a proper rotation (a unit quaternion), also for flat, linear or
singular clusters, where an SVD-based decomposition can flip.

Each body carries its own velocity v and angular velocity omega. After the stabilization passes
(the `after_stabilize` hook) the group fits every body to its start positions (so overlap
pushed apart there adds no velocity), then predicts it as a rigid body: v += h g,
c += h v, q turned by h omega, then omega = I^-1 L with the angular momentum L kept
(torque-free precession, I = R I0 R^T); particles are set to their goals. Positions
solved by the other groups are fitted back each iteration: the least-squares rigid motion
that carries the particles another group moved since the last fit by their corrections
(_motion; the plain mean over all particles would dilute a contact by the body's particle
count, so stacks would sink into each other and need hundreds of iterations), plus the
momentum the fluid's pressure gave it (pushes, summed as impulses), plus the motion the
particle contacts' impulses gave it: a contact of a body's particle is an impulse between
the pair, shared by what each side weighs where they touch (compliance), and the contacts
move the bodies by their sums at the end of their pass (move_by_impulses), so that the
colliders after them meet the bodies there; the fit adds that motion exactly. At the end of
the substep
v += (c - c_pred) / h and omega += 2 log(q q_pred^-1) / h: the predicted velocities plus what
the corrections moved, so a free body keeps its velocity and angular velocity exactly, in
f32 too (no loss from the linear particle prediction, none from the round-off of c and q).
The group runs after the colliders, last in each iteration, so a step ends with every body
exactly rigid.

Particles of one body never collide with each other (each body is its own phase group);
contacts between bodies use the signed distance each particle stores (contact.py).
"""
import numpy as np
import taichi as ti

from .. import runtime
from ..launch import kernel
from ..linalg import block6, cholesky6, cholesky_back6, mat3_at, put_at, quat_at, skew, vec3_at
from ..quaternion import quat_mul, quat_to_matrix, rotation_quat, to_matrix, unit
from .base import Constraint

# Columns of the per-body array.
# STEP and QP: the predicted displacement and orientation as stored, so that the velocities
# at the substep's end add only what the corrections moved (exact in f32 for a free body).
# VPRE and WPRE: the velocities before the solve, for restitution.
C, Q, V, W, MASS, I0, I0INV, C0, Q0, SIZE, STILL, STEP, QP, VPRE, WPRE, NCOL = (
    0, 3, 7, 10, 13, 14, 23, 32, 35, 39, 40, 41, 44, 48, 51, 54)
# Columns of the per-body sums of a fit (_add_sample), each weighted w = m |d|: w, w r,
# w r r^T, w d, w r x d; then the momentum the fluid's pressure gave it, sum m p and
# sum m r x p (p: the particles' pushes).
# The particle contacts add their impulses on a body to A_P and A_L (sum p, sum r x p, r
# from the body's centre) and count in A_N the contacts it takes part in (contact.py).
# A_DC, A_DT: the motion they moved it by (move_by_impulses), which the fit adds exactly.
A_W, A_R, A_RR, A_D, A_RD, A_P, A_L, A_N, A_DC, A_DT, ACC = \
    0, 1, 4, 13, 16, 19, 22, 25, 26, 29, 32
# The fit's regularisation, relative to the moved mass: the smallest motion wins where the
# contacts leave freedom, and two contacts a hair apart cannot turn the body by the hair's
# width of their disagreement (at 1e-3 a sphere rolling on two nearly coincident contacts
# rocked to a stop).
REGULARISATION = 0.1
REFINE = 2         # refinements of the least squares: a pressed face moves 1 - 1/11^3 of the way
ROUNDING = 8       # a particle moved less than this many ulps of |x| counts as unmoved
# Columns of the per-particle array: rest offset, signed distance, its gradient and the
# normals of the faces the particle lies on (three; body frame), the lever: where a collider touched the particle's ball, from its centre (world frame,
# written by the colliders, read and cleared by the next fit), and the same lever kept for
# the substep with that collider's restitution (TOUCH, TOUCH_E; cleared at its start); the
# particle contacts' impulses on the particle in this pass and their moments about the
# body's centre (IMP, IMP_L: each particle writes its own, and move_by_impulses sums them
# per body in a fixed order, so a run repeats to the bit where atomic sums from a parallel
# loop did not).
R0, PHI, GRAD, FACES, LEVER, TOUCH, TOUCH_E, IMP, IMP_L, PCOL = \
    0, 3, 4, 7, 16, 19, 22, 23, 26, 29


@ti.func
def rotation_of(A, q, iterations: ti.template()):
    """The rotation part of A as a unit quaternion, warm-started at q (Mueller et al. 2016)."""
    for _ in range(iterations):
        R = quat_to_matrix(q)
        num = ti.Vector([0.0, 0.0, 0.0])
        den = 0.0
        for k in ti.static(range(3)):
            col_r = ti.Vector([R[0, k], R[1, k], R[2, k]])
            col_a = ti.Vector([A[0, k], A[1, k], A[2, k]])
            num += col_r.cross(col_a)
            den += col_r.dot(col_a)
        omega = num / (ti.abs(den) + 1e-9)
        angle = omega.norm()
        if angle > 1e-9:
            q = quat_mul(rotation_quat(omega), q)
            q = q / q.norm()
    return q


@ti.func
def _add_sample(acc: ti.template(), b, m, r, d):
    """One point r of body b, of mass m, asked to move by d: into the sums of _motion, with
    weight m |d|."""
    w = m * d.norm()
    rd = r.cross(d)
    ti.atomic_add(acc[b, A_W], w)
    for k in ti.static(range(3)):
        ti.atomic_add(acc[b, A_R + k], w * r[k])
        ti.atomic_add(acc[b, A_D + k], w * d[k])
        ti.atomic_add(acc[b, A_RD + k], w * rd[k])
        for l in ti.static(range(3)):
            ti.atomic_add(acc[b, A_RR + 3 * k + l], w * r[k] * r[l])


@ti.func
def _motion(acc: ti.template(), bodies: ti.template(), b, R):
    """The rigid motion (dc, dtheta) that best carries body b's sampled points r by their d:
    weighted least squares, min sum m |d| |dc + dtheta x r - d|^2. The weight |d| lets a
    point pushed hard outweigh many nudged a little (a ball striking a box in a stack moved
    it barely, outvoted by the box's faces, corrected slightly up and down and asking for
    no sideways motion). A small regularisation eps * diag(M, I) picks the smallest motion
    in the body's own metric where the samples leave freedom; REFINE refinements (each
    solves for what is left, b - A xi) make well-determined motions exact and keep near-free
    ones damped. One sample therefore moves its point as far as asked, split between
    translation and rotation as a rigid body answers an impulse there (a body pivots about
    a contact); a face pressed evenly moves as a whole."""
    moved = acc[b, A_W]
    one = ti.Matrix.identity(float, 3)
    S = skew(vec3_at(acc, b, A_R))
    RR = mat3_at(acc, b, A_RR)
    inertia = R @ mat3_at(bodies, b, I0) @ R.transpose()
    A = block6(moved * one, -S, S, (RR[0, 0] + RR[1, 1] + RR[2, 2]) * one - RR)
    eps = REGULARISATION * moved / bodies[b, MASS]
    L = cholesky6(A + block6(eps * bodies[b, MASS] * one, ti.Matrix.zero(float, 3, 3),
                             ti.Matrix.zero(float, 3, 3), eps * inertia))
    rhs = ti.Matrix.zero(float, 6, 1)
    for k in ti.static(range(3)):
        rhs[k, 0] = acc[b, A_D + k]
        rhs[3 + k, 0] = acc[b, A_RD + k]
    xi = cholesky_back6(L, rhs, 1)
    for _ in ti.static(range(REFINE)):
        xi += cholesky_back6(L, rhs - A @ xi, 1)
    return ti.Vector([xi[0, 0], xi[1, 0], xi[2, 0]]), ti.Vector([xi[3, 0], xi[4, 0], xi[5, 0]])


@ti.func
def compliance(bodies: ti.template(), b, r):
    """K, how far body b moves at the point r (from its centre, world frame) per unit impulse
    there: K p = p / M + (I^-1 (r x p)) x r (as the fit answers the impulses in A_P, A_L)."""
    R = quat_to_matrix(quat_at(bodies, b, Q))
    S = skew(r)
    return ti.Matrix.identity(float, 3) / bodies[b, MASS] - \
        S @ (R @ mat3_at(bodies, b, I0INV) @ R.transpose()) @ S


@ti.func
def move_by_impulses(x: ti.template(), x_other: ti.template(), body: ti.template(),
                     rigid: ti.template(), bodies: ti.template(), acc: ti.template(),
                     also_other: ti.template(), serial: ti.template()):
    """Every body moved as its particles' impulses (IMP, IMP_L, summed into A_P, A_L) say:
    dc = P / M, dtheta = I^-1 L, kept in A_DC, A_DT for the fit, which adds them exactly;
    its particles are carried with it (x, and x_other with `also_other`), and the impulses
    are cleared. The particle contacts end with it, so that the groups after them (the
    colliders) meet the bodies where the impulses put them; the fit then takes only what
    those moved as samples (_accumulate)."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        b = body[i]
        if b >= 0:
            for k in ti.static(range(3)):
                ti.atomic_add(acc[b, A_P + k], rigid[i, IMP + k])
                ti.atomic_add(acc[b, A_L + k], rigid[i, IMP_L + k])
                rigid[i, IMP + k] = 0.0
                rigid[i, IMP_L + k] = 0.0
    for b in range(acc.shape[0]):
        R = quat_to_matrix(quat_at(bodies, b, Q))
        dc = vec3_at(acc, b, A_P) / bodies[b, MASS]
        dtheta = R @ mat3_at(bodies, b, I0INV) @ R.transpose() @ vec3_at(acc, b, A_L)
        put_at(acc, b, A_DC, vec3_at(acc, b, A_DC) + dc, 3)
        put_at(acc, b, A_DT, vec3_at(acc, b, A_DT) + dtheta, 3)
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        b = body[i]
        if b >= 0:
            d = _carried(acc, b, quat_to_matrix(quat_at(bodies, b, Q)) @
                         vec3_at(rigid, i, R0))
            x[i] += d
            if ti.static(also_other):
                x_other[i] += d
    for b in range(acc.shape[0]):
        for k in ti.static(range(A_P, A_DC)):
            acc[b, k] = 0.0


@ti.func
def _carried(acc: ti.template(), b, r):
    """How far body b's impulses carried its point r (from its centre, world frame)."""
    return vec3_at(acc, b, A_DC) + vec3_at(acc, b, A_DT).cross(r)


@kernel
def _accumulate(x: ti.types.ndarray(), inv_mass: ti.types.ndarray(), body: ti.types.ndarray(),
                rigid: ti.types.ndarray(), bodies: ti.types.ndarray(), acc: ti.types.ndarray(),
                push: ti.types.ndarray(), noise: float, serial: ti.template()):
    """Per body, over the particles other groups moved since the last fit (by d = x - g, g
    = c + R r0 its goal), the sums for the body's least-squares motion (_fit): m, m r,
    m r r^T, m d and m r x d, where r = R r0 or, where a collider touched the particle, the
    contact point on its ball (its lever), so friction turns the body as it should. A
    particle counts as moved only beyond the round-off of its position (noise * |x|): a free
    body far from the origin is not refitted to the rounding of its own goals. Pushes (the
    fluid's pressure as a particle's share of momentum, in `push` where the scene has fluid)
    add up as impulses m p and r x m p instead, and are cleared."""
    pushed = push.shape[0] == x.shape[0]
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        b = body[i]
        if b >= 0:
            goal = quat_to_matrix(quat_at(bodies, b, Q)) @ vec3_at(rigid, i, R0)
            d = x[i] - vec3_at(bodies, b, C) - goal - _carried(acc, b, goal)
            r = goal + vec3_at(rigid, i, LEVER)      # where the correction acts
            put_at(rigid, i, LEVER, ti.Vector([0.0, 0.0, 0.0]), 3)
            m = 1.0 / inv_mass[i]
            if d.norm() > ti.max(1e-6 * bodies[b, SIZE], noise * x[i].norm()):
                _add_sample(acc, b, m, r, d)
            if pushed and push[i].norm() > 0:
                p = m * push[i]
                lp = goal.cross(p)
                for k in ti.static(range(3)):
                    ti.atomic_add(acc[b, A_P + k], p[k])
                    ti.atomic_add(acc[b, A_L + k], lp[k])
                push[i] = ti.Vector([0.0, 0.0, 0.0])


@kernel
def _fit(bodies: ti.types.ndarray(), acc: ti.types.ndarray(), gravity: ti.types.ndarray(),
         h: float, damping: float, predict: ti.template(), serial: ti.template()):
    """Each body moved by the rigid motion that best carries its moved particles' points by
    their d (_motion; clears the sums). With `predict`, also keeps the pose as the
    substep's start and advances the body by h."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for b in range(bodies.shape[0]):
        c = vec3_at(bodies, b, C)
        q = quat_at(bodies, b, Q)
        moved = acc[b, A_W]
        R = quat_to_matrix(q)
        dc = ti.Vector([0.0, 0.0, 0.0])
        dtheta = ti.Vector([0.0, 0.0, 0.0])
        if moved > 0:      # else nothing moved it: keep the pose exactly
            dc, dtheta = _motion(acc, bodies, b, R)
        # The pushes' momentum moves the body as a whole: dc = P / M, dtheta = I^-1 L (a
        # body that fitted them as targets would answer the water as if it weighed only the
        # particles touching it, and float far too high).
        p, lp = vec3_at(acc, b, A_P), vec3_at(acc, b, A_L)
        pushed = p.norm() + lp.norm() > 0
        if pushed:
            dc += p / bodies[b, MASS]
            dtheta += R @ mat3_at(bodies, b, I0INV) @ R.transpose() @ lp
        # What the particle contacts' impulses moved it by (move_by_impulses).
        struck = vec3_at(acc, b, A_DC).norm() + vec3_at(acc, b, A_DT).norm() > 0
        dc += vec3_at(acc, b, A_DC)
        dtheta += vec3_at(acc, b, A_DT)
        if moved > 0 or pushed or struck:
            c = c + dc
            q = unit(quat_mul(rotation_quat(dtheta), q))
        for k in ti.static(range(ACC)):
            acc[b, k] = 0.0
        if ti.static(predict):
            put_at(bodies, b, C0, c, 3)
            put_at(bodies, b, Q0, q, 4)
            keep = 1.0 - ti.min(damping * h, 1.0)
            v = vec3_at(bodies, b, V) * keep + h * gravity[0]      # as the particles (solver.py)
            w = vec3_at(bodies, b, W) * keep
            R = quat_to_matrix(q)
            momentum = R @ mat3_at(bodies, b, I0) @ R.transpose() @ w
            # Written once each (no rebinding of c and q here: Taichi 1.7 lost a second
            # assignment to them inside this static branch).
            c_next = c + h * v
            q_next = unit(quat_mul(rotation_quat(h * w), q))  # exact: no loss of spin
            # Torque-free precession: the angular momentum is kept and the spin follows the
            # turned inertia, w = I(q_next)^-1 L. The explicit w -= h I^-1 (w x I w) blew up
            # a thin body (a capsule one particle thick) spun about its long axis.
            R_next = quat_to_matrix(q_next)
            w_next = R_next @ mat3_at(bodies, b, I0INV) @ R_next.transpose() @ momentum
            put_at(bodies, b, V, v, 3)
            put_at(bodies, b, W, w_next, 3)
            put_at(bodies, b, STEP, c_next - c, 3)
            put_at(bodies, b, QP, q_next, 4)
            put_at(bodies, b, C, c_next, 3)
            put_at(bodies, b, Q, q_next, 4)
        else:
            put_at(bodies, b, C, c, 3)
            put_at(bodies, b, Q, q, 4)


@kernel
def _goals(x: ti.types.ndarray(), x_prev: ti.types.ndarray(), body: ti.types.ndarray(),
           rigid: ti.types.ndarray(), bodies: ti.types.ndarray(), start: ti.template(),
           serial: ti.template()):
    """x_i = c + R r_i (with `start`: x_prev to the start fit and x to the prediction)."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        b = body[i]
        if b >= 0:
            r = vec3_at(rigid, i, R0)
            x[i] = vec3_at(bodies, b, C) + quat_to_matrix(quat_at(bodies, b, Q)) @ r
            if ti.static(start):
                x_prev[i] = vec3_at(bodies, b, C0) + quat_to_matrix(quat_at(bodies, b, Q0)) @ r
                for k in ti.static(range(4)):
                    rigid[i, TOUCH + k] = 0.0


@kernel
def _velocities(bodies: ti.types.ndarray(), inv_h: float, sleep_speed: float,
                serial: ti.template()):
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for b in range(bodies.shape[0]):
        put_at(bodies, b, VPRE, vec3_at(bodies, b, V), 3)
        put_at(bodies, b, WPRE, vec3_at(bodies, b, W), 3)
        v = vec3_at(bodies, b, V) + (vec3_at(bodies, b, C) - vec3_at(bodies, b, C0) -
                                  vec3_at(bodies, b, STEP)) * inv_h
        dq = quat_mul(quat_at(bodies, b, Q), quat_at(bodies, b, QP) * ti.Vector([1, -1, -1, -1]))
        if dq[0] < 0:
            dq = -dq
        axis = ti.Vector([dq[1], dq[2], dq[3]])
        s = axis.norm()
        w = vec3_at(bodies, b, W)
        if s > 1e-12:       # the exact angle of the correction
            w += 2.0 * ti.atan2(s, dq[0]) * inv_h * axis / s
        # Sleeping (off unless sleep_speed > 0): a body slower than sleep_speed, also at its
        # extremities, for 30 substeps in a row stops moving until something pushes it.
        if sleep_speed > 0:
            if v.norm() + w.norm() * bodies[b, SIZE] < sleep_speed:
                bodies[b, STILL] += 1.0
            else:
                bodies[b, STILL] = 0.0
            if bodies[b, STILL] > 30:
                v *= 0.0
                w *= 0.0
        put_at(bodies, b, V, v, 3)
        put_at(bodies, b, W, w, 3)


@kernel
def _bounce(inv_mass: ti.types.ndarray(), body: ti.types.ndarray(), rigid: ti.types.ndarray(),
            bodies: ti.types.ndarray(), acc: ti.types.ndarray(), threshold: float,
            serial: ti.template()):
    """Restitution against the colliders, per touched point r of a body (normal n from its
    lever): where it approached faster than `threshold` before the solve (v_n < 0 from the
    velocities before it), a sample asking its velocity to change by (-e v_n - v_n') n so
    that it leaves at -e v_n (_apply_bounce fits the body's change of v and omega)."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(body.shape[0]):
        b = body[i]
        if b >= 0:
            touch = vec3_at(rigid, i, TOUCH)
            e = rigid[i, TOUCH_E]
            if e > 0 and touch.norm() > 0:
                n = -touch / touch.norm()
                R = quat_to_matrix(quat_at(bodies, b, Q))
                r = R @ vec3_at(rigid, i, R0) + touch
                vn_pre = (vec3_at(bodies, b, VPRE) + vec3_at(bodies, b, WPRE).cross(r)).dot(n)
                if vn_pre < -threshold:
                    vn = (vec3_at(bodies, b, V) + vec3_at(bodies, b, W).cross(r)).dot(n)
                    _add_sample(acc, b, 1.0 / inv_mass[i], r, (-e * vn_pre - vn) * n)


@kernel
def _apply_bounce(bodies: ti.types.ndarray(), acc: ti.types.ndarray(), serial: ti.template()):
    """Each bounced body's change of velocity and angular velocity that best meets its
    touched points' restitution (_motion, in velocities: a face landing flat bounces once,
    not once per particle), and clears the sums."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for b in range(bodies.shape[0]):
        if acc[b, A_W] > 0:
            dv, dw = _motion(acc, bodies, b, quat_to_matrix(quat_at(bodies, b, Q)))
            put_at(bodies, b, V, vec3_at(bodies, b, V) + dv, 3)
            put_at(bodies, b, W, vec3_at(bodies, b, W) + dw, 3)
        for k in ti.static(range(ACC)):
            acc[b, k] = 0.0


@kernel
def _deviation(x: ti.types.ndarray(), body: ti.types.ndarray(), rigid: ti.types.ndarray(),
               bodies: ti.types.ndarray()) -> float:
    worst = 0.0
    for i in range(x.shape[0]):
        b = body[i]
        if b >= 0:
            g = vec3_at(bodies, b, C) + quat_to_matrix(quat_at(bodies, b, Q)) @ vec3_at(rigid, i, R0)
            ti.atomic_max(worst, (x[i] - g).norm() / bodies[b, SIZE])
    return worst


@kernel
def _polar_batch(mats: ti.types.ndarray(), out: ti.types.ndarray()):
    for k in range(mats.shape[0]):
        A = ti.Matrix([[mats[k, r, c] for c in ti.static(range(3))] for r in ti.static(range(3))])
        q = rotation_of(A, ti.Vector([1.0, 0.0, 0.0, 0.0]), 50)
        R = quat_to_matrix(q)
        for r in ti.static(range(3)):
            for c in ti.static(range(3)):
                out[k, r, c] = R[r, c]


def polar_rotations(matrices):
    """The rotation part of each 3x3 matrix (k, 3, 3), by the engine's own iteration."""
    m = np.asarray(matrices, dtype=float).reshape(-1, 3, 3)
    a = ti.ndarray(runtime.real(), m.shape)
    a.from_numpy(m.astype(runtime.np_real()))
    out = ti.ndarray(runtime.real(), m.shape)
    _polar_batch(a, out)
    return out.to_numpy()


def body_inertia(masses, rest, cell, thickness):
    """The inertia tensor about the centre of mass of particles (masses, rest offsets), each
    a cube of side `cell`, with every principal moment at least that of a solid ball of
    radius `thickness` (the deepest particle's depth): colliders meet the body with balls
    out to its surface, and a body one particle thick (a thin capsule is a line of them)
    would otherwise spin up without bound about its own axis under friction at its surface."""
    m = masses.sum()
    inertia = np.einsum("i,ij->", masses, rest ** 2) * np.eye(3) - \
        np.einsum("i,ij,ik->jk", masses, rest, rest) + m * cell ** 2 / 6 * np.eye(3)
    moments, axes = np.linalg.eigh(inertia)
    moments = np.maximum(moments, 0.4 * m * thickness ** 2)
    return (axes * moments) @ axes.T


class ShapeMatching(Constraint):
    """Every rigid body of the scene (see the module docstring). sleep_speed [m/s]: 0 (off)
    or the speed under which a body at rest for 30 substeps is frozen until pushed."""

    name = "rigid"
    captured = True
    solve_last = True           # after the colliders: each step ends exactly rigid

    def __init__(self, sleep_speed=0.0):
        self.bodies_host = []       # per body: dict(start, count, mass, inertia, ...)
        self.sleep_speed = float(sleep_speed)

    def add_body(self, start, rest, sdf, masses, position, quat, velocity, omega, size, cell):
        """A body of particles start.. with rest offsets (k, 3) [m] in its frame, signed
        distances, gradients and face normals (k, 13), masses (k,) [kg]; each particle is a
        cube of side `cell` [m] for the inertia (body_inertia)."""
        m = masses.sum()
        inertia = body_inertia(masses, rest, cell, max(cell / 2, float(np.max(-sdf[:, 0]))))
        self.bodies_host.append(dict(start=start, rest=rest, sdf=sdf, mass=m,
                                     inertia=inertia, position=position, quat=quat,
                                     velocity=velocity, omega=omega, size=size))
        return len(self.bodies_host) - 1

    def attach(self, world):
        n = world.particles.count
        real, npr = runtime.real(), runtime.np_real()
        body = -np.ones(n, dtype=np.int32)
        rigid = np.zeros((n, PCOL))
        self._initial = np.zeros((len(self.bodies_host), NCOL))
        for b, d in enumerate(self.bodies_host):
            k = len(d["rest"])
            body[d["start"]:d["start"] + k] = b
            rigid[d["start"]:d["start"] + k, R0:R0 + 3] = d["rest"]
            rigid[d["start"]:d["start"] + k, PHI:FACES + 9] = d["sdf"]
            row = self._initial[b]
            row[C:C + 3] = row[C0:C0 + 3] = d["position"]
            row[Q:Q + 4] = row[Q0:Q0 + 4] = d["quat"]
            row[V:V + 3], row[W:W + 3] = d["velocity"], d["omega"]
            row[MASS] = d["mass"]
            inertia = d["inertia"]
            # A particle cluster of one line or plane has a singular inertia about its axis:
            # pseudo-inverse, so it simply does not spin about it.
            row[I0:I0 + 9] = inertia.reshape(-1)
            row[I0INV:I0INV + 9] = np.linalg.pinv(inertia, rcond=1e-9).reshape(-1)
            row[SIZE] = d["size"]
        self.body = ti.ndarray(ti.i32, n)
        self.body.from_numpy(body)
        self.rigid = ti.ndarray(real, (n, PCOL))
        self.rigid.from_numpy(rigid.astype(npr))
        self.bodies = ti.ndarray(real, (len(self.bodies_host), NCOL))
        self.acc = ti.ndarray(real, (len(self.bodies_host), ACC))
        self.acc.fill(0)
        self.serial = runtime.serial(n)
        colliders = next((g for g in world.groups if g.name == "colliders"), None)
        self.bouncy = colliders is not None and colliders.bouncy
        # Per body: a polar decomposition and a few matrix products; a parallel loop pays
        # off only for thousands of bodies (bench_launch.py: waking the pool costs ~60 us).
        self.serial_bodies = runtime.serial(self.count, 2_000)
        self.reset(world)

    @property
    def count(self):
        return len(self.bodies_host)

    def reset(self, world):
        self.bodies.from_numpy(self._initial.astype(runtime.np_real()))

    def _fit_to(self, world, x, predict=False, h=0.0):
        ps = world.particles
        _accumulate(x, ps.inv_mass, self.body, self.rigid, self.bodies, self.acc, ps.push,
                    ROUNDING * float(np.finfo(runtime.np_real()).eps), self.serial)
        _fit(self.bodies, self.acc, world.gravity_vec, h, world.damping, predict,
             self.serial_bodies)

    def stabilize(self, world, h):
        # Each stabilization pass ends rigid, so the next one sees what is left of the
        # overlap (one fit after all passes left a body spawned in the floor inside it, and
        # the main pass then threw it out at full speed).
        ps = world.particles
        self._fit_to(world, ps.x_prev)
        _goals(ps.x_prev, ps.x_prev, self.body, self.rigid, self.bodies, False, self.serial)

    def after_stabilize(self, world, h):
        ps = world.particles
        self._fit_to(world, ps.x_prev, predict=True, h=h)
        _goals(ps.x, ps.x_prev, self.body, self.rigid, self.bodies, True, self.serial)

    def project(self, world, h):
        ps = world.particles
        self._fit_to(world, ps.x)
        _goals(ps.x, ps.x_prev, self.body, self.rigid, self.bodies, False, self.serial)

    def end_substep(self, world, h):
        _velocities(self.bodies, 1.0 / h, self.sleep_speed, self.serial_bodies)
        if self.bouncy:
            _bounce(world.particles.inv_mass, self.body, self.rigid, self.bodies, self.acc,
                    2.0 * float(np.linalg.norm(world.gravity)) * h, self.serial)
            _apply_bounce(self.bodies, self.acc, self.serial_bodies)

    def residual(self, world):
        ps = world.particles
        self._fit_to(world, ps.x)
        return {"max_goal_deviation": float(_deviation(ps.x, self.body, self.rigid,
                                                       self.bodies))}

    def add_velocity(self, body, dv, dw=(0.0, 0.0, 0.0)):
        """Add dv [m/s] to body `body`'s velocity and dw [rad/s] to its angular velocity (a
        throw, a kick): before a substep's prediction, e.g. from a group's begin_substep.
        Returns the kinetic energy it added [J] (the thrower's work, for Constraint.work)."""
        a = self.bodies.to_numpy()
        R = to_matrix(a[body, Q:Q + 4])
        inertia = R @ a[body, I0:I0 + 9].reshape(3, 3) @ R.T

        def kinetic(row):
            v, w = row[V:V + 3], row[W:W + 3]
            return 0.5 * row[MASS] * v @ v + 0.5 * w @ inertia @ w
        before = kinetic(a[body])
        a[body, V:V + 3] += np.asarray(dv, float)
        a[body, W:W + 3] += np.asarray(dw, float)
        self.bodies.from_numpy(a)
        return float(kinetic(a[body]) - before)

    def states(self):
        """Per body: centre of mass, quaternion (w, x, y, z), velocity, angular velocity."""
        a = self.bodies.to_numpy()
        return a[:, C:C + 3], a[:, Q:Q + 4], a[:, V:V + 3], a[:, W:W + 3]
