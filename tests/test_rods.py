"""Cosserat rods and ropes: cantilever against Euler-Bernoulli, twist and buckling, unit
quaternions, a helix that keeps its shape through a bounce, ropes without orientations, and
bad input."""
import textwrap

import numpy as np
import pytest

import unified as u
from unified import demos, quaternion
from conftest import run_python


L, R, RHO, E = 1.0, 0.01, 1000.0, 1e9      # the cantilever: m, m, kg/m^3, Pa


def cantilever(substeps, iterations):
    """A 1 m rod (r = 1 cm, 1000 kg/m^3, E = 1 GPa) of 20 segments clamped at one end,
    1 m up, damped so that it comes to rest sagging under its own weight."""
    s = u.Scene(radius=0.025, substeps=substeps, iterations=iterations, damping=20.0,
                particle_collisions=False)
    s.add_rod(u.straight_rod((0, 1, 0), (L, 1, 0), segments=20), radius=R, density=RHO,
              young_modulus=E, clamp="first", name="beam")
    return s


def test_cantilever_tip_deflection_matches_euler_bernoulli():
    """f64: a 1 m rod (r = 1 cm, 1000 kg/m^3, E = 1 GPa) clamped at one end sags under its
    own weight to w L^4 / (8 E I) = 4.9 cm within 3 % (measured 0.2 %: 20 segments, 400
    substeps x 1 iteration, damped to rest in 50 frames; tests/test_stiffness.py covers
    interactive settings)."""
    code = textwrap.dedent("""
        import sys
        sys.path.insert(0, "tests")
        import numpy as np, unified as u
        from test_rods import E, L, R, RHO, cantilever
        u.init(arch="cpu", precision="f64")
        w = cantilever(400, 1).build()
        w.step(50)
        I = np.pi * R ** 4 / 4
        print("RESULT", 1 - w.positions("beam")[-1, 1], RHO * np.pi * R ** 2 * 9.81 * L ** 4
              / (8 * E * I), w.stats()["max_speed"])
    """)
    out = run_python(code)
    assert out.returncode == 0, out.stderr
    got, theory, speed = map(float, out.stdout.split("RESULT")[1].split())
    assert got == pytest.approx(theory, rel=0.03)
    assert speed < 1e-2                           # at rest


def test_a_sagging_cantilever_stores_the_bending_energy_of_euler_bernoulli():
    """The rods' stored energy in the stats (residuals["rods"]["elastic_energy"]): a 1 m
    rod (r = 1 cm, 1000 kg/m^3, E = 1 GPa) clamped at one end, damped to rest under its own
    weight w, stores w^2 L^5 / (40 E I) = 30.2 mJ, within 3% (measured 30.3), and that is
    half the potential energy gravity released (Clapeyron's theorem), within 3% (measured
    0.1%); at rest its segments' spin energy is nil (f32, 20 x 2)."""
    world = cantilever(20, 2).build()
    start = world.stats()
    assert start["elastic_energy"] < 1e-6
    st = world.step(50)
    w, I = RHO * np.pi * R ** 2 * 9.81, np.pi * R ** 4 / 4
    stored = st["residuals"]["rods"]["elastic_energy"]
    assert stored == pytest.approx(w ** 2 * L ** 5 / (40 * E * I), rel=0.03)
    assert stored == pytest.approx((start["potential_energy"] - st["potential_energy"]) / 2,
                                   rel=0.03)
    assert st["residuals"]["rods"]["spin_energy"] < 1e-6 * stored
    assert st["elastic_energy"] == pytest.approx(stored)


def twisted(angle, frames, segments=20):
    scene = u.Scene(radius=0.025, substeps=40, iterations=2, gravity=(0, 0, 0), damping=4.0)
    pts = u.straight_rod((0, 0.5, 0), (1, 0.5, 0), segments=segments)
    scene.add_rod(pts, radius=0.01, rest_shape="straight",
                  young_modulus=1e7, clamp="both", twist_end=lambda t: angle * min(t, 1.0),
                  name="rod", self_collide=False)
    world = scene.build()
    world.step(frames)
    return world


