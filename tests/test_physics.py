"""Physics validation against analytic results: free fall, pendulum, friction, piles."""
import math

import numpy as np
import pytest

import unified as u
from conftest import min_pair_distance

G = 9.81


FREE_FALL = """
import numpy as np, unified as u
u.init(precision="{precision}")
scene = u.Scene(dt=1 / 60, substeps=4)
scene.add_particles([[0.0, 10.0, 0.0]], velocities=[[1.0, 2.0, -0.5]])
world = scene.build()
world.step(30)
print(repr(world.positions()[0].tolist()), world.time)
"""


@pytest.mark.parametrize("precision, tol", [("f64", 1e-9), ("f32", 4e-3)])
def test_free_fall_matches_the_symplectic_euler_solution(precision, tol):
    from conftest import run_python
    out = run_python(FREE_FALL.format(precision=precision))
    assert out.returncode == 0, out.stderr
    pos, t = out.stdout.strip().splitlines()[-1].rsplit(" ", 1)
    got, t, h = np.array(eval(pos)), float(t), 1 / 240
    x0, v0 = np.array([0.0, 10.0, 0.0]), np.array([1.0, 2.0, -0.5])
    exact = x0 + v0 * t - 0.5 * np.array([0, G, 0]) * t * t
    # Symplectic Euler (v += h g; x += h v) lags the parabola by exactly g t h / 2; in f32
    # the velocity v = (x - x_prev) / h also carries round-off of x / h at |x| = 10 m.
    lag = 0.5 * G * t * h
    assert abs(got[1] - (exact[1] - lag)) < tol
    assert np.allclose(got[[0, 2]], exact[[0, 2]], atol=max(tol, 1e-6))


@pytest.mark.parametrize("y0", [1.5, 10.0])
def test_free_fall_in_f32_is_exact_at_small_steps(y0):
    """f32 (this session's runtime): 1 s of free fall at 1 to 256 substeps per 1/60 s frame
    against the symplectic Euler recurrence in f64. Before the predicted step was kept, the
    velocity (x - x_prev) / h lost the motion to the round-off of x: a particle at 1.5 m did
    not fall at all at 256 substeps, one at 10 m fell 28% too far at 64."""
    for substeps in (1, 4, 16, 64, 256):
        scene = u.Scene(dt=1 / 60, substeps=substeps, iterations=1)
        scene.add_particles([[0.0, y0, 0.0]], velocities=[[0.5, 0.0, 0.0]])
        world = scene.build()
        world.step(60)
        h = 1 / 60 / substeps
        k = np.arange(1, 60 * substeps + 1)
        fall = G * h * h * k.sum()          # v_k = -k h g, x_k = x_0 + h sum v
        got = world.positions()[0]
        assert abs((y0 - got[1]) - fall) < 1e-3 * fall, (substeps, y0 - got[1], fall)
        assert abs(got[0] - 0.5 * 60 * substeps * h) < 1e-3 * 0.5


def test_free_spinning_body_in_f32_keeps_its_motion_at_small_steps():
    """A spinning rigid sphere 10 m up: its fall, its drift and its spin after 1 s at 4 to 256
    substeps. Refitting the body to the round-off of its own goals every substep used to
    spin it up from 3 to 4.8 rad/s at 256 substeps."""
    for substeps in (4, 64, 256):
        scene = u.Scene(dt=1 / 60, substeps=substeps, iterations=1, particle_collisions=False)
        scene.add_rigid(u.Sphere(0.06), (0.0, 10.0, 0.0), velocity=(0.5, 0.0, 0.0),
                        angular_velocity=(0.0, 3.0, 0.0), name="ball")
        world = scene.build()
        world.step(60)
        body = world.rigid_transforms()["ball"]
        h = 1 / 60 / substeps
        fall = G * h * h * np.arange(1, 60 * substeps + 1).sum()
        assert abs((10.0 - body["position"][1]) - fall) < 1e-3 * fall, substeps
        assert abs(body["position"][0] - 0.5) < 1e-3 * 0.5, substeps
        assert np.allclose(body["angular_velocity"], [0.0, 3.0, 0.0], atol=3e-3), substeps


