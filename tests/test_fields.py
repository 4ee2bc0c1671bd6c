"""Force fields (unified/fields.py) and a user's own field, each against what it should do."""
import numpy as np
import pytest
import taichi as ti

import unified as u


def run(field, x0, v0, seconds=1.0, integrator="rk4", substeps=60, mass=1.0, gravity=0.0):
    s = u.Scene(dt=seconds, substeps=substeps, gravity=(0, -gravity, 0), integrator=integrator,
                particle_collisions=False)
    s.add_particles(np.atleast_2d(x0), velocities=np.atleast_2d(v0),
                    mass=[mass] * len(np.atleast_2d(x0)), name="p")
    if field is not None:
        s.add_force(field)
    w = s.build()
    w.step(1)
    return w.positions("p"), w.particles.velocities()


@ti.data_oriented
class Push(u.ForceField):
    """A user's field: a constant force [N]."""

    def __init__(self, force):
        self.f = tuple(force)

    @ti.func
    def force(self, x, v, m, t):
        return ti.Vector([self.f[0], self.f[1], self.f[2]])


def test_a_user_field_of_one_func_moves_a_particle_as_newton_says():
    x, v = run(Push((2.0, 0.0, 0.0)), [0, 0, 0], [0, 0, 0], mass=0.5, integrator="verlet")
    assert x[0, 0] == pytest.approx(0.5 * 4.0 * 1.0, rel=1e-4)      # a = F/m = 4, t = 1
    assert v[0, 0] == pytest.approx(4.0, rel=1e-4)


def test_gravity_is_a_field_in_force_driven_scenes():
    x, _ = run(None, [0, 10, 0], [0, 0, 0], gravity=9.81, integrator="verlet")
    assert x[0, 1] == pytest.approx(10 - 0.5 * 9.81, rel=1e-4)


def test_linear_drag_decays_speed_exponentially_and_quadratic_drag_hyperbolically():
    _, v = run(u.Drag(linear=2.0), [0, 0, 0], [3, 0, 0])
    assert v[0, 0] == pytest.approx(3 * np.exp(-2.0), rel=1e-3)
    _, v = run(u.Drag(quadratic=2.0), [0, 0, 0], [3, 0, 0])
    assert v[0, 0] == pytest.approx(3 / (1 + 2.0 * 3), rel=1e-3)    # dv/dt = -c v^2


def test_wind_drags_particles_up_to_its_speed():
    _, v = run(u.Wind((1.0, 0, 0), drag=3.0), [0, 0, 0], [0, 0, 0], seconds=4.0,
               substeps=240)
    assert v[0, 0] == pytest.approx(1.0, rel=1e-4)


def test_vortex_turns_particles_about_its_axis_and_the_attractor_pulls_them_in():
    x0 = np.array([[0.5, 0, 0]])
    x, v = run(u.Vortex(axis=(0, 1, 0), strength=2.0, radius=0.5), x0, [0, 0, 0], seconds=0.1,
               substeps=20)
    assert abs(v[0, 2]) > 10 * abs(v[0, 0]) and abs(v[0, 1]) < 1e-6   # tangential
    x, _ = run(u.Attractor(center=(0, 0, 0), strength=1.0), [[1, 0, 0]], [0, 0, 0],
               seconds=0.2, substeps=40)
    assert 0.9 < x[0, 0] < 1.0


def test_turbulence_is_divergence_free():
    """Curl noise: the numerical divergence of the field is ~0 while the field is not."""
    field = u.Turbulence(strength=1.0, scale=0.5, speed=0.0)
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, (20, 3))
    eps = 1e-3
    probes = [pts] + [pts + eps * np.eye(3)[k] for k in range(3)] + \
        [pts - eps * np.eye(3)[k] for k in range(3)]
    forces = []
    for p in probes:
        # one symplectic step of h from rest: v = h a(x)
        _, v = run(field, p, np.zeros_like(p), seconds=1e-3, substeps=1,
                   integrator="symplectic_euler")
        forces.append(v / 1e-3)
    div = sum((forces[1 + k][:, k] - forces[4 + k][:, k]) / (2 * eps) for k in range(3))
    size = np.linalg.norm(forces[0], axis=1).mean()
    assert size > 0.1 and np.abs(div).max() < 1e-2 * size / 0.5
