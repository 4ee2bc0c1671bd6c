"""The renderer: its fluid surface, shadows, camera and captured frames."""
import numpy as np

# ---------------------------------------------------------------- pure geometry, no window

def ball_of_water(radius=0.1, spacing=0.02):
    """A world with one ball of fluid particles at the origin."""
    import unified as u
    scene = u.Scene(radius=spacing / 2, gravity=(0, 0, 0))
    scene.add_fluid_block((-radius,) * 3, (radius,) * 3, spacing=spacing,
                          inside=lambda p: np.linalg.norm(p, axis=1) <= radius)
    return scene.build()


def test_the_fluid_surface_of_a_ball_is_a_closed_sphere_just_outside_its_particles():
    from unified.fluid_surface import FluidSurface
    w = ball_of_water()
    x = w.particles.x.to_numpy()
    outer = np.linalg.norm(x, axis=1).max()
    s = FluidSurface([w.bodies["fluid"]], w.bounds)
    s.update(w.particles.x, x)
    v, tris = s.triangles()
    # Closed: every edge is shared by two triangles.
    edges = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    _, uses = np.unique(edges, axis=0, return_counts=True)
    assert np.all(uses % 2 == 0) and (uses == 2).mean() > 0.999
    # Round, and about half a spacing outside the outermost particle centres.
    r = np.linalg.norm(v, axis=1)
    assert r.std() < 0.1 * 0.02 * 5 and abs(r.mean() - (outer + 0.01)) < 0.5 * 0.02, \
        (r.mean(), r.std(), outer)
    # Wound and shaded outward: the normals and the triangles' faces point away from it.
    a, b, c = (v[tris[:, k]] for k in range(3))
    faces = np.cross(b - a, c - a)
    assert (np.einsum("ij,ij->i", faces, a + b + c) > 0).mean() > 0.99
    assert (np.einsum("ij,ij->i", s.normals.to_numpy()[:s.vertex_count], v) > 0).mean() > 0.99
    # The enclosed volume (divergence theorem) is that of a ball of that radius (within 5%).
    volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6
    assert abs(volume / (4 / 3 * np.pi * r.mean() ** 3) - 1) < 0.05


def test_a_lone_drop_still_shows_and_a_coarse_grid_gives_fewer_triangles():
    from unified.fluid_surface import FluidSurface
    w = ball_of_water(radius=0.1)
    x = w.particles.x.to_numpy()
    x[0] = (0.5, 0.5, 0.5)                              # a drop far from the ball
    w.particles.x.from_numpy(x)
    s = FluidSurface([w.bodies["fluid"]], ((-1, -1, -1), (1, 1, 1)))
    s.update(w.particles.x, x)
    v, _ = s.triangles()
    near = np.linalg.norm(v - x[0], axis=1) < 0.02
    assert near.sum() >= 6, "the drop has no surface of its own"
    fine = s.index_count
    s.update(w.particles.x, x, coarse=True)
    assert 0 < s.index_count < 0.5 * fine


def test_the_fluid_surface_takes_the_colours_of_the_particles_under_it():
    """--color paints the surface: each vertex takes the kernel-weighted mean colour of the
    particles near it. A ball whose left half is red and right half blue comes out red on
    the left and blue on the right (pure away from the seam), and painting leaves the
    geometry as it was."""
    import taichi as ti
    from unified.fluid_surface import FluidSurface
    w = ball_of_water()
    x = w.particles.x.to_numpy()
    rgb = np.where(x[:, :1] < 0, [[1.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]]).astype(np.float32)
    colors = ti.Vector.ndarray(3, ti.f32, len(x))
    colors.from_numpy(rgb)
    s = FluidSurface([w.bodies["fluid"]], w.bounds)
    s.update(w.particles.x, x)
    plain = s.triangles()
    s.update(w.particles.x, x, colors=colors)
    v, tris = s.triangles()
    # The same surface (its vertices come in thread order, and the splat's sums round in
    # it: each vertex lies on one of the unpainted surface's).
    gap = np.linalg.norm(v[:, None] - plain[0][None], axis=2).min(axis=1)
    assert len(tris) == len(plain[1]) and gap.max() < 1e-5, gap.max()
    paint = s.vertex_colors.to_numpy()[:s.vertex_count]
    left, right = v[:, 0] < -0.05, v[:, 0] > 0.05
    assert np.allclose(paint[left], [1, 0, 0], atol=0.02), paint[left].mean(axis=0)
    assert np.allclose(paint[right], [0, 0, 1], atol=0.02), paint[right].mean(axis=0)
    seam = np.abs(v[:, 0]) < 0.005
    assert np.all(np.abs(paint[seam].sum(axis=1) - 1) < 0.05)     # a blend, not too dark


