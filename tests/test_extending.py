"""Extending the engine from outside unified/: a constraint defined here runs in all three
solver modes; docs/EXTENDING.md's code is the worked example's, which runs and passes its
check in every mode; a user force field works in a force-driven scene."""
import re
from pathlib import Path

import numpy as np
import pytest
import taichi as ti

import unified as u
from unified import demos

ROOT = Path(__file__).resolve().parent.parent


class OnSphere(u.ScalarConstraint):
    """Defined in this test file: a particle kept on a sphere, C = |x - c| - R."""

    arity, param_count = 1, 4

    @staticmethod
    @ti.func
    def evaluate(p, q):
        d = ti.Vector([p[0, 0] - q[0], p[0, 1] - q[1], p[0, 2] - q[2]])
        n = d / d.norm()
        return d.norm() - q[3], ti.Matrix([[n[0], n[1], n[2]]])


@pytest.mark.parametrize("solver", ["jacobi", "gauss-seidel", "cg"])
def test_a_constraint_from_a_test_file_converges_in_every_solver_mode(solver):
    """Twenty beads dropped from off a 0.5 m sphere are pulled onto it: after 1 s every bead
    is within 1e-4 m of the surface (the residual in the stats says so)."""
    scene = u.Scene(radius=0.01, solver=solver, particle_collisions=False, substeps=4)
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(20, 3))
    pts = pts / np.linalg.norm(pts, axis=1, keepdims=True) * 0.7 + [0, 1, 0]
    beads = scene.add_particles(pts, name="beads")
    params = np.tile([0, 1, 0, 0.5], (20, 1))
    scene.add_constraint(OnSphere(beads.indices[:, None], params, name="on_sphere"))
    world = scene.build()
    world.step(60)
    r = np.linalg.norm(world.positions("beads") - [0, 1, 0], axis=1)
    assert np.abs(r - 0.5).max() < 1e-4
    assert world.stats()["residuals"]["on_sphere"]["max_error"] < 1e-4


def test_every_code_block_of_extending_md_is_the_worked_example_verbatim():
    doc = (ROOT / "docs" / "EXTENDING.md").read_text()
    source = (ROOT / "demos" / "custom_constraint.py").read_text()
    blocks = re.findall(r"```python\n(.*?)```", doc, flags=re.S)
    assert len(blocks) >= 4
    for block in blocks:
        assert block.strip() in source, block[:80]


@pytest.mark.parametrize("solver", ["jacobi", "gauss-seidel", "cg"])
def test_the_worked_example_runs_and_passes_its_check_in_every_mode(solver):
    module = demos.find("custom_constraint")
    world = module.build(solver=solver).build()
    world.step(60)
    module.check(world)


def test_a_user_group_can_be_turned_off():
    module = demos.find("custom_constraint")
    scene = module.build()
    world = scene.build()
    world.group("tethers").enabled = False
    world.step(30)                          # beads fall freely without their tethers
    assert world.positions("beads")[:, 1].max() < 1.0


def test_the_swirl_field_of_the_worked_example():
    swirl = demos.find("custom_constraint").Swirl(2.0)
    s = u.Scene(dt=0.01, substeps=1, gravity=(0, 0, 0), integrator="symplectic_euler",
                particle_collisions=False)
    s.add_particles([[1, 0, 0]], name="p")
    s.add_force(swirl)
    w = s.build()
    w.step(1)
    assert w.particles.velocities()[0] == pytest.approx([0, 0, 0.02], abs=1e-6)


def test_the_moving_boxs_work_is_the_energy_it_gives_its_grains():
    """The worked example's moving box measures its own work (Constraint.work: its walls'
    push m dx / h^2 times how far they moved). With the grains' mutual contacts off, nothing
    else acts on them but gravity: over 120 frames (two turns of the box) the walls bring in
    over 1 J (measured 5.1 J), the scene's energy less that work never rises by more than
    1 mJ (measured: not at all) while it falls by more than 1 J (15 J: the grains land and
    slosh), and it starts with no kick (the grains begin inside the box at its speed)."""
    from unified.stats import assert_no_energy_gain, watch_energy
    module = demos.find("custom_constraint")
    scene = module.build(particle_collisions=False)
    watch_energy(scene)
    world = scene.build()
    e0 = world.stats()["energy"]
    first = world.step(1)
    assert abs(first["energy"] - e0) < 0.05
    world.step(119)
    assert world.stats()["driver_work"] > 1.0
    assert world.notes["energy_gain"] < 1e-3
    assert world.notes["energy_released"] > 1.0
    assert_no_energy_gain(world, share=0.0)
