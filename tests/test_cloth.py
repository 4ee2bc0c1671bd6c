"""Cloth and balloons: strain convergence, bending, gradients, volume, bursting, self-collision,
mesh checks, tearing and aerodynamics."""
import numpy as np
import pytest

import unified as u
from unified import geometry
from unified.constraints.cloth import DihedralBending, IsometricBending

ZERO_G = (0.0, 0.0, 0.0)


def corner_pins(p):
    top = p[:, 1] > p[:, 1].max() - 1e-6
    return top & ((p[:, 0] < p[:, 0].min() + 1e-6) | (p[:, 0] > p[:, 0].max() - 1e-6))


def hanging_strain(substeps, iterations):
    scene = u.Scene(radius=0.02, substeps=substeps, iterations=iterations,
                    particle_collisions=False)
    scene.add_cloth((0.48, 0.48), origin=(0, 1, 0), plane="xy", pinned=corner_pins,
                    tethers=False, self_collide=False)
    world = scene.build()
    world.step(180)                 # 3 s: swinging has died down to a slow sway
    res = world.stats()["residuals"]["cloth.stretch"]
    return res["max_strain"], res["mean_strain"]


def test_hanging_cloth_strain_is_bounded_and_shrinks_with_more_work():
    """A 25 x 25 cloth hanging from two corners, stretch compliance 0, no tethers: the max
    edge strain is under 10% at 10 substeps x 1 iteration and under 2% at 20 x 4, and the
    second is at least 3 times smaller."""
    coarse, _ = hanging_strain(10, 1)
    fine, fine_mean = hanging_strain(20, 4)
    assert coarse < 0.10, coarse
    assert fine < 0.02, fine
    assert fine < coarse / 3, (coarse, fine)
    assert fine_mean < 0.002


def test_tethers_stop_overstretch_of_a_pinned_cloth():
    scene = u.Scene(radius=0.02, substeps=10, iterations=1, particle_collisions=False)
    scene.add_cloth((0.48, 0.48), origin=(0, 1, 0), plane="xy", pinned=corner_pins,
                    self_collide=False)
    world = scene.build()
    world.step(180)
    with_tethers = world.stats()["residuals"]["cloth.stretch"]["max_strain"]
    assert with_tethers < 0.03
    assert with_tethers < hanging_strain(10, 1)[0]


def strip_droop(bend_compliance, bending):
    scene = u.Scene(radius=0.01, substeps=20, iterations=4, particle_collisions=False,
                    damping=2.0)
    strip = scene.add_cloth((0.16, 0.06), origin=(0, 1, 0), plane="xz", bending=bending,
                            bend_compliance=bend_compliance, self_collide=False,
                            pinned=lambda p: p[:, 0] < 0.021)   # clamp the first two columns
    world = scene.build()
    world.step(120)
    x = world.positions(strip.name)
    return 1.0 - x[:, 1].min()


@pytest.mark.parametrize("bending", ["dihedral", "isometric"])
def test_stiffer_bending_droops_less(bending):
    stiff, soft = strip_droop(1e-4, bending), strip_droop(1e4, bending)
    assert soft > 0.08                  # a floppy strip hangs well down (free length 0.14)
    assert stiff < 0.5 * soft, (stiff, soft)


@pytest.mark.parametrize("bending", ["dihedral", "isometric"])
def test_flat_cloth_at_rest_stays_flat(bending):
    scene = u.Scene(radius=0.02, gravity=ZERO_G, particle_collisions=False)
    scene.add_cloth((0.4, 0.4), origin=(0, 1, 0), bending=bending, bend_compliance=1e-3)
    world = scene.build()
    world.step(60)
    x = world.positions()
    assert np.abs(x[:, 1] - 1.0).max() < 1e-6
    assert world.stats()["max_speed"] < 1e-4          # f32 round-off only


def folded_sheet():
    """A 0.4 x 0.2 m sheet folded 90 degrees along its middle line x = 0.2."""
    mesh = geometry.grid((0.4, 0.2), (21, 11), plane="xz")
    v = mesh.vertices
    far = v[:, 0] > 0.2
    v[far, 1] = v[far, 0] - 0.2         # the far half rises vertically
    v[far, 0] = 0.2
    return mesh