def test_shadows_fall_along_the_light_and_are_darkest_at_the_ground():
    from unified.ground import Ground
    g = Ground((0, 0.2, 0), (0, 1, 0), center=(0, 0.5, 0), size=1.0, light=(0.3, -1, 0))
    pts = np.array([[0.0, 0.2, 0.0], [0.0, 0.7, 0.0], [0.0, 1.2, 0.0]])
    p, h = g.project(pts)
    assert np.allclose(h, [0, 0.5, 1.0])
    assert np.allclose(p[:, 1], 0.2, atol=5e-3)                  # on the ground
    assert np.allclose(p[:, 0], [0, 0.15, 0.3], atol=1e-9)       # along the light
    shade = g.shade(h).mean(axis=1)
    assert shade[0] < shade[1] < shade[2]
    assert np.allclose(g.shade([5.0]), np.mean(g.shade([5.0, 6.0]), axis=0))   # none up high


def test_shadow_discs_written_on_the_device_follow_the_ground_and_only_the_lowest_casts():
    """shadows.py's kernels against Ground.project and Ground.shade (numpy): every disc lies
    at a caster's projection, shaded for its lowest point, a radius round; of casters
    stacked above one spot only the lowest casts; flattened mesh vertices are projections."""
    import taichi as ti
    from unified.ground import Ground
    from unified.shadows import DISC_SIDES, Shadows
    g = Ground((0, 0.1, 0), (0, 1, 0), center=(0, 0.5, 0), size=1.0, light=(0.25, -1, -0.35))
    rng = np.random.default_rng(1)
    spread = rng.uniform([-0.4, 0.1, -0.4], [0.4, 0.5, 0.4], (300, 3))
    column = np.array([0.3, 0.12, 0.3]) - np.outer([0, 0.1, 0.2], g.light)  # one spot
    c = np.concatenate([spread, column])
    r = np.full(len(c), 0.01)
    s = Shadows(g, len(c))
    size = len(c) * (DISC_SIDES + 1)
    verts, colors = ti.Vector.field(3, ti.f32, size), ti.Vector.field(3, ti.f32, size)
    indices = ti.field(ti.i32, 3 * DISC_SIDES * len(c))
    k = s.discs(c, r, verts, colors, indices, 0, 0, room=len(c))
    v = verts.to_numpy()[:k * (DISC_SIDES + 1)].reshape(k, DISC_SIDES + 1, 3)
    p, h = g.project(c)
    gap = np.linalg.norm(v[:, :1] - p[None], axis=2)
    who = gap.argmin(axis=1)
    assert gap.min(axis=1).max() < 1e-5 and len(set(who)) == k        # each a caster's own
    shade = colors.to_numpy()[:k * (DISC_SIDES + 1)].reshape(k, DISC_SIDES + 1, 3)
    assert np.allclose(shade[:, 0], g.shade(h[who] - r[who]), atol=1e-5)
    rim = np.linalg.norm(v[:, 1:] - v[:, :1], axis=2)
    assert np.allclose(rim, 0.01, atol=1e-6)
    stacked = set(range(300, 303)) & set(who)
    assert len(stacked) == 1 and min(stacked) == 300, stacked    # the lowest of the column
    assert k > 200      # the spread ones rarely share a cell
    tris = indices.to_numpy()[:3 * DISC_SIDES * k].reshape(-1, 3)
    assert tris.max() < k * (DISC_SIDES + 1) and np.all(tris[:, 0] % (DISC_SIDES + 1) == 0)
    s.flatten(spread, verts, colors, 10)
    assert np.allclose(verts.to_numpy()[10:310], p[:300], atol=1e-5)
    assert np.allclose(colors.to_numpy()[10:310], g.shade(h[:300]), atol=1e-5)


