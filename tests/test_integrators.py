"""Force integrators (integrators.py) on the lecture's examples: convergence orders on the
circular orbit, energy behaviour over long runs, backward Euler on a stiff spring, and a
stiff hanging chain solved implicitly. Discretisation errors are measured in f64 (in a
subprocess: the suite's runtime is f32)."""
import textwrap

import numpy as np
import pytest

import unified as u
from unified.stats import assert_no_energy_gain
from conftest import run_python

ORBIT = """
    import numpy as np, unified as u
    u.init(arch="cpu", precision="f64")
    k, m, R = 4.0, 1.0, 1.0                    # the lecture's circle: x(t) = R (cos, sin)(wt)
    w = np.sqrt(k / m)
    T = 2 * np.pi / w

    def orbit(name, steps, t_end):
        s = u.Scene(dt=t_end, substeps=steps, gravity=(0, 0, 0), integrator=name,
                    particle_collisions=False)
        s.add_particles([[0, 0, 0], [R, 0, 0]], velocities=[[0, 0, 0], [0, R * w, 0]],
                        mass=[m, m], fixed=[0], name="p")
        s.add_springs([[0, 1]], stiffness=k, rest=0.0)      # a central spring force -k x
        return s.build()
"""


def test_measured_convergence_orders_match_theory():
    """Position error at t = 0.3 T for 50, 100, 200, 400 steps (a time that is not a
    symmetry point of the orbit, where symplectic Euler's error would cancel): the orders
    from successive halvings are within 0.3 of 1 (forward, backward, symplectic Euler),
    2 (Verlet, Newmark) and 4 (RK4); measured within 0.01."""
    code = textwrap.dedent(ORBIT) + textwrap.dedent("""
        for name in u.INTEGRATORS:
            errors = []
            for steps in (50, 100, 200, 400):
                world = orbit(name, steps, 0.3 * T)
                world.step(1)
                exact = R * np.array([np.cos(0.3 * w * T), np.sin(0.3 * w * T), 0.0])
                errors.append(np.linalg.norm(world.positions("p")[1] - exact))
            order = np.log2(np.array(errors[:-1]) / np.array(errors[1:])).mean()
            print("RESULT", name, order)
    """)
    out = run_python(code)
    assert out.returncode == 0, out.stderr
    orders = {line.split()[1]: float(line.split()[2])
              for line in out.stdout.splitlines() if line.startswith("RESULT")}
    assert set(orders) == set(u.INTEGRATORS)
    for name, order in orders.items():
        assert order == pytest.approx(u.integrators.ORDER[name], abs=0.3), (name, order)


def test_energy_over_long_runs():
    """Steps of T/200, sampled every 37 steps so the samples fall at all phases of the
    orbit: over 9990 steps (about 50 orbits) symplectic Euler and Verlet keep the energy
    within 1 % (a bounded oscillation: measured 5e-4 and 3e-8); over 1998 steps forward
    Euler's grows (measured 7 times) and backward Euler's decays (to 0.14)."""
    code = textwrap.dedent(ORBIT) + textwrap.dedent("""
        for name, frames in (("symplectic_euler", 270), ("verlet", 270),
                             ("forward_euler", 54), ("backward_euler", 54)):
            world = orbit(name, 37, 37 * T / 200)
            e0 = world.solver_impl.energy()
            lo = hi = 1.0
            for _ in range(frames):
                world.step(1)
                ratio = world.solver_impl.energy() / e0
                lo, hi = min(lo, ratio), max(hi, ratio)
            print("RESULT", name, lo, hi, ratio)
    """)
    out = run_python(code)
    assert out.returncode == 0, out.stderr
    rows = {line.split()[1]: [float(v) for v in line.split()[2:]]
            for line in out.stdout.splitlines() if line.startswith("RESULT")}
    for name in ("symplectic_euler", "verlet"):
        lo, hi, _ = rows[name]
        assert 0.99 < lo and hi < 1.01, (name, lo, hi)
    assert rows["forward_euler"][2] > 3.0
    assert rows["backward_euler"][2] < 0.3