@pytest.mark.parametrize("model", [DihedralBending, IsometricBending])
def test_folded_rest_state_is_kept(model):
    """The folded sheet, free in zero gravity, shaken by random velocities, comes back to
    its fold: every hinge's bending error under 0.02 and the fold angle within 3 degrees."""
    mesh = folded_sheet()
    scene = u.Scene(radius=0.01, gravity=ZERO_G, particle_collisions=False, damping=3.0,
                    substeps=10, iterations=2)
    rng = np.random.default_rng(3)
    sheet = scene.add_cloth_mesh(mesh, bending="dihedral" if model is DihedralBending
                                 else "isometric", bend_compliance=1e-4, self_collide=False,
                                 velocity=rng.normal(0, 0.05, mesh.vertices.shape))
    world = scene.build()
    world.step(240)
    x = world.positions(sheet.name)
    hinges = mesh.hinges()
    rest = DihedralBending.rest_params(mesh.vertices, hinges)[:, 0]
    now = DihedralBending.rest_params(x, hinges)[:, 0]
    fold = np.argmax(np.abs(rest))
    assert abs(abs(rest[fold]) - np.pi / 2) < 1e-6     # the mesh really is folded 90 degrees
    assert abs(now[fold] - rest[fold]) < np.radians(3)
    assert world.stats()["residuals"][f"{sheet.name}.bend"]["max_bend"] < 0.02


