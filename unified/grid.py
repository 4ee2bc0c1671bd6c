"""NeighborGrid: a uniform grid built by counting sort, and a neighbour list per particle.

Build (once per substep, only in scenes where some group needs neighbours):
count particles per cell (atomic add), exclusive prefix sum over the cells, scatter particle
ids into cell order, then one pass over the 27 cells around each particle writes its neighbour
list (all j != i with |x_i - x_j| < radius). Every group reads the list, so the 27-cell loop
is compiled once and run once per substep however many iterations and groups use it.

Particles outside the grid's domain are clamped into the boundary cells: clamping moves two
cell coordinates closer, never apart, so every pair closer than one cell still lies in
adjacent cells and the neighbour sets stay exact; far-away particles only cost extra distance
checks. No access ever leaves the arrays.
"""
import math

import numpy as np
import taichi as ti

from . import runtime
from .launch import kernel
from .particles import vector_arg

SCAN_BLOCK = 1024          # cells per block of the two-level parallel prefix sum
MAX_CELLS = 1 << 24        # cap on memory: past it the cells grow (still exact)
MAX_SLOTS = 1024           # neighbour slots per particle at most (4 KiB each)


@ti.func
def cell_of(p, origin, inv_cell, dims):
    c = ti.cast(ti.floor((p - origin) * inv_cell), ti.i32)
    return ti.max(0, ti.min(c, dims - 1))


@ti.func
def cell_id(c, dims):
    return (c[0] * dims[1] + c[1]) * dims[2] + c[2]


@ti.func
def _count(x: ti.template(), cell_count: ti.template(), particle_cell: ti.template(),
           box: ti.template(), inv_cell, dims_arg: ti.template(),
           serial: ti.template()):
    origin, dims = box[0], dims_arg[0]
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for c in range(cell_count.shape[0]):
        cell_count[c] = 0
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        cid = cell_id(cell_of(x[i], origin, inv_cell, dims), dims)
        particle_cell[i] = cid
        ti.atomic_add(cell_count[cid], 1)


@ti.func
def _block_sums(cell_count: ti.template(), block_sum: ti.template(), n,
                serial: ti.template()):
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for b in range(block_sum.shape[0]):
        s = 0
        for k in range(b * SCAN_BLOCK, ti.min((b + 1) * SCAN_BLOCK, n)):
            s += cell_count[k]
        block_sum[b] = s


@ti.func
def _scan_blocks(block_sum: ti.template()):
    ti.loop_config(serialize=True)
    for b in range(1):
        run = 0
        for k in range(block_sum.shape[0]):
            s = block_sum[k]
            block_sum[k] = run
            run += s


@ti.func
def _scan_cells(cell_count: ti.template(), block_sum: ti.template(),
                cell_start: ti.template(), cursor: ti.template(), n,
                serial: ti.template()):
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for b in range(block_sum.shape[0]):
        run = block_sum[b]
        for k in range(b * SCAN_BLOCK, ti.min((b + 1) * SCAN_BLOCK, n)):
            cell_start[k] = run
            cursor[k] = run
            run += cell_count[k]
        if b == block_sum.shape[0] - 1:
            cell_start[n] = run


@ti.func
def _scatter(particle_cell: ti.template(), cursor: ti.template(),
             sorted_ids: ti.template(), serial: ti.template()):
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for i in range(particle_cell.shape[0]):
        slot = ti.atomic_add(cursor[particle_cell[i]], 1)
        sorted_ids[slot] = i


@ti.func
def _neighbor_lists(x: ti.template(), cell_start: ti.template(),
                    sorted_ids: ti.template(), nbr: ti.template(),
                    nbr_count: ti.template(), box: ti.template(),
                    inv_cell, dims_arg: ti.template(), radius,
                    overflow: ti.template(), serial: ti.template()):
    origin, dims = box[0], dims_arg[0]
    overflow[0] = 0
    overflow[1] = 0
    max_k = nbr.shape[1]
    r2 = radius * radius
    if ti.static(serial):
        ti.loop_config(serialize=True)
    for s in range(x.shape[0]):
        i = sorted_ids[s]          # cell order: neighbouring threads read neighbouring memory
        p = x[i]
        c = cell_of(p, origin, inv_cell, dims)
        z0, z1 = ti.max(c[2] - 1, 0), ti.min(c[2] + 1, dims[2] - 1)
        k = 0
        # The three cells along z are contiguous in cell order: 9 ranges, not 27 cells.
        for off in ti.grouped(ti.ndrange((-1, 2), (-1, 2))):
            cx, cy = c[0] + off[0], c[1] + off[1]
            if 0 <= cx < dims[0] and 0 <= cy < dims[1]:
                row = (cx * dims[1] + cy) * dims[2]
                for t in range(cell_start[row + z0], cell_start[row + z1 + 1]):
                    j = sorted_ids[t]
                    if j != i and (p - x[j]).norm_sqr() < r2:
                        if k < max_k:
                            nbr[i, k] = j
                        k += 1
        if k > max_k:
            ti.atomic_add(overflow[0], 1)
            ti.atomic_max(overflow[1], k)       # the longest list it would have needed
            k = max_k
        nbr_count[i] = k


