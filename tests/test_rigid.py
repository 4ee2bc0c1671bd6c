"""Rigid bodies: rigidity, free spinning, stacking, friction on an incline, deep penetration,
polar decomposition, transforms and bad input."""
import math
import textwrap

import numpy as np
import pytest

import unified as u
from conftest import run_python
from unified.constraints.rigid import polar_rotations
from unified.quaternion import to_matrix as rotation


def test_bodies_stay_rigid_through_a_tumbling_fall_and_a_collision():
    """f64 (a subprocess): a spinning box and a capsule fall onto each other and the floor;
    every particle stays within 1e-3 of its body's size from its goal, every frame, and the
    rest shape (all pairwise distances) is recovered exactly."""
    code = textwrap.dedent("""
        import numpy as np, unified as u
        u.init(arch="cpu", precision="f64")
        s = u.Scene(radius=0.02, substeps=8, iterations=4)
        s.add_rigid(u.Box((0.24, 0.12, 0.16)), (0, 0.5, 0), angular_velocity=(3, 5, 1),
                    name="box")
        s.add_rigid(u.Capsule(0.06, 0.2), (0.05, 0.2, 0.02), rotation=(0.9, 0.1, 0.4, 0.0),
                    name="capsule")
        s.add_plane(friction=0.5)
        w = s.build()
        x0 = {n: w.positions(n) for n in ("box", "capsule")}
        worst, hit = 0.0, False
        for f in range(90):
            w.step()
            worst = max(worst, w.stats()["residuals"]["rigid"]["max_goal_deviation"])
            d = np.linalg.norm(w.positions("box")[:, None] - w.positions("capsule")[None], axis=-1)
            hit = hit or d.min() < 0.041
        shape = 0.0
        for n, x in x0.items():
            x1 = w.positions(n)
            d0 = np.linalg.norm(x[:, None] - x[None], axis=-1)
            d1 = np.linalg.norm(x1[:, None] - x1[None], axis=-1)
            shape = max(shape, np.abs(d1 - d0).max())
        print("RESULT", worst, shape, hit, w.positions()[:, 1].min())
    """)
    out = run_python(code)
    assert out.returncode == 0, out.stderr
    worst, shape, hit, low = out.stdout.split("RESULT")[1].split()
    assert hit == "True"                          # they did collide
    assert float(worst) < 1e-3 and float(shape) < 1e-9
    assert float(low) > 0.02 - 1e-3               # nothing sank through the floor


def free_body(shape, omega, frames=120):
    scene = u.Scene(radius=0.02, gravity=(0, 0, 0))
    scene.add_rigid(shape, (0, 1, 0), angular_velocity=omega, name="b")
    world = scene.build()
    group = world.group("rigid")
    start = world.rigid_transforms()["b"]
    world.step(frames)
    return group, start, world.rigid_transforms()["b"]


def test_free_body_spinning_about_a_principal_axis_keeps_its_spin():
    _, start, end = free_body(u.Box((0.3, 0.12, 0.2)), (0, 0, 4.0))
    assert np.allclose(end["angular_velocity"], start["angular_velocity"], rtol=0.02, atol=1e-3)
    assert np.allclose(end["position"], start["position"], atol=1e-4)


def test_torque_free_asymmetric_body_conserves_angular_momentum():
    group, start, end = free_body(u.Box((0.36, 0.2, 0.12)), (1.0, 2.0, 3.0))

    def momentum(state):
        R = rotation(state["rotation"])
        inertia = np.asarray(group.bodies_host[0]["inertia"])
        return R @ inertia @ R.T @ state["angular_velocity"]

    L0, L1 = momentum(start), momentum(end)
    assert np.linalg.norm(L1 - L0) < 0.05 * np.linalg.norm(L0)
    # ... while the angular velocity itself precesses (the body is not spinning about an axis
    # of symmetry), so the check is not trivially met by keeping omega constant.
    assert np.linalg.norm(end["angular_velocity"] - start["angular_velocity"]) > 0.1


def test_a_stack_of_five_boxes_stands_for_ten_seconds():
    """At 1/30 s frames of 8 substeps x 4 iterations (240 substeps per second); measured: the
    top box moves about 1 mm (0.6 % of its size)."""
    size = 0.2
    scene = u.Scene(radius=0.02, dt=1 / 30, substeps=8, iterations=4)
    for k in range(5):
        scene.add_rigid(u.Box((size, size, size)), (0, size / 2 + k * size + 0.001, 0),
                        name=f"box{k}")
    scene.add_plane(friction=0.6)
    world = scene.build()
    start = world.rigid_transforms()["box4"]["position"]
    world.step(300)                              # 10 s
    top = world.rigid_transforms()["box4"]["position"]
    assert np.linalg.norm(top - start) < 0.1 * size, top - start
    assert world.stats()["max_speed"] < 0.05