@pytest.mark.parametrize("solver", ["gauss-seidel", "jacobi"])
def test_small_pendulum_period(solver):
    length, theta0 = 0.5, math.radians(5)
    scene = u.Scene(dt=1 / 60, substeps=32, iterations=1, solver=solver,
                    particle_collisions=False)
    pivot = np.array([0.0, 1.0, 0.0])
    bob = pivot + length * np.array([math.sin(theta0), -math.cos(theta0), 0.0])
    h = scene.add_particles([pivot, bob], fixed=[0])
    scene.add_distance_constraints([[h.start, h.start + 1]])
    world = scene.build()
    xs, ts = [], []
    for _ in range(300):
        world.step()
        xs.append(world.positions()[1, 0])
        ts.append(world.time)
    xs, ts = np.array(xs), np.array(ts)
    up = np.nonzero((xs[:-1] < 0) & (xs[1:] >= 0))[0]     # upward zero crossings
    tc = ts[up] - xs[up] * (ts[up + 1] - ts[up]) / (xs[up + 1] - xs[up])
    period = np.mean(np.diff(tc))
    exact = 2 * math.pi * math.sqrt(length / G) * (1 + theta0 ** 2 / 16)
    assert len(tc) >= 3
    assert period == pytest.approx(exact, rel=0.02)
    r = np.linalg.norm(world.positions()[1] - pivot)
    assert r == pytest.approx(length, rel=1e-3)


def incline_scene(mu, theta):
    scene = u.Scene(dt=1 / 60, substeps=16, iterations=2, radius=0.02, friction=mu)
    down = np.array([math.cos(theta), -math.sin(theta), 0.0])
    n = np.array([math.sin(theta), math.cos(theta), 0.0])
    r = scene.radius
    pts = [a * 2 * r * down + b * 2 * r * np.array([0, 0, 1.0]) + r * n
           for a in range(4) for b in range(4)]
    scene.add_particles(pts, name="block")
    scene.add_plane((0, 0, 0), n, friction=mu)
    return scene, down


@pytest.mark.parametrize("mu", [0.7, 0.9])
def test_block_on_incline_sticks_when_friction_exceeds_the_slope(mu):
    theta = math.atan(0.5)
    scene, down = incline_scene(mu, theta)
    world = scene.build()
    start = world.positions().mean(axis=0)
    world.step(60)
    moved = np.dot(world.positions().mean(axis=0) - start, down)
    assert abs(moved) < 1e-3           # under 1 mm in one second


@pytest.mark.parametrize("mu", [0.0, 0.2, 0.35])
def test_block_on_incline_slides_with_coulomb_acceleration(mu):
    theta = math.atan(0.5)
    scene, down = incline_scene(mu, theta)
    world = scene.build()
    start = world.positions().mean(axis=0)
    ts, ss = [], []
    for _ in range(45):
        world.step()
        ts.append(world.time)
        ss.append(np.dot(world.positions().mean(axis=0) - start, down))
    a_fit = np.polyfit(ts[5:], ss[5:], 2)[0] * 2
    expected = G * (math.sin(theta) - mu * math.cos(theta))
    assert a_fit == pytest.approx(expected, rel=0.10)


def test_settled_pile_has_no_overlap_and_nothing_below_the_floor():
    scene = u.Scene(dt=1 / 60, substeps=20, iterations=4, radius=0.02, friction=0.5)
    scene.add_particle_block((0.3, 0.02, 0.3), (0.54, 0.14, 0.54), jitter=0.1, name="pile")
    scene.add_box_container((0, 0, 0), (0.84, 1.0, 0.84))
    world = scene.build()
    world.step(120)
    x = world.positions()
    r = scene.radius
    assert min_pair_distance(x) > 2 * r - 0.01 * r
    assert x[:, 1].min() > r - 0.01 * r
    assert world.stats()["max_speed"] < 0.05          # it has settled


def overlapping_cloud(gravity):
    rng = np.random.default_rng(4)
    scene = u.Scene(dt=1 / 60, substeps=4, iterations=2, radius=0.02, gravity=gravity)
    scene.add_particles(0.5 + rng.uniform(-0.05, 0.05, (400, 3)), name="cloud")  # 26x too dense
    scene.add_particles([[0.5, 0.5, 0.5]] * 5, name="stacked")                   # coincident
    scene.add_box_container((0, 0, 0), (1, 1, 1))
    world = scene.build()
    peak = max(world.step()["max_speed"] for _ in range(120))
    return world, peak


