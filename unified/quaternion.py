"""Unit quaternions (w, x, y, z): in numpy on the host (arrays of shape (..., 4)) for
builders, measures, rendering and tests, and as ti.func versions for the kernels (rigid
bodies, rods).
"""
import numpy as np
import taichi as ti


def multiply(a, b):
    """The Hamilton product a b."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    w1, v1, w2, v2 = a[..., :1], a[..., 1:], b[..., :1], b[..., 1:]
    return np.concatenate([w1 * w2 - np.sum(v1 * v2, axis=-1, keepdims=True),
                           w1 * v2 + w2 * v1 + np.cross(v1, v2)], axis=-1)


def conjugate(q):
    return np.asarray(q, dtype=float) * np.array([1.0, -1.0, -1.0, -1.0])


def about(axis, angle):
    """The rotation by `angle` [rad] about the unit vector `axis`."""
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * np.asarray(axis, float)])


def to_matrix(q):
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = (q[..., k] for k in range(4))
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z),
                               2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z),
                               2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x),
                               1 - 2 * (x * x + y * y)], -1)], -2)


def from_rotation(rotation):
    """A unit quaternion (w, x, y, z) from None, a quaternion or a 3x3 rotation matrix."""
    if rotation is None:
        return np.array([1.0, 0.0, 0.0, 0.0])
    r = np.asarray(rotation, dtype=float)
    if r.shape == (4,) and np.all(np.isfinite(r)) and np.linalg.norm(r) > 1e-12:
        return r / np.linalg.norm(r)
    if r.shape == (3, 3) and np.all(np.isfinite(r)) and \
            np.allclose(r @ r.T, np.eye(3), atol=1e-6) and np.linalg.det(r) > 0:
        w = np.sqrt(max(1.0 + np.trace(r), 1e-12)) / 2
        if w > 1e-3:
            return np.array([w, (r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w),
                             (r[1, 0] - r[0, 1]) / (4 * w)])
        k = int(np.argmax(np.diag(r)))              # a half turn: use the largest axis
        i, j = (k + 1) % 3, (k + 2) % 3
        s = np.sqrt(max(1.0 + r[k, k] - r[i, i] - r[j, j], 1e-12)) * 2
        q = np.zeros(4)
        q[0] = (r[j, i] - r[i, j]) / s
        q[1 + k], q[1 + i], q[1 + j] = s / 4, (r[i, k] + r[k, i]) / s, (r[j, k] + r[k, j]) / s
        return q / np.linalg.norm(q)
    raise ValueError(f"rotation={rotation!r}: expected a unit quaternion (w, x, y, z) or a "
                     f"3x3 rotation matrix")


# ---------------------------------------------------------------- in kernels
@ti.func
def quat_mul(a, b):
    return ti.Vector([a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                      a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                      a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                      a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]])


@ti.func
def quat_to_matrix(q):
    w, x, y, z = q[0], q[1], q[2], q[3]
    return ti.Matrix([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


@ti.func
def rotation_quat(v):
    """The unit quaternion turning by |v| [rad] about v."""
    angle = v.norm()
    q = ti.Vector([1.0, 0.0, 0.0, 0.0])
    if angle > 1e-12:
        s = ti.sin(0.5 * angle) / angle
        q = ti.Vector([ti.cos(0.5 * angle), s * v[0], s * v[1], s * v[2]])
    return q


@ti.func
def unit(q):
    return q / q.norm()
