"""The Cosserat rods' constraints solved directly, a whole rod per pass (Deul, Kugelstadt,
Weiler & Bender 2018, "Direct position-based solver for stiff rods": the rod is a tree, so
its XPBD system is solved exactly in linear time).

The constraints and their Jacobians are those of rod.py: per segment s the stretch-shear
    C_s = (x_b - x_a) / l_s - d3_s,   dC/dx_a = -I / l, dC/dx_b = I / l, dC/dtheta_s = [d3_s]x,
and per pair p = (s, s+1) the bend-twist C_p = Omega_p - Omega_p^0 with
    dC/dtheta_s+1 = -dC/dtheta_s = B_p = M_p R_s^T / l_bar
(theta: world rotation vectors; W_s = R_s diag(1/I) R_s^T the segment's inverse inertia,
w_i the particles' inverse masses). Ordered (C_0, C_p0, C_1, C_p1, ...), the system
    (J W J^T + alpha~) dlambda = -C - alpha~ lambda
is block-tridiagonal in 6x6 blocks (segment s with the pair that follows it): the diagonal
block holds [d3]x W [d3]x^T + (w_a + w_b) / l^2 and B (W_s + W_s+1) B^T, coupled by
-[d3]x W_s B_s^T; the block below couples through the shared particle (-w_b / (l_s l_s+1)) and
the shared orientation (B_s W_s+1 [d3_s+1]x^T and -B_s W_s+1 B_s+1^T). Block Gauss
elimination with 6x6 Cholesky solves it in O(n) per rod, rods in parallel. A pass is one
Newton step of the rod (as in the paper, without the geometric stiffness), taken after one
Gauss-Seidel sweep of rod.py's local projections, which keeps it from overshooting where
the rod has moved far within the substep (constraints/chain.py does the same for chains).

Measured (benchmarks/bench_rods.py, tests/test_stiffness.py): a clamped steel-like rod
(E = 3e8 Pa, 25 segments) sagged 49.5x its Euler-Bernoulli deflection at 4 x 2 with the
Gauss-Seidel solve; solved directly it is within a few per cent at 4 x 2.
"""
import taichi as ti

from ..launch import kernel
from ..quaternion import quat_mul, quat_to_matrix, rotation_quat, unit
from ..linalg import (block6, cholesky_solve6, mat3_at, put_at, put_mat3_at, quat_at, skew,
                      vec3_at)
from .rod import (P_C, P_L, P_LAM, P_OM, S_C, S_FIX, S_L, S_LAM, S_Q, S_WI, _bend_twist,
                  _conj, _stretch_shear, closer_to_rest)

# Scratch columns per segment: d3 (3), W (9), C_stretch (3), B of the pair after (9),
# C_bend (3), X = D^-1 U (36), y = D^-1 r (6).
K_D3, K_W, K_CS, K_B, K_CB, K_X, K_Y, K_COUNT = 0, 3, 12, 15, 24, 27, 63, 69


@ti.func
def _coupling(inv_mass: ti.template(), sid: ti.template(), scratch: ti.template(),
              seg: ti.template(), s, has_pair_after):
    """U: the 6x6 block coupling segment s (with pair s) to segment s+1 (with pair s+1)."""
    ss = ti.Matrix.zero(float, 3, 3)
    if seg[s, S_L] > 0 and seg[s + 1, S_L] > 0:
        ss = -inv_mass[sid[s, 1]] / (seg[s, S_L] * seg[s + 1, S_L]) * \
            ti.Matrix.identity(float, 3)
    Bs = mat3_at(scratch, s, K_B)
    W1 = mat3_at(scratch, s + 1, K_W)
    D1 = skew(vec3_at(scratch, s + 1, K_D3))
    bt_ss = Bs @ W1 @ D1.transpose()
    bt_bt = ti.Matrix.zero(float, 3, 3)
    if has_pair_after:
        bt_bt = -Bs @ W1 @ mat3_at(scratch, s + 1, K_B).transpose()
    return block6(ss, ti.Matrix.zero(float, 3, 3), bt_ss, bt_bt)


