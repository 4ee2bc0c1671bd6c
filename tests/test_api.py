"""The Python API: handles, bad input (ValueError naming the argument), NaN detection."""
import numpy as np
import pytest

import unified as u


def small_scene(**kw):
    scene = u.Scene(**kw)
    scene.add_particle_block((0, 0.1, 0), (0.2, 0.3, 0.2), name="block")
    scene.add_plane()
    return scene


def test_handles_name_their_particle_ranges():
    scene = u.Scene(radius=0.02)
    a = scene.add_particles([[0, 1, 0], [0.1, 1, 0]], name="a")
    b = scene.add_particle_block((0, 0, 0), (0.08, 0.08, 0.08), name="b")
    chain = scene.add_chain((0, 2, 0), (0.4, 2, 0))
    assert (a.start, a.count) == (0, 2)
    assert (b.start, b.count) == (2, 8)
    assert chain.start == 10 and chain.count == 11
    world = scene.build()
    assert set(world.bodies) == {"a", "b", "chain"}
    assert world.positions("b").shape == (8, 3)
    assert np.allclose(world.positions("a"), [[0, 1, 0], [0.1, 1, 0]])
    assert world.velocities().shape == (21, 3)
    with pytest.raises(KeyError, match="nope"):
        world.positions("nope")


@pytest.mark.parametrize("call, match", [
    (lambda s: s.add_particles([[0, np.nan, 0]]), "positions"),
    (lambda s: s.add_particles([[0, np.inf, 0]]), "positions"),
    (lambda s: s.add_particles([[0, 0, 0]], mass=-1.0), "mass"),
    (lambda s: s.add_particles(np.zeros((0, 3))), "positions"),
    (lambda s: s.add_particle_block((0, 0, 0), (0.01, 1, 1)), "smaller than one particle"),
    (lambda s: s.add_particle_block((0, 0, 0), (1, 1, 1), spacing=-0.1), "spacing"),
    (lambda s: s.add_distance_constraints([[0, 99]]), "out of range"),
    (lambda s: s.add_distance_constraints([[0, 0]]), "itself"),
    (lambda s: s.add_distance_constraints([[0, 1]], compliance=-1), "compliance"),
    (lambda s: s.add_plane(normal=(0, 0, 0)), "normal"),
    (lambda s: s.add_sphere_collider((0, 0, 0), radius=0), "radius"),
    (lambda s: s.add_box_container((0, 0, 0), (-1, 1, 1)), "box container"),
    (lambda s: s.add_plane(restitution=2), "restitution"),
])
def test_bad_input_raises_value_error_naming_it(call, match):
    scene = u.Scene(radius=0.02)
    scene.add_particles([[0, 0, 0], [0.1, 0, 0]])
    with pytest.raises(ValueError, match=match):
        call(scene)


@pytest.mark.parametrize("kw, match", [
    (dict(radius=0), "radius"), (dict(radius=-1), "radius"), (dict(substeps=0), "substeps"),
    (dict(substeps="fast"), "'auto'"),
    (dict(iterations=0), "iterations"), (dict(solver="newton"), "solver"),
    (dict(sor=2.5), "sor"), (dict(dt=0), "dt"), (dict(gravity=(0, np.nan, 0)), "gravity"),
])
def test_bad_settings_raise_value_error(kw, match):
    with pytest.raises(ValueError, match=match):
        u.Scene(**kw)


def test_settings_changed_after_construction_are_checked_at_build():
    scene = small_scene()
    scene.substeps = -3
    with pytest.raises(ValueError, match="substeps"):
        scene.build()


def test_empty_scene_is_rejected():
    with pytest.raises(ValueError, match="no particles"):
        u.Scene().build()


def test_bad_frame_count_is_rejected():
    world = small_scene().build()
    with pytest.raises(ValueError, match="frames"):
        world.step(-1)


def test_nan_is_reported_with_group_and_frame():
    scene = u.Scene(gravity=(0, -1e38, 0), particle_collisions=False)
    scene.add_particles([[0, 0, 0]], name="doomed")
    world = scene.build()
    with pytest.raises(u.SimulationError, match=r"frame \d+.*'doomed'"):
        world.step(20)


