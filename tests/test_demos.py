"""Every demo builds, runs a few frames and passes its own check."""
import numpy as np
import pytest

from unified import demos

NAMES = sorted(demos.available())


def test_the_foundation_demos_exist():
    assert {"granular", "chain"} <= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_demo_runs_and_passes_its_check(name):
    module = demos.find(name)
    assert module.description and module.frames > 0
    world = module.build().build()
    world.step(5)
    module.check(world)
    assert world.stats()["nan_count"] == 0


def test_granular_demo_has_about_twenty_thousand_particles():
    scene = demos.find("granular").build()
    assert 18000 <= scene.count <= 22000


def test_chain_demo_swings_and_keeps_its_links():
    module = demos.find("chain")
    world = module.build().build()
    start = world.positions("chain")
    world.step(40)
    module.check(world)
    assert abs(world.positions("chain")[-1, 1] - start[-1, 1]) > 0.3   # the free end fell


@pytest.mark.parametrize("name, group", [("cloth_drape", "cloth.stretch"),
                                         ("flag", "flag.stretch")])
def test_cloth_demos_keep_strain_under_five_percent(name, group):
    """The cloth demos at their default settings, for their default frames: after the first
    second (the drop onto the sphere, the flag's first swing) max edge strain stays under 5%
    in every frame, the cloth stays in the camera's frame, and the demo's check passes at
    the end (both assert that they gained no energy beyond the air's work: the flag 0.7 mJ
    against the wind's 1.1 J of work; the tablecloth 15 mJ of the 0.39 J it released, 3.9%,
    until its hard edges' stretch was counted as stored energy, now 0.5 mJ)."""
    module = demos.find(name)
    world = module.build().build()
    worst, out = 0.0, 0.0
    for frame in range(module.frames):
        world.step()
        out = max(out, share_out_of_frame(module, world))
        if frame >= 60:
            worst = max(worst, world.stats()["residuals"][group]["max_strain"])
    assert worst < 0.05, worst
    assert out == 0.0, f"{out:.1%} of the cloth left the frame"
    module.check(world)


def test_helix_spring_demo_bounces_and_keeps_its_shape():
    """The helix_spring demo for its default 300 frames, under gravity: it squashes on the
    floor, bounces off (its lowest point leaves the floor by more than 5 cm), lands and
    comes to rest, and its check asserts it is within 5 mm of its helical shape
    (Kabsch-aligned; measured 0.6 mm at 5 s)."""
    module = demos.find("helix_spring")
    world = module.build().build()
    lowest = []
    for _ in range(module.frames):
        world.step()
        lowest.append(world.positions("spring")[:, 1].min())
    module.check(world)
    lowest = np.array(lowest)
    first = int(np.argmax(lowest < 0.02))
    assert lowest[first] < 0.02 and lowest[first:].max() > lowest[first] + 0.05   # bounced
    assert world.stats()["max_speed"] < 0.05                                # and landed


def test_particle_dreams_recycles_its_particles():
    """With 1 s lifetimes, after 1.5 s every particle has been born, none is older than its
    lifetime, some were just reborn at their fountains, all are above the floor, and (the
    check) each fountain's jet stands more than 0.75 m high and the energy never rose
    beyond the work of the rebirths, the vortex and the turbulence, all measured now (the
    rebirths gave energy: driver_work > 0)."""
    module = demos.find("particle_dreams")
    world = module.build(count=600, lifetime=1.0).build()
    world.step(90)
    module.check(world)
    assert world.stats()["driver_work"] > 0 and "energy_gain" in world.notes
    x = world.positions()
    ages = world.group("lifetimes").age.to_numpy()
    assert x[:, 1].max() < 20 and ages.max() <= 1.0 + 1e-6 and (ages < 0.2).any()


