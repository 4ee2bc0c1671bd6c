"""The one substep loop and its compiled form (solver.py, launch.py): replayed substeps give
bit-identical results to launching every kernel from Python, in every solver mode; the
number of Python calls per substep does not grow with the number of groups; force-driven
scenes (an integrator as the prediction) run with contacts, Jacobi groups, rigid bodies,
cloth and fluid, and agree with the position-based loop where both apply."""
import textwrap

import numpy as np
import pytest
import taichi as ti

import unified as u
from conftest import run_python


def mixed_scene(solver="gauss-seidel", integrator=None, fluid=True, chains=1):
    """Particles, a chain, a cloth, a rigid box and (optionally) fluid over colliders."""
    s = u.Scene(dt=1 / 60, substeps=3, iterations=2, radius=0.02, solver=solver,
                integrator=integrator)
    s.add_particle_block((0.1, 0.3, 0.1), (0.3, 0.45, 0.3), jitter=0.1, name="grains")
    for k in range(chains):
        s.add_chain((-0.5, 0.8, 0.1 * k), (-0.1, 0.8, 0.1 * k), name=f"chain{k}")
    s.add_cloth(size=(0.3, 0.3), resolution=8, origin=(0.4, 0.6, -0.2), name="cloth")
    s.add_rigid(u.Box((0.1, 0.08, 0.1)), position=(-0.3, 0.3, -0.3), name="box")
    if fluid:
        s.add_fluid_block((-0.2, 0.05, 0.2), (0.0, 0.2, 0.4), name="water")
    s.add_box_container((-0.7, 0.0, -0.7), (0.7, 1.5, 0.7))
    s.add_sphere_collider((0.55, 0.3, -0.05), 0.12)
    return s


def run(scene, compiled, frames=8):
    world = scene.build()
    world.compiled = compiled
    world.step(frames)
    return world


@pytest.mark.parametrize("solver", ["gauss-seidel", "jacobi", "cg"])
def test_replayed_substeps_are_bit_identical(solver):
    """Eight frames of a scene with every kind of group: positions and velocities equal to
    the last bit whether the substep is replayed from graphs or launched kernel by kernel."""
    scene = mixed_scene(solver)
    eager, replayed = run(scene, False), run(scene, True)
    assert np.array_equal(eager.positions(), replayed.positions())
    assert np.array_equal(eager.velocities(), replayed.velocities())
    assert np.isfinite(replayed.positions()).all()
    # the scene did move: the grains fell
    assert replayed.positions("grains")[:, 1].min() < 0.29


def test_python_calls_per_substep_do_not_grow_with_groups():
    """One chain or ten: the substep is one recorded segment (one call from Python), and the
    launches recorded into it grow with the groups."""
    plans = []
    for chains in (1, 10):
        world = run(mixed_scene(chains=chains, fluid=False), True, frames=1)
        (plan,) = world.solver_impl._plans.values()
        plans.append(plan)
    assert len(plans[0]) == len(plans[1]) == 1
    assert plans[1][0].launches > plans[0][0].launches


def test_eager_groups_cut_the_graph_and_keep_their_order():
    """A group that must run from Python (a pressure ramp) runs between recorded segments,
    and the result still equals the eager loop's."""
    s = u.Scene(dt=1 / 60, substeps=2, radius=0.02)
    s.add_balloon(center=(0, 0.4, 0), radius=0.15, subdivisions=2,
                  pressure=u.ramp(1.0, 1.5, 0.2))
    s.add_plane()
    eager, replayed = run(s, False, 12), run(s, True, 12)
    (plan,) = replayed.solver_impl._plans.values()
    assert len(plan) >= 3                       # graph, the volume group, graph, ...
    assert np.array_equal(eager.positions(), replayed.positions())


@pytest.mark.parametrize("solver", ["gauss-seidel", "jacobi"])
def test_force_driven_scene_with_every_group(solver):
    """Scene(integrator=...) with particle contacts, Jacobi groups, rigid bodies, cloth and
    fluid used to fail on the first step (the second loop had no grid, no Jacobi apply):
    now it runs, and with symplectic Euler (the same prediction as the position-based loop)
    it lands where the position-based loop does: the mean heights of the grains, the box and
    the water within 1 cm after 40 frames."""
    pbd = run(mixed_scene(solver), True, 40)
    forced = run(mixed_scene(solver, integrator="symplectic_euler"), True, 40)
    for name in ("grains", "box", "water", "cloth"):
        a, b = pbd.positions(name)[:, 1].mean(), forced.positions(name)[:, 1].mean()
        assert abs(a - b) < 0.01, (name, a, b)
    assert forced.positions("grains")[:, 1].min() > 0.0       # the container held them


@pytest.mark.parametrize("integrator", ["rk4", "backward_euler"])
def test_other_integrators_settle_on_the_floor(integrator):
    """RK4 and backward Euler as the prediction: a box of grains and a rigid box fall onto
    a plane and come to rest on it: no particle below the floor, and none moves more than
    2 mm over the last 10 frames. (Their velocities at rest are not zero: each scheme's own
    velocity plus the contact's correction leaves O(g h) in them, -g h / 2 for RK4.)"""
    s = u.Scene(dt=1 / 60, substeps=4, radius=0.02, integrator=integrator)
    s.add_particle_block((0.0, 0.1, 0.0), (0.16, 0.26, 0.16), name="grains")
    s.add_rigid(u.Box((0.1, 0.1, 0.1)), position=(0.4, 0.2, 0.0), name="box")
    s.add_plane()
    world = s.build()
    world.step(80)
    before = world.positions()
    world.step(10)
    x = world.positions()
    assert np.linalg.norm(x - before, axis=1).max() < 0.002
    # Resting on the plane: the grains' lowest centres at r, the box on its face (its
    # particles meet the floor with their balls out to its surface), its centre at 0.05 m.
    assert world.positions("grains")[:, 1].min() == pytest.approx(0.02, abs=0.002)
    assert world.rigid_transforms()["box"]["position"][1] == pytest.approx(0.05, abs=0.002)



