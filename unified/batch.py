"""Many runs of one scene at once: `unified batch` (and `unified sweep --jobs/--ray`).

A batch is the product of parameter lists (passed to the scene file's build(**settings)) and
seeds. Each job is one process with its own Taichi runtime (`python -m unified.batch SPEC`),
started by a local pool of worker threads, or by Ray tasks on a cluster (the `ray` extra):
a job that crashes, times out or raises takes only itself down; it is retried once, then
reported as failed, and the other jobs go on. Each job reports its settings, seed, error
(the scene's error(world), else the sweep's headline residual), ms per frame (simulation
only, after one untimed frame), the last frame's stats, status and attempts; with an export
folder it writes DIR/job_00007/ (export.py).

On Ray each task ships the scene file's text, so a scene file need not exist on the workers;
unified itself must be installed there (`pip install 'unified[ray]'` on every node), and an
export folder is written on the node that ran the job (give a shared file system's path).
"""
import inspect
import itertools
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np

RESULT = "UNIFIED_JOB_RESULT "
RETRIES = 1


def parse_param(text):
    """'friction=0.2:0.8:4' (4 values from 0.2 to 0.8) or 'substeps=4,8,16' or
    'shape=box,ball' -> (name, [values]); ValueError naming the bad text."""
    name, sep, spec = str(text).partition("=")
    name = name.strip()
    if not sep or not name.isidentifier() or not spec.strip():
        raise ValueError(f"--param {text!r}: expected NAME=LOW:HIGH:COUNT or NAME=A,B,C")
    parts = spec.split(":")
    if len(parts) == 3:
        try:
            lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise ValueError(f"--param {text!r}: LOW:HIGH:COUNT needs two numbers and an "
                             f"integer") from None
        if n < 1 or not (np.isfinite(lo) and np.isfinite(hi)):
            raise ValueError(f"--param {text!r}: COUNT must be >= 1 and the ends finite")
        values = [float(f"{v:.12g}") for v in np.linspace(lo, hi, n)]
        return name, values
    return name, [_value(v.strip()) for v in spec.split(",") if v.strip()]


def _value(text):
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return {"true": True, "false": False, "none": None}.get(text.lower(), text)


def check_params(module, names):
    """Each name must be a parameter of the scene file's build(), or of Scene when build()
    passes **settings on; ValueError naming the first that is not."""
    from .scene import Scene
    build = inspect.signature(module.build).parameters
    takes_more = any(p.kind == p.VAR_KEYWORD for p in build.values())
    scene = set(inspect.signature(Scene.__init__).parameters) - {"self"}
    for name in names:
        if name == "seed":      # a column of its own, and it reaches build() (demos.seeded)
            raise ValueError("--param seed: a job's seed is set by --seeds and --first-seed "
                             "(it is also the seed a scene's build() takes)")
        if name == "job":
            raise ValueError("--param job: `job` is the batch's own column (the job's number)")
        if name not in build and not (takes_more and name in scene):
            known = sorted(p for p in build if build[p].kind != build[p].VAR_KEYWORD)
            raise ValueError(f"--param {name}: {module.name}'s build() has no parameter "
                             f"{name!r} (it has {', '.join(known) or 'none'}"
                             f"{', and Scene settings' if takes_more else ''})")


def plan(module, params, seeds=1, first_seed=0, frames=None, export=None,
         formats=("npz",), arch="cpu", precision="f32", check=False, overrides=None):
    """The jobs of a batch: one per combination of `params` ({name: [values]}) and seed."""
    check_params(module, params)
    names = list(params)
    jobs = []
    for combo in itertools.product(*(params[n] for n in names)):
        for seed in range(first_seed, first_seed + seeds):
            k = len(jobs)
            jobs.append(dict(job=k, scene=str(module.path), settings=dict(zip(names, combo)),
                             seed=seed, frames=frames or module.frames, arch=arch,
                             precision=precision, check=check, overrides=dict(overrides or {}),
                             export=str(Path(export) / f"job_{k:05d}") if export else None,
                             formats=list(formats)))
    return jobs


def run_job(spec):
    """One job, in this process (a fresh one: it calls unified.init). Returns its row."""
    import unified as u
    from . import demos
    from .sweep import scene_error
    u.init(arch=spec["arch"], precision=spec["precision"], seed=spec["seed"])
    module = demos.load(spec["scene"])
    scene = demos.build_scene(module, **demos.seeded(module, spec["seed"], spec["settings"]))
    for key, value in spec["overrides"].items():      # the sweep's substeps and iterations
        setattr(scene, key, value)
    world = scene.build()
    world.checking = bool(spec["check"])    # the check's watchers cost time per frame
    exporter = None
    if spec["export"]:
        exporter = u.Exporter(world, spec["export"], spec["formats"])
    try:
        world.step(stats=False)
        if exporter:
            exporter.write()
        t0 = time.perf_counter()
        for _ in range(spec["frames"] - 1):
            world.step(stats=False)
            if exporter:
                exporter.write()
        ms = 1e3 * (time.perf_counter() - t0) / max(spec["frames"] - 1, 1)
    finally:
        if exporter:
            exporter.close()
    s = world.stats()
    row = dict(status="ok", ms_per_frame=ms, error=scene_error(module, world),
               particles=s["particles"],
               kinetic_energy=s["kinetic_energy"], max_speed=s["max_speed"], message="")
    if spec["check"] and hasattr(module, "check"):
        try:
            module.check(world)
        except AssertionError as e:
            row.update(status="check failed", message=str(e))
    return row


