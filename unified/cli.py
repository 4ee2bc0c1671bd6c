"""The command line: `unified list`, `unified run NAME|FILE.py`, `unified --version`.

Bad input exits with status 2 and one line naming the bad value; a simulation that fails
(NaN, a failed check) exits 1; an interrupted capture still closes its video.
"""
import argparse
import contextlib
import os
import signal
import sys
from pathlib import Path

from . import __version__
from .controls import COLOR_MODES, FLUID_MODES, help_text


class UsageError(Exception):
    """Bad input from the command line: exit status 2."""


def has_display():
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _nonneg_int(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text} must be >= 0")
    return v


def _pos_int(text):
    v = _nonneg_int(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text} must be >= 1")
    return v


def _substeps(text):
    """--substeps: a count >= 1, or auto (World.frame_substeps)."""
    if text == "auto":
        return text
    try:
        return _pos_int(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer >= 1 or auto") \
            from None


def _resolution(text):
    try:
        w, h = (int(p) for p in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT, e.g. 1280x720") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise argparse.ArgumentTypeError(f"{text}: width and height must be in 16..8192")
    return w, h


def _runtime_options(parser):
    """--arch and --precision, the same for run, sweep and batch."""
    parser.add_argument("--arch", default="cpu", choices=["cpu", "gpu", "cuda", "vulkan"],
                        help="where to simulate (default cpu): gpu picks CUDA, else Vulkan, "
                        "whichever this machine has; cuda or vulkan asks for one; an arch "
                        "that is missing is an error, never a silent fallback")
    parser.add_argument("--precision", default="f32", choices=["f32", "f64"],
                        help="float type of every particle array (default f32)")


def _parser():
    p = argparse.ArgumentParser(prog="unified", description="Unified particle physics demos.")
    p.add_argument("--version", action="version", version=f"unified {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    ls = sub.add_parser("list", help="list the demo scenes, their frames and length")
    ls.add_argument("--path", help="list the scene files in this folder instead")
    run = sub.add_parser(
        "run", help="run a demo (a window if there is a display, else capture)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="window controls (H in the window shows them too):\n" + help_text())
    run.add_argument("scene", help="a demo name (see `unified list`) or a scene file .py")
    run.add_argument("--frames", type=_nonneg_int, help="frames to run (default: the demo's)")
    run.add_argument("--headless", action="store_true",
                     help="no window: capture frames (to --out, --video, or if neither is "
                     "given NAME.mp4 in this folder)")
    run.add_argument("--no-render", action="store_true",
                     help="simulate only: no window, no capture, no GGUI or Vulkan")
    run.add_argument("--out", metavar="DIR",
                     help="write PNG frames DIR/frame_00000.png, ... (default: none)")
    run.add_argument("--video", metavar="FILE",
                     help="write a video, MP4 or GIF by extension (default: none; NAME.mp4 "
                     "when headless without --out)")
    run.add_argument("--res", type=_resolution, default=(1280, 720),
                     help="image size WxH (default 1280x720)")
    run.add_argument("--fluid", choices=FLUID_MODES, default="surface",
                     help="draw fluid as its free surface (default; see-through in captures) "
                     "or as particles")
    run.add_argument("--color", choices=COLOR_MODES,
                     help="colour every body by group, phase (fluid, sand, cloth, rigid ...), "
                     "velocity or density, fluid surfaces too (default: as each scene chose; "
                     "surfaces water-coloured)")
    run.add_argument("--no-shadows", action="store_true",
                     help="leave out the shadows on the ground")
    run.add_argument("--follow", action="store_true",
                     help="a camera that moves to keep every particle in frame (default: "
                     "the scene's choice; zooming in the window turns it off)")
    run.add_argument("--fps", type=_pos_int,
                     help="video frame rate (default 30; a scene with sound: 1 / dt, so the "
                     "video and its sound play in real time)")
    run.add_argument("--audio", metavar="FILE.wav",
                     help="write the scene's sound (rods with sound) to this WAV file "
                     "(default: none; an MP4 gets the sound track anyway)")
    run.add_argument("--no-audio", action="store_true",
                     help="leave the sound track out of the MP4")
    _runtime_options(run)
    run.add_argument("--substeps", type=_substeps,
                     help="override the scene's substeps: a count, or auto (each frame as "
                     "many as keep the fastest particle within its radius per substep; "
                     "default: the scene's, `--describe` shows it)")
    run.add_argument("--iterations", type=_pos_int,
                     help="override the scene's iterations (default: the scene's)")
    run.add_argument("--integrator", help="a force-driven scene's integrator: one of "
                     "forward_euler, symplectic_euler, verlet, rk4, backward_euler, newmark "
                     "(default: the scene's)")
    run.add_argument("--seed", type=_nonneg_int,
                     help="random seed of the scenes' jitter and ti.random, and the seed a "
                     "demo's build() takes to lay out its bodies (rigid_pile, rod_pile, "
                     "sticks, chimes, particle_dreams; default: none, so jittered starts "
                     "differ from run to run and those demos use their own)")
    run.add_argument("--stats", metavar="FILE",
                     help="write per-frame stats as JSON Lines to this file (default: none)")
    run.add_argument("--check", action="store_true",
                     help="after the run, assert the demo's physical claims (exit 1 if not)")
    run.add_argument("--path", help="folder to look for the scene in (default: demos/)")
    run.add_argument("--export", metavar="DIR",
                     help="write each frame's particles (DIR/particles.npz), meshes "
                     "(DIR/meshes/frame_00000.obj ...) and, with --export-formats usd, a "
                     "USD stage (DIR/scene.usd); docs/EXPORT.md says what is in them")
    run.add_argument("--export-formats", default="npz,obj", metavar="LIST",
                     help="comma-separated, of npz, obj, usd (default: npz,obj; usd needs "
                     "pip install 'unified[usd]')")
    run.add_argument("--save-state", metavar="FILE",
                     help="at the end (or on Ctrl-C, after the frame in progress) write the "
                     "world's state to FILE (.npz), to go on from with --resume")
    run.add_argument("--resume", metavar="FILE",
                     help="start from a state written by --save-state (the same scene); "
                     "--frames then counts the frames run from there")
    run.add_argument("--describe", action="store_true",
                     help="print the scene's settings, bodies and constraint groups, and exit")
    sw = sub.add_parser(
        "sweep", help="a scene's error against ms per frame over settings",
        description="Run a scene at each setting of substeps x iterations (x integrators) and "
        "print its error against its cost, the Pareto-best settings marked. The error is the "
        "scene file's own error(world) if it has one (lower is better), else the largest of "
        "its constraint groups' headline residuals at the last frame (max strain, max "
        "penetration, the fluid's max density error, ...). The cost is the wall time per "
        "frame, simulation only, after one untimed frame.")
    sw.add_argument("scene", help="a demo name or a scene file .py")
    sw.add_argument("--substeps", type=_int_list, default=[1, 2, 4, 8],
                    help="comma-separated substeps (1,2,4,8)")
    sw.add_argument("--iterations", type=_int_list, default=[1, 2, 4],
                    help="comma-separated iterations (1,2,4)")
    sw.add_argument("--integrators", type=_name_list, default=None,
                    help="comma-separated integrators (force-driven scenes only)")
    sw.add_argument("--frames", type=_pos_int, default=30, help="frames per run (30)")
    sw.add_argument("--csv", help="also write the rows to this CSV file")
    sw.add_argument("--plot", metavar="FILE.png",
                    help="also draw error against ms per frame, the Pareto front marked "
                    "(needs matplotlib: pip install 'unified[plot]')")
    _runtime_options(sw)
    sw.add_argument("--path", help="folder to look for the scene in (default: demos/)")
    sw.add_argument("--jobs", type=_pos_int, default=1,
                    help="settings run at once, each in its own process (default 1: jobs "
                    "side by side share the cores, and the sweep's point is their timings)")
    sw.add_argument("--ray", metavar="ADDRESS",
                    help="run the settings as Ray tasks: 'local', or a cluster's address "
                    "(needs pip install 'unified[ray]'; docs/BATCH.md)")
    bt = sub.add_parser(
        "batch", help="many runs of a scene over parameters and seeds, in parallel",
        description="Run a scene at every combination of --param values and seeds, each "
        "job in its own process: a local pool by default, Ray tasks with --ray. A failed "
        "job is retried once and reported; the others go on. One CSV row per job: its "
        "settings, seed, status, attempts, ms/frame, error and last-frame stats.")
    bt.add_argument("scene", help="a demo name or a scene file .py")
    bt.add_argument("--param", action="append", default=[], metavar="NAME=VALUES",
                    help="a build() parameter and its values: LOW:HIGH:COUNT (evenly "
                    "spaced) or A,B,C; repeat for a grid (default: none, the scene's "
                    "defaults)")
    bt.add_argument("--seeds", type=_pos_int, default=1,
                    help="seeds per setting, from --first-seed up, each a job's "
                    "unified.init seed and its scene's build() seed where build() takes one "
                    "(default 1)")
    bt.add_argument("--first-seed", type=_nonneg_int, default=0, help="default 0")
    bt.add_argument("--frames", type=_pos_int, help="frames per job (default: the demo's)")
    bt.add_argument("--jobs", type=_pos_int,
                    help=f"jobs at once on this machine (default: its {os.cpu_count()} CPUs)")
    bt.add_argument("--ray", metavar="ADDRESS",
                    help="run on Ray: 'local', or a cluster's address such as auto or "
                    "ray://HOST:10001 (needs pip install 'unified[ray]'; docs/BATCH.md)")
    bt.add_argument("--export", metavar="DIR",
                    help="each job's frames to DIR/job_00000/ ... (default: none)")
    bt.add_argument("--export-formats", default="npz", metavar="LIST",
                    help="of npz, obj, usd (default: npz)")
    bt.add_argument("--csv", metavar="FILE",
                    help="the results (default: batch_NAME.csv in this folder)")
    bt.add_argument("--check", action="store_true",
                    help="also run each job's check() (status 'check failed' if it fails)")
    bt.add_argument("--timeout", type=_pos_int, metavar="SECONDS",
                    help="a job running longer is stopped and counts as failed (default: none)")
    _runtime_options(bt)
    bt.add_argument("--path", help="folder to look for the scene in (default: demos/)")
    rep = sub.add_parser(
        "report", help="regenerate docs/REPORT.md (accuracy, stability)",
        description="Regenerate docs/REPORT.md and its figures: every group's error against "
        "run time, the stability sweeps and the demos' errors. Takes about 15 minutes on a "
        "2-core laptop CPU (--quick: about 3).")
    rep.add_argument("--quick", action="store_true",
                     help="reduced sizes (for the tests; about 3 minutes)")
    rep.add_argument("--out", help="folder for REPORT.md and its figures (default docs/)")
    rep.add_argument("--demos", metavar="NAMES",
                     help="the demos its last section sweeps, comma-separated "
                     "(default: every demo)")
    rep.add_argument("--only", metavar="SECTIONS",
                     help="rerun only these sections, comma-separated (orbit, chain, bead, "
                     "solvers, substeps, stability, stiffness, contacts, fluids, demos), "
                     "in place in the existing REPORT.md")
    return p


def cmd_report(args):
    from . import report
    return report.main((["--quick"] if args.quick else []) +
                       (["--out", args.out] if args.out else []) +
                       (["--demos", args.demos] if args.demos else []) +
                       (["--only", args.only] if args.only else []))


def _int_list(text):
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected integers like 1,2,4") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected integers >= 1 like 1,2,4")
    return values


def _name_list(text):
    return [v.strip() for v in text.split(",") if v.strip()]


def cmd_sweep(args):
    from . import demos, sweep
    from .integrators import check_integrator
    import unified as u
    module = demos.find(args.scene, args.path)
    u.init(arch=args.arch, precision=args.precision)
    demos.build_scene(module)           # a scene that cannot build fails here, in one line
    integrators = [None]
    if args.integrators:
        for name in args.integrators:
            check_integrator(name, "--integrators")
        if demos.build_scene(module).integrator is None:
            raise UsageError(f"--integrators: {module.name} is a position-based scene")
        integrators = args.integrators
    if args.csv:
        _writable_file(args.csv, "--csv")
    if args.plot:
        from .plot import pyplot
        pyplot()                                # PlotUnavailable: one line, exit 2
        if not args.plot.lower().endswith(".png"):
            raise UsageError(f"--plot {args.plot}: the file must end in .png")
        _writable_file(args.plot, "--plot")
    total = len(integrators) * len(args.substeps) * len(args.iterations)
    from .progress import Progress
    bar, done = Progress(total, label="settings"), []

    def progress(row):
        done.append(row)
        bar.note(f"  {len(done)}/{total}: {row['integrator']} {row['substeps']} x "
                 f"{row['iterations']}: {row['ms']:.1f} ms, error {row['error']:.3g}")
        bar.update(len(done))
    try:
        if args.jobs > 1 or args.ray:
            rows = sweep.sweep_jobs(module, args.frames, args.substeps, args.iterations,
                                    integrators, args.jobs, args.ray, args.arch,
                                    args.precision, progress)
        else:
            rows = sweep.sweep(module, args.frames, args.substeps, args.iterations,
                               integrators, progress)
    finally:
        bar.close()
    print(sweep.table(rows, module.name))
    if args.csv:
        sweep.write_csv(rows, args.csv)
        print(f"wrote {args.csv}")
    if args.plot:
        from . import plot
        plot.save(plot.sweep_figure(rows, module.name)[0], args.plot)
        print(f"wrote {args.plot}")
    return 0


def cmd_batch(args):
    from . import batch, demos
    from .export import parse_formats
    module = demos.find(args.scene, args.path)
    params = {}
    try:
        for text in args.param:
            name, values = batch.parse_param(text)
            if name in params:
                raise ValueError(f"--param {name}: given twice")
            params[name] = values
        formats = parse_formats(args.export_formats)
        jobs = batch.plan(module, params, args.seeds, args.first_seed, args.frames,
                          args.export, formats, args.arch, args.precision, args.check)
    except ValueError as e:
        raise UsageError(str(e)) from None
    csv_path = args.csv or f"batch_{module.name}.csv"
    _writable_file(csv_path, "--csv")
    where = f"Ray ({args.ray})" if args.ray else f"{args.jobs or os.cpu_count()} processes"
    print(f"{module.name}: {len(jobs)} jobs on {where}", file=sys.stderr)
    from .progress import Progress
    bar = Progress(len(jobs), label="jobs")
    finished = []

    def progress(row):
        finished.append(row)
        bar.update(len(finished))
        status = batch.measured(row, "status")
        if status != "ok":
            bar.note(f"  job {row['job']}: {status} after {batch.measured(row, 'attempts')} "
                     f"attempt(s): {batch.measured(row, 'message')}")
    try:
        rows = batch.run(jobs, args.jobs, args.ray, args.timeout, progress)
    finally:
        bar.close()
    print(batch.table(rows, list(params)))
    batch.write_csv(rows, csv_path)
    failed = sum(batch.measured(r, "status") != "ok" for r in rows)
    print(f"wrote {csv_path}: {len(rows) - failed} of {len(rows)} jobs ok", file=sys.stderr)
    return 1 if failed else 0


def cmd_list(args):
    from . import demos
    if args.path and not Path(args.path).is_dir():
        raise UsageError(f"--path {args.path}: not a folder")
    found = demos.available(args.path)
    if not found:
        print(f"no scene files in {args.path or demos.DEMO_DIR}")
    if found:
        print(f"{'scene':<20} {'frames':>6} {'length':>7}  description")
    for name, path in found.items():
        try:
            module = demos.load(path)
            desc, frames = module.description, module.frames
            length = f"{frames * _frame_length(module):6.1f}s"
        except demos.SceneFileError as e:
            desc, frames, length = f"(broken: {e})", "", ""
        print(f"{name:<20} {frames:>6} {length:>7}  {desc}")
    return 0


def _frame_length(module):
    """A scene file's dt [s]: its build()'s dt default, else the Scene's."""
    import inspect
    from .scene import Scene
    for f in (module.build, Scene.__init__):
        p = inspect.signature(f).parameters.get("dt")
        if p is not None and isinstance(p.default, (int, float)):
            return float(p.default)
    return 1 / 60


def cmd_run(args):
    from . import demos
    from .capture import check_output
    import unified as u

    headless = args.headless or bool(args.out or args.video) or not has_display()
    if args.no_render and (args.out or args.video):
        raise UsageError("--no-render cannot be combined with --out or --video")
    module = demos.find(args.scene, args.path)
    if args.describe:       # with the step the run would take (--substeps, --iterations)
        u.init(arch=args.arch, precision=args.precision, seed=args.seed)
        print(describe(module, _scene_as_asked(module, args).build()))
        return 0
    formats = _export_formats(args)
    resume = _read_state_header(args.resume, module) if args.resume else None
    if args.save_state:
        _writable_file(args.save_state, "--save-state")
    if headless and not args.no_render and not (args.out or args.video) and not args.describe:
        args.video = f"{module.name}.mp4"
        print(f"unified: no display and no --out or --video: writing {args.video}",
              file=sys.stderr)
    if args.frames == 0 and (args.out or args.video):
        raise UsageError("--frames 0: nothing to capture; give 1 or more frames (or "
                         "--no-render to only build the scene)")
    if args.video and args.video.lower().endswith(".mp4") and (args.res[0] % 2 or args.res[1] % 2):
        raise UsageError(f"--res {args.res[0]}x{args.res[1]}: MP4 needs an even width and height")
    try:
        check_output(args.out, args.video)
    except ValueError as e:
        raise UsageError(str(e)) from None
    if args.stats:
        _writable_file(args.stats, "--stats", " (.jsonl)")
    u.init(arch=args.arch, precision=args.precision, seed=args.seed)
    scene = _scene_as_asked(module, args)
    if args.integrator:
        from .integrators import check_integrator
        check_integrator(args.integrator, "--integrator")
        if scene.integrator is None:
            raise UsageError(f"--integrator: {module.name} is a position-based scene, not a "
                             f"force-driven one (it has no integrator to replace)")
        scene.integrator = args.integrator
    world = scene.build()
    world.checking = bool(args.check)       # the check's watchers cost time per frame
    if args.audio and world.audio is None:
        raise UsageError(f"--audio {args.audio}: {module.name} has no sound (no rod made "
                         f"with sound=u.RodSound(...))")
    if args.fps is None:
        args.fps = max(1, round(1 / world.dt)) if world.audio is not None else 30
    if resume is not None:
        world.load(args.resume)
        if args.substeps:                   # the command line's settings win over the file's
            world.substeps = args.substeps
        if args.iterations:
            world.iterations = args.iterations
        print(f"{module.name}: resumed from {args.resume} at frame {world.frame}, "
              f"t = {world.time:.2f} s", file=sys.stderr)
    frames = module.frames if args.frames is None else args.frames

    from .stats import StatsWriter
    writer = StatsWriter(args.stats) if args.stats else None
    exporter = None
    if args.export:
        from .export import Exporter
        exporter = Exporter(world, args.export, formats)
    per_frame = _per_frame(world, writer, exporter)
    try:
        if args.no_render:
            _simulate(world, frames, per_frame, guard=bool(args.save_state))
        elif headless:
            _capture(world, module, frames, args, per_frame)
        else:
            from .render import interactive
            interactive(world, args.res, getattr(module, "camera", None),
                        title=f"unified: {module.name}", max_frames=args.frames,
                        on_frame=per_frame, **_view(args, module))
    finally:
        if writer:
            writer.close()
        if exporter:
            exporter.close()
            print(f"exported {exporter.count} frames to "
                  f"{', '.join(str(p) for p in exporter.paths())}", file=sys.stderr)
        if world.audio is not None and world.frame > 0:
            _write_sound(world, args)
        if args.save_state and world.frame > 0:
            print(f"saved the state at frame {world.frame} to {world.save(args.save_state)}",
                  file=sys.stderr)
    s = world.stats()
    print(f"{module.name}: {world.frame} frames, {s['particles']} particles, "
          f"t = {world.time:.2f} s, max speed {s['max_speed']:.3g} m/s")
    if args.check and hasattr(module, "check"):
        try:
            module.check(world)
        except AssertionError:
            raise
        except Exception as e:      # a check that breaks is a failed check, said in one line
            raise AssertionError(f"{module.path}: check() raised {type(e).__name__}: "
                                 f"{e}") from None
        print(f"{module.name}: check passed")
    return 0


def _export_formats(args):
    from .export import parse_formats, usd_available
    try:
        formats = parse_formats(args.export_formats)
    except ValueError as e:
        raise UsageError(f"--export-formats: {e}") from None
    if args.export:
        if "usd" in formats and not usd_available():
            raise UsageError("--export-formats usd: needs Pixar's usd-core; pip install "
                             "'unified[usd]' (or leave usd out)")
        if Path(args.export).is_file():
            raise UsageError(f"--export {args.export}: is a file; give a folder")
        try:
            Path(args.export).mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise UsageError(f"--export {args.export}: cannot create folder ({e.strerror})") \
                from None
    return formats


def _read_state_header(path, module):
    from .state import StateError, read_header
    try:
        header = read_header(path)
    except StateError as e:
        raise UsageError(f"--resume: {e}") from None
    if header["scene"] != module.name:
        raise UsageError(f"--resume {path}: a state of scene {header['scene']!r}, not "
                         f"{module.name!r}")
    return header


def _writable_file(path, option, kind=""):
    """A file the run will write: its folder made, and one line naming `option` if not."""
    if Path(path).is_dir():
        raise UsageError(f"{option} {path}: is a folder; give a file name{kind}")
    try:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        open(path, "a").close()
    except OSError as e:
        raise UsageError(f"{option} {path}: cannot write ({e.strerror})") from None


def _scene_as_asked(module, args):
    """The scene `unified run` builds: with --seed as its build()'s seed where it takes one
    (demos.seeded), and the command line's --substeps and --iterations, where given."""
    from . import demos
    scene = demos.build_scene(module, **demos.seeded(module, args.seed))
    if args.substeps:
        scene.substeps = args.substeps
    if args.iterations:
        scene.iterations = args.iterations
    return scene


def _substeps_said(world):
    """The substeps asked for, and what the first frame will run where a group raises them
    (the MPM phase's elastic waves, the fluid's step limits)."""
    runs = world.frame_substeps()
    if world.substeps == "auto":
        return f"auto substeps (at least {world.AUTO_MIN}; the first frame runs {runs})"
    said = f"{world.substeps} substeps"
    return said if runs == world.substeps else f"{said} (the first frame runs {runs})"


def describe(module, world):
    """What `unified run NAME --describe` prints: the scene's settings, bodies and groups."""
    import inspect
    from .constraints.base import ScalarConstraint
    lines = [f"{module.name}: {getattr(module, 'description', '')}",
             f"  file: {module.path}",
             f"  frames: {module.frames} ({module.frames * world.dt:.1f} s at dt = "
             f"{world.dt:.4g} s)",
             f"  step: {_substeps_said(world)} x {world.iterations} iterations, solver "
             f"{world.solver}, particle radius {world.radius:g} m, gravity "
             f"{tuple(float(g) for g in world.gravity)}"]
    params = [p for p in inspect.signature(module.build).parameters.values()
              if p.default is not inspect.Parameter.empty]
    if params:
        lines.append("  build() parameters (defaults): " +
                     ", ".join(f"{p.name}={p.default!r}" for p in params))
    lines.append(f"  bodies ({len(world.bodies)}, {world.particles.count} particles):")
    for h in world.bodies.values():
        lines.append(f"    {h.name:<20} {h.kind:<10} {h.count:>7} particles")
    lines.append("  constraint groups, in solve order:")
    for g in world.groups:
        n = g.count if isinstance(g, ScalarConstraint) else None
        lines.append(f"    {g.name:<28} {type(g).__name__}" +
                     (f", {n} constraints" if n is not None else ""))
    return "\n".join(lines)


def _write_sound(world, args):
    """The sound of the frames run: to --audio, and into the MP4 unless --no-audio. Video
    frame k shows the world after its step k + 1 and plays at k / fps, so the track starts
    one frame in; at fps != 1 / dt it plays at the video's speed (pitch shifted with it)."""
    import numpy as np
    from . import audio
    # ... and lasts as long as the video: its last frame shows for 1 / fps too (silence
    # there; the sound after the last step is not simulated)
    pressure = world.audio.pressure(start=world.dt)
    pressure = np.pad(pressure, (0, int(round(world.audio.rate * world.dt))))
    rate = world.audio.rate * args.fps * world.dt
    mp4 = args.video and args.video.lower().endswith(".mp4") and not args.no_audio
    if args.audio:
        audio.write_wav(args.audio, pressure, rate)
        print(f"wrote the sound to {args.audio}", file=sys.stderr)
    if mp4 and Path(args.video).exists():
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            wav = Path(d) / "sound.wav"
            audio.write_wav(wav, pressure, rate)
            audio.mux(args.video, wav)
        print(f"added the sound track to {args.video}", file=sys.stderr)


def _per_frame(world, writer, exporter):
    """What runs after each frame: the stats line and the export's frame."""
    def after_frame():
        if writer:
            writer.write(world.stats())
        if exporter:
            exporter.write()
    return after_frame


def _simulate(world, frames, per_frame, guard=False):
    """guard: Ctrl-C takes effect between frames (a state saved on it is a whole frame's)."""
    from .capture import deferred_interrupts
    from .progress import Progress
    bar = Progress(frames)
    try:
        for f in range(frames):
            with deferred_interrupts() if guard else contextlib.nullcontext():
                world.step(stats=False)     # per_frame reads them if it writes them
                per_frame()
            bar.update(f + 1)
    finally:
        bar.close()


def _view(args, module):
    """How to draw: the renderer's options from the command line and the scene file."""
    return dict(fluid=args.fluid, color=args.color, shadows=not args.no_shadows,
                follow=args.follow or bool(getattr(module, "follow", False)))


def _capture(world, module, frames, args, per_frame):
    from .capture import FrameSink, deferred_interrupts
    from .progress import Progress
    from .render import Renderer
    r = Renderer(world, args.res, getattr(module, "camera", None), show_window=False,
                 **_view(args, module))
    bar = Progress(frames)
    sink = FrameSink(args.out, args.video, args.fps)
    try:
        with sink:
            try:
                for f in range(frames):
                    with deferred_interrupts():     # a frame, its stats line and its
                        world.step(stats=False)     # export, or none of them
                        image = r.frame()
                        sink.write(image)
                        per_frame()
                    bar.update(f + 1)
            finally:
                bar.close()
                r.close()
    finally:                            # said once the writer has closed the file
        where = ", ".join(str(p) for p in (args.out, args.video) if p)
        print(f"wrote {sink.count} frames to {where}", file=sys.stderr)


def _terminate(signum, frame):
    raise KeyboardInterrupt  # run the same clean-up as Ctrl-C: close the video


def main(argv=None):
    from .demos import SceneFileError
    from .runtime import ArchUnavailable
    from .stats import SimulationError
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    signal.signal(signal.SIGTERM, _terminate)
    # Ctrl-C closes the video cleanly even where the parent started us with SIGINT ignored
    # (a background job of a non-interactive shell).
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        return {"list": cmd_list, "run": cmd_run, "sweep": cmd_sweep, "batch": cmd_batch,
                "report": cmd_report}[args.command](args)
    except (UsageError, SceneFileError, ValueError, ArchUnavailable) as e:
        print(f"unified: error: {e}", file=sys.stderr)
        return 2
    except SimulationError as e:
        print(f"unified: simulation failed: {e}", file=sys.stderr)
        return 1
    except AssertionError as e:
        print(f"unified: check failed: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("unified: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:             # `unified list | head`: the reader has gone
        sys.stderr.close()
        return 0
    except Exception as e:
        from .render import RenderError
        if isinstance(e, RenderError):
            print(f"unified: error: {e}", file=sys.stderr)
            return 1
        raise


if __name__ == "__main__":
    sys.exit(main())