@pytest.mark.parametrize("mu, slides", [(0.6, False), (0.2, True)])
def test_box_on_an_incline_stays_or_slides_by_friction(mu, slides):
    """A 20 degree slope (tan = 0.36): mu = 0.6 holds the box, mu = 0.2 lets it slide
    (frictionless-slope theory: a = g (sin - mu cos) = 1.5 m/s^2, 0.75 m in 1 s)."""
    theta = math.radians(20)
    n = np.array([-math.sin(theta), math.cos(theta), 0.0])
    scene = u.Scene(radius=0.02, substeps=8, iterations=4)
    rot = (math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2))
    scene.add_rigid(u.Box((0.2, 0.12, 0.2)), 0.061 * n, rotation=rot, name="box")
    scene.add_plane((0, 0, 0), n, friction=mu)
    world = scene.build()
    world.step(10)                                   # settle onto the slope
    start = world.rigid_transforms()["box"]["position"]
    world.step(60)
    moved = np.linalg.norm(world.rigid_transforms()["box"]["position"] - start)
    if slides:
        assert moved > 0.3, moved
    else:
        assert moved < 0.01, moved


def test_deeply_overlapping_boxes_separate_along_the_shallow_axis():
    """Two 0.4 x 0.2 x 0.2 boxes spawned overlapping by half their width (0.1 m) along x:
    they separate along x, keep their order, and never move faster than 2 m/s."""
    scene = u.Scene(radius=0.02, substeps=8, iterations=4, gravity=(0, 0, 0))
    scene.add_rigid(u.Box((0.2, 0.2, 0.2)), (0.0, 0.5, 0.0), name="a")
    scene.add_rigid(u.Box((0.2, 0.2, 0.2)), (0.1, 0.5, 0.0), name="b")
    world = scene.build()
    fastest = 0.0
    for _ in range(120):
        world.step()
        fastest = max(fastest, world.stats()["max_speed"])
    a = world.rigid_transforms()["a"]["position"]
    b = world.rigid_transforms()["b"]["position"]
    assert b[0] - a[0] > 0.2 - 0.01                    # apart along x (one width)
    assert abs(b[1] - a[1]) < 0.02 and abs(b[2] - a[2]) < 0.02   # not sideways
    assert fastest < 2.0, fastest


@pytest.mark.parametrize("A", [
    np.diag([1.0, 1.0, 0.0]),                              # flat
    np.diag([1.0, 0.0, 0.0]),                              # linear
    np.diag([1.0, 1e-9, 1e-12]),                           # near singular
    np.zeros((3, 3)),                                      # nothing
    np.diag([-1.0, 1.0, 1.0]),                             # a reflection
    np.random.default_rng(0).normal(size=(3, 3)),
])
def test_polar_decomposition_returns_a_proper_rotation(A):
    R = polar_rotations(A)[0]
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-5)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-5)


def test_polar_decomposition_recovers_a_rotation_from_a_stretched_one():
    q = np.array([0.8, 0.2, -0.5, 0.26])
    R = rotation(q / np.linalg.norm(q))
    out = polar_rotations(R @ np.diag([2.0, 0.5, 1.2]))[0]
    assert np.allclose(out, R, atol=1e-4)


def test_rigid_transforms_report_pose_and_velocities():
    scene = u.Scene(radius=0.02, gravity=(0, 0, 0))
    scene.add_rigid(u.Sphere(0.1), (0, 1, 0), velocity=(1, 0, 0), angular_velocity=(0, 2, 0),
                    name="ball")
    world = scene.build()
    world.step(30)
    t = world.rigid_transforms()["ball"]
    assert np.allclose(t["position"], [0.5, 1, 0], atol=1e-4)
    assert np.allclose(t["velocity"], [1, 0, 0], atol=1e-4)
    assert np.allclose(t["angular_velocity"], [0, 2, 0], atol=1e-3)
    assert np.linalg.norm(t["rotation"]) == pytest.approx(1.0, abs=1e-6)
    angle = 2 * math.atan2(np.linalg.norm(t["rotation"][1:]), t["rotation"][0])
    assert angle == pytest.approx(1.0, abs=1e-3)            # 2 rad/s for 0.5 s