def test_a_small_end_turn_gives_a_twist_growing_linearly_along_the_rod():
    angle = 0.5
    world = twisted(angle, 120)
    group = world.group("rods")
    q = group.orientations()
    # Twist of each segment about the rod axis, relative to the first (in its frame).
    twist = [2 * np.arctan2(qq[3], qq[0]) for qq in              # about d3 (local z)
             quaternion.multiply(quaternion.conjugate(q[0]), q)]
    twist = np.unwrap(twist)
    ideal = angle * np.arange(len(q)) / (len(q) - 1)
    assert np.abs(twist - ideal).max() < 0.05 * angle, twist
    assert group.measures(world)["rod"]["total_twist"] == pytest.approx(angle, rel=0.05)
    x = world.positions("rod")
    assert np.abs(x[:, 1:] - [0.5, 0.0]).max() < 0.01       # still straight


@pytest.mark.parametrize("substeps, iterations", [(20, 2), (40, 2), (40, 4)])
def test_a_turned_end_does_the_work_the_twist_stores(substeps, iterations):
    """A 0.5 m rod (r = 1 cm, E = 1e7 Pa) clamped at both ends, one end turned a quarter
    turn over 1 s: the turn's work (the stats' driver_work, each turn's change of the end's
    bend-twist error times its force) is the twist energy it stores, G J theta^2 / 2L =
    0.129 J with the rods' G = E / 3, within 1% (measured 0.07-0.11% under it at the three
    settings), and so is the stats' elastic energy (0.03%)."""
    scene = u.Scene(radius=0.01, substeps=substeps, iterations=iterations,
                    gravity=(0, 0, 0), particle_collisions=False)
    pts = u.straight_rod((-0.25, 0.5, 0), (0.25, 0.5, 0), segments=25)
    angle = np.pi / 2
    scene.add_rod(pts, radius=0.01, rest_shape="straight", young_modulus=1e7, clamp="both",
                  twist_end=lambda t: angle * min(t, 1.0), name="rod")
    world = scene.build()
    assert world.stats()["driver_work"] == 0.0
    st = world.step(75)
    G, J = 1e7 / 3, np.pi * 0.01 ** 4 / 2
    stored = G * J * angle ** 2 / (2 * 0.5)
    assert st["driver_work"] == pytest.approx(stored, rel=0.01)
    assert st["elastic_energy"] == pytest.approx(stored, rel=0.01)


def arch(turns, frames=150, span=0.9):
    """A rod with a straight rest shape, bent into an arch (its ends 0.9 m apart, 0.99 m of
    rod, so it has slack) with a 1 mm out-of-plane imperfection; one end turns."""
    angle = 2 * np.pi * turns
    scene = u.Scene(radius=0.025, substeps=40, iterations=2, gravity=(0, 0, 0), damping=4.0)
    pts = u.straight_rod((0, 0.5, 0), (span, 0.5, 0), segments=30)
    pts[:, 1] += 0.19 * np.sin(np.pi * pts[:, 0] / span)
    pts[:, 2] += 0.001 * np.sin(np.pi * pts[:, 0] / span)
    scene.add_rod(pts, radius=0.01, rest_shape="straight", young_modulus=1e7, clamp="both",
                  twist_end=lambda t: angle * min(t, 1.0), name="rod", self_collide=False)
    world = scene.build()
    world.step(frames)
    return np.abs(world.positions("rod")[:, 2]).max()


def test_a_large_end_turn_buckles_the_arch_out_of_its_plane():
    """Three turns of one end of a planar arch make it leave its plane by over 15 times the
    1 mm imperfection (measured 32 mm after 2.5 s, 74 mm after 5 s: twist turning into
    writhe); a 0.5 rad turn leaves it in its plane (measured 1.2 mm)."""
    assert arch(3.0) > 0.015
    assert arch(0.08) < 0.003


shape_error = demos.find("helix_spring").shape_error    # Kabsch-aligned distance


