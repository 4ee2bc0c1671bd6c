"""The stage a scene is drawn on: an endless-looking ground and the shadows cast onto it.

The ground is a checkerboard that fades into the background far from the scene, so there is
no false horizon at the edge of a quad. Shadows are planar projections (Blinn 1988, "Me and
my (fake) shadow"): every drawn point is moved along the light's direction onto the ground
and drawn there in a darker shade, darkest where the point is at the ground, so a shadow
shows what touches what. All of it is numpy geometry; render.py draws it.
"""
import math

import numpy as np

from .constraints.colliders import BOX, PLANE

TILES_PER_SIZE = 6      # tiles across the scene's size
REACH = 6.0             # the ground's least half-width in scene sizes
MAX_TILES = 160         # across its width at most (larger tiles where it reaches far)
# Albedos: GGUI's lights (render.py) brighten a face towards them by about 1.2.
CHECKER = (0.70, 0.72, 0.75), (0.64, 0.66, 0.70)
HORIZON = 1.1           # the far ground's albedo, as a share of the background colour
SHADOW = 0.4            # the darkest shadow, as a share of the ground's colour
SHADOW_FADE = 1.0       # in scene sizes: a point this high casts no shadow
LIFT = 1e-3             # shadows sit this far above the ground, in scene sizes


class Ground:
    """The scene's ground: `point` and unit `normal` of the plane (+ its tiles to draw)."""

    def __init__(self, point, normal, center, size, light):
        self.point = np.asarray(point, float)
        self.normal = np.asarray(normal, float) / np.linalg.norm(normal)
        self.center, self.size = np.asarray(center, float), float(size)
        light = np.asarray(light, float)
        if np.dot(light, self.normal) > -0.3:       # the light must come from above
            light = light - (np.dot(light, self.normal) + 1.0) * self.normal
        self.light = light / np.linalg.norm(light)
        self.lift = LIFT * self.size

    @classmethod
    def of(cls, world, light=(0.25, -1.0, -0.35)):
        """The ground of a world: its lowest upward plane, else the lowest floor of a box
        container; None where it has neither (orbit, particle_dreams)."""
        up = -np.asarray(world.gravity, float)
        up = up / np.linalg.norm(up) if np.linalg.norm(up) > 0 else np.array([0.0, 1.0, 0.0])
        lo, hi = (np.asarray(b, float) for b in world.bounds)
        center, size = 0.5 * (lo + hi), max(float(np.max(hi - lo)), 1e-3)
        planes, floors = [], []
        for c in world.colliders:
            if c["kind"] == PLANE and np.dot(c["b"], up) > 0.95:
                planes.append((np.dot(c["a"], up), c["a"], c["b"]))
            elif c["kind"] == BOX:
                floors.append((np.dot(c["a"], up), c["a"], up))
        found = sorted(planes, key=lambda p: p[0]) or sorted(floors, key=lambda p: p[0])
        if not found:
            return None
        _, point, normal = found[0]
        return cls(point, normal, center, size, light)

    def basis(self):
        t = np.cross(self.normal, [1.0, 0, 0] if abs(self.normal[0]) < 0.9 else [0, 1.0, 0])
        t /= np.linalg.norm(t)
        return t, np.cross(self.normal, t)

    def tiles(self, background, view_distance=0.0):
        """(vertices (4k, 3), colours (4k, 3), triangles (2k, 3)): the checkerboard, its
        colour fading to `background` towards its edge, which lies well beyond the camera
        (at `view_distance` from the scene)."""
        t, b = self.basis()
        tile = nice_length(self.size / TILES_PER_SIZE)
        reach = max(REACH * self.size, 3.0 * view_distance)
        tile = max(tile, nice_length(2 * reach / MAX_TILES))
        count = int(math.ceil(reach / tile))
        origin = self.center - np.dot(self.center - self.point, self.normal) * self.normal
        # Tiles aligned to the ground's axes through `point`, so they do not shift with bounds.
        shift = np.array([np.dot(origin - self.point, t), np.dot(origin - self.point, b)])
        base = self.point + (np.floor(shift[0] / tile) * tile) * t + \
            (np.floor(shift[1] / tile) * tile) * b
        ij = np.stack(np.meshgrid(np.arange(-count, count), np.arange(-count, count),
                                  indexing="ij"), -1).reshape(-1, 2)
        corners = np.array([(0, 0), (1, 0), (1, 1), (0, 1)])
        uv = (ij[:, None, :] + corners[None]).reshape(-1, 2) * tile
        verts = base + uv[:, :1] * t + uv[:, 1:] * b
        checker = np.repeat((ij.sum(axis=1) % 2), 4)
        colors = np.asarray(CHECKER, float)[checker]
        r = np.linalg.norm(verts - origin, axis=1) / reach
        fade = np.clip((r - 0.4) / 0.6, 0, 1)[:, None] ** 0.7
        colors = (1 - fade) * colors + fade * HORIZON * np.asarray(background, float)
        quads = 4 * np.arange(len(ij))[:, None]
        tris = np.concatenate([quads + [0, 1, 2], quads + [0, 2, 3]])
        return verts.astype(np.float32), colors.astype(np.float32), tris.astype(np.int32)

    def height(self, points):
        return (np.asarray(points) - self.point) @ self.normal

    def project(self, points):
        """Points moved along the light onto the ground (lifted a little against
        z-fighting), and their heights above it."""
        h = self.height(points)
        moved = points + (h / -np.dot(self.light, self.normal))[:, None] * self.light
        # Lower casters' (darker) shadows sit a little higher, so overlapping shadows do not
        # fight over depth and the darkest shows.
        near = np.clip(1 - h / (SHADOW_FADE * self.size), 0, 1)
        return moved + (self.lift * (1 + 2 * near))[:, None] * self.normal, h

    def shade(self, heights):
        """Shadow colours (n, 3) for casters at `heights`: darkest at the ground."""
        base = np.mean(CHECKER, axis=0)
        k = np.clip(np.asarray(heights) / (SHADOW_FADE * self.size), 0, 1)
        depth = (1 - SHADOW) * (1 - k) ** 1.5
        return (base[None] * (1 - depth[:, None])).astype(np.float32)


def nice_length(x):
    """The 1, 2 or 5 times a power of ten nearest above x."""
    p = 10 ** math.floor(math.log10(x))
    return next(m * p for m in (1, 2, 5, 10) if m * p >= x * 0.999)
