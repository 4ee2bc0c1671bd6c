"""Contact shadows, written by kernels into the ground's mesh (render.py draws it).

Ground.project and Ground.shade (ground.py, numpy) say where a point's shadow falls and how
dark it is; these kernels do the same on the device each frame, since building a heap's
shadow discs in numpy and uploading them cost more than drawing them:
- `discs`: a disc under every sphere drawn (particles, rod segments, collider spheres). In a
  heap most discs lie under others, so only the lowest caster in each ground cell (0.75 of
  the least radius) casts; a 20k-grain heap keeps about one in seven.
- `flatten`: a mesh's vertices laid on the ground (cloth, rigid bodies); its triangles are
  the mesh's own, uploaded once (`put`).
"""
import numpy as np
import taichi as ti

from .ground import CHECKER, SHADOW, SHADOW_FADE

DISC_SIDES = 8          # a disc's polygon
CELL = 0.75             # a ground cell, in the least caster radius
NOT_SET = 2 ** 62       # above any (height, caster) code
vec3 = ti.types.vector(3, ti.f32)


@ti.func
def _lay(x, point, normal, light, lift, fade):
    """Ground.project: x moved along the light onto the ground and lifted (lower casters
    higher, so the darkest wins the depth test), and its height."""
    h = (x - point).dot(normal)
    near = ti.math.clamp(1.0 - h / fade, 0.0, 1.0)
    return x + (h / -light.dot(normal)) * light + lift * (1.0 + 2.0 * near) * normal, h


@ti.func
def _shade(h, fade, base):
    """Ground.shade: darkest at the ground, none from `fade` up."""
    k = ti.math.clamp(h / fade, 0.0, 1.0)
    return base * (1.0 - (1.0 - SHADOW) * (1.0 - k) ** 1.5)


@ti.kernel
def _flatten(src: ti.types.ndarray(), n: ti.i32, verts: ti.template(), colors: ti.template(),
             v0: ti.i32, point: vec3, normal: vec3, light: vec3, lift: ti.f32, fade: ti.f32,
             base: vec3):
    for i in range(n):
        p, h = _lay(ti.Vector([src[i, 0], src[i, 1], src[i, 2]]), point, normal, light, lift,
                    fade)
        verts[v0 + i] = p
        colors[v0 + i] = _shade(h, fade, base)


@ti.func
def _cell_of(p, point, t, b, lo, cell, nw):
    d = p - point
    return ti.cast(ti.floor((d.dot(t) - lo[0]) / cell), ti.i32) * nw + \
        ti.cast(ti.floor((d.dot(b) - lo[1]) / cell), ti.i32)


@ti.func
def _code(h, r, size, fade, i):
    """A caster's (height, id) as one number: the lowest caster's is the least."""
    rank = ti.math.clamp((h - r + size) / fade, 0.0, 1.0) * (2 ** 30)
    return (ti.cast(rank, ti.i64) << 32) | ti.cast(i, ti.i64)