def test_the_showcase_runs_its_default_frames_and_keeps_its_claims():
    """The `unified` demo at a reduced size (radius 0.012 instead of 0.01: about 1800
    particles) for its 240 frames: every 40 frames its check holds (nothing leaks through
    the hammock, the balloon within 5 % of its target volume, boxes rigid, no energy
    gained beyond the gas's and the water's work, no NaN). At
    radius 0.015 a water particle weighs 3.4 times more against a cloth particle than at
    0.01, and one now and then got through where the hammock presses on the balloon."""
    module = demos.find("unified")
    world = module.build(radius=0.012).build()
    families = {h.kind for h in world.bodies.values()}
    assert {"cloth", "balloon", "rigid", "rod", "fluid", "particles"} <= families, families
    for frame in range(module.frames):
        world.step()
        if frame % 40 == 39:
            module.check(world)


@pytest.mark.slow
def test_fluid_drop_splashes_a_crown_that_breaks_into_drops_and_settles():
    """fluid_drop at its defaults: a 6 cm ball hitting a 2.4 cm film at 3 m/s raises a crown
    all around the impact (in each of 8 sectors a quarter of the lifted water is more than
    half the ball's radius up; measured 6.1 cm at 5 substeps, 6.3 at 10), the spray flies
    as drops (median 94% of airborne particles with two neighbours within 1.5 spacings),
    and by 2 s the water is back in the film: the demo's check asserts all three. With
    cohesion and surface tension a tenth as strong, the spray flies as single particles."""
    module = demos.find("fluid_drop")
    world = module.build().build()
    world.step(125)
    module.check(world)
    assert world.notes["crown_height"] > 0.03
    weak = module.build(cohesion=0.02, surface_tension=0.05).build()
    weak.step(20)
    assert np.median(weak.notes["in_drops"]) < 0.8 < np.median(world.notes["in_drops"][:3])


@pytest.mark.slow
def test_fluid_cloth_holds_its_water_as_a_level_pool():
    """fluid_cloth for its 240 frames: every 60 frames its check holds (no more than 1% of
    the water below the hammock, more than 95% in it, a sag over 10 cm and deeper than the
    empty sheet's, no energy gained beyond what the emitter brought in: measured 1.4 mJ
    against 27.6 J), and once the pour has settled the pool's surface is level: the highest
    particle of each 2.8 cm column varies by less than half a spacing (measured 2.3 mm)."""
    module = demos.find("fluid_cloth")
    world = module.build().build()
    for frame in range(module.frames):
        world.step()
        if frame % 60 == 59:
            module.check(world)
    assert world.time > world.notes["poured"] + 0.7        # the level-surface check ran


def share_out_of_frame(module, world, res=(1280, 720)):
    """The share of the world's particles outside the image of the demo's camera."""
    from unified.camera import OrbitCamera
    camera = OrbitCamera(**module.camera) if getattr(module, "camera", None) else \
        OrbitCamera.framing(*world.bounds)
    _, inside = camera.project(world.positions(), res)
    return 1 - inside.mean()


def test_the_chain_stays_in_frame_and_piles_on_the_floor():
    """Every link, in every frame of the default run, projects into the 1280x720 image of
    the demo's own camera (gallery.md counts it for every demo), and the check at the end
    finds the chain's end piled on the floor."""
    module = demos.find("chain")
    world = module.build().build()
    worst = 0.0
    for _ in range(module.frames):
        world.step()
        worst = max(worst, share_out_of_frame(module, world))
    assert worst == 0.0, f"{worst:.1%} of the particles left the frame"
    module.check(world)


@pytest.mark.parametrize("name", ["balloon", "balloon_burst", "rigid_stack", "twisted_rod",
                                  pytest.param("jelly_cloth", marks=pytest.mark.slow)])
