"""A fluid's free surface as a triangle mesh, rebuilt each frame, for drawing only.

A smooth field phi(y) = sum_i W(|y - x_i| / h), W(q) = (1 - q^2)^3 for q < 1 (the poly6
shape, Mueller et al. 2003), is splatted from the particles onto a grid that follows the
fluid, and its level set phi = iso is extracted by naive surface nets (Gibson 1998): one
vertex in each cell the level set crosses, at the mean of the crossings on the cell's twelve
edges, and one quad for each grid edge it crosses, joining the four cells around that edge.
Unlike marching cubes it needs no case table and gives about half the triangles; normals are
-grad phi, so the shading is smooth. All of it is one kernel launch.
"""

import numpy as np
import taichi as ti

# Kernel radius and level in particle spacings: a lone particle (a drop of spray) still
# shows, as a blob of about its drawn size, and a flat surface sits about half a spacing
# outside the outermost particle centres, where the drawn particles' surfaces were.
SMOOTHING = 1.8         # h / spacing
ISO = 0.55              # level of phi (a lone particle's peak is 1)
CELL = 0.7              # grid cell / spacing
MAX_NODES = 2_000_000   # the grid is coarsened to stay within this
MAX_VERTICES = 400_000


@ti.func
def _flat(i, j, k, ny, nz):
    return (i * ny + j) * nz + k


