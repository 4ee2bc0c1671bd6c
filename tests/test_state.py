"""World.save / World.load: a loaded world steps on exactly as the original would have."""
import numpy as np
import pytest

import unified as u
from unified import demos

from conftest import run_cli


def _same_run(name, before, after, tmp_path, **settings):
    """Positions and velocities `after` frames past a save at frame `before`, stepped by the
    original world and by a fresh world of the same scene loaded from the file."""
    module = demos.find(name)
    original = demos.build_scene(module, **settings).build()
    original.step(before)
    path = original.save(tmp_path / name)
    original.step(after)
    fresh = demos.build_scene(module, **settings).build()
    header = fresh.load(path)
    assert header["frame"] == before and fresh.frame == before
    fresh.step(after)
    assert fresh.frame == original.frame and fresh.time == original.time
    return original, fresh


# The showcase holds every kind of state (cloth, a balloon's pressure, rigid poses, a rod, an
# emitter part way through its release, fluid lambdas); balloon_burst is saved after its
# burst (torn edges, the tear threshold, its limp skin); particle_dreams recycles particles with its
# own random numbers; granular runs its neighbour lists in parallel.
@pytest.mark.parametrize("name, before, settings", [
    ("unified", 40, {}),
    ("balloon_burst", 100, {}),
    ("particle_dreams", 20, dict(count=600, lifetime=0.15)),
    ("granular", 10, dict(particles=6000)),
])
def test_a_loaded_world_repeats_the_original_bit_for_bit(name, before, settings, tmp_path):
    original, fresh = _same_run(name, before, 6, tmp_path, **settings)
    assert np.array_equal(original.positions(), fresh.positions())
    assert np.array_equal(original.velocities(), fresh.velocities())
    if name == "balloon_burst":
        tearing = fresh.group("balloon.tearing")
        assert tearing.torn == original.group("balloon.tearing").torn > 0
    if name == "unified":
        a, b = original.rigid_transforms(), fresh.rigid_transforms()
        assert all(np.array_equal(a[k]["rotation"], b[k]["rotation"]) for k in a)
        assert 0 < fresh.group("water.emitter").emitted < fresh.bodies["water"].count


def test_a_world_built_with_another_seed_still_repeats_the_original(tmp_path):
    """A jittered start sets where the neighbour grid lies, and with it the order of every
    neighbour sum: the file keeps the original's grid."""
    module = demos.find("granular")
    original = demos.build_scene(module, particles=3000, seed=1).build()
    original.step(5)
    path = original.save(tmp_path / "sand.npz")
    original.step(5)
    other = demos.build_scene(module, particles=3000, seed=2).build()
    assert not np.array_equal(other.positions(), demos.build_scene(
        module, particles=3000, seed=1).build().positions())
    other.load(path)
    other.step(5)
    assert np.array_equal(original.positions(), other.positions())


def test_a_state_from_another_scene_is_refused_and_changes_nothing(tmp_path):
    chain = demos.build_scene(demos.find("chain")).build()
    chain.step(3)
    path = chain.save(tmp_path / "chain.npz")
    rope = demos.build_scene(demos.find("rope")).build()
    rope.step(2)
    x = rope.positions()
    with pytest.raises(u.StateError, match="scene 'chain'"):
        rope.load(path)
    assert np.array_equal(rope.positions(), x) and rope.frame == 2
    (tmp_path / "junk.npz").write_bytes(b"not a state")
    with pytest.raises(u.StateError, match="not a unified state file"):
        rope.load(tmp_path / "junk.npz")


def test_resume_in_another_process_repeats_the_uninterrupted_run(tmp_path):
    """`unified run --save-state` then `--resume` (two processes) against 20 frames in this
    one: the same arrays bit for bit, and the resumed run's export continues the frames."""
    first, second = tmp_path / "s10.npz", tmp_path / "s20.npz"
    r = run_cli("run", "chain", "--no-render", "--frames", 10, "--save-state", first)
    assert r.returncode == 0, r.stderr
    r = run_cli("run", "chain", "--no-render", "--frames", 10, "--resume", first,
                "--save-state", second, "--export", tmp_path / "export")
    assert r.returncode == 0, r.stderr
    assert "resumed from" in r.stderr and "at frame 10" in r.stderr
    world = demos.build_scene(demos.find("chain")).build()
    world.step(20)
    saved = np.load(second)
    assert np.array_equal(saved["particles/x"], world.positions())
    assert np.array_equal(saved["particles/v"], world.velocities())
    exported = np.load(tmp_path / "export" / "particles.npz")
    assert exported["frame"].tolist() == list(range(11, 21))
    assert np.array_equal(exported["positions"][-1], world.positions())
