"""NeighborGrid: the counting-sort grid gives exactly the brute-force neighbour sets."""
import numpy as np
import pytest
import taichi as ti

from unified.grid import NeighborGrid


def brute_force(x, radius):
    d2 = ((x[:, None, :] - x[None, :, :]) ** 2).sum(-1)
    return d2 < radius * radius


def check_sets(x, radius, lower=(0, 0, 0), upper=(1, 1, 1)):
    x = x.astype(np.float32)
    arr = ti.Vector.ndarray(3, ti.f32, len(x))
    arr.from_numpy(x)
    grid = NeighborGrid(len(x), lower, upper, radius, max_neighbors=len(x))
    grid.build(arr)
    assert grid.overflow == 0
    near = brute_force(x.astype(np.float64), radius)
    # Pairs within 1e-5 of the radius may round either way in float32: leave them out.
    d = np.sqrt(((x[:, None, :].astype(np.float64) - x[None, :, :]) ** 2).sum(-1))
    ambiguous = np.abs(d - radius) < 1e-5
    for i, got in enumerate(grid.neighbor_sets()):
        want = set(np.nonzero(near[i] & ~ambiguous[i])[0].tolist()) - {i}
        amb = set(np.nonzero(ambiguous[i])[0].tolist())
        assert want <= got and got - want <= amb, f"particle {i}"
    return grid


def test_random_points_match_brute_force():
    rng = np.random.default_rng(1)
    grid = check_sets(rng.random((1500, 3)), 0.06)
    assert np.mean(grid.nbr_count.to_numpy()) > 0.5      # the test is not vacuous


def test_clustered_points_match_brute_force():
    rng = np.random.default_rng(2)
    x = np.concatenate([0.5 + rng.normal(0, 0.01, (600, 3)), rng.random((300, 3))])
    grid = check_sets(x, 0.03)
    assert grid.nbr_count.to_numpy().max() > 100


@pytest.mark.parametrize("spread", [3.0, 50.0])
def test_points_outside_the_domain_are_clamped_not_lost(spread):
    rng = np.random.default_rng(3)
    x = rng.uniform(-spread, spread, (800, 3))
    x[:200] = x[0] + rng.normal(0, 0.02, (200, 3))     # a cluster far outside [0, 1]^3
    grid = check_sets(x, 0.05)
    assert grid.nbr_count.to_numpy()[:200].min() > 10


def test_same_scene_same_result_above_the_parallel_threshold():
    """60k grains (past runtime.PARALLEL_MIN, where the grid's loops run on both cores): the
    same scene stepped twice gives the same positions to the bit. The order of particles
    within a cell used to come from a parallel atomic increment, so neighbour lists (and the
    float sums over them) came out in a different order each run."""
    from unified import demos, runtime
    scene = demos.find("granular").build(particles=60_000, substeps=2, iterations=2)
    runs = []
    for _ in range(2):
        world = scene.build()
        assert world.particles.count > runtime.PARALLEL_MIN
        world.step(30)
        runs.append(world.positions())
    assert np.array_equal(runs[0], runs[1]), \
        f"{int((runs[0] != runs[1]).any(axis=1).sum())} particles differ"


def test_over_dense_spawn_gets_lists_long_enough_and_stays_in_its_box():
    """A block spawned at 0.5 r spacing (64 times the density it can hold): the count pass
    at build sizes the neighbour lists for it, so no frame cuts one short and the particles
    stay in their box. With lists fixed at 32 slots, up to 7940 of these 8000 particles had
    theirs cut short, without a word."""
    import unified as u
    r, n = 0.01, 20
    s = u.Scene(radius=r, substeps=4, iterations=2)
    s.add_particle_block((0.4, r, 0.4), (0.4 + n * 0.5 * r, r + n * 0.5 * r, 0.4 + n * 0.5 * r),
                         spacing=0.5 * r)
    s.add_box_container((0, 0, 0), (1, 0.5, 1))
    world = s.build()
    assert world.grid.max_neighbors > 32
    cut = [world.step()["neighbor_overflow"] for _ in range(60)]
    assert max(cut) == 0
    x = world.positions()
    assert ((x > 0) & (x < [1, 0.5, 1])).all(), f"{int((x[:, 1] >= 0.5).sum())} left the box"


def test_lists_cut_short_grow_with_a_warning():
    """Particles crowded after the build (moved into a tenth of their block's width): that
    frame's stats report the lists cut short and the slots they have grown to, and the next
    frame cuts none."""
    import unified as u
    s = u.Scene(radius=0.01, substeps=1, iterations=1, gravity=(0, 0, 0))
    s.add_particle_block((0.4, 0.4, 0.4), (0.5, 0.5, 0.5))
    s.add_box_container((0, 0, 0), (1, 1, 1))
    world = s.build()
    slots = world.grid.max_neighbors
    x = world.positions()
    world.particles.x.from_numpy(0.45 + 0.1 * (x - 0.45))
    first = world.step()
    assert first["neighbor_overflow"] > 0 and first["neighbor_slots"] > slots
    second = world.step()
    assert second["neighbor_overflow"] == 0
