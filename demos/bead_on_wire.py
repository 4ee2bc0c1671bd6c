"""Bead on a wire: the lecture's second example. Two beads slide under gravity on a vertical
circular wire of radius 0.5 m: the orange one is held on by a penalty spring towards the
wire (a force), the blue one by projecting it back onto the wire (a constraint, applied after
each integrator step). The spring bead wobbles off the wire by g m / k; the projected one
stays on it to round-off."""
import numpy as np
import taichi as ti

import unified as u
from unified.stats import assert_no_energy_gain, watch_energy

name = "bead_on_wire"
description = "two beads on a circular wire: a penalty spring against a constraint"
frames = 300
camera = dict(position=(1.2, 0.5, 2.2), lookat=(0.0, 0.0, -0.3))
RADIUS = 0.5
BEHIND = -0.6           # the projected bead's wire lies in the plane z = BEHIND


@ti.data_oriented
class WireSpring(u.ForceField):
    """A penalty spring of stiffness k [N/m] pulling a particle towards the circle of
    `radius` about the z axis in the plane z = 0 (and back into that plane). It acts only
    near that plane (|z| < 0.3 m): the projected bead moves in another plane."""

    def __init__(self, radius, stiffness):
        self.radius, self.k = radius, stiffness

    @ti.func
    def force(self, x, v, m, t):
        f = ti.Vector([0.0, 0.0, 0.0])
        d = ti.Vector([x[0], x[1], 0.0])
        r = d.norm()
        if ti.abs(x[2]) < 0.3 and r > 1e-9:
            f = -self.k * (r - self.radius) * d / r - self.k * ti.Vector([0.0, 0.0, x[2]])
        return f

    def potential(self, x, m):
        """k ((r - R)^2 + z^2) / 2 near the plane (the force's potential, for the stats'
        energy; a field without one does work the check cannot count)."""
        near = np.abs(x[:, 2]) < 0.3
        r = np.linalg.norm(x[near, :2], axis=1)
        return float(0.5 * self.k * ((r - self.radius) ** 2 + x[near, 2] ** 2).sum())


class OnWire(u.ScalarConstraint):
    """C = |x - c| - R for one particle: keeps it on the circle (in the xy plane through c)."""

    arity, param_count = 1, 1
    residual_key, mean_key = "max_off_wire", "mean_off_wire"

    @staticmethod
    @ti.func
    def evaluate(p, q):
        d = ti.Vector([p[0, 0], p[0, 1], 0.0])
        r = d.norm()
        n = d / r if r > 1e-12 else ti.Vector([1.0, 0.0, 0.0])
        return r - q[0], ti.Matrix([[n[0], n[1], n[2]]])


def build(integrator="symplectic_euler", stiffness=2000.0, substeps=8, **settings):
    """The beads start at the wire's side (3 o'clock) at rest and swing down and up."""
    scene = u.Scene(name=name, substeps=substeps, radius=0.03, integrator=integrator,
                    particle_collisions=False, **settings)
    spring = scene.add_particles([[RADIUS, 0, 0]], mass=[0.1], name="spring_bead",
                                 color=(0.9, 0.55, 0.2))
    projected = scene.add_particles([[RADIUS, 0, BEHIND]], mass=[0.1], name="projected_bead",
                                    color=(0.25, 0.5, 0.85))
    spring.draw_radius = projected.draw_radius = 0.045
    spring.label = f"front: a penalty spring (k = {stiffness:g} N/m) holds the bead"
    projected.label = "back: a constraint projects the bead onto its wire"
    scene.add_force(WireSpring(RADIUS, stiffness))
    scene.add_constraint(OnWire([[projected.start]], [[RADIUS]], name="wire"))
    ring = np.linspace(0, 2 * np.pi, 120, endpoint=False)
    for z, label in ((0.0, "spring_wire"), (BEHIND, "projected_wire")):
        wire = np.stack([RADIUS * np.cos(ring), RADIUS * np.sin(ring), np.full(120, z)], 1)
        scene.add_particles(wire, mass=[1.0] * 120, fixed=list(range(120)), name=label,
                            color=(0.55, 0.57, 0.62)).draw_radius = 0.012
    watch_energy(scene)      # nothing drives it: its energy may only fall (check)
    return scene


def error(world):
    """The sweep's measure: how far the spring bead is off its wire [m]."""
    return float(abs(np.hypot(*world.positions("spring_bead")[0, :2]) - RADIUS))


def check(world):
    x = world.positions()
    assert np.all(np.isfinite(x)), "NaN on the wire"
    if world.integrator != "forward_euler":     # it gains energy at any step (orbit shows it)
        assert_no_energy_gain(world)
    off = abs(np.hypot(*world.positions("projected_bead")[0, :2]) - RADIUS)
    assert off < 1e-4, f"the projected bead is {off:.2e} m off the wire"
    spring = abs(np.hypot(*world.positions("spring_bead")[0, :2]) - RADIUS)
    assert spring < 0.05, f"the spring bead is {spring:.3f} m off the wire"
