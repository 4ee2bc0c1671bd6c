"""Finding and loading scene files: the built-in demos/ and the user's own .py files.

A scene file is a module with `name`, `description`, `frames` (default frame count),
optional `camera` (dict of position, lookat, up, fov), optional `follow` (True: the camera
moves to keep every particle in frame), `build(**settings) -> Scene` and optional
`check(world)` asserting what must hold after any number of frames.
"""
import difflib
import importlib.util
import inspect
import sys
import traceback
from pathlib import Path

import numpy as np


def _demo_dir():
    """demos/ of a clone (or an editable install); a plain install ships the same files as
    unified/scenes (pyproject.toml maps them there, next to unified/assets)."""
    here = Path(__file__).resolve().parent
    clone = here.parent / "demos"
    return clone if (clone / "granular.py").is_file() else here / "scenes"


DEMO_DIR = _demo_dir()
ASSET_DIR = DEMO_DIR.parent / "assets"      # the meshes: assets/ of a clone, or unified/assets


class SceneFileError(Exception):
    """A scene file that cannot be used; the message names the file (and line)."""


def _scene_files(folder):
    return sorted(p for p in Path(folder).glob("*.py") if not p.name.startswith("_"))


def load(path):
    """Import a scene file by path and check its contract."""
    path = Path(path).resolve()
    if not path.is_file():
        raise SceneFileError(f"{path}: no such scene file")
    mod_name = f"unified_scene_{path.stem}"
    spec = importlib.util.spec_from_file_location(mod_name, path)
    module = importlib.util.module_from_spec(spec)
    try:
        sys.modules[mod_name] = module
        spec.loader.exec_module(module)
    except Exception as e:  # report the user's file and line, not our traceback
        frames = [f for f in traceback.extract_tb(e.__traceback__) if f.filename == str(path)]
        where = f"{path}:{frames[-1].lineno}" if frames else (
            f"{path}:{e.lineno}" if isinstance(e, SyntaxError) else str(path))
        raise SceneFileError(f"{where}: {type(e).__name__}: {e}") from None
    if not callable(getattr(module, "build", None)):
        raise SceneFileError(f"{path}: a scene file must define build(**settings) -> Scene")
    module.name = getattr(module, "name", path.stem)
    module.description = getattr(module, "description", (module.__doc__ or "").strip()
                                 .split("\n")[0])
    module.frames = getattr(module, "frames", 120)
    module.path = path
    _check_settings(module)
    return module


def _check_settings(module):
    """frames and camera of a scene file, checked at load: one line naming the file."""
    frames = module.frames
    if isinstance(frames, bool) or not isinstance(frames, int) or frames < 1:
        raise SceneFileError(f"{module.path}: frames = {frames!r}: expected an integer >= 1")
    follow = getattr(module, "follow", False)
    if not isinstance(follow, bool):
        raise SceneFileError(f"{module.path}: follow = {follow!r}: expected True or False")
    camera = getattr(module, "camera", None)
    if camera is None:
        return
    if not isinstance(camera, dict):
        raise SceneFileError(f"{module.path}: camera = {camera!r}: expected a dict of "
                             f"position, lookat, up, fov")
    unknown = set(camera) - {"position", "lookat", "up", "fov"}
    missing = {"position", "lookat"} - set(camera)
    if unknown or missing:
        what = f"unknown {sorted(unknown)}" if unknown else f"missing {sorted(missing)}"
        raise SceneFileError(f"{module.path}: camera: {what} (keys: position, lookat, up, "
                             f"fov)")
    for key in ("position", "lookat", "up"):
        if key in camera:
            try:
                v = np.asarray(camera[key], dtype=float)
            except (TypeError, ValueError):
                v = np.zeros(0)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise SceneFileError(f"{module.path}: camera {key}={camera[key]!r}: expected "
                                     f"three finite numbers")
    fov = camera.get("fov", 45.0)
    if isinstance(fov, bool) or not isinstance(fov, (int, float)) or not 0 < fov < 180:
        raise SceneFileError(f"{module.path}: camera fov={fov!r}: expected degrees in (0, 180)")


def build_scene(module, **settings):
    """module.build(**settings), checked: an exception or anything but a Scene becomes a
    SceneFileError naming the file."""
    from .scene import Scene
    try:
        scene = module.build(**settings)
    except Exception as e:
        raise SceneFileError(f"{module.path}: build() failed: {type(e).__name__}: {e}") from None
    if not isinstance(scene, Scene):
        got = "None" if scene is None else type(scene).__name__
        raise SceneFileError(f"{module.path}: build() returned {got}, expected a unified "
                             f"Scene")
    return scene


def seeded(module, seed, settings=None):
    """The build() settings of a run given `seed` (`unified run --seed`, a batch's seeds):
    a scene whose build() takes a `seed` of its own (rigid_pile, rod_pile, sticks, chimes,
    particle_dreams lay out their bodies with it) gets this one, unless the settings give
    theirs; other scenes' jitter follows unified.init's seed already (Scene(seed=None)).
    Without it a batch over seeds ran such a scene the same way every time."""
    settings = dict(settings or {})
    if seed is not None and "seed" not in settings and \
            "seed" in inspect.signature(module.build).parameters:
        settings["seed"] = seed
    return settings


def available(folder=None):
    """{name: path} of the scene files in `folder` (default: the built-in demos)."""
    return {p.stem: p for p in _scene_files(folder or DEMO_DIR)}


def find(name_or_path, folder=None):
    """The scene module for a demo name or a path to a .py file."""
    if str(name_or_path).endswith(".py"):
        return load(name_or_path)
    demos = available(folder)
    if name_or_path not in demos:
        close = difflib.get_close_matches(name_or_path, demos, n=3, cutoff=0.4)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise SceneFileError(f"unknown scene {name_or_path!r}{hint} (`unified list` shows all)")
    return load(demos[name_or_path])