@ti.kernel
def _discs(c: ti.types.ndarray(), r: ti.types.ndarray(), m: ti.i32, lowest: ti.template(),
           span: ti.template(), count: ti.template(), verts: ti.template(),
           colors: ti.template(), indices: ti.template(), v0: ti.i32, i0: ti.i32,
           room: ti.i32, cell: ti.f32, point: vec3, normal: vec3, light: vec3, t: vec3, b: vec3,
           lift: ti.f32, fade: ti.f32, base: vec3):
    span[0] = ti.Vector([1e30, 1e30])
    span[1] = ti.Vector([-1e30, -1e30])
    for i in range(m):
        p, _ = _lay(ti.Vector([c[i, 0], c[i, 1], c[i, 2]]), point, normal, light, lift, fade)
        d = p - point
        ti.atomic_min(span[0], ti.Vector([d.dot(t), d.dot(b)]))
        ti.atomic_max(span[1], ti.Vector([d.dot(t), d.dot(b)]))
    lo = span[0]
    size = cell
    extent = span[1] - lo
    while (extent[0] / size + 1) * (extent[1] / size + 1) > lowest.shape[0]:
        size *= 1.5         # spread wide: coarser cells rather than a bigger grid
    nw = ti.cast(extent[1] / size, ti.i32) + 1
    cells = (ti.cast(extent[0] / size, ti.i32) + 1) * nw
    for k in range(cells):
        lowest[k] = ti.i64(NOT_SET)
    # The lowest caster of each cell: its (height, id) code, least wins.
    for i in range(m):
        x = ti.Vector([c[i, 0], c[i, 1], c[i, 2]])
        p, h = _lay(x, point, normal, light, lift, fade)
        if h - r[i] > -size:
            ti.atomic_min(lowest[_cell_of(p, point, t, b, lo, size, nw)],
                          _code(h, r[i], size, fade, i))
    count[0] = 0
    ti.loop_config(serialize=True)      # in caster order: the same mesh every time
    for i in range(m):
        x = ti.Vector([c[i, 0], c[i, 1], c[i, 2]])
        p, h = _lay(x, point, normal, light, lift, fade)
        if h - r[i] > -size and count[0] < room:
            if lowest[_cell_of(p, point, t, b, lo, size, nw)] == _code(h, r[i], size, fade, i):
                j = count[0]
                count[0] += 1
                shade = _shade(h - r[i], fade, base)
                first = v0 + j * (DISC_SIDES + 1)
                verts[first] = p
                colors[first] = shade
                for s in ti.static(range(DISC_SIDES)):
                    a = 2.0 * np.pi * s / DISC_SIDES
                    verts[first + 1 + s] = p + r[i] * (ti.cos(a) * t + ti.sin(a) * b)
                    colors[first + 1 + s] = shade
                    tri = i0 + 3 * (j * DISC_SIDES + s)
                    indices[tri] = first
                    indices[tri + 1] = first + 1 + s
                    indices[tri + 2] = first + 1 + (s + 1) % DISC_SIDES


@ti.kernel
def _put_rows(dst: ti.template(), src: ti.types.ndarray(), offset: ti.i32, n: ti.i32):
    for i in range(n):
        dst[offset + i] = ti.Vector([src[i, 0], src[i, 1], src[i, 2]])


@ti.kernel
def _put_ints(dst: ti.template(), src: ti.types.ndarray(), offset: ti.i32, n: ti.i32):
    for i in range(n):
        dst[offset + i] = src[i]


class Shadows:
    """Shadow geometry on `ground` (a ground.Ground) for `casters` spheres at most."""

    def __init__(self, ground, casters):
        self.lowest = ti.field(ti.i64, max(4 * casters, 1 << 16))
        self.span = ti.Vector.field(2, ti.f32, 2)
        self.count = ti.field(ti.i32, 1)
        g = ground
        t, b = g.basis()
        self._lay = (vec3(*g.point), vec3(*g.normal), vec3(*g.light))
        self._basis = (vec3(*t), vec3(*b))
        self._tone = (float(g.lift), float(SHADOW_FADE * g.size), vec3(*np.mean(CHECKER, 0)))

    def flatten(self, points, verts, colors, v0):
        """points (n, 3) laid on the ground into verts[v0:v0 + n], shaded into colors."""
        points = np.ascontiguousarray(points, np.float32)
        _flatten(points, len(points), verts, colors, v0, *self._lay, *self._tone)

    def discs(self, centres, radii, verts, colors, indices, v0, i0, room):
        """The discs of the spheres at `centres` (m, 3) of `radii` (m,), at most `room`,
        written from verts[v0] and indices[i0] on; returns how many were written."""
        if len(centres) == 0:
            return 0
        centres = np.ascontiguousarray(centres, np.float32)
        radii = np.ascontiguousarray(radii, np.float32)
        _discs(centres, radii, len(centres), self.lowest, self.span, self.count, verts,
               colors, indices, v0, i0, room, CELL * float(radii.min()), *self._lay,
               *self._basis, *self._tone)
        return int(self.count[0])


def put(dst, rows, offset=0):
    """numpy `rows` ((k, 3) floats, or (k,) ints) into the field dst from `offset` on."""
    rows = np.ascontiguousarray(rows)
    if rows.ndim == 2:
        _put_rows(dst, rows.astype(np.float32), offset, len(rows))
    else:
        _put_ints(dst, rows.astype(np.int32), offset, len(rows))