@kernel
def neighbor_lists_only(x: ti.types.ndarray(), cell_start: ti.types.ndarray(),
                        sorted_ids: ti.types.ndarray(), nbr: ti.types.ndarray(),
                        nbr_count: ti.types.ndarray(), box: ti.types.ndarray(), inv_cell: float,
                        dims_arg: ti.types.ndarray(), radius: float,
                        overflow: ti.types.ndarray(), serial: ti.template()):
    """The list pass of the build alone, on cells already sorted (benchmarks time it)."""
    _neighbor_lists(x, cell_start, sorted_ids, nbr, nbr_count, box, inv_cell, dims_arg,
                    radius, overflow, serial)


@kernel
def _build(x: ti.types.ndarray(), cell_count: ti.types.ndarray(),
           particle_cell: ti.types.ndarray(), block_sum: ti.types.ndarray(),
           cell_start: ti.types.ndarray(), cursor: ti.types.ndarray(),
           sorted_ids: ti.types.ndarray(), nbr: ti.types.ndarray(),
           nbr_count: ti.types.ndarray(), box: ti.types.ndarray(), inv_cell: float,
           dims_arg: ti.types.ndarray(), n: ti.i32, radius: float,
           overflow: ti.types.ndarray(), serial_scatter: ti.template(),
           serial_cells: ti.template(), serial_count: ti.template(),
           serial_lists: ti.template()):
    """The whole build in one launch: each step is a top-level loop, and Taichi runs a
    kernel's top-level loops one after the other, each in parallel unless serial."""
    _count(x, cell_count, particle_cell, box, inv_cell, dims_arg, serial_count)
    _block_sums(cell_count, block_sum, n, serial_cells)
    _scan_blocks(block_sum)
    _scan_cells(cell_count, block_sum, cell_start, cursor, n, serial_cells)
    _scatter(particle_cell, cursor, sorted_ids, serial_scatter)
    _neighbor_lists(x, cell_start, sorted_ids, nbr, nbr_count, box, inv_cell, dims_arg,
                    radius, overflow, serial_lists)


@kernel
def _sort_by_height(x: ti.types.ndarray(), bin_count: ti.types.ndarray(),
                    particle_bin: ti.types.ndarray(), block_sum: ti.types.ndarray(),
                    bin_start: ti.types.ndarray(), cursor: ti.types.ndarray(),
                    height_ids: ti.types.ndarray(), y0: float, inv_bin: float, n: ti.i32,
                    serial_scatter: ti.template(), serial_bins: ti.template(),
                    serial_count: ti.template()):
    """height_ids: the particles bottom-up (a counting sort on bins of height)."""
    if ti.static(serial_bins):
        ti.loop_config(serialize=True)
    for b in range(n):
        bin_count[b] = 0
    if ti.static(serial_count):
        ti.loop_config(serialize=True)
    for i in range(x.shape[0]):
        b = ti.max(0, ti.min(ti.cast(ti.floor((x[i][1] - y0) * inv_bin), ti.i32), n - 1))
        particle_bin[i] = b
        ti.atomic_add(bin_count[b], 1)
    _block_sums(bin_count, block_sum, n, serial_bins)
    _scan_blocks(block_sum)
    _scan_cells(bin_count, block_sum, bin_start, cursor, n, serial_bins)
    _scatter(particle_bin, cursor, height_ids, serial_scatter)


def _sort_arrays(keys, count):
    """The arrays of a counting sort of `count` items on `keys` keys: per key its count, its
    start (keys + 1), a cursor; the scan's block sums; per item its key; the sorted ids."""
    return (ti.ndarray(ti.i32, keys), ti.ndarray(ti.i32, keys + 1), ti.ndarray(ti.i32, keys),
            ti.ndarray(ti.i32, math.ceil(keys / SCAN_BLOCK)), ti.ndarray(ti.i32, count),
            ti.ndarray(ti.i32, count))


