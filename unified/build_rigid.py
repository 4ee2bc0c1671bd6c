"""Building rigid bodies into a Scene: shapes voxelised into particles 2r apart (a solid
lattice), each particle's signed distance to the body's surface for deep contacts, and the
one ShapeMatching group all bodies share. Used by Scene.add_rigid; nothing here runs during a
step.

A shape is a Box(size), Sphere(radius), Capsule(radius, length) (along its local x) or any
closed TriangleMesh (for example load_obj(path)). The body is the particle lattice: its mass
is spread equally over the particles, its inertia is theirs (each a small cube of side 2r),
and its surface for the signed distances and for drawing is the shape's own.
"""
import hashlib
from dataclasses import dataclass

import numpy as np

from .checks import positive, vec3
from . import geometry
from .quaternion import from_rotation, to_matrix as quaternion_matrix
from .constraints.rigid import ShapeMatching
from .particles import RIGID


def _positive(value, what):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what}={value!r}: expected a number > 0") from None
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{what}={value!r}: expected a finite number > 0")
    return v


@dataclass
class Box:
    size: tuple = (1.0, 1.0, 1.0)

    def __post_init__(self):
        size = np.asarray(self.size, dtype=float).reshape(-1)
        if size.shape != (3,) or not np.all(np.isfinite(size) & (size > 0)):
            raise ValueError(f"Box: size={self.size!r}: expected three finite lengths > 0 [m]")
        self.size = tuple(size.tolist())

    def extent(self):
        return np.asarray(self.size, dtype=float)

    def lattice(self, d):
        e = np.asarray(self.size, dtype=float)
        n = np.floor(e / d + 1e-9).astype(int)
        if np.any(n < 1):
            return np.zeros((0, 3))
        axes = [(np.arange(n[k]) - (n[k] - 1) / 2) * d for k in range(3)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)

    def sdf(self, p):
        e = 0.5 * np.asarray(self.size, dtype=float)
        q = np.abs(p) - e
        outside = np.linalg.norm(np.maximum(q, 0), axis=1)
        phi = outside + np.minimum(q.max(axis=1), 0)
        grad = np.zeros_like(p)
        k = q.argmax(axis=1)                          # inside: the nearest face's normal
        grad[np.arange(len(p)), k] = np.where(p[np.arange(len(p)), k] >= 0, 1.0, -1.0)
        return phi, grad

    def faces(self, p, d):
        """(n, 3, 3): the outward normals of the (up to three) faces within d/4 of the
        nearest one: a particle on an edge or a corner belongs to every face that meets
        there (contacts of two boxes pick the face that fits, constraints/contact.py).
        Padded with the nearest face's normal."""
        e = 0.5 * np.asarray(self.size, dtype=float)
        q = np.abs(p) - e
        near = q >= q.max(axis=1, keepdims=True) - d / 4
        out = np.zeros((len(p), 3, 3))
        for i in range(len(p)):
            axes = sorted(np.flatnonzero(near[i]), key=lambda a: -q[i, a])
            for slot in range(3):
                a = axes[min(slot, len(axes) - 1)]
                out[i, slot, a] = 1.0 if p[i, a] >= 0 else -1.0
        return out

    def mesh(self):
        return geometry.box_mesh(self.size)


@dataclass
class Sphere:
    radius: float = 0.5

    def __post_init__(self):
        self.radius = _positive(self.radius, "Sphere: radius")

    def extent(self):
        return np.full(3, 2 * self.radius)

    def lattice(self, d):
        k = int(np.floor(self.radius / d)) + 1
        ax = np.arange(-k, k + 1) * d
        p = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)
        return p[np.linalg.norm(p, axis=1) <= self.radius - d / 2 + 1e-9]

    def sdf(self, p):
        r = np.linalg.norm(p, axis=1)
        grad = np.where(r[:, None] > 1e-12, p / np.maximum(r, 1e-12)[:, None], [0.0, 1.0, 0.0])
        return r - self.radius, grad

    def mesh(self):
        return geometry.icosphere(2, self.radius)


@dataclass
class Capsule:
    radius: float = 0.25
    length: float = 1.0          # of the cylinder between the two hemispheres, along x

    def __post_init__(self):
        self.radius = _positive(self.radius, "Capsule: radius")
        length = float(self.length)
        if not (np.isfinite(length) and length >= 0):
            raise ValueError(f"Capsule: length={self.length!r}: expected a finite number >= 0")
        self.length = length

    def extent(self):
        return np.array([self.length + 2 * self.radius, 2 * self.radius, 2 * self.radius])

    def _axis_point(self, p):
        t = np.clip(p[:, 0], -self.length / 2, self.length / 2)
        return np.stack([t, np.zeros_like(t), np.zeros_like(t)], axis=1)

    def lattice(self, d):
        half = self.length / 2 + self.radius
        kx, kr = int(np.floor(half / d)) + 1, int(np.floor(self.radius / d)) + 1
        p = np.stack(np.meshgrid(np.arange(-kx, kx + 1) * d, np.arange(-kr, kr + 1) * d,
                                 np.arange(-kr, kr + 1) * d, indexing="ij"), -1).reshape(-1, 3)
        dist = np.linalg.norm(p - self._axis_point(p), axis=1)
        return p[dist <= self.radius - d / 2 + 1e-9]

    def sdf(self, p):
        off = p - self._axis_point(p)
        r = np.linalg.norm(off, axis=1)
        grad = np.where(r[:, None] > 1e-12, off / np.maximum(r, 1e-12)[:, None],
                        [0.0, 1.0, 0.0])
        return r - self.radius, grad

    def mesh(self):
        return geometry.capsule_mesh(self.radius, self.length)