def fd_check(world, group, eps=1e-3):
    """Central differences of each constraint value against its analytic gradient."""
    x0 = world.positions()
    C0, grad = group.values(world)
    worst = 0.0
    for j in range(0, group.count, max(1, group.count // 12)):
        for a, i in enumerate(group.indices[j]):
            for d in range(3):
                vals = []
                for sign in (1, -1):
                    x = x0.copy()
                    x[i, d] += sign * eps
                    world.particles.x.from_numpy(x.astype(np.float32))
                    vals.append(group.values(world)[0][j])
                fd = (vals[0] - vals[1]) / (2 * eps)
                worst = max(worst, abs(fd - grad[j, a, d]) / (np.abs(grad[j]).max() + 1e-9))
    world.particles.x.from_numpy(x0.astype(np.float32))
    return worst


@pytest.mark.parametrize("kw", [dict(shear="diagonal", bending="dihedral"),
                                dict(shear="triangle", bending="isometric")])
def test_cloth_constraint_gradients_match_finite_differences(kw):
    scene = u.Scene(radius=0.05, gravity=ZERO_G, particle_collisions=False)
    cloth = scene.add_cloth((0.4, 0.4), origin=(0, 1, 0), self_collide=False,
                            pinned=[0], **kw)
    world = scene.build()
    rng = np.random.default_rng(0)
    world.particles.x.from_numpy((world.positions() + rng.normal(0, 0.03, (cloth.count, 3)))
                                 .astype(np.float32))
    for group in cloth.constraints:
        if isinstance(group, u.ScalarConstraint):
            assert fd_check(world, group) < 0.02, group.name


def balloon_world(pressure, stretch_compliance=0.0, frames=180, **kw):
    scene = u.Scene(radius=0.02, gravity=ZERO_G, substeps=10, iterations=2, damping=2.0)
    b = scene.add_balloon(center=(0, 1, 0), radius=0.25, subdivisions=3, pressure=pressure,
                          stretch_compliance=stretch_compliance, **kw)
    world = scene.build()
    world.step(frames)
    return world, b


def volume_ratio(world, name="balloon"):
    return world.stats()["residuals"][f"{name}.volume"]["volume_ratio"]


def test_balloon_reaches_its_pressure_ratio():
    """An elastic membrane (compliance 1e-4 m/N) and a stiff volume constraint: V / V_rest
    settles within 2% of the target 1.3."""
    world, _ = balloon_world(1.3, stretch_compliance=1e-4, frames=120)
    first = volume_ratio(world)
    world.step(60)
    assert abs(first / 1.3 - 1) < 0.02 and abs(volume_ratio(world) / 1.3 - 1) < 0.02
    x = world.positions()
    radii = np.linalg.norm(x - x.mean(axis=0), axis=1)
    assert radii.std() < 0.05 * radii.mean()          # inflated evenly, still round


def test_balloon_at_pressure_one_keeps_its_rest_volume():
    world, _ = balloon_world(1.0)
    assert abs(volume_ratio(world) - 1) < 0.01
    assert world.stats()["residuals"]["balloon.stretch"]["max_strain"] < 0.01


def test_balloon_at_pressure_zero_collapses():
    world, _ = balloon_world(0.0, frames=60)
    assert abs(volume_ratio(world)) < 0.05


@pytest.mark.parametrize("substeps, iterations", [(5, 2), (10, 2), (20, 2), (10, 4)])
def test_a_pressure_ramps_work_is_what_the_skin_stores(substeps, iterations):
    """A balloon in zero gravity inflated by a ramp from its rest volume to 1.4 x: the gas's
    work (p dV, p = lambda / h^2) is the energy its skin stores plus what the steps lose
    (work-energy theorem: 0 <= W - E <= 5% of W; measured 2.6-3.8% at the four settings,
    whose stored energy differs 12-fold, 2.5-31 J, as the skin converges)."""
    scene = u.Scene(radius=0.015, gravity=ZERO_G, substeps=substeps, iterations=iterations,
                    particle_collisions=False)
    scene.add_balloon(center=(0, 1, 0), radius=0.25, subdivisions=2,
                      pressure=u.ramp(1.0, 1.4, 0.5), stretch_compliance=2e-4, name="b")
    world = scene.build()
    assert world.stats()["driver_work"] == 0.0
    st = world.step(45)
    assert abs(st["residuals"]["b.volume"]["volume_ratio"] - 1.4) < 0.01
    work, stored = st["driver_work"], st["elastic_energy"] + st["kinetic_energy"]
    assert stored > 0.1
    assert 0.0 <= work - stored <= 0.05 * work, (work, stored)


def test_volume_gradient_matches_finite_differences():
    scene = u.Scene(radius=0.02, gravity=ZERO_G)
    b = scene.add_balloon(center=(0.1, 1, 0), radius=0.3, subdivisions=1)
    world = scene.build()
    rng = np.random.default_rng(1)
    x0 = world.positions() + rng.normal(0, 0.02, (b.count, 3))
    world.particles.x.from_numpy(x0.astype(np.float32))
    vol = world.group("balloon.volume")
    v0 = vol.volume(world)
    grad = vol.grad.to_numpy()
    assert abs(v0 - b.mesh.volume(x0)) < 1e-4 * abs(v0)
    eps = 1e-3
    for i in range(0, b.count, 5):
        for d in range(3):
            vals = []
            for sign in (1, -1):
                x = x0.copy()
                x[i, d] += sign * eps
                vals.append(b.mesh.volume(x))
            fd = (vals[0] - vals[1]) / (2 * eps)
            assert abs(fd - grad[i, d]) < 1e-3 * np.abs(grad).max()


def _masses(world, name="balloon"):
    h = world.bodies[name]
    return 1.0 / world.particles.inv_mass.to_numpy()[h.start:h.start + h.count]


@pytest.mark.parametrize("substeps", [10, 40])
def test_a_pressured_balloon_does_not_spin_itself_up(substeps):
    """Issue 18: in zero gravity a balloon at 1.4 x its rest volume (the balloon demo's skin:
    stretch compliance 2e-4, 0.1 kg/m^2) spun up by itself, |L| 6.6e-3 kg m^2/s after 1 s
    at 10 substeps and 8.5e-2 at 40 (the sequential corrections of the hard gas and the
    near-inextensible skin; VolumeConstraint._attach_spin). Its forces are internal: L
    stays below 2e-4 (measured 1.1e-5 and 6e-5)."""
    scene = u.Scene(radius=0.02, gravity=ZERO_G, substeps=substeps, iterations=2)
    scene.add_balloon(center=(0, 1, 0), radius=0.25, subdivisions=3, pressure=1.4,
                      stretch_compliance=2e-4, density=0.1)
    world = scene.build()
    world.step(60)
    x, v, m = world.positions(), world.velocities(), _masses(world)
    c = (m[:, None] * x).sum(0) / m.sum()
    spin = np.linalg.norm((m[:, None] * np.cross(x - c, v)).sum(0))
    assert spin < 2e-4
    assert abs(volume_ratio(world) - 1.4) < 0.01


@pytest.mark.parametrize("substeps, iterations", [(10, 3), (20, 2)])
def test_a_balloon_at_rest_on_a_floor_stays_at_rest(substeps, iterations):
    """Issue 18: settled on a floor with friction (damped for 2 s, then undamped for 10 s),
    the pressured balloon rolled away, faster as substeps or iterations grew (drift 5.5, 6.0
    and 8.5 m at 10 x 2, 20 x 2 and 10 x 4; its energy rose by 0.12-0.69 J). Now it stays:
    its centre moves under 1 cm and slower than 5 mm/s (measured 0.4 mm and 0.6 mm/s at
    10 x 3, 0.0 mm and 2.9 mm/s at 20 x 2), and kinetic plus potential energy never exceeds
    the settled state's by 1e-4 J (measured 3e-6 J). At the demo default 10 x 2 it still
    wanders (docs/ARCHITECTURE.md)."""
    scene = u.Scene(radius=0.015, substeps=substeps, iterations=iterations, damping=5.0)
    scene.add_balloon(center=(0, 0.25 * 1.4 ** (1 / 3) + 0.016, 0), radius=0.25,
                      subdivisions=3, pressure=1.4, stretch_compliance=2e-4, density=0.1)
    scene.add_plane((0, 0, 0), (0, 1, 0), friction=0.5)
    world = scene.build()
    m = _masses(world)
    world.step(120)
    world.damping = 0.0

    def state():
        x, v = world.positions(), world.velocities()
        centre = (m[:, None] * x).sum(0) / m.sum()
        speed = np.linalg.norm((m[:, None] * v).sum(0) / m.sum())
        return centre, speed, 0.5 * (m * (v ** 2).sum(1)).sum() + 9.81 * (m * x[:, 1]).sum()
    start, _, energy = state()
    for _ in range(10):
        world.step(60)
        centre, speed, e = state()
        assert np.linalg.norm((centre - start)[[0, 2]]) < 0.01
        assert speed < 5e-3
        assert e < energy + 1e-4


def test_balloon_bursts_when_the_membrane_tears():
    scene = u.Scene(radius=0.015, substeps=10, iterations=2)
    b = scene.add_balloon(center=(0, 0.3, 0), radius=0.25, subdivisions=3,
                          pressure=u.ramp(1.0, 3.0, 2.0), stretch_compliance=2e-4,
                          tear_strain=0.2)
    scene.add_plane()
    world = scene.build()
    volume = world.group("balloon.volume")
    ratios = []
    for _ in range(150):
        world.step()
        if volume.enabled:
            ratios.append(volume_ratio(world))
    assert not volume.enabled and volume.burst_time is not None
    assert "balloon.volume" not in world.stats()["residuals"]
    assert b.tearing.torn > 10                       # the rip spread past the first edge
    after = b.mesh.volume(world.positions("balloon")) / volume.rest_volume
    assert max(ratios) > 1.2 and after < 0.8 * max(ratios)
    assert world.stats()["nan_count"] == 0
    assert not b.stretch.active_mask().all()
    bend = world.group("balloon.bend")
    assert not bend.active_mask().all()            # hinges across torn edges are gone
    assert not bend.enabled                        # and the burst skin has gone limp ...
    world.reset()
    assert bend.enabled and volume.enabled         # ... until a reset


def test_tearing_removes_overstretched_edges_and_reset_restores_them():
    """Pull the pinned right edge of a cloth away from its pinned left edge: once the strain
    passes 20% the cloth rips along a seam and its halves come apart."""
    scene = u.Scene(radius=0.02, gravity=ZERO_G, particle_collisions=False)
    cloth = scene.add_cloth((0.48, 0.48), origin=(0, 1, 0), plane="xy", tear_strain=0.2,
                            self_collide=False, pinned=lambda p: (p[:, 0] < 1e-6) |
                            (p[:, 0] > 0.48 - 1e-6))
    world = scene.build()
    x0 = world.positions()
    right = x0[:, 0] > 0.48 - 1e-6
    for frame in range(1, 31):          # the right edge moves out at 0.6 m/s
        x = world.positions()
        x[right, 0] = x0[right, 0] + 0.01 * frame
        world.particles.x.from_numpy(x.astype(np.float32))
        world.particles.x_prev.from_numpy(x.astype(np.float32))
        world.step()
    mask = cloth.stretch.active_mask()
    torn_shear = (~world.group("cloth.shear").active_mask()).sum()
    assert cloth.tearing.torn == (~mask).sum() + torn_shear
    assert (~mask).sum() >= 13                               # at least one full seam of 13
    hidden_hinges = ~world.group("cloth.bend").active_mask()
    assert hidden_hinges.any()
    assert world.stats()["residuals"]["cloth.stretch"]["max_strain"] < 0.2   # released
    world.reset()
    assert cloth.stretch.active_mask().all() and cloth.tearing.torn == 0
    assert world.group("cloth.bend").active_mask().all()


def test_self_collision_keeps_folds_apart():
    """A hanging cloth dropped edge-first onto the floor piles up in folds: no two cloth
    particles that do not share an edge end closer than 2r by more than 3% of r
    (at 10 substeps x 4 iterations: measured 2.1%, the grid lines solved directly, 0.9%
    when they were Gauss-Seidel sweeps; at 2
    iterations about 5% of r remains)."""
    r = 0.02
    scene = u.Scene(radius=r, substeps=10, iterations=4, friction=0.3)
    rng = np.random.default_rng(2)
    cloth = scene.add_cloth((0.6, 0.6), origin=(0, 0.3, 0), plane="xy", name="cloth",
                            velocity=rng.normal(0, 0.1, (16 * 16, 3)), bend_compliance=1e4)
    scene.add_aerodynamics(cloth)
    scene.add_plane(friction=0.5)
    world = scene.build()
    world.step(150)
    x = world.positions("cloth")
    assert x[:, 1].max() < 0.4                        # it has collapsed into folds
    nu, nv = cloth.mesh.grid_shape
    ij = np.stack(np.divmod(np.arange(cloth.count), nv), axis=1)
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    grid_step = np.abs(ij[:, None] - ij[None]).sum(axis=2)
    far = grid_step >= 2                                # not joined by a warp or weft edge
    far &= ~((np.abs(ij[:, None] - ij[None]) == 1).all(axis=2))   # nor by a diagonal
    assert d[far].min() > 2 * r - 0.03 * r, d[far].min()


def test_a_cloth_draped_over_a_ball_is_not_pushed_off_it():
    """A round cloth dropped 10 cm onto a raised ball drapes and stays centred, gaining no
    energy. Its self-contacts between mesh neighbours (at 2r and 2.8r at rest) once fought
    its edges and shear every substep, and mass scaling, which does not keep momentum,
    turned that into a push: the cloth left the ball at 5 m/s by frame 60 (centre 0.8 m off
    the axis; still 5 cm in 90 frames with mass scaling off). Measured with the rest-pose
    filter: 1-2 mm off the axis after 90 frames."""
    r = 0.02
    scene = u.Scene(radius=r, substeps=10, iterations=3, friction=0.4)
    mesh = geometry.disc(0.6, 2 * r, (0.0, 1.0, 0.0))
    scene.add_cloth_mesh(mesh, shear="triangle", name="cloth")
    scene.add_sphere_collider((0.0, 0.6, 0.0), 0.3, friction=0.6)
    world = scene.build()
    start = world.stats()["potential_energy"]
    for _ in range(90):
        world.step()
        stats = world.stats()
        released = start - stats["potential_energy"]
        assert stats["kinetic_energy"] <= released + 1e-4, (stats["kinetic_energy"], released)
    off = np.hypot(*world.positions("cloth").mean(axis=0)[[0, 2]])
    assert off < 0.01, off


def test_a_disc_has_a_round_rim_and_even_edges():
    mesh = geometry.disc(0.5, 0.04, center=(1.0, 2.0, 3.0))
    x = mesh.vertices - (1.0, 2.0, 3.0)
    assert np.allclose(x[:, 1], 0.0)
    reach = np.hypot(x[:, 0], x[:, 2])
    assert reach.max() == pytest.approx(0.5) and np.sum(np.isclose(reach, 0.5)) > 30
    lengths = np.linalg.norm(np.diff(mesh.vertices[mesh.edges()], axis=1)[:, 0], axis=1)
    assert lengths.max() <= np.sqrt(2) * 0.04 + 1e-9    # no longer than a grid's diagonal
    assert mesh.triangle_areas().sum() == pytest.approx(np.pi * 0.5 ** 2, rel=0.05)


def test_a_cloth_finer_than_its_particles_lies_flat():
    """Edges shorter than 2r (a 0.3 m cloth at 1 cm edges, r = 2 cm) were refused: the
    particles of neighbouring vertices overlap at rest. Its own particles closer than 3r at
    rest never meet through contacts now, so it falls flat onto the floor and stays there."""
    scene = u.Scene(radius=0.02, substeps=10, iterations=2)
    scene.add_cloth((0.3, 0.3), resolution=(31, 31), origin=(0, 0.2, 0), name="cloth")
    scene.add_plane()
    world = scene.build()
    world.step(60)
    x = world.positions("cloth")
    assert np.ptp(x[:, 1]) < 1e-3 and abs(x[:, 1].mean() - 0.02) < 1e-3
    assert world.stats()["max_speed"] < 0.01
    assert world.stats()["residuals"]["cloth.stretch"]["max_strain"] < 0.01


@pytest.mark.parametrize("make, message", [
    (lambda: geometry.grid((1, 1), (3, 3)), "not closed"),
    (lambda: geometry.TriangleMesh(geometry.icosphere(0).vertices,
                                   geometry.icosphere(0).triangles[:, ::-1]), "inside out"),
    (lambda: _flip_one(geometry.icosphere(1)), "inconsistent winding"),
    (lambda: geometry.TriangleMesh([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]],
                                   [[0, 1, 2], [0, 1, 3]]), "degenerate"),
    (lambda: geometry.TriangleMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0]],
                                   [[0, 1, 2], [3, 2, 1]]), "duplicates"),
    (lambda: geometry.TriangleMesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 5]]),
     "out of range"),
])
def test_bad_balloon_meshes_are_rejected(make, message):
    scene = u.Scene(radius=0.02)
    with pytest.raises(ValueError, match=message):
        scene.add_balloon(make())