def _launch(spec, timeout):
    """Run one job in a new process; its row (status "failed" with the last line it said)."""
    cmd = [sys.executable, "-m", "unified.batch", json.dumps(spec)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return dict(status="failed", message=f"timed out after {timeout} s")
    for line in reversed(proc.stdout.splitlines()):
        if line.startswith(RESULT):
            return json.loads(line[len(RESULT):])
    said = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    return dict(status="failed", message=" ".join(said[-1:] +
                                                  [f"(exit status {proc.returncode})"]))


def _with_retry(spec, timeout):
    for attempt in range(1, RETRIES + 2):
        row = _launch(spec, timeout)
        if row["status"] != "failed":
            break
    return dict(row, attempts=attempt)


def _shipped(spec, timeout):
    """A Ray task: the scene file's text travels with the job (the worker may have no copy
    of it)."""
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / Path(spec["scene"]).name
        path.write_text(spec.pop("source"))
        row = _with_retry(dict(spec, scene=str(path)), timeout)
    row["message"] = row.get("message", "").replace(str(path), spec["scene"])
    return row


def job_row(spec, result):
    """A job's CSV row: job, seed, its parameters, then what it measured. A measured
    column whose name a parameter has taken is written as measured_NAME (granular's
    `particles`: the count asked for, and the count built)."""
    row = dict(job=spec["job"], seed=spec["seed"], **spec["settings"], **spec["overrides"])
    for key, value in dict(result, export=spec["export"] or "").items():
        row[f"measured_{key}" if key in row else key] = value
    return row


def measured(row, key):
    """What the job measured under `key` (job_row's measured_NAME where a parameter has
    the name)."""
    return row.get(f"measured_{key}", row.get(key))


def run(jobs, workers=None, ray_address=None, timeout=None, progress=None):
    """Run the jobs (plan()); returns their rows in job order. workers: parallel jobs
    (default: the CPU count); ray_address: "local" (a Ray instance on this machine) or a
    cluster's address ("auto", "ray://host:10001"): the jobs then run as Ray tasks."""
    rows = [None] * len(jobs)

    def done(spec, result):
        rows[spec["job"]] = row = job_row(spec, result)
        if progress:
            progress(row)
    if ray_address:
        _run_on_ray(jobs, ray_address, workers, timeout, done)
    else:
        with ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
            futures = {pool.submit(_with_retry, spec, timeout): spec for spec in jobs}
            for f in as_completed(futures):     # here, on this thread: rows need no lock
                done(futures[f], f.result())
    return rows


def _run_on_ray(jobs, address, workers, timeout, done):
    try:
        import ray
    except ImportError:
        raise ValueError("--ray: needs Ray; pip install 'unified[ray]'") from None
    local = address == "local"
    ray.init(address=None if local else address, num_cpus=(workers or os.cpu_count())
             if local else None, include_dashboard=False, log_to_driver=False,
             ignore_reinit_error=True)
    try:
        task = ray.remote(num_cpus=1)(_shipped)
        pending = {}
        for spec in jobs:
            shipped = dict(spec, source=Path(spec["scene"]).read_text())
            pending[task.remote(shipped, timeout)] = spec
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            spec = pending.pop(ready[0])
            try:
                result = ray.get(ready[0])
            except Exception as e:          # the task itself was lost (a node went away)
                result = dict(status="failed", attempts=1, message=f"{type(e).__name__}: {e}")
            done(spec, result)
    finally:
        ray.shutdown()


def write_csv(rows, path):
    import csv
    fields = []
    for r in rows:
        fields += [k for k in r if k not in fields]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)


def table(rows, params):
    head = ["job", "seed", *params, "status", "ms/frame", "error"]
    lines = [" ".join(f"{h:>10}" for h in head)]
    for r in rows:
        status, error = measured(r, "status"), measured(r, "error")
        cells = [r["job"], r["seed"], *(r.get(p) for p in params), status,
                 f"{measured(r, 'ms_per_frame'):.2f}" if status == "ok" else "-",
                 f"{error:.4g}" if error is not None else "-"]
        lines.append(" ".join(f"{str(c):>10}" for c in cells))
    return "\n".join(lines)


def _main(argv):
    """The child: run one job from its JSON spec, print its row as the last line."""
    spec = json.loads(argv[0])
    try:
        row = run_job(spec)
    except Exception as e:
        row = dict(status="failed", message=f"{type(e).__name__}: {e}")
    print(RESULT + json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