def test_a_window_larger_than_the_screen_is_shrunk_to_fit_inside_it():
    from unified.camera import fit_window
    size, pos = fit_window((1920, 1080), (1366, 768))
    assert size[0] <= 0.9 * 1366 and size[1] <= 0.9 * 768
    assert abs(size[0] / size[1] - 16 / 9) < 0.01
    assert pos[0] + size[0] <= 1366 and pos[1] + size[1] <= 768
    assert fit_window((640, 360), None) == ((640, 360), (100, 100))


# ---------------------------------------------------------------- drawn (offscreen GGUI)

def red_box_under_water():
    import unified as u
    scene = u.Scene(radius=0.01)
    scene.add_plane()
    scene.add_rigid(u.Box((0.08, 0.08, 0.08)), (0.1, 0.04, 0.1), density=3000,
                    color=(0.9, 0.1, 0.1))
    scene.add_fluid_block((0, 0, 0), (0.2, 0.16, 0.2), inside=lambda p: ~np.all(
        np.abs(p - (0.1, 0.04, 0.1)) < 0.05, axis=1))
    scene.add_box_container((-0.01, 0, -0.01), (0.21, 0.3, 0.21))
    return scene.build()


def red_pixels(img):
    """Pixels of the red box, tinted blue where seen through the water (water, ground and
    background all have less red than green)."""
    img = img.astype(int)
    return int((img[..., 0] > img[..., 1] + 15).sum())


def poison(r, fields):
    """A frame of NaN meshes drawn straight through GGUI: the memory their buffers free
    is what GGUI hands the next frame's meshes (what freed data leave there by chance)."""
    for f in fields:
        r.scene.mesh(f, normals=f)
    r.canvas.scene(r.scene)
    r.window.get_image_buffer_as_numpy()


def test_every_mesh_is_drawn_whatever_the_memory_ggui_reuses_holds():
    """GGUI's mesh shader multiplies an instance transform it never writes by 0 for a plain
    mesh; where that buffer came back holding a NaN the mesh vanished (CI lost fluid_cloth's
    water, balloon_burst's balloon, the floor). The renderer's meshes still show; GGUI's
    plain call, drawn the same way, loses them (the check that the poison works)."""
    import taichi as ti
    import unified as u
    from unified.render import Renderer
    scene = u.Scene(radius=0.01)
    scene.add_plane()
    scene.add_rigid(u.Box((0.08, 0.08, 0.08)), (0.0, 0.04, 0.0), color=(0.9, 0.1, 0.1))
    nan = [ti.Vector.field(3, ti.f32, n) for n in range(1, 13)]       # vertex buffers of
    for f in nan:                                                     # 12 sizes
        f.from_numpy(np.full((f.shape[0], 3), np.nan, np.float32))
    r = Renderer(scene.build(), (160, 120), dict(position=(0.3, 0.3, 0.4), lookat=(0, 0, 0)))
    full = r.frame()
    assert red_pixels(full) > 200
    for _ in range(4):
        poison(r, nan)
        assert np.array_equal(r.frame(), full)
    r._mesh = lambda vertices, **kw: r.scene.mesh(vertices, **kw)       # GGUI's plain mesh
    lost = 0
    for _ in range(4):
        poison(r, nan)
        lost += red_pixels(r.frame()) == 0
    r.close()
    assert lost >= 3


