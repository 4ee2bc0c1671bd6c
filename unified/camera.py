"""The view: an orbit camera (GGUI's perspective: `fov` is the vertical angle) that can
frame a box, follow what moves, and project points to pixels; and the window's place on the
screen. Numpy only, so the framing can be computed and tested without a window."""
import math

import numpy as np


class OrbitCamera:
    """A camera orbiting `lookat` at `distance`, from yaw/pitch angles [rad]."""

    def __init__(self, position, lookat, up=(0, 1, 0), fov=45.0):
        self.lookat = np.asarray(lookat, dtype=float)
        offset = np.asarray(position, dtype=float) - self.lookat
        self.distance = max(float(np.linalg.norm(offset)), 1e-6)
        self.yaw = math.atan2(offset[0], offset[2])
        self.pitch = math.asin(np.clip(offset[1] / self.distance, -1, 1))
        self.up, self.fov = tuple(up), float(fov)
        self._following = False

    @classmethod
    def framing(cls, lower, upper, fov=45.0):
        """A camera that sees the whole box [lower, upper] from the front, a little above."""
        lower, upper = np.asarray(lower, float), np.asarray(upper, float)
        center = 0.5 * (lower + upper)
        radius = max(0.5 * float(np.linalg.norm(upper - lower)), 1e-3)
        distance = 1.1 * radius / math.sin(math.radians(fov) / 2)
        direction = np.array([0.45, 0.4, 0.8])
        direction /= np.linalg.norm(direction)
        return cls(center + distance * direction, center, fov=fov)

    def position(self):
        cp = math.cos(self.pitch)
        return self.lookat + self.distance * np.array(
            [cp * math.sin(self.yaw), math.sin(self.pitch), cp * math.cos(self.yaw)])

    def orbit(self, d_yaw, d_pitch):
        self.yaw += d_yaw
        self.pitch = float(np.clip(self.pitch + d_pitch, -1.5, 1.5))

    def zoom(self, factor):
        self.distance = float(np.clip(self.distance * factor, 1e-3, 1e4))

    def basis(self):
        """Unit (right, up, forward) of the view."""
        forward = self.lookat - self.position()
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, self.up)
        right /= np.linalg.norm(right)
        return right, np.cross(right, forward), forward

    def fit(self, lower, upper, aspect, margin=0.85):
        """(lookat, distance) from this view's direction that show the box [lower, upper]
        whole, within `margin` of the image's half-width and half-height."""
        lower, upper = np.asarray(lower, float), np.asarray(upper, float)
        center = 0.5 * (lower + upper)
        corners = np.array([[(lower, upper)[i >> k & 1][k] for k in range(3)]
                            for i in range(8)]) - center
        right, up, forward = self.basis()
        half = math.tan(math.radians(self.fov) / 2) * margin
        need = np.maximum(np.abs(corners @ right) / (half * aspect), np.abs(corners @ up) / half)
        return center, float(max(np.max(need - corners @ forward), 1e-3))

    def follow(self, lower, upper, aspect, ease=0.15):
        """Move a step of `ease` towards the view that fits the box (the first call jumps):
        a camera that keeps the action in frame as it spreads or gathers."""
        center, distance = self.fit(lower, upper, aspect)
        k = ease if self._following else 1.0
        self._following = True
        self.lookat = self.lookat + k * (center - self.lookat)
        self.distance += k * (distance - self.distance)

    def project(self, points, res):
        """Pixel coordinates (n, 2) of `points` in an image of `res` (width, height), and
        whether each lies in the image in front of the camera (GGUI's perspective: `fov`
        is the vertical angle)."""
        eye = self.position()
        right, up, forward = self.basis()
        rel = np.asarray(points, float) - eye
        depth = rel @ forward
        half = math.tan(math.radians(self.fov) / 2)
        aspect = res[0] / res[1]
        with np.errstate(divide="ignore", invalid="ignore"):
            nx = (rel @ right) / (depth * half * aspect)
            ny = (rel @ up) / (depth * half)
        pixels = np.stack([(nx + 1) * res[0] / 2, (1 - ny) * res[1] / 2], axis=1)
        inside = (depth > 0) & (np.abs(nx) <= 1) & (np.abs(ny) <= 1)
        return pixels, inside

    def apply(self, cam):
        cam.position(*self.position())
        cam.lookat(*self.lookat)
        cam.up(*self.up)
        cam.fov(self.fov)


def screen_size():
    """(width, height) of the screen in pixels, or None where it cannot be told (tkinter
    missing or no display)."""
    try:
        import tkinter
        root = tkinter.Tk()
        root.withdraw()
        size = root.winfo_screenwidth(), root.winfo_screenheight()
        root.destroy()
        return size
    except Exception:       # no tkinter, no display: GGUI's defaults
        return None


def fit_window(res, screen, margin=0.9):
    """A window size (the same shape, at most `margin` of the screen) and a position that
    keep the window inside the screen."""
    if screen is None:
        return tuple(res), (100, 100)
    scale = min(1.0, margin * screen[0] / res[0], margin * screen[1] / res[1])
    size = tuple(max(16, int(v * scale) // 2 * 2) for v in res)
    return size, tuple(max(0, (s - v) // 2) for s, v in zip(screen, size))