def test_a_helix_keeps_its_helical_shape_through_a_bounce():
    """A 3-turn helix (radius 0.1 m, rod radius 1 cm, E = 10 MPa: a rubber spring) with its
    helical rest shape, no gravity, thrown at the floor at 2 m/s and glancing at 0.3 m/s:
    it squashes (measured up to 55 mm off its shape), bounces off, and comes back to its
    shape within 3 mm after 5 s, lightly damped (its segments carry their spin, so it rings
    longer than quasi-static orientations let it: measured 2.3 mm at 5 s, 1.5 at 6 s)."""
    scene = u.Scene(radius=0.01, substeps=20, iterations=2, gravity=(0, 0, 0), damping=1.0)
    rest = u.helix(center=(0, 0.1, 0), radius=0.1, pitch=0.05, turns=3, spacing=0.02)
    scene.add_rod(rest, radius=0.01, young_modulus=1e7, name="spring")
    scene.add_plane((0, 0, 0), (0, 1, 0))
    world = scene.build()
    v = np.tile([0.3, -2.0, 0.0], (world.particles.count, 1))
    world.particles.v.from_numpy(v.astype(world.particles.velocities().dtype))
    worst = 0.0
    for _ in range(300):
        world.step()
        worst = max(worst, shape_error(world.positions("spring"), rest))
    x = world.positions("spring")
    assert worst > 0.02                     # the bounce did deform it
    assert x[:, 1].min() > 0.03             # it left the floor again
    assert shape_error(x, rest) < 3e-3
    assert np.isfinite(x).all()


def test_quaternions_keep_unit_length_over_ten_thousand_substeps():
    code = textwrap.dedent("""
        import numpy as np, unified as u
        u.init(arch="cpu", precision="f64")
        s = u.Scene(radius=0.02, substeps=100, iterations=2, particle_collisions=False)
        s.add_rod(u.straight_rod((0, 1, 0), (0.8, 1.2, 0.1), segments=20), radius=0.01,
                  young_modulus=1e6, clamp="first", rotary_inertia=True, name="whip")
        w = s.build()
        w.step(100)                                 # 10^4 substeps of swinging
        q = w.group("rods").orientations()
        print("RESULT", np.abs(np.linalg.norm(q, axis=1) - 1).max(), w.stats()["max_speed"])
    """)
    out = run_python(code)
    assert out.returncode == 0, out.stderr
    drift, speed = map(float, out.stdout.split("RESULT")[1].split())
    assert drift < 1e-6 and speed > 0.1


def test_rope_mode_has_no_orientations():
    scene = u.Scene(radius=0.02, substeps=10)
    scene.add_rod(u.straight_rod((0, 1, 0), (1, 1, 0), spacing=0.04), mode="rope",
                  clamp="first", name="rope")
    world = scene.build()
    names = [g.name for g in world.groups]
    assert "rods" not in names and {"rope.stretch", "rope.bend"} <= set(names)
    world.step(30)
    assert world.stats()["residuals"]["rope.stretch"]["max_stretch"] < 0.05


@pytest.mark.parametrize("points, kw, needle", [
    ([[0, 0, 0]], {}, "at least two points"),
    ([[0, 0, 0], [0, 0, 0]], {}, "coincide"),
    ([[0, 0, 0], [1, 0, 0], [1, 0, 0]], {}, "coincide"),
    ([[0, 0, 0], [np.nan, 0, 0]], {}, "not finite"),
    ([[0, 0, 0], [1, 0, 0]], {"radius": 0}, "radius"),
    ([[0, 0, 0], [1, 0, 0]], {"radius": -1}, "radius"),
    ([[0, 0, 0], [1, 0, 0]], {"mode": "spaghetti"}, "mode"),
    ([[0, 0, 0], [1, 0, 0]], {"clamp": "middle"}, "clamp"),
    ([[0, 0, 0], [1, 0, 0]], {"young_modulus": -5}, "young_modulus"),
])
def test_bad_rod_input_is_a_clear_value_error(points, kw, needle):
    with pytest.raises(ValueError, match=needle):
        u.Scene(radius=0.02).add_rod(points, **kw)


def test_rods_of_one_scene_must_agree_on_rotary_inertia():
    scene = u.Scene(radius=0.02)
    scene.add_rod([[0, 0, 0], [0.04, 0, 0]], name="a")
    with pytest.raises(ValueError, match="rotary_inertia"):
        scene.add_rod([[0, 1, 0], [0.04, 1, 0]], rotary_inertia=False, name="b")
