"""The material point phase: continua (jelly, foam, cream, paste) as particles of the one
particle set, advanced by MLS-MPM (Hu et al. 2018, "A moving least squares material point
method with displacement discontinuity and two-way rigid body coupling", quadratic B-splines
and APIC transfers, Jiang et al. 2015) once per substep. It is not a constraint C(x) = 0: it
replaces the prediction x* = x + h v of its particles by the continuum's own step, and the
position-based groups then correct x* as they correct any particle's:

    particle to grid:  m_i = sum_p w_ip m_p,
                       (m v)_i = sum_p w_ip (m_p v_p
                                 + (m_p C_p - h V_p (4 / dx^2) tau_p) (x_i - x_p))
    grid:              v_i = (m v)_i / m_i, then the colliders' boundary conditions
    grid to particle:  v_p = sum_i w_ip v_i + FLIP (v_p - sum_i w_ip v~_i)  (v~_i: the grid
                       velocity of the transfer alone, without forces; Fei et al. 2021),
                       C_p = (4 / dx^2) sum_i w_ip v_i (x_i - x_p)^T,
                       x*_p = x_p + h sum_i w_ip v_i,  F_p <- (I + h C_p) F_p,
                       then the material's return mapping (materials.py)

v_p already holds gravity's h g (the solver's prediction ran first), and P2G is linear in
v_p, so gravity enters the grid exactly once. The step written is x* - x, so the velocity
update afterwards adds only what the other groups (contacts with cloth, rigid bodies, rods,
grains; the contacts' stabilization passes) moved: two-way coupling through the particle
contacts. Those corrections would move the material points one by one, finer than the grid
can see, so after the stabilization passes and after each iteration they go to the grid
and back (mass-weighted, so their momentum is kept): each point moves by the grid's
correction at its place (the velocity update then carries it), and deforms by its gradient
(F <- (I + grad d) F). Corrected one by one, the points of one cell passed through each
other unresisted (a jelly resting on a layer of particles sank through itself, layer by
layer, while every F stayed the identity). MPM particles never meet each other through
contacts (particles.collides): the continuum's stress keeps them apart.

Colliders act on grid nodes as boundary conditions (a node within a quarter cell of a wall
or behind it (for a box container, any node within three cells outside its walls) loses
the velocity component into the wall, and Coulomb friction takes
mu |v_n| off the tangential part: a face pressed by the material's weight sticks where
tan(slope) < mu), and only there: the colliders group leaves the material points alone.

Stresses (Kirchhoff tau, so P F^T of Hu et al.):
  NeoHookean:        tau = mu (F F^T - I) + lambda ln(J) I, F the deformation gradient;
  HerschelBulkley:   tau = K/2 (J^2 - 1) I + G dev(b_e), b_e the isochoric elastic left
                     Cauchy-Green tensor. After the trial step the deviatoric stress is
                     returned to the flow rule (Yue et al. 2015, sec. 4): in the equivalent
                     shear stress s = |dev tau| / sqrt(2) (equal to the shear stress in
                     simple shear), s = s_trial - G^ h ((s - tau_y) / eta)^(1/n) when
                     s_trial > tau_y (the yield surface is von Mises: a uniaxial stress
                     yields at sqrt(3) tau_y), G^ = G tr(b_e) / 3; steady simple shear then
                     flows at tau = tau_y + eta rate^n.

The grid is a dense ndarray window that follows the material: each substep it is placed
one cell below the released particles' lowest cell and spans their bounding box plus the
stencil, and only that part is cleared and updated, so the grid's work is where the
material is. Its size is the scene's bounds padded by the material's own extent (room to
spread); nodes lie on multiples of dx, so walls on round coordinates lie on nodes. A
material spread wider than that is clamped to the window's edge (counted as `outside`).

The explicit step must not outrun the fastest elastic wave: the group's max_step, 0.4 dx / c,
raises a frame's substep count (World.frame_substeps), and travel_limit (half a cell)
raises it for fast material.
"""
import numpy as np
import taichi as ti

from .. import runtime
from ..launch import kernel
from ..materials import HERSCHEL_BULKLEY, NEO_HOOKEAN, ROW
from .base import Constraint
from .colliders import BOX, collider_contacts, collider_shape, packed_shapes