def test_the_demo_delivers_its_claim_over_its_default_run(name):
    """The whole default run, then the demo's check, which asserts what the README's table
    says of it at the end: the balloon knocked about by the volley and still in the
    picture; the burst skin collapsed (under 30% of its peak volume, below 60% of its height)
    with the confetti spilled and no energy gained beyond the gas's work; the tower knocked over; the twisted rod coiled round itself;
    the jellies resting in the hammock, each within 3% of its volume, with no energy gained
    (14.6 mJ against 13.4 allowed before the contacts kept momentum)
    (the chain's pile and the showcase's hammock on its balloon: their own tests). In every
    frame under 1% of the particles lie outside the camera's image (one of the volley's
    balls is 2.5% of the balloon scene, one bead 1.6% of the rod)."""
    module = demos.find(name)
    world = module.build().build()
    out = 0.0
    for _ in range(module.frames):
        world.step()
        out = max(out, share_out_of_frame(module, world))
    module.check(world)
    assert out < 0.01, f"{out:.1%} of the particles left the frame"


def test_twisted_rods_clamps_are_drawn_and_the_crank_turns_with_the_twist():
    """The clamps are drawn (a square jaw at each end, a crank on the turned one), and after
    0.5 s the crank has turned about the end tangent as the rod's end frame did (right-handed,
    8 turns over 5 s: 5.03 rad)."""
    module = demos.find("twisted_rod")
    world = module.build().build()
    clamps = world.group("clamps")

    def crank():
        lines = clamps.segments(world)
        assert lines.shape == (4 + 1 + 4 + 1 + 2, 2, 3)
        return lines[-2, 1] - lines[-2, 0]
    before = crank()
    world.step(30)
    after = crank()
    axis = clamps.axes[1]
    turned = np.arctan2(np.dot(np.cross(before, after), axis), np.dot(before, after))
    expected = (2 * np.pi * 8 * 0.5 / 5.0 + np.pi) % (2 * np.pi) - np.pi
    assert abs(turned - expected) < 1e-6, (turned, expected)


@pytest.mark.parametrize("name", ["rope", "sticks", "chimes"])
def test_a_demo_gains_no_energy_beyond_its_drivers_work_over_its_default_run(name):
    """rope's, sticks' and chimes' checks assert their energy (the rods' stored and spin
    energy counted; sticks' driver, which lets the sticks go, and chimes' gusts count the
    energy they bring in): over the default run the total less the drivers' work rises by
    at most 1% of what it has released plus 1 mJ, counted from the first frame (measured:
    rope 4 mJ against 3.2 J released, 0.13%, its crossing ropes starting apart now, where
    a first-frame kick gave 0.57 J; sticks 3 mJ against 10.1 J, with 10.6 J let in;
    chimes 2.8 mJ against 0.89 J, with 1.34 J blown in, where the approach the
    stabilization hid in its pressed contacts gave 9.6 mJ, 1.2%: its check failed).
    rod_pile's full run is the energy audit's: 14 s more of a suite at its time budget."""
    module = demos.find(name)
    world = module.build().build()
    world.step(module.frames)
    module.check(world)
    assert world.notes["energy_released"] > 0.5     # it did release energy


@pytest.mark.parametrize("name, seed", [("rigid_pile", None), ("rope", None), ("sticks", 0),
                                        ("sticks", 3)])
def test_a_demos_bodies_start_apart(name, seed):
    """Built, before any step, no particle of one body is within 2r of another body's (nor
    below the floor): an overlapping start is pushed apart in the first frame, energy from
    nowhere. rigid_pile's layers once started 48 bodies up to 3.3 cm into others (89 J in
    its first frame), rope's crossing ropes 1.2 cm into each other (0.57 J), sticks held
    0.3-0.8 x 2r apart (seeds 0 to 4; seed 3 gained 27% of what it released, now 0.08%)."""
    module = demos.find(name)
    scene = module.build() if seed is None else module.build(seed=seed)
    x = np.concatenate(scene._x)
    body = np.concatenate([np.full(h.count, k) for k, h in enumerate(scene.handles.values())])
    r = scene.radius
    closest = np.inf
    for s in range(0, len(x), 512):
        d = np.linalg.norm(x[s:s + 512, None] - x[None], axis=-1)
        d[body[s:s + 512, None] == body[None]] = np.inf
        closest = min(closest, d.min())
    assert closest >= 2 * r - 1e-6, closest
    assert x[:, 1].min() >= r - 1e-6
