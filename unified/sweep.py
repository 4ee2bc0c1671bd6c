"""`unified sweep`: a scene's error against its cost over settings of substeps and
iterations (and integrators, for force-driven scenes), with the Pareto-best settings marked.

The error of a run is the scene's own measure when its file defines `error(world)` (lower is
better), else the largest of its groups' headline residuals (each group's first "max_..."
or "..._max" number in the stats: max strain, max penetration, max density error, ...), at the last
frame.
Cost is the wall time per frame, rendering excluded, after one untimed frame (kernels
compile).
"""
import csv
import time

import numpy as np

from .demos import build_scene


def headline_error(world):
    """The largest headline residual over the groups: each group's first "max_..." or
    "..._max" number (max strain, max penetration, the fluid's density_error_max, ...);
    groups without one are left out."""
    worst = 0.0
    for residual in world.stats()["residuals"].values():
        for key, value in residual.items():
            if (key.startswith("max_") or key.endswith("_max")) and \
                    isinstance(value, (int, float)):
                worst = max(worst, abs(float(value)) if np.isfinite(value) else np.inf)
                break
    return worst


def scene_error(module, world):
    """The scene file's own error(world) if it has one, else the headline residual."""
    return float(module.error(world) if hasattr(module, "error") else headline_error(world))


def measure(module, frames, substeps, iterations, integrator=None):
    """One run of the scene file `module` at these settings: (ms per frame, error)."""
    scene = build_scene(module)
    scene.substeps, scene.iterations = substeps, iterations
    if integrator is not None:
        scene.integrator = integrator
    world = scene.build()
    world.checking = False      # no check is run: its watchers would only cost time
    world.step(1, stats=False)
    t0 = time.perf_counter()
    world.step(max(frames - 1, 0), stats=False)
    ms = 1e3 * (time.perf_counter() - t0) / max(frames - 1, 1)
    return ms, scene_error(module, world)


def pareto(rows):
    """Marks rows (dicts with ms and error) that no other row beats in both."""
    for r in rows:
        r["pareto"] = not any(o is not r and o["ms"] <= r["ms"] and o["error"] <= r["error"]
                              and (o["ms"] < r["ms"] or o["error"] < r["error"]) for o in rows)
    return rows


def sweep(module, frames, substeps, iterations, integrators=(None,), progress=None):
    rows = []
    for integrator in integrators:
        for s in substeps:
            for i in iterations:
                ms, error = measure(module, frames, s, i, integrator)
                rows.append(dict(integrator=integrator or "-", substeps=s, iterations=i,
                                 ms=ms, error=error))
                if progress:
                    progress(rows[-1])
    return pareto(rows)


def sweep_jobs(module, frames, substeps, iterations, integrators=(None,), workers=1,
               ray_address=None, arch="cpu", precision="f32", progress=None):
    """sweep(), each setting a job in its own process (batch.py): `workers` at once on this
    machine, or as Ray tasks. A setting whose job fails has error inf."""
    from . import batch
    settings = [(i, s, n) for i in integrators for s in substeps for n in iterations]
    jobs = []
    for integrator, s, n in settings:
        overrides = dict(substeps=s, iterations=n)
        if integrator is not None:
            overrides["integrator"] = integrator
        jobs += batch.plan(module, {}, frames=frames, arch=arch, precision=precision,
                           overrides=overrides)
    for k, job in enumerate(jobs):
        job["job"] = k

    def row_of(r):
        ok = r["status"] == "ok"
        return dict(integrator=r.get("integrator") or "-", substeps=r["substeps"],
                    iterations=r["iterations"], ms=r["ms_per_frame"] if ok else np.inf,
                    error=r["error"] if ok else np.inf)
    rows = [row_of(r) for r in batch.run(
        jobs, workers, ray_address,
        progress=(lambda r: progress(row_of(r))) if progress else None)]
    return pareto(rows)


def table(rows, name):
    lines = [f"{name}: error against ms per frame (* = Pareto-best: nothing is both faster "
             "and more accurate)",
             f"{'integrator':<17} {'substeps':>8} {'iterations':>10} {'ms/frame':>10} "
             f"{'error':>12}  best"]
    for r in rows:
        lines.append(f"{r['integrator']:<17} {r['substeps']:>8} {r['iterations']:>10} "
                     f"{r['ms']:>10.2f} {r['error']:>12.4g}  {'*' if r['pareto'] else ''}")
    return "\n".join(lines)


def write_csv(rows, path):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["integrator", "substeps", "iterations", "ms", "error",
                                          "pareto"])
        w.writeheader()
        w.writerows(rows)
