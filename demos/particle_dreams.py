"""Particle dreams: a force-driven particle effect after Karl Sims' "Particle Dreams"
(1988). Three fountains spray particles into a vortex stirred by curl-noise turbulence;
gravity pulls them down, air drag slows them, they bounce on the floor, and each is
recycled to its fountain at the end of its lifetime. No constraints between particles:
forces, a symplectic Euler step and a floor. Each particle is drawn with a short trail (its
velocity over the last 0.05 s), as Sims drew his."""
import numpy as np
import taichi as ti

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "particle_dreams"
description = "fountains of particles in a vortex and turbulence, bouncing, recycled"
frames = 480
camera = dict(position=(0.0, 3.0, 5.6), lookat=(0.0, 0.8, 0.0))
SPREAD = 0.25          # the width of a fountain's cone (its horizontal speed over its vertical)
TRAIL = 0.05           # [s]: each particle is drawn with the path of its last 0.05 s behind it
FOUNTAINS = [((-0.9, 0.05, 0.0), (0.95, 0.45, 0.2)), ((0.9, 0.05, 0.0), (0.3, 0.6, 0.95)),
             ((0.0, 0.05, -0.9), (0.95, 0.85, 0.35))]


@ti.func
def _uniform(i, life, k, seed):
    """A number in [0, 1) hashed from particle i, its life count and the draw k (PCG hash,
    O'Neill 2014): the same every run and after World.load, where ti.random's state would
    neither be saved nor repeat."""
    h = ti.u32(i) * ti.u32(0x9E3779B1) ^ ti.u32(life) * ti.u32(0x85EBCA77) ^ \
        ti.u32(k * 0x632BE5AB + seed)
    h = h * ti.u32(747796405) + ti.u32(2891336453)
    h = ((h >> ((h >> ti.u32(28)) + ti.u32(4))) ^ h) * ti.u32(277803737)
    h = (h >> ti.u32(22)) ^ h
    return ti.f32(h >> ti.u32(8)) / 16777216.0


@ti.func
def _energy(x, v, m, g):
    return m * (0.5 * v.norm_sqr() - g.dot(x))


@ti.kernel
def _recycle(x: ti.types.ndarray(), v: ti.types.ndarray(), inv_mass: ti.types.ndarray(),
             gravity: ti.types.ndarray(), age: ti.types.ndarray(), lives: ti.types.ndarray(),
             source: ti.types.ndarray(), lifetime: float, speed: float, h: float,
             seed: ti.i32, work: ti.types.ndarray()):
    """Age every particle by h. Before its birth (age < 0) it waits, held still, at its
    fountain; one past its lifetime starts again there. work[0] += the energy (kinetic and
    gravity's) this gives or takes."""
    g = gravity[0]
    total = 0.0         # a reduction (thread-local sums), not an atomic add per particle
    for i in range(x.shape[0]):
        m = 1.0 / inv_mass[i]
        before = _energy(x[i], v[i], m, g)
        age[i] += h
        if age[i] < 0:              # not born yet: waiting, still, in its fountain's mouth
            x[i] = ti.Vector([source[i, 0], source[i, 1], source[i, 2]])
            v[i] = ti.Vector([0.0, 0.0, 0.0])
        elif age[i] > lifetime or age[i] < h:          # recycled, or just born
            if age[i] > lifetime:
                age[i] -= lifetime
            lives[i] += 1
            x[i] = ti.Vector([source[i, 0], source[i, 1], source[i, 2]])
            r = ti.Vector([_uniform(i, lives[i], k, seed) for k in ti.static(range(3))])
            spread = ti.Vector([r[0] - 0.5, 0.0, r[1] - 0.5]) * SPREAD
            v[i] = speed * (ti.Vector([0.0, 1.0, 0.0]) + spread) * (0.8 + 0.4 * r[2])
        total += _energy(x[i], v[i], m, g) - before
    work[0] += total


