"""The capture guard against read-backs that lose a mesh draw (no window needed)."""
import numpy as np

from unified.render import Renderer


def fake_renderer(images):
    """A Renderer whose draws do nothing and whose read-backs come from a list."""
    r = Renderer.__new__(Renderer)
    r.res, r.background = (60, 30), (0.9, 0.9, 0.9)
    r._background_seen, r.rereads = None, 0
    feed = iter(images)
    r.draw = lambda: None
    r.image = lambda: next(feed)
    return r


def picture(mesh=True):
    img = np.full((30, 60, 3), round(0.9 * 255), np.uint8)
    img[20:, :] = 120                    # the floor, a mesh draw
    img[5:10, 5:10] = (200, 40, 40)      # a particle, always drawn
    if not mesh:
        img[20:, :] = round(0.9 * 255)
    return img


def test_a_frame_that_lost_its_mesh_is_read_again_and_the_full_one_kept():
    full, lost = picture(), picture(mesh=False)
    # First frame: read until two agree; the lost read-backs (twice in a row) do not win.
    r = fake_renderer([lost, lost, full, full])
    assert np.array_equal(r.frame(), full)
    # Later frames: one read-back when it shows as much as before, more when it lost a draw.
    r.image = iter([full]).__next__
    assert np.array_equal(r.frame(), full) and r.rereads == 3
    r.image = iter([lost, full]).__next__
    assert np.array_equal(r.frame(), full) and r.rereads == 4
