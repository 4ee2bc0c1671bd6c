"""Force fields for force-driven scenes (Scene(integrator=...)): forces that depend on a
particle's position, velocity, mass and the time. Each is a small class with one @ti.func,

    force(self, x, v, m, t) -> ti.Vector  [N]

whose parameters are plain Python numbers read inside it (Taichi bakes them in, so each
field instance compiles its kernel once). A user's own field is written the same way: see
the Swirl in demos/custom_constraint.py (docs/EXTENDING.md).

Damped springs are not a field (they act between pairs): Scene.add_springs.
"""
import numpy as np
import taichi as ti

from .checks import positive, vec3


@ti.data_oriented
class ForceField:
    """Base class: subclass it, decorate the subclass with @ti.data_oriented, and write
    force(self, x, v, m, t) as a @ti.func returning the force [N] on one particle."""

    def potential(self, x, m):
        """Potential energy [J] of particles at x (n, 3) with masses m (n,), for the energy
        in the stats; None when the field is not conservative."""
        return None


@ti.data_oriented
class Gravity(ForceField):
    """m g, with g [m/s^2] a 3-vector (force-driven scenes add the scene's gravity)."""

    def __init__(self, g=(0.0, -9.81, 0.0)):
        self.g = tuple(vec3(g, "g"))

    @ti.func
    def force(self, x, v, m, t):
        return m * ti.Vector([self.g[0], self.g[1], self.g[2]])

    def potential(self, x, m):
        return float(-(m[:, None] * x * np.asarray(self.g)).sum())


@ti.data_oriented
class Wind(ForceField):
    """A uniform wind of `velocity` [m/s] pulling each particle with drag coefficient
    `drag` [kg/s]: f = drag (velocity - v)."""

    def __init__(self, velocity, drag=0.1):
        self.w = tuple(vec3(velocity, "velocity"))
        self.drag = positive(drag, "drag", allow_zero=True)

    @ti.func
    def force(self, x, v, m, t):
        return self.drag * (ti.Vector([self.w[0], self.w[1], self.w[2]]) - v)


@ti.data_oriented
class Drag(ForceField):
    """Air drag: f = -linear v - quadratic |v| v  ([kg/s] and [kg/m])."""

    def __init__(self, linear=0.0, quadratic=0.0):
        self.linear = positive(linear, "linear", allow_zero=True)
        self.quadratic = positive(quadratic, "quadratic", allow_zero=True)

    @ti.func
    def force(self, x, v, m, t):
        return -(self.linear + self.quadratic * v.norm()) * v


@ti.data_oriented
class Vortex(ForceField):
    """A swirl about the axis through `center` along `axis`: a tangential acceleration
    `strength` [m/s^2] at distance `radius` [m], falling off as r / (r^2 + radius^2) outside
    its core, plus an optional inward pull `inflow` [m/s^2] that keeps particles near it."""

    def __init__(self, center=(0, 0, 0), axis=(0, 1, 0), strength=5.0, radius=0.5,
                 inflow=0.0):
        self.c = tuple(vec3(center, "center"))
        a = vec3(axis, "axis")
        if np.linalg.norm(a) == 0:
            raise ValueError("axis: must not be zero")
        self.a = tuple(a / np.linalg.norm(a))
        self.strength, self.inflow = float(strength), float(inflow)
        self.radius = positive(radius, "radius")

    @ti.func
    def force(self, x, v, m, t):
        a = ti.Vector([self.a[0], self.a[1], self.a[2]])
        d = x - ti.Vector([self.c[0], self.c[1], self.c[2]])
        radial = d - d.dot(a) * a
        r2 = radial.norm_sqr()
        scale = 2.0 * self.radius / (r2 + self.radius * self.radius)
        return m * scale * (self.strength * a.cross(radial) - self.inflow * radial)


@ti.data_oriented
class Attractor(ForceField):
    """A point attractor: acceleration `strength` / (d^2 + softening^2) towards `center`
    (negative strength repels); `softening` [m] keeps it finite at the centre."""

    def __init__(self, center=(0, 0, 0), strength=1.0, softening=0.1):
        self.c = tuple(vec3(center, "center"))
        self.strength = float(strength)
        self.softening = positive(softening, "softening")

    @ti.func
    def force(self, x, v, m, t):
        d = ti.Vector([self.c[0], self.c[1], self.c[2]]) - x
        r2 = d.norm_sqr() + self.softening * self.softening
        return m * self.strength * d / (r2 * ti.sqrt(r2))


@ti.data_oriented
class Turbulence(ForceField):
    """Curl noise (Bridson et al. 2007): the curl of a smooth vector potential made of a few
    sine waves drifting in time, so the flow has no divergence (particles swirl, they do not
    bunch up). `strength` [m/s^2], `scale` [m] (the eddy size), `speed` [1/s] (how fast the
    pattern changes); f = m * strength * curl(psi)."""

    WAVES = ((1.0, 1.7, 0.6), (2.3, 0.8, 1.9), (0.7, 2.9, 1.3))

    def __init__(self, strength=2.0, scale=0.5, speed=0.5):
        self.strength, self.speed = float(strength), float(speed)
        self.scale = positive(scale, "scale")

    @ti.func
    def force(self, x, v, m, t):
        p = x / self.scale
        curl = ti.Vector([0.0, 0.0, 0.0])
        for w in ti.static(self.WAVES):
            # psi = (sin(k1 y + s t), sin(k2 z + s t), sin(k3 x + s t)), curl taken by hand
            s = self.speed * t
            dy = w[0] * ti.cos(w[0] * p[1] + s)          # d psi_x / dy
            dz = w[1] * ti.cos(w[1] * p[2] + s)          # d psi_y / dz
            dx = w[2] * ti.cos(w[2] * p[0] + s)          # d psi_z / dx
            curl += ti.Vector([-dz, -dx, -dy])
        return m * self.strength * curl / 3.0