class Lifetimes(u.Constraint):
    """Recycles particles at the end of their lifetime [s] (a group with no constraint: it
    only acts at the end of each substep)."""

    name = "lifetimes"

    def __init__(self, sources, lifetime, speed, rng, colors=None):
        self.sources = np.asarray(sources, dtype=float)
        self.colors = None if colors is None else np.asarray(colors, dtype=float)
        self.lifetime, self.speed = float(lifetime), float(speed)
        # Births staggered over the first lifetime, so the flow is steady from then on.
        self.ages = -rng.uniform(0, lifetime, len(self.sources))
        self.seed = int(rng.integers(1 << 30))

    def attach(self, world):
        from unified import runtime
        self.age = ti.ndarray(runtime.real(), len(self.sources))
        self.lives = ti.ndarray(ti.i32, len(self.sources))
        self.source = ti.ndarray(runtime.real(), (len(self.sources), 3))
        self.source.from_numpy(self.sources.astype(runtime.np_real()))
        self._work = ti.ndarray(runtime.real(), 1)
        self.reset(world)

    def work(self, world):
        """[J] since the start: the energy the rebirths gave (a particle shot up anew) and
        took (one that had fallen and slowed, or waited in its fountain's mouth)."""
        return float(self._work.to_numpy()[0])

    def reset(self, world):
        from unified import runtime
        self.age.from_numpy(self.ages.astype(runtime.np_real()))
        self.lives.fill(0)
        self._work.fill(0.0)

    def end_substep(self, world, h):
        ps = world.particles
        _recycle(ps.x, ps.v, ps.inv_mass, world.gravity_vec, self.age, self.lives, self.source,
                 self.lifetime, self.speed, h, self.seed, self._work)

    def residual(self, world):
        return {"oldest": float(self.age.to_numpy().max())}

    def segments(self, world):
        """Trails: from each born particle back along its velocity for TRAIL s, in its
        fountain's colour."""
        ps = world.particles
        born = self.age.to_numpy() > 0
        x, v = ps.x.to_numpy()[born], ps.v.to_numpy()[born]
        lines = np.stack([x, x - TRAIL * v], axis=1)
        return lines, None if self.colors is None else self.colors[born]


def build(count=6000, lifetime=3.0, speed=6.0, substeps=2, seed=1, **settings):
    """`count` particles (a third per fountain) living `lifetime` s each, shot up at about
    `speed` m/s (a jet 1.8 m high without the air)."""
    scene = u.Scene(name=name, substeps=substeps, radius=0.012, integrator="symplectic_euler",
                    particle_collisions=False, seed=seed, **settings)
    rng = np.random.default_rng(seed)
    per = count // len(FOUNTAINS)
    sources = []
    for (origin, color) in FOUNTAINS:
        start = np.tile(origin, (per, 1))           # waiting to be born
        scene.add_particles(start, mass=[0.01] * per, name=f"fountain{len(sources) // per}",
                            color=color).draw_radius = 0.02
        sources += [origin] * per
    # The vortex's inward pull and a rough floor keep the landed spray near the fountains
    # (with 1.5 m/s^2 and friction 0.1 it slid 4.5 m out, and half of it left the picture).
    scene.add_force(u.Vortex(center=(0, 0, 0), axis=(0, 1, 0), strength=5.0, radius=0.8,
                             inflow=4.0))
    scene.add_force(u.Turbulence(strength=2.0, scale=0.6, speed=0.7))
    scene.add_force(u.Drag(linear=0.004, quadratic=0.002))
    scene.add_plane(friction=0.8, restitution=0.6)
    colors = np.repeat([c for _, c in FOUNTAINS], per, axis=0)
    scene.add_constraint(Lifetimes(sources, lifetime, speed, rng, colors))
    watch_energy(scene)     # the fountains, the vortex and the turbulence do work (check)
    return scene


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN in the particles"
    assert x[:, 1].min() > -1e-3, "a particle went through the floor"
    assert_no_energy_gain(world)
    group = world.group("lifetimes")
    oldest = group.residual(world)["oldest"]
    assert oldest <= group.lifetime + 1e-6 or world.time == 0, "a particle outlived its lifetime"
    if world.time > group.lifetime:         # the flow is steady: every fountain stands high
        for k, (origin, _) in enumerate(FOUNTAINS):
            jet = world.positions(f"fountain{k}")
            jet = jet[np.hypot(*(jet - origin)[:, [0, 2]].T) < 0.3]
            top = np.percentile(jet[:, 1], 90) if len(jet) > 20 else 0.0
            assert top > 0.75, f"fountain {k} rises only {top:.2f} m (90% of its jet lower)"