class NeighborGrid:
    """Uniform grid over [lower, upper] with cells no smaller than `radius` [m].

    After :meth:`build`, ``nbr[i, :nbr_count[i]]`` are the particles within `radius` of i
    (at most `max_neighbors`; the number of particles that had more is ``overflow``).
    """

    def __init__(self, count, lower, upper, radius, max_neighbors=32, height_bin=None):
        if radius <= 0:
            raise ValueError(f"radius={radius!r}: the neighbour radius must be positive")
        lower = np.asarray(lower, dtype=float)
        upper = np.maximum(np.asarray(upper, dtype=float), lower + radius)
        # What made it (World.save keeps it: a grid placed elsewhere orders the lists, and so
        # the float sums over them, differently)
        self.placement = dict(lower=lower.tolist(), upper=upper.tolist(), radius=float(radius),
                              height_bin=height_bin)
        cell = float(radius)
        extent = upper - lower
        while np.prod(np.ceil(extent / cell)) > MAX_CELLS:
            cell *= 1.25
        self.radius = float(radius)
        self.cell_size = cell
        self.origin = lower
        self.dims = np.maximum(np.ceil(extent / cell).astype(np.int32), 1)
        self.cell_count_total = n_cells = int(np.prod(self.dims))
        self.max_neighbors = int(max_neighbors)
        self.count = count
        (self.cell_count, self.cell_start, self.cursor, self.block_sum, self.particle_cell,
         self.sorted_ids) = _sort_arrays(n_cells, count)
        self.nbr = ti.ndarray(ti.i32, (count, self.max_neighbors))
        self.nbr_count = ti.ndarray(ti.i32, count)
        self.cut_counts = ti.ndarray(ti.i32, 2)      # particles cut short, longest list needed (read by the stats)
        self.cut_counts.fill(0)
        self._args = (vector_arg(self.origin), 1.0 / cell, vector_arg(self.dims, ti.i32))
        self.serial = runtime.serial(count)
        # The scatter decides the order of particles within a cell, and so the order of every
        # neighbour list and of the float sums over it: in parallel it changes from run to
        # run. On the CPU it is always serial (particle ids ascending within each cell; a
        # cheap loop, bench_granular.py), so a seed gives the same result at any size.
        self.serial_scatter = runtime.serial(count, limit=math.inf)
        self.serial_lists = runtime.serial(count, runtime.NEIGHBOR_PARALLEL_MIN)
        self.serial_cells = runtime.serial(n_cells, 4 * runtime.PARALLEL_MIN)
        # height_bin [m]: also keep the particles in bottom-up order, to that resolution in
        # height (height_ids; for the contacts' shock-propagation sweep).
        self.height_ids = None
        if height_bin is not None:
            n_bins = int(min(np.ceil(extent[1] / height_bin), MAX_CELLS))
            self._height = (float(lower[1]), n_bins / extent[1], n_bins)
            (self.bin_count, self.bin_start, self.bin_cursor, self.bin_block_sum,
             self.particle_bin, self.height_ids) = _sort_arrays(n_bins, count)
            self.serial_bins = runtime.serial(n_bins, 4 * runtime.PARALLEL_MIN)

    def build(self, x):
        origin, inv_cell, dims = self._args
        _build(x, self.cell_count, self.particle_cell, self.block_sum, self.cell_start,
               self.cursor, self.sorted_ids, self.nbr, self.nbr_count, origin, inv_cell, dims,
               self.cell_count_total, self.radius, self.cut_counts, self.serial_scatter,
               self.serial_cells, self.serial and self.serial_cells, self.serial_lists)
        if self.height_ids is not None:
            y0, inv_bin, n_bins = self._height
            _sort_by_height(x, self.bin_count, self.particle_bin, self.bin_block_sum,
                            self.bin_start, self.bin_cursor, self.height_ids, y0, inv_bin,
                            n_bins, self.serial_scatter, self.serial_bins, self.serial)

    @property
    def overflow(self):
        """How many particles had more neighbours than max_neighbors at the last build."""
        return int(self.cut_counts.to_numpy()[0])

    def needed(self):
        """The longest neighbour list the last build would have needed (0: none was cut)."""
        return int(self.cut_counts.to_numpy()[1])

    def grow(self, slots):
        """Room for `slots` neighbours per particle (capped at MAX_SLOTS); True if it grew.
        The lists are new arrays: recorded substeps must be recorded again."""
        slots = min(int(slots), MAX_SLOTS)
        if slots <= self.max_neighbors:
            return False
        self.max_neighbors = slots
        self.nbr = ti.ndarray(ti.i32, (self.count, slots))
        return True

    def neighbor_sets(self):
        """The neighbour lists as Python sets (for tests and debugging)."""
        nbr, cnt = self.nbr.to_numpy(), self.nbr_count.to_numpy()
        return [set(nbr[i, :cnt[i]].tolist()) for i in range(self.count)]