def test_what_lies_behind_the_water_shows_through_its_nearest_layer_only():
    """The surface is blended at WATER_OPACITY over what lies behind it, through one layer:
    a change of the background behind a ball of water changes the ball's middle by
    1 - opacity (0.3), where blending its near and far sides both would give 0.09."""
    from unified.render import WATER_OPACITY, Renderer
    r = Renderer(ball_of_water(), (160, 120), dict(position=(0, 0, 0.5), lookat=(0, 0, 0)))
    images = []
    for grey in (0.2, 0.9):
        r.background = (grey, grey, grey)
        images.append(r.frame().astype(float))
    r.close()
    through = (images[1] - images[0])[50:70, 70:90] / ((0.9 - 0.2) * 255)
    assert np.all(np.abs(through - (1 - WATER_OPACITY)) < 0.02), through.min()
    edge = (images[1] - images[0])[:, :5] / ((0.9 - 0.2) * 255)      # no water there
    assert np.allclose(edge, 1, atol=0.01)


def test_a_body_under_the_fluid_surface_stays_visible_and_the_ground_shows_its_shadow():
    from unified.render import Renderer
    w = red_box_under_water()
    camera = dict(position=(0.45, 0.45, 0.6), lookat=(0.1, 0.05, 0.1))
    images = {}
    for fluid, shadows in (("surface", True), ("particles", True), ("particles", False)):
        r = Renderer(w, (320, 240), camera, fluid=fluid, shadows=shadows)
        images[fluid, shadows] = r.frame()
        r.close()
    surface, particles = images["surface", True], images["particles", True]
    assert red_pixels(surface) > 100, "the box under the water is hidden"
    assert red_pixels(surface) > 3 * red_pixels(particles) + 50
    img = surface.astype(int)
    blue = (img[..., 2] > img[..., 0] + 40).sum()
    assert blue > 0.1 * img[..., 0].size, "no water drawn"
    # The shadow: pixels the shadows change are darker, and they lie around the tank's foot.
    lit = images["particles", False].astype(int).sum(axis=2)
    shaded = particles.astype(int).sum(axis=2)
    changed = shaded != lit
    assert changed.sum() > 300 and (shaded[changed] < lit[changed]).mean() > 0.95
    rows = np.nonzero(changed)[0]
    assert rows.mean() > 0.5 * len(lit), "the shadow is not on the ground below the water"


def test_the_camera_projection_puts_points_where_ggui_draws_them():
    """OrbitCamera.project (used to count particles out of frame) against a rendered image:
    a red sphere at a known point is drawn around the pixel the projection gives."""
    import unified as u
    from unified.render import OrbitCamera, Renderer
    scene = u.Scene(radius=0.02, gravity=(0, 0, 0))
    scene.add_particles([(0.3, 0.1, -0.2)], color=(1, 0, 0))
    scene.add_particles([(-0.3, -0.2, 0.1)], color=(0.1, 0.1, 0.1))     # for the bounds
    world = scene.build()
    camera = OrbitCamera((0.2, 0.4, 1.5), (0, 0, 0))
    r = Renderer(world, (320, 180), camera, shadows=False)
    img = r.frame().astype(int)
    r.close()
    red = np.argwhere((img[..., 0] > 150) & (img[..., 1] < 80))
    assert len(red) > 5
    pixels, inside = camera.project([(0.3, 0.1, -0.2)], (320, 180))
    assert inside[0] and np.hypot(*(red.mean(axis=0)[::-1] - pixels[0])) < 3
    assert not camera.project([(0, 0, 3.0)], (320, 180))[1][0]          # behind the eye