def test_nan_check_can_be_turned_off():
    scene = u.Scene(gravity=(0, -1e38, 0), particle_collisions=False, check_nan=False)
    scene.add_particles([[0, 0, 0]], name="doomed")
    world = scene.build()
    assert world.step(20)["nan_count"] == 1


def test_stats_have_the_documented_fields():
    world = small_scene().build()
    s = world.step(2)
    for key in ("frame", "time", "wall", "particles", "kinetic_energy", "potential_energy",
                "elastic_energy", "energy", "max_speed", "nan_count", "residuals"):
        assert key in s
    assert s["frame"] == 2 and s["time"] == pytest.approx(2 / 60)
    assert set(s["residuals"]) == {"colliders", "contacts"}
    assert s["kinetic_energy"] > 0
    x, m = world.positions(), 1 / world.particles.inv_mass.to_numpy()
    assert s["potential_energy"] == pytest.approx(9.81 * (m * x[:, 1]).sum(), rel=1e-4)
    assert s["energy"] == pytest.approx(s["kinetic_energy"] + s["potential_energy"])


def test_an_undriven_scene_check_fails_on_energy_from_nowhere():
    """watch_energy / assert_no_energy_gain, as chain, dam_break, granular and fluid_drop
    check: a ball dropped on a floor only loses energy and passes; given 2 m/s upwards
    from nowhere after it lands (0.2 J, where 0.5 J had been released), it fails."""
    from unified.stats import assert_no_energy_gain, watch_energy
    s = u.Scene(particle_collisions=False)
    s.add_particles([[0.0, 0.5, 0.0]], mass=0.1)
    s.add_plane()
    watch_energy(s)
    world = s.build()
    world.step(60)
    assert_no_energy_gain(world)
    assert world.notes["energy_released"] > 0.4
    world.particles.v.from_numpy(np.array([[0.0, 2.0, 0.0]], dtype=np.float32))
    world.step(5)
    with pytest.raises(AssertionError, match="from nowhere"):
        assert_no_energy_gain(world)


def test_a_run_that_reads_no_stats_does_not_measure_them():
    """As `unified run` steps without --check: step(stats=False) returns nothing and leaves
    the residuals unmeasured, and with world.checking False watch_energy's observer does
    not measure them either (nor keep notes); world.stats() still measures them when asked,
    on the state then, and the watcher switched back on watches from there."""
    from unified.stats import watch_energy
    s = u.Scene(radius=0.02)
    s.add_particle_block((-0.1, 0.2, -0.1), (0.1, 0.3, 0.1))
    s.add_plane()
    watch_energy(s)
    world = s.build()
    world.checking = False
    assert world.step(3, stats=False) is None
    assert world._last_stats["residuals"] is None and "energy_gain" not in world.notes
    st = world.stats()
    assert set(st["residuals"]) == {"contacts", "colliders"} and st["energy"] > 0
    world.checking = True
    world.step(3, stats=False)
    assert world.notes["energy_released"] > 0 and world.notes["energy_gain"] == 0.0


def test_the_airs_work_is_the_energy_it_gives_and_takes():
    """stats["driver_work"] for a cloth's aerodynamics, in zero gravity with the cloth's own
    constraints switched off (nothing else acts): blowing on a resting patch (3 m/s up,
    1 m/s across) the energy equals the air's work; moving through still air, the drag's
    work is negative and equals the kinetic energy lost, to 1e-3 of it (f32), and the
    balance check passes where, without the work, the gain would fail it."""
    from unified.stats import assert_no_energy_gain, watch_energy
    for wind, v0 in (((0.0, 3.0, 1.0), 0.0), ((0.0, 0.0, 0.0), 2.0)):
        s = u.Scene(gravity=(0, 0, 0), particle_collisions=False, substeps=4, radius=0.05)
        c = s.add_cloth(size=(0.2, 0.2), resolution=3, origin=(0, 1, 0), plane="xz",
                        velocity=(0.0, v0, 0.0))
        s.add_aerodynamics(c, wind=wind, drag=1.0, lift=0.5)
        watch_energy(s)
        world = s.build()
        for g in world.groups:
            g.enabled = g.name == "cloth.air"
        e0 = world.stats()["energy"]
        st = world.step(30)
        work = st["driver_work"]
        assert abs(work) > 0.01
        assert (work > 0) == (v0 == 0)      # the wind gives, the drag takes
        assert st["energy"] - e0 == pytest.approx(work, rel=1e-3, abs=1e-5)
        assert_no_energy_gain(world)