CFL = 0.4           # max_step = CFL dx / (elastic wave speed)
# Share of FLIP in the grid-to-particle velocity (Fei et al. 2021: APIC plus FLIP). APIC
# alone smooths each particle's velocity towards the grid's affine fit at every transfer, a
# numerical viscosity of order dx^2 / h that grows as steps shrink: a 10 Pa s film flowed at
# 0.77 of Nusselt's rate, 0.65 at twice the substeps; keeping 0.98 of what the transfer
# smoothed away gives 0.91 and 0.83 (docs/MPM.md). At 1.0 a slumped pile kept moving at
# 2.7 m/s.
FLIP = 0.98
NEAR = 3            # [cells] how far outside a box container's walls its wall nodes reach
# pdata columns: mass [kg], rest volume [m^3], accumulated plastic shear strain, last
# equivalent stress over yield (HB with a yield stress; else 0)
MASS, VOL, PLASTIC, OVER = 0, 1, 2, 3
NOZZLE, NOZZLE_MASS = 2.0, 20.0    # [cells] of a nozzle's held material on the grid, weight
# release columns (streams): release time [s], outlet point (3), velocity (3)
TAU, OUT, VEL = 0, 1, 4


@ti.func
def _stencil(xp, origin, inv_dx, size):
    """Grid coordinates of a particle: (base node, fractional offset, B-spline weights (row
    a: node base + a along each axis)), clamped inside the grid; origin is the window's
    first node in whole cells."""
    X = xp * inv_dx - origin.cast(float)
    for a in ti.static(range(3)):
        X[a] = ti.min(ti.max(X[a], 1.0), size[a] - 2.0)
    base = ti.cast(ti.floor(X - 0.5), ti.i32)
    fx = X - ti.cast(base, float)
    w = ti.Matrix.rows([0.5 * (1.5 - fx) ** 2, 0.75 - (fx - 1.0) ** 2, 0.5 * (fx - 0.5) ** 2])
    return base, fx, w


@ti.func
def _grid_to_particle(grid: ti.template(), xp, vp, origin, inv_dx, size, dx, flip):
    """What the grid gives a point at xp of velocity vp: (the grid's velocity there, the
    APIC matrix C, the velocity it leaves with: the grid's, keeping `flip` of what the
    transfer smoothed away)."""
    base, fx, w = _stencil(xp, origin, inv_dx, size)
    new_v = ti.Vector([0.0, 0.0, 0.0])
    old_v = ti.Vector([0.0, 0.0, 0.0])
    new_C = ti.Matrix.zero(float, 3, 3)
    for a, b, c in ti.static(ti.ndrange(3, 3, 3)):
        off = ti.Vector([a, b, c])
        dpos = (off.cast(float) - fx) * dx
        weight = w[a, 0] * w[b, 1] * w[c, 2]
        gv = grid[base + off]
        vi = ti.Vector([gv[0], gv[1], gv[2]])
        new_v += weight * vi
        old_v += weight * ti.Vector([gv[4], gv[5], gv[6]])
        new_C += 4.0 * inv_dx * inv_dx * weight * vi.outer_product(dpos)
    return new_v, new_C, new_v + flip * (vp - old_v)


