"""A World's state on disk: save every array and number the next step reads, load it back.

What is saved: the particle arrays (x, x_prev, v, inv_mass, phase and the solver's scratch),
and for every constraint group, the integrator and its force fields, each Taichi ndarray they
hold (lambdas, rigid poses, rod orientations, active flags of torn edges, pressure state) and
each plain number (times, counters such as an emitter's released count or the torn count,
a disabled flag); the world's frame, time, substeps and iterations, the neighbour grid's
placement and its lists' size, and the frame observers' notes. Arrays keep their dtype,
so stepping a loaded world in the same precision and on the CPU repeats the original bit
for bit, as a CPU run repeats itself (tests/test_state.py, tests/test_grid.py); on a GPU,
loops that sum with atomics do so in no fixed order, so there it agrees to round-off.

What is not: the scene itself. Load into a world built from the same scene file and
settings (its seed may differ: what the seed decides, the particles and the grid's
placement, comes from the file); the file records the scene's name, particle count,
precision and each array's shape, and a mismatch is refused with one line naming it.
"""
import json
from pathlib import Path

import numpy as np
import taichi as ti

from . import runtime
from .grid import NeighborGrid

FORMAT = 1
_SCALARS = (bool, int, float, np.integer, np.floating)


class StateError(ValueError):
    """A state file that cannot be loaded into this world (one line says why)."""


def _holders(world):
    """(key, object) for every object whose arrays and numbers make up the state."""
    yield "particles", world.particles
    for i, g in enumerate(world.groups):
        yield f"group{i}:{g.name}", g
    integrator = world.solver_impl.integrator
    if integrator is not None:
        yield "integrator", integrator
        for i, f in enumerate(integrator.fields):
            yield f"field{i}:{type(f).__name__}", f


def _contents(obj):
    arrays, numbers = {}, {}
    for name, value in vars(obj).items():
        if isinstance(value, ti.Ndarray):
            arrays[name] = value
        elif value is None or isinstance(value, _SCALARS):
            numbers[name] = value.item() if isinstance(value, np.generic) else value
    return arrays, numbers


def save(world, path):
    """Write the world's state to `path` (a .npz file; the suffix is added if missing).
    Returns the path written."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays, numbers = {}, {}
    for key, obj in _holders(world):
        a, n = _contents(obj)
        arrays.update({f"{key}/{name}": arr.to_numpy() for name, arr in a.items()})
        numbers[key] = n
    header = dict(format=FORMAT, scene=world.name, particles=world.particles.count,
                  precision=np.dtype(runtime.np_real()).name, frame=world.frame,
                  time=world.time, substeps=world.substeps, iterations=world.iterations,
                  grid=world.grid and dict(world.grid.placement,
                                           slots=world.grid.max_neighbors),
                  numbers=numbers, notes=world.notes)
    text = json.dumps(header, default=_plain).encode()
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "wb") as f:       # a save cut short never leaves a broken file at `path`
        np.savez_compressed(f, __header__=np.frombuffer(text, np.uint8), **arrays)
    tmp.replace(path)
    return path


def _plain(value):
    """numpy arrays and numbers in the notes, as JSON has them (lists, numbers)."""
    if isinstance(value, (np.ndarray, np.generic)):
        return value.tolist()
    raise TypeError(f"world.notes: {type(value).__name__} cannot be saved")


def read_header(path):
    """The state file's header: scene, particles, precision, frame, time, ..."""
    try:
        with np.load(path) as data:
            return json.loads(bytes(data["__header__"]).decode())
    except FileNotFoundError:
        raise StateError(f"state {path}: no such file") from None
    except (OSError, ValueError, KeyError) as e:
        raise StateError(f"state {path}: not a unified state file ({e})") from None


def load(world, path):
    """Set `world` to the state saved in `path` (see the module's doc). Checks everything
    before it changes anything, so a refused file leaves the world as it was."""
    header = read_header(path)
    if header.get("format") != FORMAT:
        raise StateError(f"state {path}: format {header.get('format')}, this unified reads "
                         f"{FORMAT}")
    precision = np.dtype(runtime.np_real()).name
    for what, theirs, ours in (("scene", header["scene"], world.name),
                               ("particles", header["particles"], world.particles.count),
                               ("precision", header["precision"], precision)):
        if theirs != ours:
            raise StateError(f"state {path}: saved from {what} {theirs!r}, this world has "
                             f"{ours!r}")
    holders = dict(_holders(world))
    if set(holders) != set(header["numbers"]):
        raise StateError(f"state {path}: saved groups {sorted(header['numbers'])} differ from "
                         f"this world's {sorted(holders)}")
    with np.load(path) as data:
        saved = {k: data[k] for k in data.files if k != "__header__"}
    targets = {}
    for key, obj in holders.items():
        for name, arr in _contents(obj)[0].items():
            k = f"{key}/{name}"
            value = saved.pop(k, None)
            if value is None:
                raise StateError(f"state {path}: has no array {k}")
            if value.shape[:len(arr.shape)] != tuple(arr.shape):
                raise StateError(f"state {path}: {k} has shape {value.shape}, this world's "
                                 f"{tuple(arr.shape)}")
            targets[k] = (arr, value)
    for k in saved:     # scratch a group allocates on first use (contacts' slip) may be absent
        key, name = k.rsplit("/", 1)
        if key not in holders or getattr(holders[key], name, 0) is not None:
            raise StateError(f"state {path}: has an array this world does not: {k}")
    if bool(header["grid"]) != (world.grid is not None):
        had = "with" if header["grid"] else "without"
        raise StateError(f"state {path}: saved from a world {had} a neighbour grid, this "
                         f"one is not")
    if header["grid"]:      # the original's grid: where it lay (from the jittered start) and
        grid = header["grid"]                   # how long its lists had grown
        if grid != dict(world.grid.placement, slots=world.grid.max_neighbors):
            world.grid = NeighborGrid(world.particles.count, grid["lower"], grid["upper"],
                                      grid["radius"], grid["slots"], grid["height_bin"])
    for arr, value in targets.values():
        arr.from_numpy(value)
    for key, obj in holders.items():
        for name, value in header["numbers"][key].items():
            setattr(obj, name, value)
    world.frame, world.time = header["frame"], header["time"]
    world.substeps, world.iterations = header["substeps"], header["iterations"]
    world.notes = header["notes"]
    world.recompile()                   # replays recorded before hold the old scalars
    from .stats import frame_stats      # the last frame's stats (frame_substeps reads them)
    world._last_stats = frame_stats(world, 0.0)[0]
    world._last_stats["substeps"] = world.substeps
    return header