def test_an_emitters_work_is_what_its_stream_brings_in():
    """A fluid emitter's work is the kinetic and potential energy of the particles it has
    released (parked, they count for nothing): for a stream falling freely in a tall box,
    the energy less that work stays at frame 0's (the stream's own pressure and viscosity
    only take energy), while the raw total rises."""
    from unified.stats import assert_no_energy_gain, watch_energy
    s = u.Scene(radius=0.005)
    s.add_box_container((-0.2, 0, -0.2), (0.2, 2.0, 0.2))
    s.add_fluid_emitter((0.0, 1.8, 0.0), speed=1.0, until=0.2)
    watch_energy(s)
    world = s.build()
    world.step(15)          # before the stream reaches the floor
    st = world.stats()
    assert st["residuals"]["emitter.emitter"]["emitted"] > 0
    assert st["energy"] > 0.05 and st["driver_work"] > 0.05
    assert world.notes["energy_gain"] < 1e-3 * st["driver_work"]
    assert st["energy"] <= st["driver_work"] + 1e-6
    assert st["energy"] > 0.9 * st["driver_work"]
    assert_no_energy_gain(world)


def test_unmeasured_work_is_said_and_refuses_the_balance_check():
    """A scheduled ideal gas's work is not measured: the stats say so (driver_work null,
    work_unmeasured naming the group) and the balance check refuses to pass silently."""
    from unified.stats import assert_no_energy_gain, watch_energy
    s = u.Scene(radius=0.02, substeps=4)
    s.add_balloon(center=(0, 0.3, 0), radius=0.15, subdivisions=1,
                  pressure_model="ideal_gas", pressure=u.ramp(1000.0, 2000.0, 0.2), name="b")
    s.add_plane()
    watch_energy(s)
    world = s.build()
    st = world.step(2)
    assert st["driver_work"] is None and st["work_unmeasured"] == ["b.volume"]
    with pytest.raises(AssertionError, match="b.volume do work that is not measured"):
        assert_no_energy_gain(world)


def test_elastic_energy_is_what_a_compliant_spring_stores():
    """A 0.1 kg bob hanging from a spring of compliance 1e-3 m/N (k = 1000 N/m) at rest
    stretches m g / k, storing (m g)^2 / 2k; stats["energy"] counts it (f32)."""
    s = u.Scene(substeps=20, iterations=4, particle_collisions=False, damping=20.0)
    s.add_particles([[0, 1, 0], [0, 0.7, 0]], fixed=np.array([True, False]), mass=0.1)
    s.add_distance_constraints([[0, 1]], compliance=1e-3)
    world = s.build()
    world.step(120)
    stats = world.stats()
    stored = (0.1 * 9.81) ** 2 / 2 / 1000
    assert stats["residuals"]["distance"]["elastic_energy"] == pytest.approx(stored, rel=0.05)
    assert stats["elastic_energy"] == pytest.approx(stored, rel=0.05)


def test_reset_returns_to_the_initial_state():
    world = small_scene().build()
    x0 = world.positions()
    world.step(5)
    world.reset()
    assert world.frame == 0 and np.allclose(world.positions(), x0)


def test_frame_observers_see_every_frame_and_keep_notes():
    """Scene.on_frame: called after each frame's stats, in order; world.notes starts empty
    and is cleared by reset; a non-callable is refused naming it."""
    scene = small_scene()
    scene.on_frame(lambda w: w.notes.setdefault("frames", []).append(w.frame))
    scene.on_frame(lambda w: w.notes.__setitem__("lowest", w.positions()[:, 1].min()))
    world = scene.build()
    assert world.notes == {}
    world.step(3)
    assert world.notes["frames"] == [1, 2, 3]
    assert world.notes["lowest"] == pytest.approx(world.positions()[:, 1].min())
    world.reset()
    assert world.notes == {}
    with pytest.raises(ValueError, match="on_frame"):
        scene.on_frame("not a function")