class MeshShape:
    """Any closed, outward-wound TriangleMesh, voxelised by its winding number."""

    def __init__(self, mesh, what="shape"):
        mesh.validate(closed=True, what=what)
        if mesh.volume() <= 1e-12:
            raise ValueError(f"{what}: the mesh encloses zero volume")
        self._mesh = mesh
        # Same vertices and triangles, same voxels: bodies of one mesh share them.
        self.key = hashlib.sha1(np.ascontiguousarray(mesh.vertices, float).tobytes() +
                                np.ascontiguousarray(mesh.triangles).tobytes()).hexdigest()

    def extent(self):
        return self._mesh.vertices.max(0) - self._mesh.vertices.min(0)

    def lattice(self, d):
        lo, hi = self._mesh.vertices.min(0), self._mesh.vertices.max(0)
        axes = [np.arange(lo[k] + d / 2, hi[k], d) for k in range(3)]
        if any(len(a) == 0 for a in axes):
            return np.zeros((0, 3))
        p = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        return p[geometry.winding_numbers(self._mesh, p) > 0.5]

    def sdf(self, p):
        q, dist = geometry.closest_points(self._mesh, p)
        inside = geometry.winding_numbers(self._mesh, p) > 0.5
        phi = np.where(inside, -dist, dist)
        away = (q - p) * np.where(inside, 1.0, -1.0)[:, None]      # outward
        grad = away / np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-12)
        return phi, grad

    def mesh(self):
        return self._mesh


def as_shape(shape):
    if isinstance(shape, (Box, Sphere, Capsule, MeshShape)):
        return shape
    if isinstance(shape, geometry.TriangleMesh):
        return MeshShape(shape)
    raise ValueError(f"shape={shape!r}: expected Box, Sphere, Capsule or a closed TriangleMesh")


MAX_BODY_PARTICLES = 10_000_000     # a body this size is a mistake, not a memory error
_MESH_VOXELS = {}       # (mesh key, spacing) -> (lattice, phi, grad): a mesh is voxelised once


def _voxels(shape, d):
    """The shape's lattice at spacing d, the signed distance there and its gradient, and the
    normals (k, 3, 3) of the faces each particle lies on (the gradient three times, but on
    a box's edges and corners)."""
    key = (shape.key, d) if isinstance(shape, MeshShape) else None
    if key in _MESH_VOXELS:
        return _MESH_VOXELS[key]
    local = shape.lattice(d)
    phi, grad = shape.sdf(local) if len(local) else (np.zeros(0), np.zeros((0, 3)))
    faces = shape.faces(local, d) if hasattr(shape, "faces") else \
        np.repeat(grad[:, None, :], 3, axis=1)
    if key is not None:
        _MESH_VOXELS[key] = (local, phi, grad, faces)
    return local, phi, grad, faces


def rigid_group(scene):
    if scene._rigid is None:
        scene._rigid = scene.add_constraint(ShapeMatching())
    return scene._rigid


def add_rigid(scene, shape, position, rotation=None, density=None, mass=None, velocity=None,
              angular_velocity=None, name=None, color=None):
    shape = as_shape(shape)
    position = vec3(position, "position")
    q = from_rotation(rotation)
    v = np.zeros(3) if velocity is None else vec3(velocity, "velocity")
    w = np.zeros(3) if angular_velocity is None else vec3(angular_velocity, "angular_velocity")
    d = 2 * scene.radius
    estimate = float(np.prod(np.floor(shape.extent() / d) + 1))
    if estimate > MAX_BODY_PARTICLES:
        raise ValueError(f"{name or 'rigid'}: the shape {shape} would need about "
                         f"{estimate:.3g} particles at spacing 2r = {d} m (at most "
                         f"{MAX_BODY_PARTICLES:.0e} per body); make it smaller or the scene's "
                         f"radius larger")
    local, phi, grad, faces = _voxels(shape, d)
    if len(local) == 0:
        raise ValueError(f"{name or 'rigid'}: the shape {shape} is smaller than one particle "
                         f"(spacing 2r = {d}); make it larger or the scene's radius smaller")
    if mass is None:
        density = positive(1000.0 if density is None else density, "density")
        mass = density * d ** 3 * len(local)
    elif density is not None:
        raise ValueError("give density or mass, not both")
    mass = positive(mass, "mass")
    masses = np.full(len(local), mass / len(local))
    com = local.mean(axis=0)
    rest = local - com
    R = quaternion_matrix(q)
    x = position + rest @ R.T
    handle = scene.add_particles(x, velocities=v + np.cross(w, x - position), mass=masses,
                                 name=name or "rigid", self_collide=False, color=color,
                                 kind="rigid", phase_flags=RIGID)
    group = rigid_group(scene)
    mesh = shape.mesh()
    size = float(np.linalg.norm(rest.max(0) - rest.min(0)) + d)
    handle.rigid_body = group.add_body(handle.start, rest,
                                       np.column_stack([phi, grad, faces.reshape(-1, 9)]),
                                       masses, position, q, v, w, size, d)
    handle.rigid_mesh = geometry.TriangleMesh(mesh.vertices - com, mesh.triangles)
    handle.rigid, handle.show_particles = group, False
    handle.rigid_flat = isinstance(shape, Box)        # drawn with flat faces
    handle.constraints.append(group)
    return handle