@ti.func
def _linearise(x: ti.template(), sid: ti.template(), seg: ti.template(),
               pair: ti.template(), scratch: ti.template(), s, p, has_pair):
    """Directors, inverse inertia, constraint values and B of segment s and pair p."""
    q = quat_at(seg, s, S_Q)
    R = quat_to_matrix(q)
    d3 = R @ ti.Vector([0.0, 0.0, 1.0])
    free = 1.0 - seg[s, S_FIX]
    wi = vec3_at(seg, s, S_WI) * free
    W = R @ ti.Matrix([[wi[0], 0.0, 0.0], [0.0, wi[1], 0.0], [0.0, 0.0, wi[2]]]) @ \
        R.transpose()
    a, b = sid[s, 0], sid[s, 1]
    C = ti.Vector([0.0, 0.0, 0.0])
    if seg[s, S_L] > 0:         # a clamp frame (length 0) has no stretch-shear
        C = (x[b] - x[a]) / seg[s, S_L] - d3
    put_at(scratch, s, K_D3, d3, 3)
    put_mat3_at(scratch, s, K_W, W)
    put_at(scratch, s, K_CS, C, 3)
    if has_pair:
        lb = pair[p, P_L]
        rest = vec3_at(pair, p, P_OM)
        rel = closer_to_rest(quat_mul(_conj(q), quat_at(seg, s + 1, S_Q)), rest, lb)
        rw, rv = rel[0], ti.Vector([rel[1], rel[2], rel[3]])
        M = rw * ti.Matrix.identity(float, 3) - skew(rv)
        put_mat3_at(scratch, s, K_B, M @ R.transpose() / lb)
        put_at(scratch, s, K_CB, 2.0 / lb * rv - rest, 3)


