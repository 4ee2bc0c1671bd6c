"""The command line end to end, in subprocesses (a fresh Taichi runtime each)."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT, run_cli, run_python


def test_list_shows_demos_with_frames_length_and_descriptions():
    out = run_cli("list")
    assert out.returncode == 0, out.stderr
    lines = {line.split()[0]: line.split() for line in out.stdout.splitlines() if line.strip()}
    assert "granular" in lines and "chain" in lines
    from unified import demos
    for name in ("granular", "orbit"):      # orbit steps 1/60 s too, from its build()'s dt
        module = demos.find(name)
        assert lines[name][1] == str(module.frames)
        assert lines[name][2] == f"{module.frames / 60:.1f}s"
        assert " ".join(lines[name][3:]) == module.description


def test_describe_lists_settings_bodies_and_groups():
    out = run_cli("run", "rope", "--describe", "--substeps", "auto")
    assert out.returncode == 0, out.stderr
    text = out.stdout
    from unified import demos
    module = demos.find("rope")
    assert f"frames: {module.frames}" in text and "auto substeps (at least 2;" in text
    world = demos.build_scene(module).build()
    for name, h in world.bodies.items():
        assert f"{name}" in text and f"{h.count} particles" in text
    for g in world.groups:
        assert g.name in text
    assert "build() parameters" in text


def test_headless_without_an_output_says_where_it_writes_and_render_image(tmp_path):
    out = run_cli("run", "chain", "--headless", "--frames", 2, "--res", "160x96",
                  cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "writing chain.mp4" in out.stderr and (tmp_path / "chain.mp4").stat().st_size > 0
    # World.render_image: the frame as an array, for notebooks
    r = run_python("import numpy as np, unified as u\n"
                   "from unified import demos\n"
                   "u.init()\n"
                   "w = demos.build_scene(demos.find('rigid_pile')).build()\n"
                   "a = w.render_image(res=(200, 120))\n"
                   "w.step(20)\n"
                   "b = w.render_image(res=(200, 120))\n"
                   "print(*a.shape, a.dtype, a.std() > 5, (a != b).any(axis=2).mean())")
    assert r.returncode == 0, r.stderr
    h, w, c, dtype, drawn, changed = r.stdout.split()[-6:]
    assert (h, w, c, dtype, drawn) == ("120", "200", "3", "uint8", "True")
    assert float(changed) > 0.01      # the bodies fell: the second image differs


def test_version():
    out = run_cli("--version")
    assert out.returncode == 0 and out.stdout.startswith("unified ")


def test_headless_capture_end_to_end(tmp_path):
    import imageio.v3 as iio
    import imageio_ffmpeg
    d = tmp_path / "cap"
    out = run_cli("run", "granular", "--headless", "--frames", 10, "--out", d,
                  "--video", d / "v.mp4", "--stats", d / "s.jsonl", "--res", "320x240",
                  cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    # Only what was asked for: no ImGui layout file left behind, no Taichi warning.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cap"]
    assert "Warning" not in out.stderr, out.stderr
    pngs = sorted(d.glob("frame_*.png"))
    assert [p.name for p in pngs] == [f"frame_{k:05d}.png" for k in range(10)]
    for p in pngs:
        img = iio.imread(p)
        assert img.shape == (240, 320, 3)
        assert img.std() > 5            # not blank: particles and walls on a background
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(d / "v.mp4"))
    assert frames == 10
    stats = [json.loads(line) for line in (d / "s.jsonl").read_text().splitlines()]
    assert [s["frame"] for s in stats] == list(range(1, 11))
    assert all(s["nan_count"] == 0 and "contacts" in s["residuals"] for s in stats)
    assert "frames 10/10" in out.stderr          # the progress bar


@pytest.mark.parametrize("args, needle", [
    (["run", "granular", "--frames", "-1"], "--frames"),
    (["run", "granular", "--res", "12x"], "--res"),
    (["run", "granular", "--res", "0x100"], "--res"),
    (["run", "granulr", "--no-render"], "granular"),        # closest names
    (["run", "granular", "--out", "/proc/nope/frames"], "/proc/nope"),
    (["run", "granular", "--video", "out.avi"], ".mp4 or .gif"),
    (["run", "granular", "--res", "321x240", "--video", "x.mp4"], "even"),
    (["run", "granular", "--substeps", "0"], "--substeps"),
    (["run", "granular", "--substeps", "many"], "or auto"),
    (["list", "--path", "/nonexistent"], "/nonexistent"),
])
def test_bad_arguments_exit_2_with_a_message(args, needle, tmp_path):
    out = run_cli(*args, cwd=tmp_path)
    assert out.returncode == 2, (out.stdout, out.stderr)
    assert needle in out.stderr
    assert "Traceback" not in out.stderr


def test_missing_gpu_arch_is_a_clear_error():
    out = run_cli("run", "chain", "--arch", "cuda", "--no-render", "--frames", 1)
    if out.returncode != 0:          # no CUDA here: a one-line error, not a traceback
        assert out.returncode == 2 and "cuda" in out.stderr
        assert "Traceback" not in out.stderr


USER_SCENE = '''
"""A user's scene: two particles falling on a floor."""
import unified as u
name = "two_balls"
frames = 5
def build():
    s = u.Scene()
    s.add_particles([[0, 0.5, 0], [0.1, 0.6, 0]])
    s.add_plane()
    return s
