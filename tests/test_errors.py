"""Bad input gets one line naming the file, option or value, and the right exit status,
never a traceback; output files stay valid (the reliability audit's items 7 and 8)."""
import json

import numpy as np
import pytest

import unified as u
from conftest import run_cli

SCENE = """import unified as u
{top}
def build(**settings):
    {body}
{extra}
"""
GOOD_BUILD = ("s = u.Scene(particle_collisions=False)\n    s.add_particles([[0, 1, 0]])\n"
              "    return s")


def scene_file(tmp_path, top="", body=GOOD_BUILD, extra=""):
    f = tmp_path / "my_scene.py"
    f.write_text(SCENE.format(top=top, body=body, extra=extra))
    return f


def one_line_error(out, status, *needles):
    assert out.returncode == status, (out.returncode, out.stderr)
    assert "Traceback" not in out.stderr, out.stderr
    lines = [ln for ln in out.stderr.splitlines() if ln.startswith("unified:")]
    assert len(lines) == 1, out.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


@pytest.mark.parametrize("body, needle", [("return 42", "returned int"),
                                          ("return None", "returned None")])
def test_build_that_returns_no_scene(tmp_path, body, needle):
    f = scene_file(tmp_path, body=body)
    one_line_error(run_cli("run", f, "--no-render", "--frames", "1"), 2, str(f), needle)


@pytest.mark.parametrize("top, needle", [
    ('frames = "ten"', "frames"),
    ("camera = dict(position=(1, 2))", "camera"),
    ("camera = 5", "camera"),
])
def test_bad_scene_file_settings(tmp_path, top, needle):
    f = scene_file(tmp_path, top=top)
    one_line_error(run_cli("run", f, "--no-render", "--frames", "1"), 2, str(f), needle)


def test_check_that_raises_is_a_failed_check(tmp_path):
    f = scene_file(tmp_path, extra="\ndef check(world):\n    {}['missing']\n")
    one_line_error(run_cli("run", f, "--no-render", "--frames", "1", "--check"), 1,
                   "check", "KeyError", str(f))


def test_sweep_of_a_scene_whose_build_raises(tmp_path):
    f = scene_file(tmp_path, body="raise RuntimeError('no such asset')")
    one_line_error(run_cli("sweep", f, "--substeps", "1", "--iterations", "1", "--frames",
                           "1"), 2, str(f), "no such asset")


@pytest.mark.parametrize("option", ["--video", "--stats"])
def test_output_onto_a_folder(tmp_path, option):
    (tmp_path / "taken.mp4").mkdir()
    args = ["run", "granular", "--frames", "1", option, tmp_path / "taken.mp4"]
    if option == "--stats":
        args.append("--no-render")
    one_line_error(run_cli(*args), 2, option, "folder")


def test_zero_frames_into_a_video_is_a_usage_error(tmp_path):
    one_line_error(run_cli("run", "granular", "--frames", "0", "--video", tmp_path / "x.mp4"),
                   2, "--frames 0")
    assert not (tmp_path / "x.mp4").exists()


@pytest.mark.parametrize("make, needle", [
    (lambda: u.Sphere(float("nan")), "radius"),
    (lambda: u.Box((0.1, float("inf"), 0.1)), "size"),
    (lambda: u.Capsule(-1.0, 0.2), "radius"),
])
def test_bad_shapes_name_their_value(make, needle):
    with pytest.raises(ValueError, match=needle):
        make()


def test_wrong_length_mass_array_names_mass():
    s = u.Scene()
    with pytest.raises(ValueError, match="mass.*3 particles"):
        s.add_particles(np.zeros((3, 3)), mass=[1.0, 2.0])


def test_absurd_rigid_size_is_refused_before_allocating():
    s = u.Scene(radius=0.01)
    with pytest.raises(ValueError, match="particles"):
        s.add_rigid(u.Box((1e4, 1e4, 1e4)), (0, 0, 0))


def test_stats_stay_strict_json_with_nan(tmp_path):
    """With check_nan=False a NaN particle is counted, max speed is not pretended finite,
    and the stats line parses as strict JSON (no NaN or Infinity tokens)."""
    s = u.Scene(particle_collisions=False, check_nan=False)
    s.add_particles([[0, 1, 0], [1, 1, 0]])
    world = s.build()
    x = world.positions()
    x[1, 0] = np.nan                            # a particle gone bad
    world.particles.x.from_numpy(x)
    world.step(1)
    stats = world.stats()
    assert stats["nan_count"] == 1
    path = tmp_path / "s.jsonl"
    writer = u.stats.StatsWriter(path)
    writer.write(stats)
    writer.close()
    back = json.loads(path.read_text(), parse_constant=lambda c: pytest.fail(c))
    assert back["nan_count"] == 1 and back["max_speed"] is None
    assert back["kinetic_energy"] is None and back["potential_energy"] is None
    assert back["energy"] is None and back["null_count"] == 4     # and max_speed