def test_the_follow_camera_fits_what_it_follows_and_keeps_its_direction():
    from unified.camera import OrbitCamera
    camera = OrbitCamera((2.0, 1.0, 3.0), (0, 0.5, 0))
    yaw, pitch = camera.yaw, camera.pitch
    lower, upper = np.array([-0.3, 0.0, -0.2]), np.array([0.5, 2.5, 0.4])
    camera.follow(lower, upper, 16 / 9)                 # the first call jumps to the fit
    corners = np.array([[(lower, upper)[i >> k & 1][k] for k in range(3)] for i in range(8)])
    pixels, inside = camera.project(corners, (1600, 900))
    assert inside.all()
    ndc = np.abs(pixels / (1600, 900) * 2 - 1)
    assert np.isclose(ndc.max(), 0.85, atol=1e-6)       # tight at the margin
    assert (camera.yaw, camera.pitch) == (yaw, pitch)
    far = camera.distance
    camera.follow(lower, lower + 0.1, 16 / 9)           # then eases towards a new fit
    assert 0.5 * far < camera.distance < far


def test_a_group_draws_its_lines_in_the_colours_it_gives():
    """Constraint.segments may return (lines, colours): particle_dreams' trails take their
    fountain's colour. Ten pure green lines across the view give green pixels; the same
    lines without colours give none (they take the one segment colour, a dark grey)."""
    import unified as u
    from unified.render import Renderer

    class Lines(u.Constraint):
        name = "lines"

        def __init__(self, coloured):
            self.coloured = coloured

        def segments(self, world):
            ends = np.array([[[-0.5, 0.1 * k, 0.0], [0.5, 0.1 * k, 0.0]] for k in range(10)])
            return (ends, np.tile([0.0, 1.0, 0.0], (10, 1))) if self.coloured else ends

    green = {}
    for coloured in (True, False):
        scene = u.Scene(particle_collisions=False, gravity=(0, 0, 0))
        scene.add_particles([[0.0, 0.5, 0.0]])
        scene.add_constraint(Lines(coloured))
        world = scene.build()
        r = Renderer(world, (160, 120), dict(position=(0.0, 0.5, 1.6), lookat=(0.0, 0.5, 0.0)),
                     shadows=False)
        img = r.frame().astype(int)
        r.close()
        green[coloured] = ((img[..., 1] > 150) & (img[..., 0] < 80) & (img[..., 2] < 80)).sum()
    assert green[True] > 100 and green[False] == 0, green


def test_a_streams_nozzle_is_drawn_as_a_capsule_whose_tip_is_the_outlet():
    """An MPM stream's nozzle is drawn (issue 19: fixtures shown): a capsule of 1.25 nozzle
    radii round the stream's axis, behind the outlet and ending at it, tilted with the
    stream; with a ground it casts a shadow, without one it is still drawn."""
    import unified as u
    from unified.render import Renderer
    outlet, d = np.array([0.05, 0.3, 0.0]), np.array([1.0, -2.0, 0.0]) / np.sqrt(5.0)
    for ground in (True, False):
        scene = u.Scene(radius=0.005)
        if ground:
            scene.add_plane()
        h = scene.add_mpm_stream(outlet, u.HerschelBulkley(), direction=d, speed=0.5,
                                 until=0.2, spacing=0.01)
        world = scene.build()
        r = Renderer(world, (160, 120), dict(position=(0.3, 0.4, 0.6), lookat=(0, 0.25, 0)))
        radius = h.emitter.nozzle[2]
        v = r.pole.to_numpy() - outlet
        along = v @ d
        off = np.linalg.norm(v - along[:, None] * d, axis=1)
        inside = (along > -4 * radius) & (along < -1.25 * radius)     # its cylinder
        assert inside.sum() > 10 and np.allclose(off[inside], 1.25 * radius, rtol=0.02)
        assert abs(along.max()) < 0.02 * radius and along.min() > -5.3 * radius
        assert (r.pole_shadow is not None) == ground
        r.close()