@u.kernel
def _keep_above(x: ti.types.ndarray(), inv_mass: ti.types.ndarray(), height: float):
    for i in range(x.shape[0]):
        if inv_mass[i] > 0 and x[i][1] < height:
            x[i][1] = height


class KeepAbove(u.Constraint):
    """A user group as docs/EXTENDING.md describes a captured one: u.kernel, fixed scalars."""

    captured = True

    def __init__(self, height):
        self.height, self.name = height, "keep_above"

    def project(self, world, h):
        ps = world.particles
        _keep_above(ps.x, ps.inv_mass, self.height)


@ti.kernel
def _lowest(x: ti.types.ndarray()) -> float:
    m = 1e9
    for i in range(x.shape[0]):
        ti.atomic_min(m, x[i][1])
    return m


class ReadsBack(KeepAbove):
    """Wrongly claims to be captured: its kernel returns a value to Python."""

    def project(self, world, h):
        self.lowest = _lowest(world.particles.x)


def test_a_user_group_written_with_u_kernel_is_recorded():
    """A group from outside unified/ with captured = True joins the recorded segment (one
    segment in all) and gives the eager loop's result; the grains stop at its height."""
    s = u.Scene(dt=1 / 60, substeps=2, radius=0.02)
    s.add_particle_block((0.0, 0.3, 0.0), (0.12, 0.42, 0.12))
    s.add_constraint(KeepAbove(0.25))
    eager, replayed = run(s, False, 30), run(s, True, 30)
    (plan,) = replayed.solver_impl._plans.values()
    assert len(plan) == 1
    assert np.array_equal(eager.positions(), replayed.positions())
    assert replayed.positions()[:, 1].min() == pytest.approx(0.25, abs=1e-6)


def test_a_captured_group_that_reads_back_is_refused_clearly():
    """A plain ti.kernel launched while recording would run once and be missing from every
    replay: it raises CaptureError naming the group, its method and the kernel."""
    s = u.Scene(dt=1 / 60, substeps=2, radius=0.02, particle_collisions=False)
    s.add_particles([[0.0, 1.0, 0.0]])
    s.add_constraint(ReadsBack(0.0))
    world = s.build()
    with pytest.raises(u.launch.CaptureError, match="keep_above.project: _lowest"):
        world.step(1)
    world.compiled = False
    world.step(1)                               # eagerly it runs
    assert world.group("keep_above").lowest < 1.0


def test_changed_settings_are_recorded_again():
    """Damping changed between steps takes effect in the replayed loop as in the eager one
    (the world's settings are part of what is recorded); a group's attribute changed by
    hand takes effect after world.recompile()."""
    def scene():
        s = u.Scene(dt=1 / 60, substeps=2, radius=0.02)
        s.add_particle_block((0.0, 0.3, 0.0), (0.12, 0.42, 0.12), name="grains")
        s.add_constraint(KeepAbove(0.25))
        return s
    results = []
    for compiled in (False, True):
        world = scene().build()
        world.compiled = compiled
        world.step(5)
        world.damping = 1.0                     # no recompile: the world's own setting
        world.step(5)
        damped = world.positions()
        world.group("keep_above").height = 0.28
        if compiled:
            world.recompile()
        world.step(40)
        results.append((damped, world.positions()))
    for eager, replayed in zip(*results):
        assert np.array_equal(eager, replayed)
    assert results[1][1][:, 1].min() == pytest.approx(0.28, abs=1e-6)


def test_the_frontends_memoised_source_excerpts_are_taichis_own():
    """unified.frontend_cache memoises the source excerpt Taichi's frontend formats for
    every AST node (half of a first frame's time). In verify mode every excerpt is also
    formatted afresh and compared: building and stepping scenes of every family (cloth, a
    balloon, rigid bodies, a rod, fluid, grains, material points) raises no difference, and
    most calls are served from the memo."""
    out = run_python(textwrap.dedent("""
        from unified import frontend_cache
        assert frontend_cache.install(verify=True)
        import unified as u
        u.init(arch="cpu")
        s = u.Scene(radius=0.02, substeps=2)
        s.add_cloth_mesh(u.geometry.grid((0.3, 0.3), (6, 6), origin=(-0.15, 0.6, -0.15),
                                          plane="xz"), name="cloth")
        s.add_balloon(center=(0.5, 0.4, 0), radius=0.1, subdivisions=1, name="b")
        s.add_rigid(u.Box((0.1, 0.1, 0.1)), (0, 0.2, 0.5))
        s.add_rod(u.straight_rod((-0.5, 0.5, 0), (-0.2, 0.5, 0), segments=6), name="rod")
        s.add_fluid_block((0.3, 0.05, 0.3), (0.45, 0.2, 0.45))
        s.add_particle_block((-0.5, 0.05, 0.3), (-0.4, 0.15, 0.4))
        s.add_mpm_block((-0.5, 0.3, -0.5), (-0.4, 0.4, -0.4), u.NeoHookean())
        s.add_plane()
        w = s.build()
        w.step(2)
        print("counts", len(frontend_cache._installed["memo"]),
              frontend_cache._installed["calls"][0])
    """))
    assert out.returncode == 0, out.stderr[-3000:]
    unique, calls = map(int, out.stdout.split("counts")[1].split())
    assert unique > 1000 and calls > 3 * unique, (unique, calls)