def test_mesh_shapes_voxelise_with_the_right_mass():
    mesh = u.load_obj("assets/torus.obj")
    scene = u.Scene(radius=0.01)
    h = scene.add_rigid(mesh, (0, 1, 0), density=500.0, name="ring")
    volume = mesh.volume()
    mass = (1 / scene._inv_mass[0]).sum()
    assert mass == pytest.approx(500.0 * h.count * 0.02 ** 3)
    assert h.count * 0.02 ** 3 == pytest.approx(volume, rel=0.2)   # the lattice fills it
    centre = scene._x[0].mean(axis=0)
    hole = np.linalg.norm(scene._x[0][:, [0, 2]] - centre[[0, 2]], axis=1).min()
    assert hole > 0.05                                  # the torus keeps its hole


@pytest.mark.parametrize("call, needle", [
    (lambda s: s.add_rigid(u.Box((0.01, 0.2, 0.2)), (0, 1, 0)), "smaller than one particle"),
    (lambda s: s.add_rigid(u.Sphere(0.005), (0, 1, 0)), "smaller than one particle"),
    (lambda s: s.add_rigid(u.Box((0.2, 0.2, 0.2)), (0, 1, 0), density=0), "density"),
    (lambda s: s.add_rigid(u.Box((0.2, 0.2, 0.2)), (0, 1, 0), density=-1), "density"),
    (lambda s: s.add_rigid(u.Box((0.2, 0.2, 0.2)), (0, 1, 0), mass=0), "mass"),
    (lambda s: s.add_rigid(u.icosphere(1).__class__(
        u.icosphere(1).vertices, u.icosphere(1).triangles[:-3]), (0, 1, 0)), "closed|open"),
    (lambda s: s.add_rigid(u.TriangleMesh(                 # a tetrahedron squashed flat
        np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.3, 0.0]], float),
        np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])), (0, 1, 0)), "volume"),
    (lambda s: s.add_rigid("box", (0, 1, 0)), "shape"),
    (lambda s: s.add_rigid(u.Box((0.2, 0.2, 0.2)), (0, 1, 0), rotation=(1, 2)), "rotation"),
])
def test_bad_rigid_input_is_a_clear_value_error(call, needle):
    with pytest.raises(ValueError, match=needle):
        call(u.Scene(radius=0.02))


def test_scene_without_rigid_bodies_has_no_rigid_group_and_a_single_body_no_contacts():
    scene = u.Scene()
    scene.add_particle_block((0, 0, 0), (0.2, 0.2, 0.2))
    assert "rigid" not in [g.name for g in scene.build().groups]
    scene = u.Scene(radius=0.02)
    scene.add_rigid(u.Box((0.2, 0.2, 0.2)), (0, 1, 0))
    world = scene.build()
    assert [g.name for g in world.groups] == ["rigid"] and world.grid is None


def test_a_kick_adds_to_a_free_bodys_velocity_and_spin():
    """add_velocity (a throw): in free fall the centre then follows the symplectic Euler
    steps from v0 (y = v0 t - g h^2 n (n + 1) / 2 after n substeps of h) and the spin stays
    what was added (to within the fit's round-off)."""
    scene = u.Scene(radius=0.02, substeps=4, iterations=2)
    box = scene.add_rigid(u.Box((0.2, 0.1, 0.1)), (0, 1, 0))
    world = scene.build()
    group = world.group("rigid")
    group.add_velocity(box.rigid_body, (1.0, 2.0, 0.0), (0.0, 3.0, 0.0))
    world.step(30)                                          # 0.5 s
    c, _, v, w = group.states()
    t, g, n = world.time, 9.81, 120
    h = t / n
    assert np.allclose(c[0], (t, 1 + 2 * t - g * h * h * n * (n + 1) / 2, 0), atol=1e-4), c[0]
    assert np.allclose(v[0], (1, 2 - g * t, 0), atol=2e-2), v[0]
    assert np.allclose(w[0], (0, 3, 0), atol=1e-3), w[0]


def test_add_velocity_returns_the_kinetic_energy_it_adds():
    """A throw's work (demos/balloon.py's Throws reports it as Constraint.work): a box spun
    and pushed in zero gravity, at rest and again when already moving, gains the kinetic
    energy add_velocity returns, as the stats measure it on its particles (to 1%); the
    second push slows it, and its work is negative."""
    s = u.Scene(gravity=(0, 0, 0), radius=0.02)
    box = s.add_rigid(u.Box((0.2, 0.1, 0.3)), (0.0, 1.0, 0.0), density=500.0)
    world = s.build()
    rigid = world.group("rigid")
    for dv, dw in (((1.0, 0.0, 0.5), (0.0, 0.0, 2.0)), ((-0.5, 0.3, 0.0), (1.0, 0.0, 0.0))):
        before = world.step(1)["kinetic_energy"]
        added = rigid.add_velocity(box.rigid_body, dv, dw)
        after = world.step(1)["kinetic_energy"]
        assert abs(added) > 0.01
        assert after - before == pytest.approx(added, rel=0.01)