def test_overlapping_spawn_separates_slowly_without_gravity():
    world, peak = overlapping_cloud((0, 0, 0))
    # Bound: separation runs through the stabilization pass (no speed) and the main pass at
    # max_depenetration_speed (0.1 m/s) per pair; a cloud many layers deep stays under 1 m/s.
    assert peak < 1.0
    assert world.stats()["nan_count"] == 0
    assert min_pair_distance(world.positions()) > 1.9 * 0.02


def test_overlapping_spawn_under_gravity_is_no_faster_than_free_fall():
    world, peak = overlapping_cloud((0, -G, 0))
    assert peak < 1.1 * math.sqrt(2 * G * 1.0)       # falling from the top of the 1 m box
    assert world.stats()["nan_count"] == 0
    assert world.positions()[:, 1].min() > 0.019


def hanging_chain_stretch(solver, iterations, direct=False):
    """One 1/60 s step of a 31-link hanging chain: add_chain solves it directly; the same
    pairs as a plain DistanceConstraints group go through the solver mode's XPBD passes."""
    scene = u.Scene(dt=1 / 60, substeps=1, iterations=iterations, solver=solver,
                    radius=0.01, particle_collisions=False)
    if direct:
        scene.add_chain((0, 1, 0), (0, 0.4, 0), links=31, name="chain")
    else:
        h = scene.add_particles(np.linspace((0, 1, 0), (0, 0.4, 0), 31), fixed=[0])
        pairs = h.start + np.stack([np.arange(30), np.arange(1, 31)], axis=1)
        scene.add_constraint(u.DistanceConstraints(pairs, np.full((30, 1), 0.02), 0.0,
                                                   "chain.links"))
    world = scene.build()
    world.step(1)
    return world.stats()["residuals"]["chain.links"]["max_stretch"]


@pytest.mark.parametrize("solver", ["jacobi", "gauss-seidel", "cg"])
def test_chain_stretch_falls_as_iterations_grow(solver):
    stretch = [hanging_chain_stretch(solver, k) for k in (1, 4, 16, 64)]
    assert all(b < a for a, b in zip(stretch, stretch[1:])), stretch
    assert stretch[-1] < 0.5 * stretch[0], stretch
    # Solved directly the chain is inextensible from the first iteration, in every mode.
    assert max(hanging_chain_stretch(solver, k, direct=True) for k in (1, 4)) < 1e-4


def hanging_column(solver, sor, substeps, iterations, links=8, rest=0.1, mass=0.05,
                   compliance=1e-2):
    """A column of `links` compliant links (a plain DistanceConstraints group, so it goes
    through the solver mode's XPBD passes) hanging from a pinned particle, settled for 3 s
    (damped at 10 / s, about critically for its slowest mode):
    each link's elongation over Hooke's alpha T_k (T_k the weight below it), and the stats'
    stored energy over sum alpha T_k^2 / 2."""
    scene = u.Scene(substeps=substeps, iterations=iterations, solver=solver, sor=sor,
                    damping=10.0, radius=0.01, particle_collisions=False)
    h = scene.add_particles([[0.0, 1.0 - k * rest, 0.0] for k in range(links + 1)],
                            mass=mass, fixed=[0])
    pairs = h.start + np.stack([np.arange(links), np.arange(1, links + 1)], axis=1)
    scene.add_constraint(u.DistanceConstraints(pairs, np.full((links, 1), rest), compliance,
                                               "column"))
    world = scene.build()
    world.step(180)
    tension = (links - np.arange(links)) * mass * G
    elongation = -np.diff(world.positions()[:, 1]) - rest
    energy = world.stats()["elastic_energy"] / (0.5 * compliance * np.sum(tension ** 2))
    return elongation / (compliance * tension), energy


@pytest.mark.parametrize("solver, sor", [("jacobi", 1.0), ("jacobi", 1.5),
                                         ("gauss-seidel", 1.0)])
def test_a_hanging_compliant_column_stretches_as_its_compliance_says(solver, sor):
    """Reference: Hooke's law, link k stretched by alpha T_k and storing alpha T_k^2 / 2.
    Under Jacobi the average over each particle's constraints used to apply only part of
    each multiplier (omega / 2 here), so the column hung up to 1.9x softer than its
    compliance (omega 1; 1.25x at 1.5) at any iteration count, and its stored energy read
    3.1x; the particles' masses are now split among their constraints (Tonge et al.
    2012)."""
    for substeps, iterations in ((10, 20), (20, 10)):
        ratio, energy = hanging_column(solver, sor, substeps, iterations)
        assert np.all(np.abs(ratio - 1) < 0.01), (substeps, iterations, ratio)
        assert abs(energy - 1) < 0.02, (substeps, iterations, energy)


