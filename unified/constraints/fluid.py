"""Position-based fluids (Macklin & Mueller 2013), with the coupling of Macklin et al. 2014.

All fluid particles of a scene (phase flag FLUID, inv_mass > 0) form one group; it reads the
shared NeighborGrid (radius = kernel radius h) and builds no grid of its own.

Density constraint per fluid particle i, in normalised form (V = m / rho0 is the volume of a
particle, chosen at build so that the rest lattice of spacing d has density exactly rho0):
    C_i = rho_i / rho0 - 1 = V sum_j s_j W_poly6(x_i - x_j, h) - 1,
s_j = 1 for fluid neighbours, `solid_weight` for solid ones (sec. 7.1 of the 2014 paper: solids
count in the density, so fluid neither sticks to nor leaks through them). The constraint moves
solid neighbours too, each by its inverse mass relative to a fluid particle's (w_j / w_fluid
in the denominator and in dx_j = (w_j / w_fluid) s_j sum_i lambda_i grad_j C_i): the fluid's
pressure acts on solids, so the coupling is two-way and buoyancy follows the mass ratio (a
rigid particle's body hardly gives, so its w_j is left out of the denominator). The
constraint is unilateral (C_i = max(C_i, 0)): it only pushes particles apart, and cohesion
is added explicitly, so the free surface does not clump. With the spiky kernel gradient grad W:
    lambda_i = -C_i / (sum_k |grad_k C_i|^2 + eps),
(grad_k C_i is taken with the spiky kernel, as in the paper: it is the exact gradient of the
same sum with the spiky kernel in place of poly6, and does not vanish as particles meet),
    dx_i = V sum_j (lambda_i + lambda_j + s_corr_ij) grad W_ij   (fluid j; solid j: s_j lambda_i),
    s_corr_ij = -k (W(r_ij) / W(dq h))^n  (artificial pressure against the tensile instability).
eps is `relaxation` times the denominator of the rest lattice, and s_corr is divided by that
denominator (the paper's values assume h ~ 1), so both mean the same at every scale. s_corr
is a displacement added at every pass, so it is also scaled with the step (scorr_scale:
(h / h_ref)^2 x 4 / iterations, at most 1) to be the same artificial pressure at every step:
unscaled, a still tank stood 32% below its rest density at 32 substeps. A central pair
push, it has a pair potential, which the stats count as the fluid's elastic_energy
(FluidDensity.scorr_energy): left out, the energy it gave back was energy from nowhere.
The stats' density errors are two-way, over interior particles (FluidDensity.density_report):
an expanded fluid is not reported as exact.

Walls count in the density too (the boundary of Akinci et al. 2012, as a continued lattice):
a particle within h of a collider adds the density of the rest lattice continued beyond the
wall (wall_table, by its distance to it) and its gradient, and the wall pushes back by
lambda_i; without them fluid at walls packed closer and a still tank stood 0.9 of its
height. Two perpendicular walls each add their half-space, so the quarter beyond both is
taken off once (corner_table): counted twice, it pushed the fluid along a box's edges and
walls, and a block at rest in a closed box gained 1.8 J in its first frame at 24
substeps. Rigid particles take the fluid's pressure as momentum (ParticleSet.push, summed by
their body as impulses, not fitted as targets): moved as targets by the particle contacts,
a box floated as if it weighed only its touched particles (a 500 kg/m^3 box 0.04
submerged). A drop or a stream's thin front has too few neighbours for the density to
push it, so the fluid also meets rigid particles through contacts of its own, at the
particle contacts' distance 2r (_rigid_contact): the fluid particle takes the whole
overlap (averaged over the rigid particles it overlaps; a body outweighs a particle of
water) and the rigid particle the opposite momentum, in push. With the density alone a
drop sank into a box, and one was shot out of it at 12 m/s. Part of the pressure is
carried from substep to substep (WARM_START), so deep water needs less compression to
stand.

At the velocity level (end_substep), from the velocities v = (x - x_prev) / h:
  XSPH viscosity   v_i += c V sum_j (v_j - v_i) W_ij
  vorticity        omega_i = V sum_j (v_i - v_j) x grad W_ij, N = grad|omega| / |grad|omega||,
                   a_i = epsilon (N x omega_i)
  cohesion and surface tension (Akinci, Akinci & Teschner 2013), K_ij = 2 / (rho_i + rho_j):
                   a_i = -sum_j K_ij [cohesion rho0 V C(r_ij) r_ij/|r_ij| + tension (n_i - n_j)],
                   n_i = -h V sum_j grad W_ij / rho_j (outward surface normal), C the Akinci
                   spline (attracts for r > h/2, repels closer).
"""
import math

import numpy as np
import taichi as ti

from .. import runtime
from ..launch import kernel
from ..particles import FLUID, RIGID, jacobi_apply
from .base import Constraint
from .colliders import collider_contacts, collider_shape, packed_shapes

H_REF, ITERATIONS_REF = 1.0 / 240.0, 4     # the step at which s_corr's k is given (scorr_scale)
# Layout of the packed parameter array (one launch argument instead of a dozen).
(P_H, P_POLY, P_SPIKY, P_EPS, P_SOLID, P_SCORR_K, P_SCORR_N, P_SCORR_W, P_XSPH, P_VORT,
 P_COHESION, P_TENSION, P_AKINCI, P_MASS, P_WALLS, P_REACH, P_COUNT) = range(17)
# The fraction of the last substep's pressure (its summed lambdas) applied again at the next
# substep's first pass, at the reference step H_REF and longer (warm_start scales it down
# for shorter steps). A still 30-layer tank at the defaults: 0 -> 11% compression at the
# floor, 0.5 -> 6.6%, 0.65 -> single particles thrown out (28% expanded), 1 -> the tank
# blew apart (the pressure that pushed particles apart is in their velocity already).
WARM_START = 0.5
WARM_MIN = 0.05
WALL_SAMPLES = 64       # rows of the wall-density table over distances 0..h