@ti.kernel
def _extract(x: ti.types.ndarray(), members: ti.types.ndarray(), n: ti.i32,
             phi: ti.template(), cell: ti.template(), verts: ti.template(),
             normals: ti.template(), indices: ti.template(), counts: ti.template(),
             ox: ti.f32, oy: ti.f32, oz: ti.f32, nx: ti.i32, ny: ti.i32, nz: ti.i32,
             dx: ti.f32, h: ti.f32, iso: ti.f32, colors: ti.types.ndarray(),
             tint: ti.template(), vertex_colors: ti.template(), tinted: ti.template()):
    """With `tinted`, the particles' colours are splatted too (tint = sum W c_i) and each
    vertex takes their weighted mean there (tint / phi, both interpolated)."""
    origin = ti.Vector([ox, oy, oz])
    dims = ti.Vector([nx, ny, nz])
    for I in range(nx * ny * nz):
        phi[I] = 0.0
        if ti.static(tinted):
            tint[I] = ti.Vector([0.0, 0.0, 0.0])
    reach = h / dx
    for p in range(n):
        xp = ti.cast(ti.Vector([x[members[p]][0], x[members[p]][1], x[members[p]][2]]), ti.f32)
        local = (xp - origin) / dx
        lo = ti.max(ti.ceil(local - reach, ti.i32), 0)
        hi = ti.min(ti.floor(local + reach, ti.i32), dims - 1)
        for a, b, c in ti.ndrange((lo[0], hi[0] + 1), (lo[1], hi[1] + 1), (lo[2], hi[2] + 1)):
            q2 = ((ti.Vector([a, b, c]) - local) * dx).norm_sqr() / (h * h)
            if q2 < 1.0:
                w = (1.0 - q2) ** 3
                phi[_flat(a, b, c, ny, nz)] += w
                if ti.static(tinted):
                    tint[_flat(a, b, c, ny, nz)] += w * colors[members[p]]
    counts[0] = 0
    counts[1] = 0
    # One vertex per cell that the level set crosses.
    for C in range((nx - 1) * (ny - 1) * (nz - 1)):
        i = C // ((ny - 1) * (nz - 1))
        j = (C // (nz - 1)) % (ny - 1)
        k = C % (nz - 1)
        v = ti.Vector([0.0] * 8)
        inside = 0
        for c in ti.static(range(8)):
            v[c] = phi[_flat(i + (c >> 2 & 1), j + (c >> 1 & 1), k + (c & 1), ny, nz)]
            if v[c] > iso:
                inside += 1
        cell[C] = -1
        if 0 < inside < 8:
            mean = ti.Vector([0.0, 0.0, 0.0])
            crossings = 0
            for c in ti.static(range(8)):
                corner = ti.Vector([c >> 2 & 1, c >> 1 & 1, c & 1], ti.f32)
                for axis in ti.static(range(3)):
                    bit = ti.static(1 << (2 - axis))
                    if ti.static((c & bit) == 0):
                        d = ti.static(c | bit)
                        if (v[c] > iso) != (v[d] > iso):
                            t = (iso - v[c]) / (v[d] - v[c])
                            e = ti.Vector([0.0, 0.0, 0.0])
                            e[axis] = t
                            mean += corner + e
                            crossings += 1
            u = mean / crossings
            grad = ti.Vector([0.0, 0.0, 0.0])
            paint = ti.Vector([0.0, 0.0, 0.0])
            weight = 0.0
            for c in ti.static(range(8)):
                w = ti.Vector([u[0] if c >> 2 & 1 else 1.0 - u[0],
                               u[1] if c >> 1 & 1 else 1.0 - u[1],
                               u[2] if c & 1 else 1.0 - u[2]])
                s = ti.Vector([1.0 if c >> 2 & 1 else -1.0, 1.0 if c >> 1 & 1 else -1.0,
                               1.0 if c & 1 else -1.0])
                grad += v[c] * s * ti.Vector([w[1] * w[2], w[0] * w[2], w[0] * w[1]])
                if ti.static(tinted):
                    paint += w[0] * w[1] * w[2] * tint[_flat(i + (c >> 2 & 1), j + (c >> 1 & 1),
                                                            k + (c & 1), ny, nz)]
                    weight += w[0] * w[1] * w[2] * v[c]
            index = ti.atomic_add(counts[0], 1)
            if index < verts.shape[0]:
                verts[index] = origin + (ti.Vector([i, j, k], ti.f32) + u) * dx
                normals[index] = -grad.normalized(1e-12)
                if ti.static(tinted):
                    vertex_colors[index] = ti.min(paint / ti.max(weight, 1e-6), 1.0)
                cell[C] = index
    # A quad for each grid edge that the level set crosses, wound so that its normal points
    # out of the fluid (towards lower phi).
    for I in range(nx * ny * nz):
        i = I // (ny * nz)
        j = (I // nz) % ny
        k = I % nz
        node = ti.Vector([i, j, k])
        for axis in ti.static(range(3)):
            ua, va = ti.static((axis + 1) % 3, (axis + 2) % 3)
            if node[axis] < dims[axis] - 1 and node[ua] >= 1 and node[va] >= 1 and \
                    node[ua] < dims[ua] - 1 and node[va] < dims[va] - 1:
                e = ti.Vector([0, 0, 0])
                e[axis] = 1
                there = node + e
                s0 = phi[I] > iso
                s1 = phi[_flat(there[0], there[1], there[2], ny, nz)] > iso
                if s0 != s1:
                    quad = ti.Vector([0, 0, 0, 0])
                    for q in ti.static(range(4)):
                        du, dv = ti.static(((-1, -1), (0, -1), (0, 0), (-1, 0))[q])
                        m = node
                        m[ua] += du
                        m[va] += dv
                        quad[q] = cell[(m[0] * (ny - 1) + m[1]) * (nz - 1) + m[2]]
                    if quad.min() >= 0:
                        t = ti.atomic_add(counts[1], 2)
                        if 3 * t + 5 < indices.shape[0]:
                            if not s0:
                                quad = ti.Vector([quad[0], quad[3], quad[2], quad[1]])
                            indices[3 * t] = quad[0]
                            indices[3 * t + 1] = quad[1]
                            indices[3 * t + 2] = quad[2]
                            indices[3 * t + 3] = quad[0]
                            indices[3 * t + 4] = quad[2]
                            indices[3 * t + 5] = quad[3]


class FluidSurface:
    """The surface of the particles of `handles` (the renderer's fluid bodies, or material
    point bodies of one colour), which lie about `spacing` apart.

    update(x, x_host) rebuilds it from the particle positions; then `vertices`, `normals` and
    `indices` (Taichi fields, as GGUI's scene.mesh takes them) hold `vertex_count` vertices
    and `index_count` indices. coarse=True doubles the cell (an interactive window while the
    camera moves)."""

    def __init__(self, handles, bounds, spacing=None, max_vertices=None):
        self.handles = list(handles)
        first = self.handles[0]
        self.spacing = float(spacing or (first.fluid or first.mpm).spacing)
        n = sum(h.count for h in self.handles)
        max_vertices = max_vertices or min(MAX_VERTICES, max(20_000, 8 * n))
        self.h = SMOOTHING * self.spacing
        lo, hi = (np.asarray(b, float) for b in bounds)
        extent = hi - lo + 4 * self.h
        self.max_nodes = int(min(MAX_NODES, np.prod(np.ceil(extent / (CELL * self.spacing)) + 2)))
        self.phi = ti.field(ti.f32, self.max_nodes)
        self.cell = ti.field(ti.i32, self.max_nodes)
        self.vertices = ti.Vector.field(3, ti.f32, max_vertices)
        self.normals = ti.Vector.field(3, ti.f32, max_vertices)
        self.indices = ti.field(ti.i32, 6 * max_vertices)
        self.counts = ti.field(ti.i32, 2)
        self.tint = self.vertex_colors = None       # made on the first coloured update
        self.members = None
        self.vertex_count = self.index_count = 0

    def _members(self):
        counts = tuple(h.released for h in self.handles)
        if self.members is None or counts != self._member_counts:
            ids = np.concatenate([np.arange(h.start, h.start + c, dtype=np.int32)
                                  for h, c in zip(self.handles, counts)])
            self.members = ti.ndarray(ti.i32, max(len(ids), 1))
            if len(ids):
                self.members.from_numpy(ids)
            self._member_counts, self._ids = counts, ids
        return self.members, len(self._ids)

    def update(self, x, x_host, coarse=False, colors=None):
        """x: the particles' positions (the world's ndarray), x_host: the same as numpy;
        colors: the particles' colours (an (n, 3) f32 ndarray) to paint the surface with,
        into `vertex_colors`, or None (the surface takes one colour where it is drawn)."""
        members, n = self._members()
        if n == 0:
            self.vertex_count = self.index_count = 0
            return
        pts = x_host[self._ids]
        lo = pts.min(axis=0) - self.h - self.spacing
        hi = pts.max(axis=0) + self.h + self.spacing
        dx = CELL * self.spacing * (2 if coarse else 1)
        dims = np.ceil((hi - lo) / dx).astype(int) + 1
        while np.prod(dims) > self.max_nodes:      # spread out: coarsen rather than cut
            dx *= 1.1
            dims = np.ceil((hi - lo) / dx).astype(int) + 1
        tinted = colors is not None
        if tinted and self.tint is None:
            self.tint = ti.Vector.field(3, ti.f32, self.max_nodes)
            self.vertex_colors = ti.Vector.field(3, ti.f32, self.vertices.shape[0])
        _extract(x, members, n, self.phi, self.cell, self.vertices, self.normals,
                 self.indices, self.counts, *(float(v) for v in lo), *(int(v) for v in dims),
                 float(dx), float(max(self.h, 1.5 * dx)), ISO,
                 colors if tinted else x, self.tint if tinted else self.normals,
                 self.vertex_colors if tinted else self.normals, tinted)
        nv, nt = self.counts.to_numpy()
        self.vertex_count = int(min(nv, self.vertices.shape[0]))
        self.index_count = int(min(3 * nt, self.indices.shape[0] // 6 * 6))

    def triangles(self):
        """The current surface as numpy: vertex positions (n, 3) and triangles (m, 3)."""
        tris = self.indices.to_numpy()[:self.index_count].reshape(-1, 3)
        return self.vertices.to_numpy()[:self.vertex_count], tris
