"""Chains of distance constraints solved directly: C_k(x) = |x_a - x_b| - l_k for the pairs
(a, b) of a path (Deul, Kugelstadt, Weiler & Bender 2018, "Direct position-based solver for
stiff rods": a linear-time solve for tree-structured groups).

Constraint k has gradient n_k = (x_a - x_b) / |x_a - x_b| on a and -n_k on b. Each XPBD
pass solves the whole chain's linearised system at once,
    (J W J^T + alpha~) dlambda = -C - alpha~ lambda,   alpha~ = alpha / h^2,
which is tridiagonal along the path: A_kk = w_a + w_b + alpha~_k, and A_k,k+1 = w_s g_k . g_k+1
with s the particle the two share and g their gradients on it. The Thomas algorithm solves it
in O(n), serially along each chain, chains in parallel; then x_a += w_a n_k dlambda_k and
x_b -= w_b n_k dlambda_k.
A pass is one Newton step of the chain (without the geometric stiffness), so a compliance-0
chain is inextensible to round-off after a pass or two whatever its length, where
Gauss-Seidel sweeps need O(n^2) (a 60-link chain stretched 9.9% at 4 x 2 that way). Each
pass starts with one Gauss-Seidel sweep along the chain (every link projected exactly on its
own): a Newton step linearised where links have moved by more than their length overshoots
(a collapsing chain at 1 substep x 1 iteration flew apart), one taken after the sweep does not.
The same solve runs in every solver mode: it is exact for the group, so there is nothing to
average. Scene.add_distance_constraints uses this group whenever its pairs form paths (no
particle in more than two pairs, no loops), add_chain always. A grid cloth's stretch is two
families of chains, its warp lines and its weft lines (build_cloth.py): each family's lines are
solved together, one family after the other, a line relaxation of the sheet; other meshes'
edges keep XPBD.
"""
import numpy as np
import taichi as ti

from ..launch import kernel
from .. import runtime
from .distance import DistanceConstraints

EPS = 1e-12


@ti.func
def _coupling(inv_mass: ti.template(), idx: ti.template(), tri: ti.template(), j, k):
    """A_jk for neighbours j, k on a chain: w_s g_j . g_k at the particle s they share."""
    pj, pk = idx[j], idx[k]
    s = pj[1]
    if pj[0] == pk[0] or pj[0] == pk[1]:
        s = pj[0]
    sj = 1.0 if pj[0] == s else -1.0
    sk = 1.0 if pk[0] == s else -1.0
    nj = ti.Vector([tri[j, 0], tri[j, 1], tri[j, 2]])
    nk = ti.Vector([tri[k, 0], tri[k, 1], tri[k, 2]])
    return inv_mass[s] * sj * sk * nj.dot(nk)


@kernel
def _solve_chains(x: ti.types.ndarray(), inv_mass: ti.types.ndarray(), idx: ti.types.ndarray(),
                  data: ti.types.ndarray(), runs: ti.types.ndarray(), tri: ti.types.ndarray(),
                  first: ti.i32, last: ti.i32, inv_h2: float, reset: ti.i32,
                  serial: ti.template()):
    """Runs first..last-1 (chains that share no particle); data[j] = (rest, compliance,
    lambda); tri[j] = (n (3), C, c', d') scratch."""
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for r in range(first, last):
        a, b = runs[r], runs[r + 1]
        for j in range(a, b):       # a Gauss-Seidel sweep first (see the module docstring)
            ids = idx[j]
            if reset != 0:
                data[j, 2] = 0.0
            d = x[ids[0]] - x[ids[1]]
            length = d.norm()
            alpha = data[j, 1] * inv_h2
            denom = inv_mass[ids[0]] + inv_mass[ids[1]] + alpha
            if ids[2] != 0 and length > EPS and denom > EPS:
                dl = (data[j, 0] - length - alpha * data[j, 2]) / denom
                data[j, 2] += dl
                x[ids[0]] += inv_mass[ids[0]] * dl * d / length
                x[ids[1]] -= inv_mass[ids[1]] * dl * d / length
        for j in range(a, b):       # normals and values at the positions now
            d = x[idx[j][0]] - x[idx[j][1]]
            length = d.norm()
            n = ti.Vector([0.0, 0.0, 0.0])
            if length > EPS:
                n = d / length
            for k in ti.static(range(3)):
                tri[j, k] = n[k]
            tri[j, 3] = length - data[j, 0]
        for j in range(a, b):       # forward elimination
            ids = idx[j]
            n = ti.Vector([tri[j, 0], tri[j, 1], tri[j, 2]])
            alpha = data[j, 1] * inv_h2
            diag, rhs, upper, lower = 1.0, 0.0, 0.0, 0.0
            if ids[2] != 0:
                diag = inv_mass[ids[0]] + inv_mass[ids[1]] + alpha
                rhs = -tri[j, 3] - alpha * data[j, 2]
                if j + 1 < b and idx[j + 1][2] != 0:
                    upper = _coupling(inv_mass, idx, tri, j, j + 1)
                if j > a and idx[j - 1][2] != 0:
                    lower = _coupling(inv_mass, idx, tri, j - 1, j)
            cp, dp = 0.0, rhs
            if j > a:
                cp, dp = tri[j - 1, 4], tri[j - 1, 5]
            denom = diag - lower * cp
            if denom < EPS:         # both ends pinned: nothing to move
                denom = 1.0
                rhs, upper, lower = 0.0, 0.0, 0.0
            tri[j, 4] = upper / denom
            tri[j, 5] = (rhs - lower * dp) / denom
        for t in range(b - a):      # back substitution: dlambda_j in tri[j, 5]
            j = b - 1 - t
            if j + 1 < b:
                tri[j, 5] -= tri[j, 4] * tri[j + 1, 5]
        for j in range(a, b):       # apply, along the chain (neighbours share a particle)
            ids = idx[j]
            if ids[2] != 0:
                dl = tri[j, 5]
                n = ti.Vector([tri[j, 0], tri[j, 1], tri[j, 2]])
                data[j, 2] += dl
                x[ids[0]] += inv_mass[ids[0]] * dl * n
                x[ids[1]] -= inv_mass[ids[1]] * dl * n