def _flip_one(mesh):
    t = mesh.triangles.copy()
    t[0] = t[0, ::-1]
    return geometry.TriangleMesh(mesh.vertices, t)


@pytest.mark.parametrize("call, message", [
    (lambda s: s.add_cloth((0, 1)), "size"),
    (lambda s: s.add_cloth((1, 1), resolution=(1, 5)), "resolution"),
    (lambda s: s.add_cloth((1, 1), resolution=(5, 5)), "slip through"),
    (lambda s: s.add_cloth((1, 1), bending="spline"), "bending"),
    (lambda s: s.add_cloth((1, 1), density=-1), "density"),
    (lambda s: s.add_cloth((1, 1), tear_strain=0), "tear_strain"),
    (lambda s: s.add_cloth((1, 1), pinned=[10 ** 6]), "pinned"),
    (lambda s: s.add_balloon(pressure=-1), "pressure"),
    (lambda s: s.add_balloon(radius=0), "radius"),
    (lambda s: s.add_aerodynamics(s.add_particles([[0, 0, 0]])), "no triangles"),
])
def test_bad_cloth_input_is_a_clear_error(call, message):
    with pytest.raises(ValueError, match=message):
        call(u.Scene(radius=0.02))


def test_obj_round_trip_and_cloth_from_a_mesh_file(tmp_path):
    mesh = geometry.icosphere(2, 0.3)
    path = tmp_path / "ball.obj"
    geometry.save_obj(path, mesh)
    back = u.load_obj(path)
    assert np.allclose(back.vertices, mesh.vertices, atol=1e-6)
    assert (back.triangles == mesh.triangles).all()
    assert abs(back.volume() - 4 / 3 * np.pi * 0.3 ** 3) < 0.05 * back.volume()