@ti.func
def _node(q, span):
    """The q-th node of a window spanning `span` nodes (row-major)."""
    return ti.Vector([q // (span[1] * span[2]), (q // span[2]) % span[1], q % span[2]])


@ti.func
def _clear_window(grid: ti.template(), span):
    """Zero the window's nodes (a top-level loop where the kernel calls it)."""
    for q in range(span[0] * span[1] * span[2]):
        grid[_node(q, span)] = ti.Vector.zero(float, 7)


@ti.func
def _released(release: ti.template(), k, t, streams: ti.template()):
    """Particle k is out by time t (a block's always are; a stream's from its turn)."""
    out = True
    if ti.static(streams):
        out = release[k, TAU] <= t
    return out


@ti.func
def _on_grid(release: ti.template(), k, t, dx, streams: ti.template()):
    """Particle k takes part in the transfer to the grid: released by time t, or within
    NOZZLE cells of its nozzle's outlet."""
    on = _released(release, k, t, streams)
    if ti.static(streams):
        if not on:
            speed = ti.Vector([release[k, VEL], release[k, VEL + 1],
                               release[k, VEL + 2]]).norm()
            on = (release[k, TAU] - t) * speed < NOZZLE * dx
    return on


@ti.func
def _kirchhoff(kind, row, F, J):
    """Kirchhoff stress of one particle from its material row and state (F or b_e, J)."""
    I = ti.Matrix.identity(float, 3)
    tau = ti.Matrix.zero(float, 3, 3)
    if kind == NEO_HOOKEAN:
        tau = row[1] * (F @ F.transpose() - I) + row[2] * ti.log(ti.max(J, 0.05)) * I
    else:
        dev = F - F.trace() / 3.0 * I
        tau = 0.5 * row[2] * (J * J - 1.0) * I + row[1] * dev
    return tau


@ti.func
def _stored_energy(kind, row, F, J):
    """The elastic energy density psi [J/m^3] (per rest volume) whose Kirchhoff stress is
    _kirchhoff's: Neo-Hookean mu/2 (tr(F^T F) - 3) - mu ln J + lambda/2 (ln J)^2 (Bonet &
    Wood, eq. 5.27); Herschel-Bulkley K/2 ((J^2 - 1)/2 - ln J) + G/2 (tr(b_e) - 3) (Yue et
    al. 2015, eq. 3): the elastic part, which the flow does not keep."""
    psi = 0.0
    lnj = ti.log(ti.max(J, 0.05))
    if kind == NEO_HOOKEAN:
        psi = 0.5 * row[1] * ((F.transpose() @ F).trace() - 3.0) - row[1] * lnj + \
            0.5 * row[2] * lnj * lnj
    else:
        psi = 0.5 * row[2] * (0.5 * (J * J - 1.0) - lnj) + 0.5 * row[1] * (F.trace() - 3.0)
    return psi


@ti.func
def _return_map(row, b, h):
    """Herschel-Bulkley return mapping of the trial b_e: (new b_e, plastic strain increment,
    equivalent stress over yield, 0 without a yield stress)."""
    I = ti.Matrix.identity(float, 3)
    G, tau_y, eta, n = row[1], row[3], row[4], row[5]
    tr = b.trace()
    dev = b - tr / 3.0 * I
    s_trial = G * dev.norm() / ti.sqrt(2.0)      # equivalent shear stress of the trial
    g_hat = G * tr / 3.0
    d_plastic, over = 0.0, 0.0
    if s_trial > tau_y and s_trial > 0:
        s = 0.0
        if ti.abs(n - 1.0) < 1e-6:      # Bingham: the flow rule is linear
            s = (s_trial + g_hat * h * tau_y / eta) / (1.0 + g_hat * h / eta)
        elif n < 1.0:
            # f(s) = s - s_trial + G^ h ((s - tau_y)/eta)^(1/n) is increasing and convex
            # above tau_y: Newton from s_trial (where f >= 0) falls to the root from above.
            s = s_trial
            for _ in range(12):
                rate = ((s - tau_y) / eta) ** (1.0 / n)
                slope = 1.0 + g_hat * h * rate / (n * ti.max(s - tau_y, 1e-12))
                s = ti.max(s - (s - s_trial + g_hat * h * rate) / slope, tau_y)
        else:                           # concave: bisection on [tau_y, s_trial]
            lo, hi = tau_y, s_trial
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                if mid - s_trial + g_hat * h * ((mid - tau_y) / eta) ** (1.0 / n) > 0:
                    hi = mid
                else:
                    lo = mid
            s = 0.5 * (lo + hi)
        b = tr / 3.0 * I + (s / s_trial) * dev
        # Back to det(b_e) = 1: with its trace kept and its deviator shrunk, b_e's volume
        # grew at every flow step, and G tr(b_e) / 3 (the flow rule's modulus) and the
        # stored energy G / 2 (tr(b_e) - 3) with it, though the stress had relaxed.
        b *= ti.pow(ti.max(b.determinant(), 1e-12), -1.0 / 3.0)
        d_plastic = (s_trial - s) / g_hat
        s_trial = s
    if tau_y > 0:       # the equivalent stress over the yield stress (at most 1 at rest)
        over = s_trial / tau_y
    return b, d_plastic, over


@ti.func
def _deform(k, f, row, F: ti.template(), J: ti.template()):
    """Carry particle k's state through the deformation f: F <- f F (Neo-Hookean), or the
    elastic trial b_e <- f b_e f^T made isochoric and J <- det(f) J (Herschel-Bulkley);
    returns the trial b_e (the caller returns it to the yield surface)."""
    b_trial = ti.Matrix.identity(float, 3)
    if ti.cast(row[0], ti.i32) == NEO_HOOKEAN:
        F[k] = f @ F[k]
        J[k] = F[k].determinant()
    else:
        det_f = f.determinant()
        J[k] *= det_f
        b_trial = ti.pow(ti.max(det_f, 1e-6), -2.0 / 3.0) * f @ F[k] @ f.transpose()
        F[k] = b_trial
    return b_trial


@kernel
def _mpm_substep(x: ti.types.ndarray(), x_prev: ti.types.ndarray(), v: ti.types.ndarray(),
                 step: ti.types.ndarray(), x_grid: ti.types.ndarray(),
                 x_start: ti.types.ndarray(), ids: ti.types.ndarray(), F: ti.types.ndarray(),
                 C: ti.types.ndarray(), J: ti.types.ndarray(), pdata: ti.types.ndarray(),
                 mat: ti.types.ndarray(), materials: ti.types.ndarray(),
                 release: ti.types.ndarray(), clock: ti.types.ndarray(),
                 grid: ti.types.ndarray(), window: ti.types.ndarray(),
                 shapes: ti.types.ndarray(), n_shapes: ti.i32,
                 h: float, dx: float, flip: float, gravity: ti.types.ndarray(),
                 work: ti.types.ndarray(), streams: ti.template(), serial: ti.template()):
    inv_dx = 1.0 / dx
    size = ti.Vector([grid.shape[0], grid.shape[1], grid.shape[2]])
    t_end = clock[0] + h
    clock[0] = t_end
    for a in ti.static(range(3)):
        window[a] = 1 << 30
        window[3 + a] = -(1 << 30)
    # Streams: particles not yet out ride in the nozzle at its speed; the last NOZZLE cells
    # of them take part in the transfer as a heavy, moving wall, so the material that left
    # hangs from the nozzle (without them each layer fell free of the next).
    if ti.static(streams):
        if ti.static(serial):
            ti.loop_config(serialize=True)
        for k in range(ids.shape[0]):
            i = ids[k]
            if release[k, TAU] > t_end:
                vel = ti.Vector([release[k, VEL], release[k, VEL + 1], release[k, VEL + 2]])
                out = ti.Vector([release[k, OUT], release[k, OUT + 1], release[k, OUT + 2]])
                x[i] = out + vel * (t_end - release[k, TAU])
                # the nozzle's work: it carries them at its speed against gravity
                work[0] -= pdata[k, MASS] * gravity[0].dot(x[i] - x_prev[i])
                x_grid[k] = x[i]
                x_start[k] = x_prev[i]
                v[i] = vel
                step[i] = x[i] - x_prev[i]
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for k in range(ids.shape[0]):       # the window: the cells the released particles reach
        if _on_grid(release, k, t_end, dx, streams):
            cell = ti.cast(ti.floor(x_prev[ids[k]] * inv_dx - 0.5), ti.i32)
            for a in ti.static(range(3)):
                ti.atomic_min(window[a], cell[a])
                ti.atomic_max(window[3 + a], cell[a])
    for a in ti.static(range(3)):       # origin one cell below; span to the stencil's end + 1
        window[3 + a] = ti.max(ti.min(window[3 + a] - window[a] + 5, size[a]), 0)
        window[a] -= 1
    o = ti.Vector([window[0], window[1], window[2]])
    span = ti.Vector([window[3], window[4], window[5]])
    _clear_window(grid, span)
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for k in range(ids.shape[0]):       # particle to grid
        if _on_grid(release, k, t_end, dx, streams):
            i = ids[k]
            xp = x_prev[i]
            base, fx, w = _stencil(xp, o, inv_dx, size)
            m = pdata[k, MASS]
            if ti.static(streams):
                if release[k, TAU] > t_end:     # the nozzle's wall: it holds its thread
                    m *= NOZZLE_MASS
            row = ti.Vector([materials[mat[k], c] for c in ti.static(range(ROW))])
            tau = _kirchhoff(ti.cast(row[0], ti.i32), row, F[k], J[k])
            affine = -h * pdata[k, VOL] * 4.0 * inv_dx * inv_dx * tau + m * C[k]
            for a, b, c in ti.static(ti.ndrange(3, 3, 3)):
                off = ti.Vector([a, b, c])
                dpos = (off.cast(float) - fx) * dx
                weight = w[a, 0] * w[b, 1] * w[c, 2]
                carried = weight * (m * v[i] + m * C[k] @ dpos)     # no forces: for FLIP
                mv = weight * (m * v[i] + affine @ dpos)
                grid[base + off] += ti.Vector([mv[0], mv[1], mv[2], weight * m, carried[0],
                                               carried[1], carried[2]])
    for q in range(span[0] * span[1] * span[2]):    # grid: momentum to velocity, walls
        I = _node(q, span)
        g = grid[I]
        if g[3] > 0:
            vel = ti.Vector([g[0], g[1], g[2]]) / g[3]
            xn = (o + I).cast(float) * dx
            for s in range(n_shapes):
                kind, a, b, sz, mu = collider_shape(shapes, s)
                ref = xn
                if kind == BOX:     # nodes behind a wall, near the box, are its wall's nodes
                    near = NEAR * dx
                    if (xn >= a - near).all() and (xn <= b + near).all():
                        ref = ti.min(ti.max(xn, a), b)
                normals, pens = collider_contacts(kind, a, b, sz, xn, ref, 0.25 * dx, False)
                for r in ti.static(range(3)):
                    if pens[r] > 0:
                        nrm = normals[r, :]
                        vn = vel.dot(nrm)
                        if vn < 0:
                            vt = vel - vn * nrm
                            lt = vt.norm()
                            vel = vt * ti.max(0.0, 1.0 + mu[1] * vn / ti.max(lt, 1e-20))
            grid[I] = ti.Vector([vel[0], vel[1], vel[2], g[3], g[4] / g[3], g[5] / g[3],
                                 g[6] / g[3]])
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for k in range(ids.shape[0]):       # grid to particle, then the material's update
        if _released(release, k, t_end, streams):
            i = ids[k]
            xp = x_prev[i]
            new_v, new_C, left = _grid_to_particle(grid, xp, v[i], o, inv_dx, size, dx, flip)
            v[i] = left
            x[i] = xp + h * new_v
            x_grid[k] = x[i]
            x_start[k] = xp
            step[i] = x[i] - xp
            C[k] = new_C
            row = ti.Vector([materials[mat[k], c] for c in ti.static(range(ROW))])
            b_trial = _deform(k, ti.Matrix.identity(float, 3) + h * new_C, row, F, J)
            if ti.cast(row[0], ti.i32) == HERSCHEL_BULKLEY:
                b, d_plastic, over = _return_map(row, b_trial, h)
                F[k] = b
                pdata[k, PLASTIC] += d_plastic
                pdata[k, OVER] = over
        elif ti.static(streams):
            if _on_grid(release, k, t_end, dx, streams):
                # A held point on the grid, weighing NOZZLE_MASS times its own mass there: it
                # would leave with v' (the transfer's velocity, as a released point's) and
                # the nozzle puts it back to its own speed, doing 1/2 M (v^2 - v'^2) of work:
                # what it gives the thread it holds, and what it takes back.
                i = ids[k]
                _v, _C, left = _grid_to_particle(grid, x_prev[i], v[i], o, inv_dx, size, dx,
                                                 flip)
                held = NOZZLE_MASS * pdata[k, MASS]
                work[0] += 0.5 * held * (v[i].dot(v[i]) - left.dot(left))


@kernel
def _share_corrections(x: ti.types.ndarray(), x_prev: ti.types.ndarray(),
                       x_grid: ti.types.ndarray(), x_start: ti.types.ndarray(),
                       ids: ti.types.ndarray(), F: ti.types.ndarray(), J: ti.types.ndarray(),
                       pdata: ti.types.ndarray(), mat: ti.types.ndarray(),
                       materials: ti.types.ndarray(), release: ti.types.ndarray(),
                       clock: ti.types.ndarray(), grid: ti.types.ndarray(),
                       window: ti.types.ndarray(), dx: float, also_prev: ti.template(),
                       streams: ti.template(), serial: ti.template()):
    """What the other groups moved the material points by since the last share, d = x -
    x_grid (contacts with cloth, rigid bodies, rods; the stabilization passes, which move
    x_prev too: `also_prev`), goes to the grid (mass-weighted, so its momentum is kept) and
    back: each point moves by the grid's d at its place instead of its own, and deforms by
    its gradient, F <- (I + grad d) F. Moved one by one, points of one cell passed through
    each other unresisted (a jelly resting on a layer of particles sank through itself,
    layer by layer, while every F stayed the identity): the grid cannot see a motion finer
    than its cells."""
    inv_dx = 1.0 / dx
    size = ti.Vector([grid.shape[0], grid.shape[1], grid.shape[2]])
    o = ti.Vector([window[0], window[1], window[2]])
    span = ti.Vector([window[3], window[4], window[5]])
    _clear_window(grid, span)
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for k in range(ids.shape[0]):       # mass-weighted displacements to the grid
        if _released(release, k, clock[0], streams):
            i = ids[k]
            base, fx, w = _stencil(x_start[k], o, inv_dx, size)     # where the transfer saw it
            m = pdata[k, MASS]
            d = x[i] - x_grid[k]
            for a, b, c in ti.static(ti.ndrange(3, 3, 3)):
                weight = w[a, 0] * w[b, 1] * w[c, 2] * m
                grid[base + ti.Vector([a, b, c])] += ti.Vector([weight * d[0], weight * d[1],
                                                                weight * d[2], weight, 0.0,
                                                                0.0, 0.0])
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for k in range(ids.shape[0]):       # back: the shared displacement and its gradient
        if _released(release, k, clock[0], streams):
            i = ids[k]
            base, fx, w = _stencil(x_start[k], o, inv_dx, size)
            grad = ti.Matrix.zero(float, 3, 3)
            shared = ti.Vector([0.0, 0.0, 0.0])
            for a, b, c in ti.static(ti.ndrange(3, 3, 3)):
                off = ti.Vector([a, b, c])
                g = grid[base + off]
                if g[3] > 0:
                    d = ti.Vector([g[0], g[1], g[2]]) / g[3]
                    weight = w[a, 0] * w[b, 1] * w[c, 2]
                    shared += weight * d
                    grad += 4.0 * inv_dx * inv_dx * weight * \
                        d.outer_product((off.cast(float) - fx) * dx)
            if ti.static(also_prev):
                x_prev[i] += shared - (x[i] - x_grid[k])
            x[i] = x_grid[k] + shared
            x_grid[k] = x[i]
            row = ti.Vector([materials[mat[k], c] for c in ti.static(range(ROW))])
            _deform(k, ti.Matrix.identity(float, 3) + grad, row, F, J)


@kernel
def _mpm_measures(x: ti.types.ndarray(), ids: ti.types.ndarray(), J: ti.types.ndarray(),
                  pdata: ti.types.ndarray(), release: ti.types.ndarray(),
                  clock: ti.types.ndarray(), grid: ti.types.ndarray(),
                  window: ti.types.ndarray(), dx: float, F: ti.types.ndarray(),
                  mat: ti.types.ndarray(), table: ti.types.ndarray(),
                  streams: ti.template(), out: ti.types.ndarray()):
    """out: released count, max |J - 1|, sum |J - 1|, sum plastic strain, max stress over
    yield, particles outside the grid, mass on the grid's window, stored elastic energy."""
    for c in range(8):
        out[c] = 0.0
    size = ti.Vector([grid.shape[0], grid.shape[1], grid.shape[2]])
    for k in range(ids.shape[0]):
        if _released(release, k, clock[0], streams):
            e = ti.abs(J[k] - 1.0)
            out[0] += 1.0
            ti.atomic_max(out[1], e)
            out[2] += e
            out[3] += pdata[k, PLASTIC]
            ti.atomic_max(out[4], pdata[k, OVER])
            row = ti.Vector([table[mat[k], c] for c in ti.static(range(ROW))])
            out[7] += pdata[k, VOL] * _stored_energy(ti.cast(row[0], ti.i32), row, F[k],
                                                     J[k])
            X = x[ids[k]] / dx - ti.Vector([window[0], window[1], window[2]]).cast(float)
            if X.min() < 1.0 or X[0] > size[0] - 2.0 or X[1] > size[1] - 2.0 or \
                    X[2] > size[2] - 2.0:
                out[5] += 1.0
    for I in ti.grouped(ti.ndrange(window[3], window[4], window[5])):
        out[6] += grid[I][3]


class MaterialPoints(Constraint):
    """Every MPM particle of a scene (Scene.add_mpm_block / add_mpm_stream), one grid of
    spacing dx = 2 particle spacings (8 particles per cell at rest)."""

    name = "mpm"
    captured = True

    def __init__(self, spacing):
        self.spacing = float(spacing)
        self.dx = 2.0 * self.spacing
        self.materials = []         # Material objects, by index
        self.blocks = []            # dict(start, count, material, density, release)
        self.travel_limit = 0.5 * self.dx
        self.flip = FLIP

    # ---------------------------------------------------------------- building
    def material_index(self, material):
        for k, m in enumerate(self.materials):
            if m is material:
                return k
        self.materials.append(material)
        return len(self.materials) - 1

    def add(self, start, count, material, density, release=None, spin=(0.0, 0.0, 0.0)):
        """spin [rad/s]: the block's initial angular velocity, so its particles start with
        the affine velocity C = [spin]x of that rotation (APIC carries it)."""
        self.blocks.append(dict(start=start, count=count, material=self.material_index(material),
                                density=float(density), release=release,
                                spin=np.asarray(spin, dtype=float)))

    @property
    def max_step(self):
        """[s] the longest stable explicit step: CFL dx / (fastest elastic wave)."""
        c = max(self.materials[b["material"]].wave_speed(b["density"]) for b in self.blocks)
        return CFL * self.dx / c

    @property
    def count(self):
        return sum(b["count"] for b in self.blocks)

    # ---------------------------------------------------------------- world
    def attach(self, world):
        real, npr = runtime.real(), runtime.np_real()
        n = self.count
        self.serial = runtime.serial(n)
        self.streams = any(b["release"] is not None for b in self.blocks)
        ids = np.concatenate([np.arange(b["start"], b["start"] + b["count"])
                              for b in self.blocks]).astype(np.int32)
        mass = np.concatenate([np.full(b["count"], b["density"] * self.spacing ** 3)
                               for b in self.blocks])
        pdata = np.zeros((n, 4))
        pdata[:, MASS], pdata[:, VOL] = mass, self.spacing ** 3
        mat = np.concatenate([np.full(b["count"], b["material"]) for b in self.blocks])
        self.ids = ti.ndarray(ti.i32, n)
        self.ids.from_numpy(ids)
        self.mat = ti.ndarray(ti.i32, n)
        self.mat.from_numpy(mat.astype(np.int32))
        self._pdata0 = pdata.astype(npr)
        self.pdata = ti.ndarray(real, (n, 4))
        self.F = ti.Matrix.ndarray(3, 3, real, n)
        self.C = ti.Matrix.ndarray(3, 3, real, n)
        self.J = ti.ndarray(real, n)
        self.x_grid = ti.Vector.ndarray(3, real, n)     # where the grid (or the last share)
        self.x_start = ti.Vector.ndarray(3, real, n)    # put them; where the substep began
        # Contacts move material points; without them (colliders act on the grid) no share.
        self.moved_by_others = any(g.name == "contacts" for g in world.groups)
        self.table = ti.ndarray(real, (len(self.materials), ROW))
        self.table.from_numpy(np.array([m.row() for m in self.materials], dtype=npr))
        rel = np.zeros((n if self.streams else 1, 7))
        if self.streams:
            rel[:, TAU] = -1.0
            k = 0
            for b in self.blocks:
                if b["release"] is not None:
                    rel[k:k + b["count"]] = b["release"]
                k += b["count"]
        self.release = ti.ndarray(real, rel.shape)
        self.release.from_numpy(rel.astype(npr))
        self.clock = ti.ndarray(real, 1)
        # The grid: a window that follows the material, as large as the scene's bounds padded
        # by the material's own extent (room to spread).
        x = world.particles.positions()[ids]
        extent = x.max(axis=0) - x.min(axis=0)
        lo, hi = world.bounds
        pad = max(float(extent.max()), 8 * self.dx) + 4 * self.dx
        self.grid_shape = tuple(int(c) for c in np.ceil((hi - lo + 2 * pad) / self.dx) + 1)
        # per node: momentum then velocity (3), mass, the carried velocity (3, for FLIP)
        self.grid = ti.Vector.ndarray(7, real, self.grid_shape)
        self.window = ti.ndarray(ti.i32, 6)         # first node (cells), span (nodes)
        self.shapes = packed_shapes(world.colliders)
        self.n_shapes = len(world.colliders)
        self._measures = ti.ndarray(real, 8)
        self.work_done = ti.ndarray(real, 1)        # [J] the streams' nozzles, since frame 0
        self.reset(world)

    def reset(self, world):
        n = self.count
        eye = np.broadcast_to(np.eye(3, dtype=runtime.np_real()), (n, 3, 3)).copy()
        self.F.from_numpy(eye)
        C = np.zeros_like(eye)
        k = 0
        for b in self.blocks:
            wx, wy, wz = b["spin"]
            C[k:k + b["count"]] = [[0.0, -wz, wy], [wz, 0.0, -wx], [-wy, wx, 0.0]]
            k += b["count"]
        self.C.from_numpy(C)
        self.J.from_numpy(np.ones(n, dtype=runtime.np_real()))
        self.pdata.from_numpy(self._pdata0)
        self.clock.fill(0)
        self.work_done.fill(0)
        self.grid.fill(0)
        self.window.from_numpy(np.zeros(6, dtype=np.int32))

    def begin_substep(self, world, h):
        ps = world.particles
        _mpm_substep(ps.x, ps.x_prev, ps.v, ps.step, self.x_grid, self.x_start, self.ids,
                     self.F, self.C, self.J, self.pdata, self.mat, self.table, self.release,
                     self.clock, self.grid, self.window, self.shapes, self.n_shapes, h,
                     self.dx, self.flip, world.gravity_vec, self.work_done, self.streams,
                     self.serial)

    def _share(self, world, also_prev):
        if self.moved_by_others:
            ps = world.particles
            _share_corrections(ps.x, ps.x_prev, self.x_grid, self.x_start, self.ids, self.F,
                               self.J, self.pdata, self.mat, self.table, self.release,
                               self.clock, self.grid, self.window, self.dx, also_prev,
                               self.streams, self.serial)

    def after_stabilize(self, world, h):
        self._share(world, True)

    def project(self, world, h):
        self._share(world, False)

    # ---------------------------------------------------------------- reading
    def measures(self, world):
        _mpm_measures(world.particles.x, self.ids, self.J, self.pdata, self.release,
                      self.clock, self.grid, self.window, self.dx, self.F, self.mat,
                      self.table, self.streams, self._measures)
        return self._measures.to_numpy()

    def time(self):
        """[s] the phase's own clock (the end of the last substep)."""
        return float(self.clock.to_numpy()[0])

    def residual(self, world):
        m = self.measures(world)
        n = max(m[0], 1.0)
        out = {"volume_error_max": float(m[1]), "volume_error_mean": float(m[2] / n),
               "plastic_strain_mean": float(m[3] / n), "outside": int(m[5]),
               "elastic_energy": float(m[7])}
        if any(mat.kind == HERSCHEL_BULKLEY and mat.yield_stress > 0
               for mat in self.materials):
            out["stress_over_yield_max"] = float(m[4])
        return out

    def work(self, world):
        """[J] what the streams' nozzles did since frame 0 (they carry the material they
        hold at their speed against gravity, and put the held points on the grid back to it
        every substep: _mpm_substep); blocks get no work from outside."""
        return float(self.work_done.to_numpy()[0]) if self.streams else 0.0

    def grid_mass(self, world):
        """[kg] the mass on the grid after the last substep's transfers (a stream's held
        material near its nozzle counts NOZZLE_MASS times: it is the nozzle's wall)."""
        return float(self.measures(world)[6])

    def volumes(self):
        """(n,) [m^3] each MPM particle's current volume J V0."""
        return self.J.to_numpy() * self._pdata0[:, VOL]