'''


def test_user_scene_file_runs(tmp_path):
    f = tmp_path / "my_scene.py"
    f.write_text(USER_SCENE)
    out = run_cli("run", f, "--no-render", "--stats", tmp_path / "s.jsonl")
    assert out.returncode == 0, out.stderr
    assert len((tmp_path / "s.jsonl").read_text().splitlines()) == 5
    listed = run_cli("list", "--path", tmp_path)
    assert "my_scene" in listed.stdout and "two particles" in listed.stdout


@pytest.mark.parametrize("source, line", [("import numpy\nimport not_a_module\n", 2),
                                          ("x = 1\n", None)])
def test_broken_user_scene_exits_2_naming_the_file(tmp_path, source, line):
    f = tmp_path / "broken.py"
    f.write_text(source)
    out = run_cli("run", f, "--no-render")
    assert out.returncode == 2
    assert str(f) in out.stderr and "Traceback" not in out.stderr
    if line:
        assert f"{f}:{line}" in out.stderr


@pytest.mark.parametrize("after", [1, 4, 9])
def test_interrupted_capture_leaves_a_playable_video(tmp_path, after):
    """Ctrl-C at several moments of a capture: a playable MP4 whose frames are exactly the
    PNGs written and the stats file's lines (an interrupt inside a frame's write is held
    until the frame and its stats line are complete)."""
    import imageio_ffmpeg
    video, frames_dir, stats = tmp_path / "v.mp4", tmp_path / "f", tmp_path / "s.jsonl"
    proc = subprocess.Popen([sys.executable, "-m", "unified", "run", "chain", "--frames", "500",
                             "--video", video, "--out", frames_dir, "--res", "160x120",
                             "--stats", stats],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 240
    while time.time() < deadline and len(list(frames_dir.glob("*.png"))) < after:
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    written = len(list(frames_dir.glob("*.png")))
    assert written >= after
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(video))
    assert frames == written
    assert len(stats.read_text().splitlines()) == written
    # said once the video is closed, naming it
    assert f"wrote {written} frames to {frames_dir}, {video}" in err


def test_capture_killed_outright_keeps_a_playable_video(tmp_path):
    """SIGKILL to Python and its ffmpeg at once after 45 frames: the MP4 still opens and holds
    the frames of its flushed fragments (a keyframe every half second; before, nothing was
    on disk until frame 250 and the file was 28 bytes)."""
    import imageio_ffmpeg
    video, frames_dir = tmp_path / "v.mp4", tmp_path / "f"
    proc = subprocess.Popen([sys.executable, "-m", "unified", "run", "chain", "--frames", "500",
                             "--video", video, "--out", frames_dir, "--res", "160x120"],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 240
    while time.time() < deadline and len(list(frames_dir.glob("*.png"))) < 45:
        time.sleep(0.02)
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
    for pid in [proc.pid] + [int(c) for c in children]:
        os.kill(pid, signal.SIGKILL)
    proc.wait(timeout=60)
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(video))
    assert frames >= 15


def _saturated(img):
    return (img.max(axis=2) - img.min(axis=2)) > 60


def _blue(img):
    return (img[:, :, 2] - img[:, :, 0]) > 60


# Per demo: which pixels show its subject, the least share of the frame they must cover, and
# the least contrast of the frame. Cloth and balloons: their surface colour; fluids: the
# water's blue (coloured by speed); rigid bodies: their shaded meshes; rods: their colour.
CAPTURED = {**{n: (_saturated, 0.01, 5) for n in ("cloth_drape", "balloon_burst")},
            **{n: (_blue, 0.001, 0) for n in ("dam_break", "fluid_cloth")},
            **{n: (_saturated, 0.005, 0) for n in ("rigid_stack", "rigid_fluid")},
            **{n: (_saturated, 0.002, 0) for n in ("rope", "rod_pile")},
            "particle_dreams": (_saturated, 0.0005, 0),     # its first births only, by frame 5
            "unified": (_saturated, 0.01, 5)}


@pytest.fixture(scope="module")
def captures(tmp_path_factory):
    """`unified run NAME --headless --frames 5 --out DIR --res 320x240` for every demo of
    CAPTURED, through the command line's main() in one child process (one Taichi runtime:
    the kernels they share compile once): {name: (exit status, its frames folder)}."""
    folder = tmp_path_factory.mktemp("captures")
    code = ("from unified.cli import main\n"
            f"for name in {sorted(CAPTURED)!r}:\n"
            "    rc = main(['run', name, '--headless', '--frames', '5', '--out', "
            f"{str(folder)!r} + '/' + name, '--res', '320x240'])\n"
            "    print('captured', name, rc, flush=True)\n")
    out = run_python(code, timeout=900)
    status = dict(line.split()[1:] for line in out.stdout.splitlines()
                  if line.startswith("captured "))
    return {name: (int(status.get(name, -1)), folder / name, out.stderr[-2000:])
            for name in CAPTURED}


@pytest.mark.parametrize("name", sorted(CAPTURED))
def test_demos_capture_headless_frames(captures, name):
    """Five headless frames of each cloth, fluid, rigid and rod demo, its subject visible."""
    import imageio.v3 as iio
    rc, folder, stderr = captures[name]
    assert rc == 0, stderr
    pngs = sorted(folder.glob("frame_*.png"))
    assert len(pngs) == 5
    img = iio.imread(pngs[-1]).astype(float)
    shows, least, contrast = CAPTURED[name]
    assert img.std() > contrast
    covered = shows(img).mean()
    assert covered > least, covered


def test_sweep_prints_a_row_per_setting_and_marks_the_pareto_front(tmp_path):
    import csv
    out = run_cli("sweep", "chain", "--substeps", "1,4", "--iterations", "1,3", "--frames", 4,
                  "--csv", tmp_path / "s.csv", "--plot", tmp_path / "s.png")
    assert out.returncode == 0, out.stderr
    import imageio.v3 as iio
    assert iio.imread(tmp_path / "s.png").shape[:2] == (480, 720)     # the figure
    rows = [line for line in out.stdout.splitlines() if line.startswith("-")]
    assert len(rows) == 4 and any(r.rstrip().endswith("*") for r in rows)
    with open(tmp_path / "s.csv") as f:
        data = [dict(r, ms=float(r["ms"]), error=float(r["error"])) for r in csv.DictReader(f)]
    assert len(data) == 4
    for r in data:           # marked rows are beaten by none; unmarked ones by some row
        beaten = any(o["ms"] <= r["ms"] and o["error"] <= r["error"] and o is not r and
                     (o["ms"] < r["ms"] or o["error"] < r["error"]) for o in data)
        assert (r["pareto"] == "True") == (not beaten)
    # more substeps and iterations lower the chain's stretch
    assert data[-1]["error"] < data[0]["error"]


@pytest.mark.parametrize("args, needle", [
    (["sweep", "chain", "--substeps", "0,2"], "substeps"),
    (["sweep", "chain", "--plot", "s.jpg"], "--plot"),
    (["batch", "chain", "--param", "stiffnes=1,2"], "stiffnes"),
    (["batch", "chain", "--param", "links"], "--param"),
    (["sweep", "chain", "--integrators", "rk4"], "position-based"),
    (["sweep", "orbit", "--integrators", "leapfrog"], "leapfrog"),
    (["run", "orbit", "--integrator", "leapfrog", "--no-render"], "leapfrog"),
])
def test_bad_sweep_and_integrator_arguments_exit_2(args, needle):
    out = run_cli(*args)
    assert out.returncode == 2 and needle in out.stderr and "Traceback" not in out.stderr


def test_progress_on_a_terminal_is_a_rich_bar_and_ends_with_a_summary():
    """A terminal gets rich's bar (count, rate, ETA) with notes above it; a pipe gets a plain
    line per 10% (the tests above); both end with the summary line."""
    import io
    from unified.progress import Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True
    stream = Terminal()
    bar = Progress(4, label="frames", stream=stream)
    assert bar._rich is not None
    for k in range(4):
        bar.update(k + 1)
    bar.note("a note")
    bar.close()
    text = stream.getvalue()
    assert "4/4" in text and "a note" in text and "ETA" in text
    assert "frames: 4 in " in text.rstrip().splitlines()[-1]
    plain = io.StringIO()
    bar = Progress(20, stream=plain)
    for k in range(20):
        bar.update(k + 1)
    bar.close()
    lines = plain.getvalue().splitlines()
    assert len(lines) == 12 and lines[-2].startswith("frames 20/20") and "frames/s" in lines[-1]