def test_drag_on_a_plate_matches_the_formula():
    """One triangle broadside to a 5 m/s wind: after 1 ms its velocity is
    0.5 rho C_d A U^2 / M x t along the wind (within 2%)."""
    scene = u.Scene(radius=0.02, gravity=ZERO_G, particle_collisions=False, dt=1e-3,
                    substeps=1, iterations=1)
    mesh = geometry.TriangleMesh([[0, 0, 0], [0, 0, 1], [1, 0, 0]], [[0, 1, 2]])
    plate = scene.add_cloth_mesh(mesh, density=0.5, self_collide=False, bending=None)
    scene.add_aerodynamics(plate, wind=(0, -5.0, 0), drag=1.2, lift=0.5, air_density=1.2)
    world = scene.build()
    world.step(1)
    area, mass = 0.5, 0.25
    expected = 0.5 * 1.2 * 1.2 * area * 25.0 / mass * 1e-3
    v = world.velocities()
    assert np.allclose(v[:, [0, 2]], 0, atol=1e-6)           # no lift broadside to the flow
    assert abs(-v[:, 1].mean() / expected - 1) < 0.02


def test_meshes_in_assets_make_a_balloon_and_a_cloth():
    from conftest import ROOT
    scene = u.Scene(radius=0.01)
    ball = scene.add_balloon(u.load_obj(ROOT / "assets" / "icosphere2.obj"), name="ball")
    sheet = scene.add_cloth_mesh(u.load_obj(ROOT / "assets" / "sheet_16x11.obj"),
                                 self_collide=False, name="sheet")
    world = scene.build()
    world.step(2)
    assert ball.count == 162 and sheet.count == 176
    assert abs(world.stats()["residuals"]["ball.volume"]["volume_ratio"] - 1) < 0.01


