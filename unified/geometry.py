"""Triangle meshes for cloth, balloons and rendering: make, load, check, and take apart.

A TriangleMesh is vertices (n, 3) [m] and triangles (m, 3) vertex ids, counter-clockwise
seen from outside (so a closed mesh's normals point out and its signed volume is positive).
Everything here is numpy and runs once, at scene build.
"""
from pathlib import Path

import numpy as np

PLANES = {"xz": ((1, 0, 0), (0, 0, 1)), "xy": ((1, 0, 0), (0, 1, 0)),
          "yz": ((0, 1, 0), (0, 0, 1))}


class TriangleMesh:
    def __init__(self, vertices, triangles):
        self.vertices = np.asarray(vertices, dtype=float)
        self.triangles = np.asarray(triangles)
        self.grid_shape = None      # (nu, nv) for a grid cloth (vertex id = i * nv + j)

    def __repr__(self):
        return f"TriangleMesh({len(self.vertices)} vertices, {len(self.triangles)} triangles)"

    # ------------------------------------------------------------------ measures
    def triangle_areas(self, x=None):
        x = self.vertices if x is None else x
        a, b, c = (x[self.triangles[:, k]] for k in range(3))
        return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)

    def volume(self, x=None):
        """Signed volume [m^3] enclosed (closed meshes): sum over triangles of a.(b x c) / 6."""
        x = self.vertices if x is None else x
        a, b, c = (x[self.triangles[:, k]] - x[0] for k in range(3))
        return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)

    def vertex_areas(self):
        """Each vertex's share of the surface: a third of its triangles' areas [m^2]."""
        area = np.zeros(len(self.vertices))
        np.add.at(area, self.triangles.ravel(), np.repeat(self.triangle_areas() / 3.0, 3))
        return area

    # ------------------------------------------------------------------ topology
    def edges(self):
        """Unique undirected edges (e, 2), each as (low id, high id), sorted."""
        t = self.triangles
        e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
        return np.unique(np.sort(e, axis=1), axis=0)

    def hinges(self):
        """Pairs of triangles sharing an edge: (h, 4) ids (i, j, k, l) where (i, j) is the
        shared edge, triangle (i, j, k) is wound that way and (j, i, l) is the other."""
        owner, hinges = {}, []
        for tri in self.triangles.tolist():
            for s in range(3):
                i, j, k = tri[s], tri[(s + 1) % 3], tri[(s + 2) % 3]
                if (j, i) in owner:
                    hinges.append((j, i, owner[(j, i)], k))
                else:
                    owner[(i, j)] = k
        return np.array(hinges, dtype=np.int64).reshape(-1, 4)

    # ------------------------------------------------------------------ checks
    def validate(self, closed=False, what="mesh"):
        """Raise ValueError naming the first problem: shape, non-finite or duplicate vertices,
        out-of-range ids, degenerate triangles, unused vertices, an edge in more than two
        triangles, inconsistent winding; and with closed=True, boundary edges and a negative
        volume (inside out)."""
        v, t = self.vertices, self.triangles
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 3:
            raise ValueError(f"{what}: vertices must have shape (n, 3) with n >= 3, got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError(f"{what}: vertex {np.argwhere(~np.isfinite(v))[0][0]} is not finite")
        if t.ndim != 2 or t.shape[1] != 3 or len(t) == 0 or not np.issubdtype(t.dtype, np.integer):
            raise ValueError(f"{what}: triangles must be integers of shape (m, 3), got "
                             f"{t.shape} {t.dtype}")
        bad = np.argwhere((t < 0) | (t >= len(v)))
        if bad.size:
            r = bad[0][0]
            raise ValueError(f"{what}: triangle {r} {t[r].tolist()} has a vertex id out of range "
                             f"[0, {len(v)})")
        same = (t[:, 0] == t[:, 1]) | (t[:, 1] == t[:, 2]) | (t[:, 2] == t[:, 0])
        scale = float(np.ptp(v, axis=0).max()) or 1.0
        area = self.triangle_areas()
        flat = same | (area <= 1e-10 * scale * scale)
        if flat.any():
            r = int(np.argmax(flat))
            raise ValueError(f"{what}: triangle {r} {t[r].tolist()} is degenerate (zero area)")
        rounded = np.round(v / (1e-9 * scale))
        _, first, counts = np.unique(rounded, axis=0, return_index=True, return_counts=True)
        if np.any(counts > 1):
            d = np.sort(first[counts > 1])[0]
            twin = int(np.nonzero(np.all(rounded == rounded[d], axis=1))[0][1])
            raise ValueError(f"{what}: vertices {d} and {twin} are duplicates (same position "
                             f"{v[d].tolist()}); merge them so the surface is connected")
        used = np.zeros(len(v), dtype=bool)
        used[t.ravel()] = True
        if not used.all():
            raise ValueError(f"{what}: vertex {int(np.argmin(used))} is in no triangle")
        directed = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
        d_unique, d_count = np.unique(directed, axis=0, return_counts=True)
        if np.any(d_count > 1):
            e = d_unique[d_count > 1][0].tolist()
            raise ValueError(f"{what}: inconsistent winding: edge {e} runs the same way in two "
                             f"triangles (or an edge is shared by more than two)")
        undirected, u_count = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
        if np.any(u_count > 2):
            raise ValueError(f"{what}: edge {undirected[u_count > 2][0].tolist()} is shared by "
                             f"more than two triangles (not a surface)")
        if closed:
            if np.any(u_count != 2):
                e = undirected[u_count != 2][0].tolist()
                raise ValueError(f"{what}: not closed: edge {e} belongs to only one triangle")
            if self.volume() <= 0:
                raise ValueError(f"{what}: triangles are wound inside out (negative volume "
                                 f"{self.volume():.3g}); reverse their order")
        return self


# ---------------------------------------------------------------------- makers
def block_lattice(lower, upper, spacing, what="block", inside=None):
    """Points (n, 3) of a cubic lattice of `spacing` filling the box [lower, upper], each
    half a spacing in from its faces, kept where inside(points) is True (if given); `what`
    names the block in the errors."""
    counts = np.floor((upper - lower) / spacing + 1e-9).astype(int)
    if np.any(counts < 1):
        raise ValueError(f"{what} lower={lower.tolist()} upper={upper.tolist()} is smaller "
                         f"than one particle spacing ({spacing})")
    axes = [lower[a] + spacing * (0.5 + np.arange(counts[a])) for a in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    if inside is not None:
        keep = np.asarray(inside(pts.copy()), dtype=bool).reshape(-1)
        if keep.shape != (len(pts),):
            raise ValueError("inside(positions) must return one bool per lattice point")
        if not keep.any():
            raise ValueError(f"{what} lower={lower.tolist()} upper={upper.tolist()}: "
                             f"inside() keeps no particle")
        pts = pts[keep]
    return pts


def grid(size=(1.0, 1.0), resolution=(16, 16), origin=(0.0, 0.0, 0.0), plane="xz"):
    """A rectangular sheet of resolution[0] x resolution[1] vertices spanning size [m] from
    `origin` (its first corner) along the plane's two axes ("xz", "xy", "yz" or a pair of
    3-vectors). Quads are split along alternating diagonals, so the sheet has no preferred
    fold direction."""
    nu, nv = (int(r) for r in resolution)
    if nu < 2 or nv < 2:
        raise ValueError(f"resolution={resolution!r}: need at least 2 x 2 vertices")
    u_axis, v_axis = (np.asarray(a, dtype=float) for a in (PLANES[plane] if isinstance(
        plane, str) else plane))
    su, sv = (float(s) for s in size)
    iu, iv = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    x = (np.asarray(origin, dtype=float) + (iu[..., None] * su / (nu - 1)) * u_axis
         + (iv[..., None] * sv / (nv - 1)) * v_axis).reshape(-1, 3)
    tris = []
    for i in range(nu - 1):
        for j in range(nv - 1):
            a, b, c, d = i * nv + j, (i + 1) * nv + j, (i + 1) * nv + j + 1, i * nv + j + 1
            if (i + j) % 2 == 0:
                tris += [(a, d, c), (a, c, b)]
            else:
                tris += [(a, d, b), (b, d, c)]
    mesh = TriangleMesh(x, np.array(tris, dtype=np.int64))
    mesh.grid_shape = (nu, nv)
    return mesh


def disc(radius=0.5, spacing=0.04, center=(0.0, 0.0, 0.0), plane="xz"):
    """A round sheet (a tablecloth) of `radius` [m] in `plane` about `center`: the square grid
    of `spacing` [m] cut to half a spacing outside the circle, the vertices outside it then
    moved in onto it, so the rim is round rather than stepped."""
    radius, spacing = float(radius), float(spacing)
    if not (np.isfinite(radius) and np.isfinite(spacing) and 0 < spacing < radius):
        raise ValueError(f"disc: need 0 < spacing ({spacing!r}) < radius ({radius!r})")
    n = 2 * int(np.ceil(radius / spacing)) + 1
    half = (n - 1) / 2 * spacing
    u_axis, v_axis = (np.asarray(a, dtype=float) for a in (PLANES[plane] if isinstance(
        plane, str) else plane))
    sheet = grid((2 * half, 2 * half), (n, n), (0.0, 0.0, 0.0), "xz")
    uv = sheet.vertices[:, [0, 2]] - half
    inside = np.hypot(uv[:, 0], uv[:, 1]) <= radius + 0.5 * spacing
    tris = sheet.triangles[inside[sheet.triangles].all(axis=1)]
    used = np.zeros(len(uv), bool)
    used[tris.ravel()] = True
    ids = np.cumsum(used) - 1
    uv, tris = uv[used], ids[tris]
    reach = np.hypot(uv[:, 0], uv[:, 1])
    out = reach > radius
    uv[out] *= (radius / reach[out])[:, None]
    x = np.asarray(center, dtype=float) + uv[:, :1] * u_axis + uv[:, 1:] * v_axis
    return TriangleMesh(x, tris)


def grid_structural_edges(mesh):
    """For a grid sheet: the edges along its two axes (warp and weft), sorted (low, high)."""
    nu, nv = mesh.grid_shape
    ids = np.arange(nu * nv).reshape(nu, nv)
    pairs = np.concatenate([np.stack([ids[:-1].ravel(), ids[1:].ravel()], 1),
                            np.stack([ids[:, :-1].ravel(), ids[:, 1:].ravel()], 1)])
    return np.unique(np.sort(pairs, axis=1), axis=0)


def grid_diagonals(mesh):
    """For a grid sheet: both diagonals of every quad (shear springs)."""
    nu, nv = mesh.grid_shape
    ids = np.arange(nu * nv).reshape(nu, nv)
    return np.concatenate([np.stack([ids[:-1, :-1].ravel(), ids[1:, 1:].ravel()], 1),
                           np.stack([ids[1:, :-1].ravel(), ids[:-1, 1:].ravel()], 1)])


def icosphere(subdivisions=2, radius=1.0, center=(0.0, 0.0, 0.0)):
    """A sphere of 20 * 4^s triangles, vertices on the sphere, wound outward."""
    if not isinstance(subdivisions, (int, np.integer)) or not 0 <= subdivisions <= 7:
        raise ValueError(f"subdivisions={subdivisions!r}: expected an integer in [0, 7]")
    p = (1 + 5 ** 0.5) / 2
    v = [(-1, p, 0), (1, p, 0), (-1, -p, 0), (1, -p, 0), (0, -1, p), (0, 1, p),
         (0, -1, -p), (0, 1, -p), (p, 0, -1), (p, 0, 1), (-p, 0, -1), (-p, 0, 1)]
    t = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(a, dtype=float) / np.linalg.norm(a) for a in v]
    for _ in range(subdivisions):
        mid, new = {}, []

        def midpoint(a, b):
            k = (min(a, b), max(a, b))
            if k not in mid:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                mid[k] = len(verts) - 1
            return mid[k]
        for a, b, c in t:
            ab, bc, ca = midpoint(a, b), midpoint(b, c), midpoint(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        t = new
    return TriangleMesh(np.asarray(center, float) + radius * np.array(verts),
                        np.array(t, dtype=np.int64))


# ---------------------------------------------------------------------- files
def load_obj(path):
    """Vertices and triangles of a Wavefront OBJ (polygons are fanned into triangles)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such mesh file")
    verts, tris = [], []
    for lineno, line in enumerate(path.read_text().splitlines(), 1):
        parts = line.split()
        try:
            if parts and parts[0] == "v":
                verts.append([float(s) for s in parts[1:4]])
            elif parts and parts[0] == "f":
                ids = [int(s.split("/")[0]) for s in parts[1:]]
                ids = [i - 1 if i > 0 else len(verts) + i for i in ids]
                tris += [(ids[0], ids[k], ids[k + 1]) for k in range(1, len(ids) - 1)]
        except ValueError:
            raise ValueError(f"{path}:{lineno}: cannot read {line.strip()!r}") from None
    return TriangleMesh(np.array(verts, dtype=float).reshape(-1, 3),
                        np.array(tris, dtype=np.int64).reshape(-1, 3))


def save_obj(path, mesh):
    lines = [f"v {a:.6f} {b:.6f} {c:.6f}" for a, b, c in mesh.vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.triangles]
    Path(path).write_text("\n".join(lines) + "\n")


# ---------------------------------------------------------------------- solids (rigid bodies)
def box_mesh(size=(1.0, 1.0, 1.0)):
    """A closed box of `size` [m] centred on the origin (12 triangles, wound outward)."""
    e = 0.5 * np.asarray(size, dtype=float)
    v = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * e
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    return TriangleMesh(v, np.array(tris))


def capsule_mesh(radius=0.5, length=1.0, segments=16, rings=8):
    """A closed capsule along x: a cylinder of `length` [m] between two hemispheres."""
    verts, rows = [], []
    for k in range(2 * rings + 2):            # latitude rows, two at the cylinder's ends
        half = k <= rings
        phi = np.pi * (k if half else k - 1) / (2 * rings)
        x = -np.cos(phi) * radius + (-0.5 if half else 0.5) * length
        ring = radius * np.sin(phi)
        rows.append(len(verts))
        for s in range(segments):
            a = 2 * np.pi * s / segments
            verts.append((x, ring * np.cos(a), ring * np.sin(a)))
    tris = []
    for k in range(len(rows) - 1):
        for s in range(segments):
            a, b = rows[k] + s, rows[k] + (s + 1) % segments
            c, d = rows[k + 1] + s, rows[k + 1] + (s + 1) % segments
            tris += [(a, b, c), (b, d, c)]
    mesh = TriangleMesh(verts, np.array(tris))
    return _weld(mesh)


def torus(major=0.5, minor=0.2, segments=24, sides=12):
    """A closed torus around y: tube radius `minor` [m] at distance `major` from the axis."""
    verts = []
    for i in range(segments):
        u = 2 * np.pi * i / segments
        for j in range(sides):
            w = 2 * np.pi * j / sides
            r = major + minor * np.cos(w)
            verts.append((r * np.cos(u), minor * np.sin(w), r * np.sin(u)))
    tris = []
    for i in range(segments):
        for j in range(sides):
            a, b = i * sides + j, i * sides + (j + 1) % sides
            c, d = ((i + 1) % segments) * sides + j, ((i + 1) % segments) * sides + (j + 1) % sides
            tris += [(a, b, c), (b, d, c)]
    return TriangleMesh(verts, np.array(tris))


def _weld(mesh, tol=1e-9):
    """Merge coincident vertices (the poles of a capsule) and drop collapsed triangles."""
    key = np.round(mesh.vertices / tol).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    tris = inverse.reshape(-1)[mesh.triangles]
    ok = (tris[:, 0] != tris[:, 1]) & (tris[:, 1] != tris[:, 2]) & (tris[:, 2] != tris[:, 0])
    return TriangleMesh(mesh.vertices[first], tris[ok])


def winding_numbers(mesh, points, chunk=2048):
    """Generalised winding number of each point (1 inside a closed mesh, 0 outside): the sum
    of the solid angles of its triangles seen from the point, over 4 pi."""
    p = np.asarray(points, dtype=float)
    tri = mesh.vertices[mesh.triangles]                       # (m, 3, 3)
    out = np.empty(len(p))
    for s in range(0, len(p), chunk):
        d = tri[None] - p[s:s + chunk, None, None, :]         # (k, m, 3, 3)
        a, b, c = d[:, :, 0], d[:, :, 1], d[:, :, 2]
        la, lb, lc = (np.linalg.norm(v, axis=-1) for v in (a, b, c))
        num = np.einsum("kmi,kmi->km", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("kmi,kmi->km", a, b) * lc
               + np.einsum("kmi,kmi->km", b, c) * la + np.einsum("kmi,kmi->km", c, a) * lb)
        out[s:s + chunk] = 2 * np.arctan2(num, den).sum(axis=1) / (4 * np.pi)
    return out


def closest_points(mesh, points, chunk=1024):
    """The closest point on the mesh surface to each point, and its distance."""
    p = np.asarray(points, dtype=float)
    tri = mesh.vertices[mesh.triangles]
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    best_q, best_d = np.empty_like(p), np.full(len(p), np.inf)
    for s in range(0, len(p), chunk):
        q = p[s:s + chunk, None, :]                           # (k, 1, 3)
        # Projection onto each triangle's plane, kept where it falls inside the triangle.
        proj = q - np.einsum("kmi,mi->km", q - a, n)[..., None] * n
        inside = np.ones(proj.shape[:2], dtype=bool)
        for u, v in ((a, b), (b, c), (c, a)):
            inside &= np.einsum("kmi,mi->km", np.cross(v - u, proj - u), n) >= 0
        cands = [np.where(inside[..., None], proj, np.inf)]
        for u, v in ((a, b), (b, c), (c, a)):                 # else the nearest edge point
            e = v - u
            t = np.clip(np.einsum("kmi,mi->km", q - u, e) / np.maximum(
                np.einsum("mi,mi->m", e, e), 1e-300), 0, 1)
            cands.append(u + t[..., None] * e)
        cands = np.stack(cands)                                # (4, k, m, 3)
        dist = np.linalg.norm(np.nan_to_num(cands - q, posinf=1e30), axis=-1)
        flat = dist.reshape(-1, dist.shape[1], dist.shape[2]).transpose(1, 0, 2).reshape(
            dist.shape[1], -1)
        k = flat.argmin(axis=1)
        rows = np.arange(len(k))
        cand = cands.transpose(1, 0, 2, 3).reshape(len(k), -1, 3)
        best_q[s:s + chunk] = cand[rows, k]
        best_d[s:s + chunk] = flat[rows, k]
    return best_q, best_d
