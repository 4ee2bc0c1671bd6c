"""`unified batch` and parallel sweeps: jobs in their own processes, failures contained."""
import csv
import importlib.util

import numpy as np
import pytest

from unified import batch, demos, sweep

from conftest import run_cli

FLAKY_SCENE = '''
import os
import unified as u
name = "flaky"
description = "a scene whose build() crashes the process (crash=1) or raises (crash=2)"
frames = 6
def build(crash=0, height=1.0, **settings):
    if crash == 1:
        os._exit(3)
    if crash == 2:
        raise RuntimeError("no scene today")
    scene = u.Scene(name=name, **settings)
    scene.add_particles([[0.0, height, 0.0]], name="ball")
    scene.add_plane()
    return scene
'''


def test_param_specs():
    assert batch.parse_param("friction=0.2:0.8:4") == ("friction", [0.2, 0.4, 0.6, 0.8])
    assert batch.parse_param("substeps=4,8") == ("substeps", [4, 8])
    assert batch.parse_param("shape=box,ball") == ("shape", ["box", "ball"])
    for bad in ("friction", "=1,2", "friction=0.2:x:3", "friction=0:1:0"):
        with pytest.raises(ValueError, match="--param"):
            batch.parse_param(bad)
    with pytest.raises(ValueError, match="has no parameter 'stiffnes'"):
        batch.check_params(demos.find("chain"), ["stiffnes"])
    # the job's seed is its own column and reaches build()'s seed: a --param seed ran
    # every job, then the CSV row raised a TypeError (a traceback, exit 1)
    with pytest.raises(ValueError, match="--param seed: a job's seed is set by --seeds"):
        batch.check_params(demos.find("rigid_pile"), ["seed"])


def test_pool_runs_each_job_in_its_own_process_and_contains_failures(tmp_path):
    """Two good jobs (a falling particle at two heights: the error is the scene's headline,
    the export holds its frames) and two bad ones (a process that dies, a build that
    raises): each bad one is tried twice and reported, and the good ones are unharmed."""
    scene = tmp_path / "flaky.py"
    scene.write_text(FLAKY_SCENE)
    out = tmp_path / "rows.csv"
    r = run_cli("batch", scene, "--param", "crash=0,1,2", "--param", "height=0.5,1.0",
                "--jobs", 2, "--export", tmp_path / "export", "--csv", out, cwd=tmp_path)
    assert r.returncode == 1, r.stderr          # some jobs failed
    rows = list(csv.DictReader(out.open()))
    assert [int(row["job"]) for row in rows] == list(range(6))
    good = [row for row in rows if row["crash"] == "0"]
    assert [row["status"] for row in good] == ["ok", "ok"]
    assert all(row["attempts"] == "1" and float(row["ms_per_frame"]) > 0 for row in good)
    for row in good:            # 6 frames of free fall from its height
        x = np.load(tmp_path / row["export"] / "particles.npz")["positions"]
        assert x.shape == (6, 1, 3)
        assert x[0, 0, 1] == pytest.approx(float(row["height"]), abs=0.01)
    bad = [row for row in rows if row["crash"] != "0"]
    assert all(row["status"] == "failed" and row["attempts"] == "2" for row in bad)
    assert all("exit status 3" in row["message"] for row in bad if row["crash"] == "1")
    assert all("no scene today" in row["message"] for row in bad if row["crash"] == "2")
    assert "2 of 6 jobs ok" in r.stderr


def test_parallel_sweep_matches_the_one_process_sweep():
    module = demos.find("rope")
    one = sweep.sweep(module, 6, [4, 8], [1])
    two = sweep.sweep_jobs(module, 6, [4, 8], [1], workers=2)
    assert [r["error"] for r in two] == pytest.approx([r["error"] for r in one], rel=1e-6)


@pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                    reason="ray (the ray extra) is not installed")
def test_ray_runs_the_jobs_as_tasks(tmp_path):
    """A local Ray instance, two jobs: the scene file's text travels with each task."""
    scene = tmp_path / "flaky.py"
    scene.write_text(FLAKY_SCENE)
    out = tmp_path / "rows.csv"
    r = run_cli("batch", scene, "--param", "height=0.5,1.0", "--ray", "local", "--jobs", 2,
                "--csv", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(out.open()))
    assert [row["status"] for row in rows] == ["ok", "ok"]
    assert [float(row["height"]) for row in rows] == [0.5, 1.0]


ROW_SCENE = '''
import numpy as np
import unified as u
name = "row"
description = "`particles` particles dropped in a row from where build()'s own seed puts it"
frames = 2
def build(seed=0, particles=1, **settings):
    scene = u.Scene(name=name, **settings)
    x = np.random.default_rng(seed).uniform(-0.5, 0.5)
    scene.add_particles([[x + 0.1 * k, 1.0, 0.0] for k in range(particles)], name="row")
    scene.add_plane()
    return scene
'''


def test_a_seed_reaches_a_scene_that_lays_itself_out_with_its_own(tmp_path):
    """A scene whose build() takes a `seed` (rigid_pile, rod_pile, sticks, chimes,
    particle_dreams place their bodies with it) gets the batch job's seed and `unified run
    --seed`'s: before, every job of a batch over seeds laid it out with build()'s default
    (`--seeds 25` ran 25 identical piles), and so did `unified run --seed N`."""
    scene = tmp_path / "row.py"
    scene.write_text(ROW_SCENE)
    start = lambda seed: np.random.default_rng(seed).uniform(-0.5, 0.5)     # noqa: E731
    out = tmp_path / "rows.csv"
    r = run_cli("batch", scene, "--seeds", 2, "--first-seed", 3, "--export",
                tmp_path / "jobs", "--csv", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(out.open()))
    assert [int(row["seed"]) for row in rows] == [3, 4]
    for row in rows:
        x = np.load(tmp_path / row["export"] / "particles.npz")["positions"]
        assert x[0, 0, 0] == pytest.approx(start(int(row["seed"])), abs=1e-6)
    r = run_cli("run", scene, "--seed", 5, "--no-render", "--frames", 1, "--export",
                tmp_path / "run", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    x = np.load(tmp_path / "run" / "particles.npz")["positions"]
    assert x[0, 0, 0] == pytest.approx(start(5), abs=1e-6)


def test_a_parameter_named_like_a_measured_column_keeps_both(tmp_path):
    """A build() parameter that has the name of a column the batch measures (granular's
    `particles`) is its own column, and the measured one is written as
    measured_particles: before, every job ran and then the CSV row raised a TypeError
    (a traceback, no CSV). `job` is refused in one line, as `seed` is."""
    scene = tmp_path / "row.py"
    scene.write_text(ROW_SCENE)
    out = tmp_path / "rows.csv"
    r = run_cli("batch", scene, "--param", "particles=2,3", "--csv", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(out.open()))
    assert [(row["particles"], row["measured_particles"], row["status"]) for row in rows] \
        == [("2", "2", "ok"), ("3", "3", "ok")]
    with pytest.raises(ValueError, match="--param job: `job` is the batch's own column"):
        batch.check_params(demos.load(scene), ["job"])