def hanging_stretchy_cloth(solver, substeps=20, iterations=40, compliance=2e-3):
    """A 9 x 9 cloth of stretch edges of `compliance` (no shear, bending or tethers) hanging
    from its top edge, damped to rest over 400 frames: its stored energy over half the work
    its weight did (Clapeyron's theorem for a linear elastic body loaded from rest, so 1),
    and its deepest sag [m]."""
    scene = u.Scene(radius=0.02, substeps=substeps, iterations=iterations, solver=solver,
                    damping=1.0, particle_collisions=False)
    scene.add_cloth((0.4, 0.4), resolution=(9, 9), origin=(0, 1, 0), plane="xy",
                    stretch_compliance=compliance, shear=None, bending=None, tethers=False,
                    self_collide=False, pinned=lambda p: p[:, 1] > 1.4 - 1e-6)
    world = scene.build()
    x0 = world.positions()
    world.step(400)
    x, w = world.positions(), world.particles.inv_mass.to_numpy()
    free = w > 0
    drop = x0[free, 1] - x[free, 1]
    half_work = 0.5 * np.sum(9.81 * drop / w[free])
    return world.stats()["elastic_energy"] / half_work, float(drop.max())


def test_a_jacobi_cloth_is_as_stiff_as_its_compliance_and_stores_what_its_load_did():
    """Under Jacobi each particle of a cloth is moved by about six stretch edges: its stored
    energy read 6.2x half the work of its weight, and it sagged 6.2x as deep as in
    Gauss-Seidel order, at any iteration count (its masses now split among the edges,
    base.py). Converged (20 x 40), both orders hang the same cloth."""
    jacobi, sag_j = hanging_stretchy_cloth("jacobi")
    gs, sag_gs = hanging_stretchy_cloth("gauss-seidel")
    assert abs(jacobi - 1) < 0.03 and abs(gs - 1) < 0.03, (jacobi, gs)
    assert abs(sag_j / sag_gs - 1) < 0.05, (sag_j, sag_gs)