def test_phase_filter_turns_self_collision_off_but_not_contact_with_others():
    scene = u.Scene(dt=1 / 60, substeps=4, gravity=(0, 0, 0), radius=0.02)
    ghost = scene.add_particles([[0, 0, 0], [0.01, 0, 0]], self_collide=False, name="ghost")
    solid = scene.add_particles([[0.5, 0, 0], [0.51, 0, 0]], name="solid")
    world = scene.build()
    world.step(30)
    x = world.positions()
    assert np.linalg.norm(x[ghost.start] - x[ghost.start + 1]) == pytest.approx(0.01, abs=1e-6)
    assert np.linalg.norm(x[solid.start] - x[solid.start + 1]) > 0.04 - 1e-4


@pytest.mark.parametrize("speed", [20.0, 100.0])
def test_fast_particle_does_not_pass_through_a_cloth(speed):
    """A 1 cm shot at 20 and 100 m/s (1.7 and 8 m per frame, 8 and 40 radii per substep)
    down onto a 40 cm cloth pinned round its edge: it used to pass straight through (found
    6 and 33 m below it); swept against the cloth's triangles (constraints/crossing.py) it
    is stopped on it, the stats count the stop, and the cloth takes the blow."""
    s = u.Scene(radius=0.01, substeps=4, iterations=2, gravity=(0, 0, 0))
    cloth = s.add_cloth((0.4, 0.4), origin=(-0.2, 0.0, -0.2), plane="xz",
                        pinned=lambda p: (np.abs(p[:, 0]) > 0.199) | (np.abs(p[:, 2]) > 0.199))
    s.add_particles([[0.013, 0.5, 0.007]], velocities=[[0.0, -speed, 0.0]], name="shot",
                    mass=0.01)
    world = s.build()
    lowest, stopped, dent = np.inf, 0, 0.0
    for _ in range(10):
        stats = world.step()
        lowest = min(lowest, float(world.positions("shot")[0][1]))
        stopped += stats["residuals"]["cloth_crossings"]["stopped"]
        dent = min(dent, float(world.positions(cloth.name)[:, 1].min()))
    assert lowest > dent
    assert stopped >= 1
    # The cloth was pushed down where it was struck (measured 0.98 and 2.3 mm; it is
    # inextensible and pinned all round, so the dent is small: 1 mm was too close a bound).
    assert dent < -5e-4


def _shot_at_a_particle_wall(substeps):
    """A 2 cm particle at 20 m/s (8 radii per substep at 4 substeps) at a wall of fixed
    particles 4 cm apart: (the shot's x after 10 frames, every frame's (substeps, speed at
    its start))."""
    s = u.Scene(radius=0.02, substeps=substeps, gravity=(0, 0, 0))
    ys, zs = np.meshgrid(np.arange(-5, 6) * 0.04, np.arange(-5, 6) * 0.04)
    wall = np.stack([np.zeros(ys.size), ys.ravel(), zs.ravel()], 1)
    s.add_particles(wall, name="wall", fixed=np.ones(len(wall), bool))
    s.add_particles([[-0.5, 0.01, 0.005]], velocities=[[20.0, 0.0, 0.0]], name="shot")
    world = s.build()
    frames, speed = [], 20.0
    for _ in range(10):
        stats = world.step()
        frames.append((stats["substeps"], speed))
        speed = stats["max_speed"]
    return float(world.positions("shot")[0][0]), frames


def test_auto_substeps_keep_a_fast_particle_from_passing_a_wall_of_particles():
    """substeps="auto" (World.frame_substeps): each frame runs as many substeps as keep the
    fastest particle within its radius per substep, so the shot meets the wall and comes
    back; at a fixed 4 substeps it steps through it."""
    through, _ = _shot_at_a_particle_wall(4)
    assert through > 0.1
    x, frames = _shot_at_a_particle_wall("auto")
    assert x < 0.0
    for substeps, speed in frames:
        assert substeps >= u.World.AUTO_MIN
        assert speed / 60 / substeps < 0.02         # v h < r at the frame's start
    assert frames[0][0] == math.ceil(20.0 / 60 / 0.02)   # no more than the rule asks