def test_backward_euler_is_stable_on_a_stiff_spring_far_beyond_the_explicit_limit():
    """A 1 kg particle on a spring of k = 1e8 N/m (omega = 1e4 /s; explicit schemes need
    h < 2 / omega = 2e-4 s): backward Euler at h = 0.02 s, 100 times that limit, stays
    bounded and loses energy; symplectic Euler just above the limit (h = 2.2e-4 s) blows
    up. (f32: at this step the linear solve is well conditioned.)"""
    def run(name, h, steps):
        s = u.Scene(dt=h * steps, substeps=steps, gravity=(0, 0, 0), integrator=name,
                    particle_collisions=False, check_nan=False)
        s.add_particles([[0, 0, 0], [1.01, 0, 0]], mass=[1.0, 1.0], fixed=[0], name="p")
        s.add_springs([[0, 1]], stiffness=1e8, rest=1.0)
        world = s.build()
        e0 = world.solver_impl.energy()
        world.step(1)
        return world.positions("p")[1], world.solver_impl.energy() / e0

    x, ratio = run("backward_euler", 0.02, 100)
    assert np.all(np.isfinite(x)) and abs(x[0] - 1.0) < 0.011 and ratio < 1.0
    x, ratio = run("symplectic_euler", 2.2e-4, 400)
    assert not np.all(np.isfinite(x)) or ratio > 100


def test_a_stiff_hanging_chain_settles_to_its_static_stretch_implicitly():
    """Ten 0.1 kg particles hanging from a pin on springs of k = 1e5 N/m, backward Euler at
    1/60 s steps (8 times the explicit limit 2 / omega), damped: each spring stretches by
    the weight it carries over k (the top one 9.81e-5 m) within 2 %."""
    n, k, m = 10, 1e5, 0.1
    s = u.Scene(dt=1 / 60, substeps=1, integrator="backward_euler", particle_collisions=False)
    pts = [[0, 1 - 0.1 * i, 0] for i in range(n + 1)]
    s.add_particles(pts, mass=[m] * (n + 1), fixed=[0], name="chain")
    s.add_springs([[i, i + 1] for i in range(n)], stiffness=k, damping=50.0)
    world = s.build()
    world.step(120)
    y = world.positions("chain")[:, 1].astype(float)
    stretch = -np.diff(y) - 0.1
    expected = m * 9.81 * np.arange(n, 0, -1) / k
    assert stretch == pytest.approx(expected, rel=0.02, abs=2e-7)


@pytest.mark.parametrize("kw, needle", [
    (dict(integrator="leapfrog"), "integrator"),
    (dict(integrator="rk4", newton_iterations=0), "newton_iterations"),
])
def test_bad_integrator_settings_are_clear_errors(kw, needle):
    with pytest.raises(ValueError, match=needle):
        u.Scene(**kw)


def test_forces_need_a_force_driven_scene():
    scene = u.Scene()
    scene.add_particles([[0, 0, 0], [1, 0, 0]])
    with pytest.raises(ValueError, match="integrator"):
        scene.add_springs([[0, 1]], stiffness=1.0)
    with pytest.raises(ValueError, match="integrator"):
        scene.add_force(u.Drag(linear=1.0))


def test_a_force_driven_scene_counts_its_springs_potential_and_its_fields_work():
    """stats["field_energy"]: a bob on a 100 N/m spring, released 10 cm stretched in zero
    gravity, holds k x^2 / 2 = 0.5 J there, and the total (kinetic + springs) stays at it
    within 1% over a second of oscillation (Verlet, 377 steps per period); a Vortex field has
    no potential, so its work is driver_work (Drag, which only takes, is left out of it)."""
    s = u.Scene(gravity=(0, 0, 0), integrator="verlet", substeps=10, particle_collisions=False)
    s.add_particles([[0.0, 0.0, 0.0], [0.35, 0.0, 0.0]], mass=[1.0, 1.0],
                    fixed=[True, False])
    s.add_springs([[0, 1]], stiffness=100.0, rest=[0.25])
    s.add_force(u.fields.Drag(linear=0.0))
    world = s.build()
    st = world.stats()
    assert st["field_energy"] == pytest.approx(0.5, rel=1e-4)
    assert st["driver_work"] == 0.0
    energies = [world.step(1)["energy"] for _ in range(60)]
    assert max(energies) == pytest.approx(0.5, rel=0.01)
    assert min(energies) == pytest.approx(0.5, rel=0.01)
    s.add_force(u.fields.Vortex())
    st = s.build().stats()
    assert st["driver_work"] == 0.0 and "work_unmeasured" not in st