@pytest.mark.parametrize("solver", ["gauss-seidel", "jacobi"])
def test_a_hard_cloth_stores_what_its_load_did_at_any_step(solver):
    """Hard (compliance 0) edges solved with a few iterations still stretch under a load,
    by less as the steps shrink and the iterations grow, and give that stretch back: an
    elastic material of the step's making. They were counted as storing nothing (energy
    from nowhere where a tablecloth's stretched rim sprang back: cloth_drape "gained" 15 mJ,
    46 mJ at 6 substeps). Their count, |C| |f| / 2 as for a compliant edge, is half the work
    the weight did (Clapeyron) within 3% whatever the sag (measured 0.990-1.018 at sags of
    0.12-26 mm; in f32 the 0.2 mm sag of 20 x 8 iterations under Jacobi reads 1.032, 1.000
    in f64)."""
    sags = []
    for substeps, iterations in ((5, 1), (10, 2), (10, 4)):
        ratio, sag = hanging_stretchy_cloth(solver, substeps, iterations, compliance=0.0)
        assert abs(ratio - 1) < 0.03, (substeps, iterations, ratio, sag)
        sags.append(sag)
    assert sags[0] > 10 * sags[2] > 0, sags        # the material is the step's: it stiffens


@pytest.mark.parametrize("solver, bound", [("jacobi", 0.04), ("gauss-seidel", 0.01),
                                           ("cg", 0.01)])