@kernel
def _solve_rods(x: ti.types.ndarray(), inv_mass: ti.types.ndarray(), sid: ti.types.ndarray(),
                seg: ti.types.ndarray(), pid: ti.types.ndarray(), pair: ti.types.ndarray(),
                rods: ti.types.ndarray(), scratch: ti.types.ndarray(), inv_h2: float,
                reset: ti.i32, serial: ti.template()):
    """rods[r] = (first segment, end segment, first pair)."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for r in range(rods.shape[0]):
        s0, s1, p0 = rods[r, 0], rods[r, 1], rods[r, 2]
        n = s1 - s0
        for k in range(n):              # a Gauss-Seidel sweep along the rod first
            _stretch_shear(x, inv_mass, sid, seg, s0 + k, inv_h2, reset)
            if k > 0:
                _bend_twist(seg, pid, pair, p0 + k - 1, inv_h2, reset)
        for k in range(n):
            _linearise(x, sid, seg, pair, scratch, s0 + k, p0 + k, k < n - 1)
        for k in range(n):              # forward elimination
            s, p = s0 + k, p0 + k
            l = seg[s, S_L]
            d3 = vec3_at(scratch, s, K_D3)
            D = skew(d3)
            W = mat3_at(scratch, s, K_W)
            P = d3.outer_product(d3)
            top = ti.Matrix.identity(float, 3)      # a clamp frame: no stretch-shear row
            r_s = ti.Vector([0.0, 0.0, 0.0])
            if l > 0:
                a_shear, a_stretch = seg[s, S_C] / l * inv_h2, seg[s, S_C + 1] / l * inv_h2
                alpha_s = a_shear * (ti.Matrix.identity(float, 3) - P) + a_stretch * P
                top = (inv_mass[sid[s, 0]] + inv_mass[sid[s, 1]]) / (l * l) * \
                    ti.Matrix.identity(float, 3) + D @ W @ D.transpose() + alpha_s
                r_s = -vec3_at(scratch, s, K_CS) - alpha_s @ vec3_at(seg, s, S_LAM)
            corner = ti.Matrix.zero(float, 3, 3)
            bottom = ti.Matrix.identity(float, 3)
            r_b = ti.Vector([0.0, 0.0, 0.0])
            if k < n - 1:
                B = mat3_at(scratch, s, K_B)
                W1 = mat3_at(scratch, s + 1, K_W)
                lb = pair[p, P_L]
                alpha_b = ti.Vector([pair[p, P_C + c] for c in ti.static(range(3))]) / lb * \
                    inv_h2
                corner = -D @ W @ B.transpose()
                bottom = B @ (W + W1) @ B.transpose()
                for c in ti.static(range(3)):
                    bottom[c, c] += alpha_b[c]
                r_b = -vec3_at(scratch, s, K_CB) - alpha_b * vec3_at(pair, p, P_LAM)
            Dk = block6(top, corner, corner.transpose(), bottom)
            rk = ti.Vector([r_s[0], r_s[1], r_s[2], r_b[0], r_b[1], r_b[2]])
            if k > 0:
                U = _coupling(inv_mass, sid, scratch, seg, s - 1, k < n - 1)
                Xp = ti.Matrix([[scratch[s - 1, K_X + 6 * i + j] for j in ti.static(range(6))]
                                for i in ti.static(range(6))])
                yp = ti.Vector([scratch[s - 1, K_Y + i] for i in ti.static(range(6))])
                Dk -= U.transpose() @ Xp
                rk -= U.transpose() @ yp
            U_next = ti.Matrix.zero(float, 6, 6)
            if k < n - 1:
                U_next = _coupling(inv_mass, sid, scratch, seg, s, k + 1 < n - 1)
            rhs = ti.Matrix.zero(float, 6, 7)
            for i in ti.static(range(6)):
                for j in ti.static(range(6)):
                    rhs[i, j] = U_next[i, j]
                rhs[i, 6] = rk[i]
            sol = cholesky_solve6(Dk, rhs, 7)
            for i in ti.static(range(6)):
                for j in ti.static(range(6)):
                    scratch[s, K_X + 6 * i + j] = sol[i, j]
                scratch[s, K_Y + i] = sol[i, 6]
        for t in range(n - 1):          # back substitution: dlambda_s in K_Y
            s = s1 - 2 - t
            for i in ti.static(range(6)):
                acc = scratch[s, K_Y + i]
                for j in ti.static(range(6)):
                    acc -= scratch[s, K_X + 6 * i + j] * scratch[s + 1, K_Y + j]
                scratch[s, K_Y + i] = acc
        for k in range(n):              # apply
            s, p = s0 + k, p0 + k
            l = seg[s, S_L]
            dl_s = vec3_at(scratch, s, K_Y)
            dl_b = vec3_at(scratch, s, K_Y + 3)
            if l > 0:
                put_at(seg, s, S_LAM, vec3_at(seg, s, S_LAM) + dl_s, 3)
                a, b = sid[s, 0], sid[s, 1]
                x[a] -= inv_mass[a] / l * dl_s
                x[b] += inv_mass[b] / l * dl_s
            g = skew(vec3_at(scratch, s, K_D3)).transpose() @ dl_s
            if k < n - 1:
                put_at(pair, p, P_LAM, vec3_at(pair, p, P_LAM) + dl_b, 3)
                g -= mat3_at(scratch, s, K_B).transpose() @ dl_b
            if k > 0:
                g += mat3_at(scratch, s - 1, K_B).transpose() @ vec3_at(scratch, s - 1, K_Y + 3)
            if seg[s, S_FIX] == 0:
                theta = mat3_at(scratch, s, K_W) @ g
                put_at(seg, s, S_Q, unit(quat_mul(rotation_quat(theta), quat_at(seg, s, S_Q))), 4)