def scorr_potential(prm, samples=1024):
    """psi(r) for r = 0 .. h in `samples` steps: the integral from r to h of
    (W(s) / W(dq))^n |W_spiky'(s)| (V folded in, as in prm), the radial potential of s_corr's
    push per unit of k' (FluidDensity.scorr_energy)."""
    h, n = prm[P_H], prm[P_SCORR_N]
    s = np.linspace(0.0, h, 16 * samples + 1)
    f = (prm[P_SCORR_W] * prm[P_POLY] * (h * h - s * s) ** 3) ** n * abs(prm[P_SPIKY]) * \
        (h - s) ** 2
    tail = np.concatenate([np.cumsum(((f[1:] + f[:-1]) / 2 * np.diff(s))[::-1])[::-1], [0.0]])
    return tail[::16]


def poly6_np(r, h):
    r = np.asarray(r, dtype=float)
    return np.where(r < h, 315.0 / (64.0 * math.pi * h ** 9) * (h * h - r * r) ** 3, 0.0)


def spiky_grad_np(d, h):
    r = np.linalg.norm(d, axis=-1, keepdims=True)
    safe = np.where(r > 0, r, 1.0)      # r = 0 (the particle itself) has no gradient
    coef = np.where((r > 0) & (r < h), -45.0 / (math.pi * h ** 6) * (h - r) ** 2 / safe, 0.0)
    return coef * d


def rest_lattice(spacing, h):
    """Offsets of a cubic lattice of `spacing` within h of a particle (itself included)."""
    k = int(math.ceil(h / spacing))
    ax = np.arange(-k, k + 1) * spacing
    pts = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), axis=-1).reshape(-1, 3)
    return pts[np.linalg.norm(pts, axis=1) < h]


def wall_table(spacing, h, volume, samples=WALL_SAMPLES, shifts=4):
    """(samples + 1, 2 + 3 (samples + 1)): the flat wall's columns (flat_wall_table), then
    for each second distance the corner's three (corner_table), packed in one array that
    the kernels take as they took the flat one."""
    flat = flat_wall_table(spacing, h, volume, samples, shifts)
    corner = corner_table(spacing, h, volume, samples, shifts)
    return np.concatenate([flat, corner.reshape(samples + 1, -1)], axis=1)


def corner_table(spacing, h, volume, samples=WALL_SAMPLES, shifts=4):
    """(samples + 1, samples + 1, 3): for a particle at distances s = i h / samples and
    t = j h / samples from two perpendicular walls, the density V sum W_poly6 of the rest
    lattice continued beyond both (the quarter space that each wall's flat table counts, so
    twice in all), and its gradient along the first wall's normal and along the second's
    (spiky, as the flat table's). Averaged over `shifts` offsets of the lattice along the
    edge."""
    k = int(math.ceil(h / spacing))
    layers = spacing / 2 + np.arange(k + 1) * spacing
    dist = np.linspace(0.0, h, samples + 1)
    along = (np.arange(-k - 1, k + 2)[:, None] + np.arange(shifts)[None] / shifts).ravel() * \
        spacing
    a = -(dist[:, None, None, None, None] + layers[None, None, :, None, None])
    b = -(dist[None, :, None, None, None] + layers[None, None, None, :, None])
    pts = np.stack(np.broadcast_arrays(a, b, along[None, None, None, None, :]), axis=-1)
    rho = volume * poly6_np(np.linalg.norm(pts, axis=-1), h).sum(axis=(2, 3, 4))
    grad = volume * spiky_grad_np(-pts, h).sum(axis=(2, 3, 4))
    return np.concatenate([rho[..., None], grad[..., :2]], axis=-1) / shifts


def flat_wall_table(spacing, h, volume, samples=WALL_SAMPLES, shifts=4):
    """(samples + 1, 2): for a particle at distance s = k h / samples from a flat wall, the
    density V sum W_poly6 of the rest lattice continued beyond the wall (its first layer
    spacing / 2 behind the wall, where a particle touching the wall sees its mirror image),
    and that density's gradient along the wall's normal, with the spiky kernel as for
    particles (negative: it grows towards the wall). Averaged over `shifts`^2 offsets of the
    lattice along the wall. A particle resting on a wall thus has the rest density, not the
    half of it that made fluid at walls pack closer (a still tank stood 0.9 of its height)."""
    k = int(math.ceil(h / spacing))
    ij = np.arange(-k - 1, k + 2) * spacing
    layers = spacing / 2 + np.arange(k + 1) * spacing
    table = np.zeros((samples + 1, 2))
    for row, dist in enumerate(np.linspace(0.0, h, samples + 1)):
        for u in np.arange(shifts) / shifts * spacing:
            for v in np.arange(shifts) / shifts * spacing:
                a, b, y = np.meshgrid(ij + u, ij + v, -(dist + layers), indexing="ij")
                pts = np.stack([a, y, b], axis=-1).reshape(-1, 3)    # wall normal: +y
                table[row, 0] += volume * poly6_np(np.linalg.norm(pts, axis=1), h).sum()
                table[row, 1] += volume * spiky_grad_np(-pts, h)[:, 1].sum()
    return table / shifts ** 2


@ti.func
def _active_fluid(phase, w):
    return (phase & FLUID) != 0 and w > 0


@ti.func
def _poly6(r2, prm: ti.template()):
    """V W_poly6 (V folded in at build)."""
    h = prm[P_H]
    w = 0.0
    if r2 < h * h:
        q = h * h - r2
        w = prm[P_POLY] * q * q * q
    return w


