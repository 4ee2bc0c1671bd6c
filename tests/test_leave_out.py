"""A scene builds only what it uses: no grid without contacts, no renderer without capture."""
import unified as u
from conftest import run_python


def test_scene_without_contacts_builds_no_grid():
    scene = u.Scene(particle_collisions=False)
    scene.add_chain((0, 1, 0), (0.5, 1, 0))
    world = scene.build()
    assert world.grid is None
    assert [g.name for g in world.groups] == ["chain.links"]


def test_single_particle_needs_no_contacts():
    scene = u.Scene()
    scene.add_particles([[0, 1, 0]])
    world = scene.build()
    assert world.grid is None and world.groups == []


def test_group_without_self_collision_alone_needs_no_contacts():
    scene = u.Scene()
    scene.add_particle_block((0, 0, 0), (0.2, 0.2, 0.2), self_collide=False)
    assert scene.build().grid is None


def test_contacts_bring_the_grid():
    scene = u.Scene()
    scene.add_particle_block((0, 0, 0), (0.2, 0.2, 0.2))
    world = scene.build()
    assert world.grid is not None and "contacts" in [g.name for g in world.groups]


def test_a_run_without_capture_never_imports_the_renderer():
    out = run_python(
        "import sys, unified as u\n"
        "u.init()\n"
        "s = u.Scene(); s.add_particle_block((0, 0, 0), (0.2, 0.2, 0.2)); s.add_plane()\n"
        "w = s.build(); w.step(3); w.stats()\n"
        "bad = [m for m in sys.modules if m.startswith(('unified.render', 'unified.capture',"
        " 'imageio'))]\n"
        "print('LOADED', bad)\n")
    assert out.returncode == 0, out.stderr
    assert "LOADED []" in out.stdout