def test_the_work_of_fields_with_no_potential_is_the_energy_they_give():
    """50 particles stirred by a Vortex and Turbulence (no potential: they do work) in zero
    gravity, for a second: the energy gained (3.05 J) equals the fields' measured work
    (driver_work) to round-off under forward and symplectic Euler (the impulse h f of the
    force at the step's start gives exactly h f . (v0 + v1) / 2), and to second order under
    Verlet, RK4 and Newmark (the power's trapezoid: measured 3e-5, 3e-5, 1e-4 at 2 substeps,
    4x less at 4); backward Euler, which damps, gains less than the work (1.4% at 2
    substeps, 0.7% at 4). Their work was unmeasured before (driver_work None)."""
    code = textwrap.dedent("""
        import numpy as np, unified as u
        u.init(arch="cpu", precision="f64")
        rng = np.random.default_rng(0)
        x = rng.uniform(-0.5, 0.5, (50, 3)) + [0.0, 2.0, 0.0]
        for name in u.INTEGRATORS:
            for substeps in (2, 4):
                s = u.Scene(integrator=name, substeps=substeps, gravity=(0, 0, 0),
                            particle_collisions=False)
                s.add_particles(x, mass=0.01)
                s.add_force(u.Vortex(strength=5.0, radius=0.3, inflow=1.0))
                s.add_force(u.Turbulence(strength=2.0, scale=0.5, speed=0.5))
                world = s.build()
                e0 = world.stats()["energy"]
                st = world.step(60)
                print("RESULT", name, substeps, st["energy"] - e0, st["driver_work"])
    """)
    out = run_python(code)
    assert out.returncode == 0, out.stderr
    rows = [line.split()[1:] for line in out.stdout.splitlines() if line.startswith("RESULT")]
    error = {(name, int(n)): (float(de) - float(w)) / float(w) for name, n, de, w in rows}
    assert len(error) == 2 * len(u.INTEGRATORS)
    for name in u.INTEGRATORS:
        coarse, fine = error[name, 2], error[name, 4]
        if name in ("forward_euler", "symplectic_euler"):
            assert abs(coarse) < 1e-9 and abs(fine) < 1e-9, (name, coarse, fine)
        elif name == "backward_euler":
            assert -0.03 < coarse < 0 and -0.015 < fine < 0, (name, coarse, fine)
        else:
            assert abs(coarse) < 3e-4 and abs(fine) < abs(coarse) / 3, (name, coarse, fine)


def test_the_orbit_demos_energy_check_holds_its_integrators_bound_and_catches_a_drift():
    """The orbit demo's check bounds the energy's rise by E omega h / (1 - omega h / 2)
    (symplectic Euler's modified energy): at 20 steps per orbit over its 600 frames
    symplectic Euler rises 4.8 J against a bound of 35 J (its six planets, started at six
    phases, swing less together than one alone), Verlet 0.03 J, RK4,
    Newmark and backward Euler nothing; the same bound fails on forward Euler's growing
    orbits, for which the check asserts none."""
    from unified import demos
    module = demos.find("orbit")
    worlds = {}
    for name in ("symplectic_euler", "backward_euler", "forward_euler"):
        world = worlds[name] = module.build(integrator=name, steps_per_orbit=20).build()
        world.step(module.frames)
        module.check(world)
    assert worlds["symplectic_euler"].notes["energy_gain"] > 1.0     # it does swing
    forward = worlds["forward_euler"]
    with pytest.raises(AssertionError, match="from nowhere"):
        wh = 2 * np.pi / 20
        assert_no_energy_gain(forward, slack=wh / (1 - wh / 2) * forward.notes["energy_first"])