@ti.func
def _spiky(d, r, prm: ti.template()):
    """V grad_i W_spiky(x_i - x_j); it points from i towards j."""
    h = prm[P_H]
    g = ti.Vector([0.0, 0.0, 0.0])
    if r > 0 and r < h:
        g = prm[P_SPIKY] * (h - r) * (h - r) / r * d
    return g


@ti.func
def _neighbor_kind(phase_j, w_j):
    """1 = active fluid, 2 = solid, 0 = ignore (a parked emitter particle)."""
    kind = 0
    if (phase_j & FLUID) == 0:
        kind = 2
    elif w_j > 0:
        kind = 1
    return kind


@ti.func
def _corner(wall: ti.template(), n1, pen1, n2, pen2, h):
    """The density and gradient of the quarter space beyond two walls (normals n1, n2,
    penetrations of h pen1, pen2), which their flat tables both count: zero unless the
    walls are perpendicular (a box's edge, two planes at right angles)."""
    rho = 0.0
    grad = ti.Vector([0.0, 0.0, 0.0])
    if ti.abs(n1.dot(n2)) < 0.1:
        u1 = ti.min(ti.max(1.0 - pen1 / h, 0.0), 1.0) * WALL_SAMPLES
        u2 = ti.min(ti.max(1.0 - pen2 / h, 0.0), 1.0) * WALL_SAMPLES
        k1 = ti.min(ti.cast(u1, ti.i32), WALL_SAMPLES - 1)
        k2 = ti.min(ti.cast(u2, ti.i32), WALL_SAMPLES - 1)
        f1, f2 = u1 - k1, u2 - k2
        q = ti.Vector([0.0, 0.0, 0.0])
        for c in ti.static(range(3)):       # bilinear in the two distances
            q[c] = (1 - f1) * (1 - f2) * wall[k1, 2 + 3 * k2 + c] + \
                f1 * (1 - f2) * wall[k1 + 1, 2 + 3 * k2 + c] + \
                (1 - f1) * f2 * wall[k1, 2 + 3 * (k2 + 1) + c] + \
                f1 * f2 * wall[k1 + 1, 2 + 3 * (k2 + 1) + c]
        rho = q[0]
        grad = q[1] * n1 + q[2] * n2
    return rho, grad


@ti.func
def _walls(sh: ti.template(), wall: ti.template(), prm: ti.template(), p):
    """The density and its gradient that the colliders' walls within h add to a particle
    at p: the rest lattice continued beyond each wall (WallDensity's table, by the
    distance to the wall; the walls do not move, so they add to grad_i C_i only), less
    the quarter space beyond each pair of perpendicular walls, which both count (a corner
    of three counts its eighth not at all: a few particles at a box's corners)."""
    h = prm[P_H]
    rho = 0.0
    grad = ti.Vector([0.0, 0.0, 0.0])
    count = ti.cast(prm[P_WALLS], ti.i32)
    for c in range(count):
        kind, a, b, s, _mat = collider_shape(sh, c)
        normals, pens = collider_contacts(kind, a, b, s, p, p, h, False)
        for m in ti.static(range(3)):
            if pens[m] > 0:
                u = ti.min(ti.max(1.0 - pens[m] / h, 0.0), 1.0) * WALL_SAMPLES
                k = ti.min(ti.cast(u, ti.i32), WALL_SAMPLES - 1)
                f = u - k
                rho += prm[P_SOLID] * ((1 - f) * wall[k, 0] + f * wall[k + 1, 0])
                grad += prm[P_SOLID] * ((1 - f) * wall[k, 1] + f * wall[k + 1, 1]) * \
                    normals[m, :]
                for m2 in ti.static(range(3)):      # pairs within this collider
                    if ti.static(m2 > m):
                        if pens[m2] > 0:
                            r2, g2 = _corner(wall, normals[m, :], pens[m], normals[m2, :],
                                             pens[m2], h)
                            rho -= prm[P_SOLID] * r2
                            grad -= prm[P_SOLID] * g2
                for c2 in range(c + 1, count):      # and with the later colliders
                    kind2, a2, b2, s2, _mat2 = collider_shape(sh, c2)
                    normals2, pens2 = collider_contacts(kind2, a2, b2, s2, p, p, h, False)
                    for m2 in ti.static(range(3)):
                        if pens2[m2] > 0:
                            r2, g2 = _corner(wall, normals[m, :], pens[m], normals2[m2, :],
                                             pens2[m2], h)
                            rho -= prm[P_SOLID] * r2
                            grad -= prm[P_SOLID] * g2
    return rho, grad


@ti.func
def _density_sums(x: ti.template(), phase: ti.template(), inv_mass: ti.template(),
                  nbr: ti.template(), nbr_count: ti.template(), prm: ti.template(),
                  sh: ti.template(), wall: ti.template(), i):
    """rho_i / rho0, grad_i C_i, sum_j |grad_j C_i|^2 and the neighbour count within h."""
    p = x[i]
    rho, grad_i = _walls(sh, wall, prm, p)
    rho += _poly6(0.0, prm)
    sum2 = 0.0
    count = 0
    h2 = prm[P_H] * prm[P_H]
    for k in range(nbr_count[i]):
        j = nbr[i, k]
        kind = _neighbor_kind(phase[j], inv_mass[j])
        if kind != 0:
            d = p - x[j]
            r2 = d.norm_sqr()
            if r2 < h2:
                r = ti.sqrt(r2)
                s = 1.0 if kind == 1 else prm[P_SOLID]
                rho += s * _poly6(r2, prm)
                g = _spiky(d, r, prm)
                grad_i += s * g
                if kind == 1:
                    sum2 += g.norm_sqr()
                elif (phase[j] & RIGID) == 0:
                    # a solid moves too, by its mass relative to a fluid particle's (a rigid
                    # particle's body, far heavier than a particle of water, hardly gives)
                    sum2 += inv_mass[j] * prm[P_MASS] * s * s * g.norm_sqr()
                count += 1
    return rho, grad_i, sum2, count