def test_cloth_groups_converge_in_every_solver_mode(solver, bound):
    """A 9 x 9 cloth (stretch, diagonal shear, dihedral bending, tethers) hanging from two
    corners, 5 substeps x 2 iterations (5 CG steps per projection): max strain after 0.5 s
    under 4% (Jacobi), 1% (Gauss-Seidel, global CG)."""
    scene = u.Scene(radius=0.03, substeps=5, iterations=2, solver=solver,
                    particle_collisions=False, damping=1.0)
    scene.add_cloth((0.48, 0.48), origin=(0, 1, 0), plane="xy", pinned=corner_pins,
                    self_collide=False)
    world = scene.build()
    for group in world.groups:
        group.cg_iterations = 5
    world.step(30)
    assert world.stats()["residuals"]["cloth.stretch"]["max_strain"] < bound
    assert world.stats()["nan_count"] == 0


@pytest.mark.slow
def test_a_fine_cloth_at_the_peers_settings_gains_no_energy():
    """The peers' cloth (../shared/peers): 128 x 128, 1 m square, flat, pinned at two corners,
    unified's cloth defaults, 1/60 s frames of 5 substeps x 1 iteration, 2 s. Its kinetic
    energy stays below the potential energy it has released (it reached 45 J, with 0.2 kg
    able to release about 2 J) and its grid edges stay near their length (mean strain was
    700%): the warp and weft lines are now solved directly (constraints/chain.py)."""
    n = 128
    scene = u.Scene(dt=1 / 60, substeps=5, iterations=1, radius=0.5 / (n - 1),
                    particle_collisions=False)
    pinned = lambda p: (p[:, 2] < 1e-6) & ((p[:, 0] < 1e-6) | (p[:, 0] > 1 - 1e-6))
    scene.add_cloth((1.0, 1.0), resolution=(n, n), origin=(0, 0, 0), plane="xz",
                    pinned=pinned, self_collide=False, name="cloth")
    world = scene.build()
    w = world.particles.inv_mass.to_numpy()
    m = np.where(w > 0, 1 / np.maximum(w, 1e-30), 0.0)
    y0 = world.positions()[:, 1]
    worst = 0.0
    for frame in range(120):
        world.step()
        x, v = world.positions(), world.velocities()
        kinetic = 0.5 * (m * (v ** 2).sum(axis=1)).sum()
        released = 9.81 * (m * (y0 - x[:, 1])).sum()
        assert kinetic < released + 0.05, (frame, kinetic, released)
        grid = x.reshape(n, n, 3)
        strain = np.concatenate([np.linalg.norm(np.diff(grid, axis=a), axis=-1).ravel()
                                 for a in (0, 1)]) * (n - 1) - 1
        worst = max(worst, float(strain.mean()))
    assert worst < 0.05, worst