def path_order(pairs):
    """The pairs walked along their paths: (order, runs), order[j] the given index of the
    j-th pair walked, runs the offsets where each path starts; None if the pairs do not form
    disjoint paths (a particle in three pairs, or a loop)."""
    pairs = np.asarray(pairs).reshape(-1, 2)
    ends = {}
    for k, (a, b) in enumerate(pairs.tolist()):
        for p in (a, b):
            ends.setdefault(p, []).append(k)
            if len(ends[p]) > 2:
                return None
    order, runs, seen = [], [0], np.zeros(len(pairs), dtype=bool)
    for start, ks in ends.items():
        if len(ks) != 1 or seen[ks[0]]:
            continue
        p, k = start, ks[0]
        while k is not None and not seen[k]:
            seen[k] = True
            order.append(k)
            a, b = pairs[k]
            p = b if a == p else a
            k = next((c for c in ends[p] if not seen[c]), None)
        runs.append(len(order))
    if len(order) != len(pairs):        # the rest are loops
        return None
    return np.asarray(order, dtype=np.int64), np.asarray(runs)


def path_walk(pairs):
    """path_order as a ChainConstraints walk (one family), or None."""
    walked = path_order(pairs)
    return None if walked is None else (*walked, [0, len(walked[1]) - 1])


class ChainConstraints(DistanceConstraints):
    """Distance constraints along paths (add_chain's links), solved directly per chain (the
    module docstring); the same parameters, stats and tearing as DistanceConstraints."""

    def __init__(self, indices, params=None, compliance=0.0, name=None, walk=None):
        """walk: (order, runs, batches) to give the chains explicitly (grid cloth: its warp
        lines, then its weft lines): order[j] the given index of the j-th pair walked, runs
        the offsets where each chain starts, batches the offsets into runs of families that
        are solved one after the other (chains within one share no particle). Default: the
        pairs' own paths (path_order), one family."""
        super().__init__(indices, params, compliance, name)
        if walk is None:
            walk = path_walk(self.indices)
            if walk is None:
                raise ValueError(f"{self.name}: the pairs do not form chains (a particle in "
                                 f"three pairs, or a loop)")
        self._walk, self._runs, self._batches = (np.asarray(a) for a in walk)

    def constraint_order(self, inv_mass):
        return self._walk, [0, self.count]

    def attach(self, world):
        super().attach(world)
        runs = self._runs
        self.runs = ti.ndarray(ti.i32, len(runs))
        self.runs.from_numpy(runs.astype(np.int32))
        self.tri = ti.ndarray(runtime.real(), (max(self.count, 1), 6))
        # self.serial (the base's, by the constraint count) decides across chains too:
        # deciding by the number of chains put a flag's 80 lines on the pool at 4x the cost.
        self.captured = True
        self._batch_list = [(int(a), int(b)) for a, b in
                            zip(self._batches[:-1], self._batches[1:])]

    def project(self, world, h):
        if not self.count:
            return
        ps = world.particles
        for first, last in self._batch_list:       # each family resets its own multipliers
            _solve_chains(ps.x, ps.inv_mass, self.idx, self.data, self.runs, self.tri, first,
                          last, 1.0 / (h * h), self._reset, self.serial)
        self._reset = 0