def _stiff_chain(integrator, substeps):
    """Ten 10 g particles on springs of 1e4 N/m (omega up to 2800 rad/s), pinned at one
    end and released stretched 10%: (energy at the start, the largest over the first 30
    frames, over the next 30)."""
    n = 10
    s = u.Scene(substeps=substeps, gravity=(0, 0, 0), integrator=integrator,
                particle_collisions=False, check_nan=False)
    fixed = np.zeros(n, bool)
    fixed[0] = True
    s.add_particles(np.stack([np.arange(n) * 0.11, np.zeros(n), np.zeros(n)], 1), mass=0.01,
                    fixed=fixed)
    s.add_springs(np.stack([np.arange(n - 1), np.arange(1, n)], 1), 1e4, rest=0.1)
    world = s.build()
    start, most = world.solver_impl.energy(), [0.0, 0.0]
    for frame in range(60):
        world.step()
        with np.errstate(all="ignore"):         # the fixed-step run overflows
            e = world.solver_impl.energy()
        half = frame // 30
        most[half] = max(most[half], e) if np.isfinite(e) else np.inf
    return start, most[0], most[1]


@pytest.mark.parametrize("integrator", ["symplectic_euler", "verlet"])
def test_auto_substeps_keep_an_explicit_integrator_stable_on_stiff_springs(integrator):
    """At 4 substeps (h omega = 11) the chain blows up; "auto" keeps h omega below 2 by the
    Gershgorin bound on the springs (Integrator.max_step): the energy oscillates about its
    start within 15% (a symplectic scheme's error near its limit) and does not grow."""
    start, first, second = _stiff_chain(integrator, 4)
    assert not second < 10 * start
    start, first, second = _stiff_chain(integrator, "auto")
    assert first < 1.15 * start and second < 1.01 * first


def test_auto_substeps_warn_that_forward_euler_cannot_be_kept_stable():
    with pytest.warns(RuntimeWarning, match="forward_euler"):
        s = u.Scene(substeps="auto", integrator="forward_euler", particle_collisions=False)
        s.add_particles([[0, 0, 0], [0.1, 0, 0]], mass=0.01)
        s.add_springs([[0, 1]], 100.0)
        s.build()


@pytest.mark.parametrize("offset", [0.0, 0.05])
def test_fast_particle_does_not_tunnel_through_a_sphere_collider(offset):
    """100 m/s at a 10 cm sphere collider, 0.42 m per substep (four times its diameter): it
    used to pass straight through; swept against the sphere, it never comes closer than its
    radius: head-on it stops at the surface, off the centre line it is deflected round it."""
    s = u.Scene(substeps=4, iterations=2, radius=0.01, gravity=(0, 0, 0),
                particle_collisions=False)
    s.add_particles([[-1.0, offset, 0.0]], velocities=[[100.0, 0.0, 0.0]], name="shot")
    s.add_sphere_collider((0.0, 0.0, 0.0), 0.1)
    world = s.build()
    closest = np.inf
    for _ in range(10):
        world.step()
        closest = min(closest, float(np.linalg.norm(world.positions("shot")[0])))
    assert closest > 0.1 + 0.01 - 1e-3
    x = world.positions("shot")[0]
    if offset == 0.0:
        assert x[0] < 0.0                   # head-on: stopped on the side it came from
    else:
        assert x[1] > offset + 0.02         # off-centre: deflected around it, not through


def test_a_grain_pushed_out_through_a_wall_by_the_stabilization_stays_in_its_box():
    """A box keeps in what started the substep inside it. The contacts' stabilization moves
    the start positions, and once pushed a grain 2r out through a wall: then the box took it
    for one that started outside and let it go (grains at dt 1/24 fell out of their box, the
    stability report's long_step). A grain just inside the wall, moving at it at 2.4 m/s, with
    a pinned grain 0.5 mm from it (overlap 3.95 cm), is now held in."""
    r = 0.02
    s = u.Scene(radius=r, substeps=1, iterations=2, gravity=(0, 0, 0))
    s.add_particles([[0.5, 0.5, 0.019]], velocities=[[0.0, 0.0, -2.4]], name="grain")
    s.add_particles([[0.5, 0.5, 0.0195]], fixed=[0], name="pin")
    s.add_box_container((0, 0, 0), (1, 1, 1), friction=0.0)
    world = s.build()
    for _ in range(5):
        world.step()
        z = world.positions("grain")[0, 2]
        assert z > r - 1e-4, z