@ti.func
def _lambda_loop(x: ti.template(), phase: ti.template(), inv_mass: ti.template(),
                 nbr: ti.template(), nbr_count: ti.template(), prm: ti.template(),
                 sh: ti.template(), wall: ti.template(), rho: ti.template(), lam: ti.template(),
                 dlam: ti.template(), fresh: ti.template(), serial: ti.template()):
    """lambda_i of the unilateral constraint, dlam = -max(C_i, 0) / (sum |grad C_i|^2 + eps),
    summed into lam for the next substep's warm start. `fresh`: lam = that lambda alone
    (for tests)."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        if _active_fluid(phase[i], inv_mass[i]):
            r, grad_i, sum2, _n = _density_sums(x, phase, inv_mass, nbr, nbr_count, prm, sh,
                                                wall, i)
            rho[i] = r
            step = -(r - 1.0) / (sum2 + grad_i.norm_sqr() + prm[P_EPS])
            if ti.static(fresh):
                lam[i] = ti.min(step, 0.0)
            else:
                dlam[i] = ti.min(step, 0.0)
                lam[i] += dlam[i]


@ti.func
def _rigid_contact(i, j, x: ti.template(), x_prev: ti.template(), prm: ti.template(), dep_step):
    """Fluid particle i against rigid particle j: (pen, n), how far i is to move along n
    (from j to i) to stand P_REACH off j: the overlap that arose in this substep in full, and
    older overlap (in x_prev) at most dep_step, as the particle contacts do."""
    d = x[i] - x[j]
    r = d.norm()
    target = ti.min(prm[P_REACH], (x_prev[i] - x_prev[j]).norm() + dep_step)
    pen = ti.max(target - r, 0.0)
    n = ti.Vector([0.0, 0.0, 0.0])
    if r > 1e-9 * prm[P_REACH]:
        n = d / r
    return pen, n


@ti.func
def _rigid_contact_count(i, x: ti.template(), x_prev: ti.template(), phase: ti.template(),
                         nbr: ti.template(), nbr_count: ti.template(), prm: ti.template(),
                         dep_step):
    """How many rigid particles fluid particle i overlaps in this pass (as its own loop in
    _correction_loop counts them)."""
    c = 0
    for k in range(nbr_count[i]):
        j = nbr[i, k]
        if (phase[j] & RIGID) != 0:
            pen, _n = _rigid_contact(i, j, x, x_prev, prm, dep_step)
            if pen > 0:
                c += 1
    return c


@ti.func
def _correction_loop(x: ti.template(), x_prev: ti.template(), phase: ti.template(),
                     inv_mass: ti.template(), nbr: ti.template(), nbr_count: ti.template(),
                     prm: ti.template(), sh: ti.template(), wall: ti.template(),
                     lam: ti.template(), dx: ti.template(), dn: ti.template(),
                     push: ti.template(), scorr_scale, omega, dep_step, rigid: ti.template(),
                     serial: ti.template()):
    """The pressure's corrections (dx, averaged by dn; a rigid particle's in push), and with
    `rigid` the contacts of fluid and rigid particles (module docstring): the fluid particle
    takes the whole overlap, averaged over the rigid particles it overlaps, and the rigid
    particle the opposite momentum."""
    h2 = prm[P_H] * prm[P_H]
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        w = inv_mass[i]
        if w > 0:
            fluid_i = (phase[i] & FLUID) != 0
            rigid_i = (phase[i] & RIGID) != 0
            p = x[i]
            li = lam[i]
            acc = ti.Vector([0.0, 0.0, 0.0])
            contact = ti.Vector([0.0, 0.0, 0.0])
            contacts = 0
            if fluid_i:         # the walls push back by the same lambda
                _rho_w, grad_w = _walls(sh, wall, prm, p)
                acc += li * grad_w
            touched = False
            for k in range(nbr_count[i]):
                j = nbr[i, k]
                kind = _neighbor_kind(phase[j], inv_mass[j])
                if kind != 0:
                    d = p - x[j]
                    r2 = d.norm_sqr()
                    if ti.static(rigid):
                        if fluid_i and (phase[j] & RIGID) != 0:
                            pen, n = _rigid_contact(i, j, x, x_prev, prm, dep_step)
                            if pen > 0:
                                contact += pen * n
                                contacts += 1
                        elif rigid_i and kind == 1:
                            pen, n = _rigid_contact(j, i, x, x_prev, prm, dep_step)
                            if pen > 0:     # the momentum j takes, the other way
                                c = _rigid_contact_count(j, x, x_prev, phase, nbr, nbr_count,
                                                         prm, dep_step)
                                acc -= w / inv_mass[j] * pen / ti.max(c, 1) * n
                    if r2 < h2:
                        g = _spiky(d, ti.sqrt(r2), prm)
                        if fluid_i and kind == 1:
                            scorr = 0.0
                            if prm[P_SCORR_K] > 0:
                                q = _poly6(r2, prm) * prm[P_SCORR_W]
                                if prm[P_SCORR_N] == 4:     # the default: pow is slow
                                    q *= q
                                    q *= q
                                else:
                                    q = ti.pow(q, prm[P_SCORR_N])
                                scorr = -prm[P_SCORR_K] * scorr_scale * q
                            acc += (li + lam[j] + scorr) * g
                        elif fluid_i:
                            acc += prm[P_SOLID] * li * g
                        elif kind == 1:
                            # A solid particle: pushed by each fluid neighbour's pressure
                            # (grad_j C_i), scaled by its mass relative to the fluid's.
                            acc += w * prm[P_MASS] * prm[P_SOLID] * lam[j] * g
                            touched = True
            if contacts > 0:
                acc += contact / contacts
            if rigid_i:
                # momentum for its body to sum (ShapeMatching), over-relaxed as the fluid's
                # own share is in the Jacobi apply: the pair's momenta stay equal and opposite
                push[i] += omega * acc
            elif fluid_i or touched:
                dx[i] += acc
                dn[i] += 1.0


@kernel
def _lambdas(x: ti.types.ndarray(), phase: ti.types.ndarray(), inv_mass: ti.types.ndarray(),
             nbr: ti.types.ndarray(), nbr_count: ti.types.ndarray(), prm: ti.types.ndarray(),
             sh: ti.types.ndarray(), wall: ti.types.ndarray(), rho: ti.types.ndarray(),
             lam: ti.types.ndarray(), serial: ti.template()):
    _lambda_loop(x, phase, inv_mass, nbr, nbr_count, prm, sh, wall, rho, lam, lam, True,
                 serial)


@kernel
def _density_pass(x: ti.types.ndarray(), phase: ti.types.ndarray(),
                  inv_mass: ti.types.ndarray(), nbr: ti.types.ndarray(),
                  nbr_count: ti.types.ndarray(), prm: ti.types.ndarray(),
                  sh: ti.types.ndarray(), wall: ti.types.ndarray(), x_prev: ti.types.ndarray(),
                  rho: ti.types.ndarray(), lam: ti.types.ndarray(), dlam: ti.types.ndarray(),
                  dx: ti.types.ndarray(), dn: ti.types.ndarray(), push: ti.types.ndarray(),
                  omega: float, scorr_scale: float, warm_start: float, dep_step: float,
                  first: ti.template(), warm: ti.template(), rigid: ti.template(),
                  serial: ti.template(), serial_apply: ti.template()):
    """One density iteration in one launch (a kernel's top-level loops run one after the
    other): with `first` (the substep's first), the last substep's summed pressure times
    warm_start starts this one's sum, and with `warm` it is applied again; then every
    lambda, every correction and the Jacobi apply. `rigid`: the scene has rigid bodies,
    whose particles the fluid meets through contacts too (dep_step, _rigid_contact)."""
    if ti.static(first):
        for i in range(x.shape[0]):
            lam[i] *= warm_start
    if ti.static(warm):
        _correction_loop(x, x_prev, phase, inv_mass, nbr, nbr_count, prm, sh, wall, lam, dx,
                         dn, push, 0.0, omega, dep_step, rigid, serial)
        jacobi_apply(x, x, dx, dn, omega, False, serial_apply)
    _lambda_loop(x, phase, inv_mass, nbr, nbr_count, prm, sh, wall, rho, lam, dlam, False,
                 serial)
    _correction_loop(x, x_prev, phase, inv_mass, nbr, nbr_count, prm, sh, wall, dlam, dx, dn,
                     push, scorr_scale, omega, dep_step, rigid, serial)
    jacobi_apply(x, x, dx, dn, omega, False, serial_apply)


@kernel
def _velocity_fields(x: ti.types.ndarray(), v: ti.types.ndarray(), phase: ti.types.ndarray(),
                     inv_mass: ti.types.ndarray(), nbr: ti.types.ndarray(),
                     nbr_count: ti.types.ndarray(), prm: ti.types.ndarray(),
                     rho: ti.types.ndarray(), omega: ti.types.ndarray(),
                     normal: ti.types.ndarray(), v_new: ti.types.ndarray(),
                     serial: ti.template()):
    h2 = prm[P_H] * prm[P_H]
    tension = prm[P_TENSION] > 0          # the surface normal only serves surface tension
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        if _active_fluid(phase[i], inv_mass[i]):
            p, vi = x[i], v[i]
            om = ti.Vector([0.0, 0.0, 0.0])
            nrm = ti.Vector([0.0, 0.0, 0.0])
            visc = ti.Vector([0.0, 0.0, 0.0])
            for k in range(nbr_count[i]):
                j = nbr[i, k]
                if _neighbor_kind(phase[j], inv_mass[j]) == 1:
                    d = p - x[j]
                    r2 = d.norm_sqr()
                    if r2 < h2:
                        g = _spiky(d, ti.sqrt(r2), prm)
                        om += (vi - v[j]).cross(g)
                        if tension:
                            nrm -= g / ti.max(rho[j], 0.1)
                        visc += (v[j] - vi) * _poly6(r2, prm)
            omega[i] = om
            normal[i] = prm[P_H] * nrm
            v_new[i] = vi + prm[P_XSPH] * visc


@ti.func
def _akinci_spline(r, h):
    """Akinci et al. 2013, eq. 2, without its 32 / (pi h^9) factor (folded into P_AKINCI)."""
    c = 0.0
    if r < h:
        q = (h - r) * (h - r) * (h - r) * r * r * r
        if 2.0 * r > h:
            c = q
        elif r > 0:
            c = 2.0 * q - h ** 6 / 64.0
    return c


@kernel
def _velocity_forces(x: ti.types.ndarray(), v: ti.types.ndarray(), phase: ti.types.ndarray(),
                     inv_mass: ti.types.ndarray(), nbr: ti.types.ndarray(),
                     nbr_count: ti.types.ndarray(), prm: ti.types.ndarray(),
                     rho: ti.types.ndarray(), omega: ti.types.ndarray(),
                     normal: ti.types.ndarray(), v_new: ti.types.ndarray(), dt: float,
                     serial: ti.template()):
    h = prm[P_H]
    vortex = prm[P_VORT] > 0
    tension = prm[P_COHESION] > 0 or prm[P_TENSION] > 0
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        if _active_fluid(phase[i], inv_mass[i]):
            p, om_i = x[i], omega[i]
            om_len = om_i.norm()
            grad_om = ti.Vector([0.0, 0.0, 0.0])
            a = ti.Vector([0.0, 0.0, 0.0])
            for k in range(nbr_count[i]):
                j = nbr[i, k]
                if _neighbor_kind(phase[j], inv_mass[j]) == 1:
                    d = p - x[j]
                    r = d.norm()
                    if r < h:
                        if vortex:
                            grad_om += (omega[j].norm() - om_len) * _spiky(d, r, prm) / \
                                ti.max(rho[j], 0.1)
                        if tension and r > 0:
                            K = 2.0 / ti.max(rho[i] + rho[j], 0.2)
                            a -= K * (prm[P_COHESION] * prm[P_AKINCI] * _akinci_spline(r, h)
                                      * d / r + prm[P_TENSION] * (normal[i] - normal[j]))
            gl = grad_om.norm()
            if gl > 1e-9:
                a += prm[P_VORT] * (grad_om / gl).cross(om_i)
            v[i] = v_new[i] + dt * a


@kernel
def _report(x: ti.types.ndarray(), phase: ti.types.ndarray(), inv_mass: ti.types.ndarray(),
            nbr: ti.types.ndarray(), nbr_count: ti.types.ndarray(), prm: ti.types.ndarray(),
            sh: ti.types.ndarray(), wall: ti.types.ndarray(),
            one_sided: float, few: ti.i32, psi: ti.types.ndarray(), out: ti.types.ndarray()):
    """out = (max |e|, sum |e|, sum e, count) over interior particles (|grad_i C_i| under
    `one_sided`: a particle at the surface or a wall has its neighbours on one side, and
    the unilateral constraint lets it be light or squeezed; and more than `few`
    neighbours: a lone particle or a small drop has no gradient either), then
    (max compression, sum of compression, count) over all fluid, neighbours sum and max;
    e = rho / rho0 - 1; then sum_i m_i sum_j psi(r_ij) over fluid pairs (s_corr's potential,
    psi sampled on [0, h]: FluidDensity.scorr_energy)."""
    a_max, a_sum, s_sum, n_in = 0.0, 0.0, 0.0, 0
    c_max, c_sum, n, nb_sum, nb_max, pot = 0.0, 0.0, 0, 0, 0, 0.0
    h = prm[P_H]
    last = psi.shape[0] - 1
    for i in range(x.shape[0]):
        if _active_fluid(phase[i], inv_mass[i]):
            if prm[P_SCORR_K] > 0:
                for k in range(nbr_count[i]):
                    j = nbr[i, k]
                    r = (x[i] - x[j]).norm()
                    if _neighbor_kind(phase[j], inv_mass[j]) == 1 and r < h:
                        u = r / h * last
                        a = ti.min(ti.cast(u, ti.i32), last - 1)
                        t = u - a
                        pot += ((1.0 - t) * psi[a] + t * psi[a + 1]) / inv_mass[i]
            r, g, _s, count = _density_sums(x, phase, inv_mass, nbr, nbr_count, prm, sh, wall, i)
            e = r - 1.0
            ti.atomic_max(c_max, ti.max(e, 0.0))
            c_sum += ti.max(e, 0.0)
            n += 1
            nb_sum += count
            ti.atomic_max(nb_max, count)
            if g.norm() < one_sided and count > few:
                ti.atomic_max(a_max, ti.abs(e))
                a_sum += ti.abs(e)
                s_sum += e
                n_in += 1
    out[0], out[1], out[2], out[3] = a_max, a_sum, s_sum, n_in
    out[4], out[5], out[6], out[7], out[8], out[9] = c_max, c_sum, n, nb_sum, nb_max, pot


@kernel
def _inspect(x: ti.types.ndarray(), phase: ti.types.ndarray(), inv_mass: ti.types.ndarray(),
             nbr: ti.types.ndarray(), nbr_count: ti.types.ndarray(), prm: ti.types.ndarray(),
             sh: ti.types.ndarray(), wall: ti.types.ndarray(),
             i: ti.i32, grads: ti.types.ndarray(), out: ti.types.ndarray()):
    """grad_k C_i for k = i (row 0) and each neighbour (rows 1..); out = (C_i with poly6,
    unclamped; the same density with the spiky kernel, whose exact gradient grads is)."""
    r, grad_i, _s, _n = _density_sums(x, phase, inv_mass, nbr, nbr_count, prm, sh, wall, i)
    grads[0] = grad_i
    h = prm[P_H]
    spiky = -prm[P_SPIKY] / 3.0 * h * h * h
    for k in range(nbr_count[i]):
        j = nbr[i, k]
        d = x[i] - x[j]
        g = ti.Vector([0.0, 0.0, 0.0])
        kind = _neighbor_kind(phase[j], inv_mass[j])
        dist = d.norm()
        if kind != 0 and dist < h:
            s = 1.0 if kind == 1 else prm[P_SOLID]
            spiky += s * -prm[P_SPIKY] / 3.0 * (h - dist) ** 3
            if kind == 1:
                g = -_spiky(d, dist, prm)
        grads[k + 1] = g
    out[0], out[1] = r - 1.0, spiky - 1.0


class FluidDensity(Constraint):
    """The PBF group: every fluid particle of the scene. See the module docstring.

    spacing d [m]: rest spacing of the fluid particles; smoothing: kernel radius h in units of
    d; relaxation: eps as a fraction of the rest-state denominator; solid_weight: how much a
    solid neighbour counts in the density; artificial_pressure: (k, n, dq) of s_corr, dq in
    units of h; viscosity: XSPH c (per substep, in [0, 1]); vorticity: confinement epsilon
    [m/s]; cohesion, surface_tension: Akinci's gamma for the cohesion and curvature terms.
    """

    needs_neighbors = True
    name = "fluid"
    captured = True

    def __init__(self, spacing, rest_density=1000.0, smoothing=2.0, relaxation=0.01,
                 solid_weight=1.0, artificial_pressure=(0.1, 4, 0.2), viscosity=0.02,
                 vorticity=0.0, cohesion=0.0, surface_tension=0.0):
        self.spacing = float(spacing)
        self.rest_density = float(rest_density)
        self.h = h = float(smoothing) * self.spacing
        self.neighbor_radius = h
        # A substep may move a fluid particle at most one kernel radius: its neighbour list
        # (built each substep, radius h) misses particles it would reach beyond that, and
        # the overlaps it then resolves at once throw particles (a dam break at one substep
        # doubled its energy). World.step subdivides frames that would go faster. And a
        # substep is at most twice the reference step: at 1/60 s a dam break's column
        # over-compresses at its floor in one step and the correction throws it (+84 J of
        # 282 even with the travel limit); at 1/120 s it loses energy as it should.
        self.travel_limit = h
        self.max_step = 2 * H_REF
        lattice = rest_lattice(self.spacing, h)
        self.volume = 1.0 / float(poly6_np(np.linalg.norm(lattice, axis=1), h).sum())
        self.rest_neighbors = len(lattice) - 1
        self.max_neighbors = max(64, 2 * self.rest_neighbors)
        grads = self.volume * spiky_grad_np(-lattice, h)
        rest_denominator = float((grads ** 2).sum())    # sum_k |grad_k C|^2 at rest [1/m^2]
        # |grad_i C_i| of a particle with the rest lattice on one side only (a flat surface)
        self.half_space_gradient = float(np.linalg.norm(grads[lattice[:, 1] < 0].sum(axis=0)))
        self.eps = float(relaxation) * rest_denominator
        k, n, dq = artificial_pressure
        self.options = dict(smoothing=smoothing, relaxation=relaxation, solid_weight=solid_weight,
                            artificial_pressure=tuple(artificial_pressure), viscosity=viscosity,
                            vorticity=vorticity, cohesion=cohesion,
                            surface_tension=surface_tension, rest_density=rest_density,
                            spacing=spacing)
        prm = np.zeros(P_COUNT)
        prm[P_H] = h
        prm[P_POLY] = self.volume * 315.0 / (64.0 * math.pi * h ** 9)
        prm[P_SPIKY] = self.volume * -45.0 / (math.pi * h ** 6)
        prm[P_EPS] = self.eps
        prm[P_SOLID] = solid_weight
        # The paper's s_corr is a lambda in units where h ~ 1; dividing by the rest
        # denominator makes k mean the same at every scale (k = 0.1: like 10 % compression).
        prm[P_SCORR_K], prm[P_SCORR_N] = k / rest_denominator, n
        w_dq = self.volume * float(poly6_np(dq * h, h))
        prm[P_SCORR_W] = 1.0 / w_dq if w_dq > 0 else 0.0
        prm[P_XSPH], prm[P_VORT] = viscosity, vorticity
        prm[P_COHESION], prm[P_TENSION] = cohesion, surface_tension
        prm[P_AKINCI] = self.rest_density * self.volume * 32.0 / (math.pi * h ** 9)
        prm[P_MASS] = self.rest_density * self.spacing ** 3     # a fluid particle [kg]
        self._prm_host = prm
        self._psi = scorr_potential(prm)
        self._wall_table = wall_table(self.spacing, h, self.volume)
        self.velocity_pass = viscosity > 0 or vorticity > 0 or cohesion > 0 or \
            surface_tension > 0

    def attach(self, world):
        n = world.particles.count
        real = runtime.real()
        self.prm = ti.ndarray(real, P_COUNT)
        prm = self._prm_host.copy()
        prm[P_WALLS] = len(world.colliders)
        prm[P_REACH] = 2.0 * world.radius       # the particle contacts' distance
        self.rigid = bool(world.particles.push.shape[0] == n)     # fluid and rigid bodies
        self.prm.from_numpy(prm.astype(runtime.np_real()))
        self.walls = packed_shapes(world.colliders)
        self.wall_table = ti.ndarray(real, self._wall_table.shape)
        self.wall_table.from_numpy(self._wall_table.astype(runtime.np_real()))
        self.rho = ti.ndarray(real, n)
        self.lam = ti.ndarray(real, n)
        self.dlam = ti.ndarray(real, n)
        self.reset(world)
        if self.velocity_pass:
            self.omega = ti.Vector.ndarray(3, real, n)
            self.normal = ti.Vector.ndarray(3, real, n)
            self.v_new = ti.Vector.ndarray(3, real, n)
        self._out = ti.ndarray(real, 10)
        self.psi = ti.ndarray(real, len(self._psi))
        self.psi.from_numpy(self._psi.astype(runtime.np_real()))
        self.serial = runtime.serial(n, runtime.NEIGHBOR_PARALLEL_MIN)

    def _args(self, world):
        ps, g = world.particles, world.grid
        return ps.x, ps.phase, ps.inv_mass, g.nbr, g.nbr_count, self.prm, self.walls, \
            self.wall_table

    # Warm start: lambda is summed over the substep and WARM_START of it applied again at the
    # next substep's first pass, so part of deep water's standing pressure is carried over
    # instead of rebuilt each substep from a fresh compression (which grows with depth: 11%
    # at the floor of 30 layers at the defaults without it). Which pass is the first is
    # counted from begin_substep.
    def begin_substep(self, world, h):
        self._passes = 0

    def project(self, world, h):
        ps = world.particles
        first = self._passes == 0
        self._passes += 1
        warm_start = self.warm_start(h)
        _density_pass(*self._args(world), ps.x_prev, self.rho, self.lam, self.dlam, ps.dx,
                      ps.dn, ps.push, world.sor, self.scorr_scale(h, world.iterations), warm_start,
                      world.max_depenetration_speed * h, first, first and warm_start > 0,
                      self.rigid, self.serial, ps.serial)

    @staticmethod
    def warm_start(h):
        """WARM_START at the reference step and longer, scaled by (h / h_ref)^2 below it: the
        compression it saves shrinks as h^2, while the carried pressure keeps pushing fluid
        that has since expanded (0.5 at every step ran a dam break's front 47% ahead of
        Martin & Moyce's at 16 substeps early on, 20% at T = 2.5; 23% and 9% without)."""
        factor = WARM_START * min(1.0, (h / H_REF) ** 2)
        # Below WARM_MIN (16 substeps and more) the warm pass is not worth its launch: a
        # 30-layer tank at 16 x 2 compresses 1.9% without it, 1.8% with (bench_deep_water.py).
        return factor if factor >= WARM_MIN else 0.0

    @staticmethod
    def scorr_scale(h, iterations):
        """s_corr is a displacement added at every pass: as a force (an artificial pressure)
        it means k / h^2 per pass, so the same k pushes harder the smaller the step. Scaled
        by (h / h_ref)^2 (h_ref = 1/240 s, the fluid defaults' substep) and by
        ITERATIONS_REF / iterations, it is the same pressure at every step: at 32 substeps
        unscaled it held a still tank 32% below its rest density (1.12 x its height). It is
        never made stronger than at the reference (four times k at 2 substeps blew the tank
        apart): longer steps keep k as given."""
        return min(1.0, (h / H_REF) ** 2 * ITERATIONS_REF / max(iterations, 1))

    def end_substep(self, world, h):
        if not self.velocity_pass:
            return
        ps, g = world.particles, world.grid
        fields = (ps.x, ps.v, ps.phase, ps.inv_mass, g.nbr, g.nbr_count, self.prm, self.rho,
                  self.omega, self.normal, self.v_new)
        _velocity_fields(*fields, self.serial)
        _velocity_forces(*fields, h, self.serial)

    def reset(self, world):
        self.rho.fill(1.0)
        self.lam.fill(0.0)
        self.dlam.fill(0.0)
        self._passes = 0

    # Interior: more than a quarter of the rest neighbours (spray and drops of a few
    # particles are not: a lone one reads rho / rho0 - 1 = -0.81, and every fluid demo's
    # sweep error was that), and |grad_i C_i| under this fraction of a half-space's. The
    # walls count in the density, so a particle at a wall is balanced and counts; 0.25 also
    # let in particles a layer or two below the free surface (in a still tank 0.2 m deep,
    # 85% of all particles and up to 5.5% light), 0.1 keeps 60% and those within 2.3%.
    INTERIOR = 0.1

    def density_report(self, world):
        """Fresh from the current positions (the neighbour lists of the last grid build).
        density_error_max / _mean: |rho / rho0 - 1| over interior particles, compression
        and expansion alike; density_error_signed: its signed mean (negative: expanded);
        compression_max / _mean: the constraint's own (unilateral) error over all fluid."""
        _report(*self._args(world), self.INTERIOR * self.half_space_gradient,
                self.rest_neighbors // 4, self.psi, self._out)
        a_max, a_sum, s_sum, n_in, c_max, c_sum, n, nb_sum, nb_max, pot = \
            self._out.to_numpy().tolist()
        n, n_in = max(int(n), 1), max(int(n_in), 1)
        return dict(density_error_max=a_max, density_error_mean=a_sum / n_in,
                    density_error_signed=s_sum / n_in, compression_max=c_max,
                    compression_mean=c_sum / n, neighbors_mean=nb_sum / n,
                    neighbors_max=int(nb_max), elastic_energy=self.scorr_energy(world, pot))

    def scorr_energy(self, world, pot):
        """The energy [J] s_corr's repulsion stores. A pass moves fluid particle i by
        dx_i = -k' s sum_j (W(r_ij) / W(dq))^n grad W_spiky (s = scorr_scale; SOR omega),
        a central pair push, and over a substep's passes that is a force m_i dx_i x
        iterations / h^2: the gradient of the pair potential m k' s omega iterations / h^2
        psi(r), psi(r) = the integral from r to the kernel radius of (W / W(dq))^n
        |W_spiky'| (scorr_potential; `pot` = sum_i m_i sum_j psi(r_ij), each pair twice). It
        is not small (2.3 J in rigid_fluid's tank, where the fall releases 4.7 J), and the
        water gives it back as it spreads: counted, rigid_fluid's 0.21 J "gain" is gone.
        Before any substep it is read at the scene's substep."""
        h = world.last_h or (world.dt / world.substeps if isinstance(world.substeps, int)
                             else H_REF)
        k = self._prm_host[P_SCORR_K]
        return 0.5 * pot * k * self.scorr_scale(h, world.iterations) * world.sor * \
            world.iterations / h ** 2

    def residual(self, world):
        return self.density_report(world)

    def inspect(self, world, i):
        """For tests: C_i (poly6, unclamped), C_spiky_i (the same sum with the spiky kernel),
        grad_i C_i and grad_j C_i per neighbour j, and lambda_i. As in Macklin & Mueller
        2013 the density is poly6 but the gradient is the spiky kernel's (poly6's gradient
        vanishes as particles meet), so `grads` is the exact gradient of C_spiky."""
        g = world.grid
        grads = ti.Vector.ndarray(3, runtime.real(), g.max_neighbors + 1)
        out = ti.ndarray(runtime.real(), 2)
        _inspect(*self._args(world), int(i), grads, out)
        C, C_spiky = out.to_numpy().tolist()
        count = int(g.nbr_count.to_numpy()[i])
        return dict(C=C, C_spiky=C_spiky, grads=grads.to_numpy()[:count + 1],
                    neighbors=g.nbr.to_numpy()[i, :count], lam=float(self.lam.to_numpy()[i]))

    def update_lambdas(self, world):
        """For tests: compute rho and lambda from the current positions without moving them."""
        _lambdas(*self._args(world), self.rho, self.lam, self.serial)
