"""The one place that calls ``ti.init``.

Every field and kernel of the engine is created after :func:`init`; nothing happens at import
time, so a process chooses its arch and precision once and all worlds share one Taichi runtime.
"""
import os

import numpy as np
import taichi as ti

from . import frontend_cache

ARCHS = {"cpu": "cpu", "gpu": "gpu", "cuda": "cuda", "vulkan": "vulkan"}
PRECISIONS = {"f32": (ti.f32, np.float32), "f64": (ti.f64, np.float64)}

_state = {"arch": None, "precision": None, "seed": None}


class ArchUnavailable(RuntimeError):
    """The arch asked for is not on this machine."""


def init(arch="cpu", precision="f32", seed=None, debug=False):
    """Start Taichi for this process.

    arch: "cpu" (default), "gpu" (any GPU backend Taichi finds, else the CPU), "cuda" or
    "vulkan" (that backend or an error). precision: "f32" (default) or "f64", the float type of
    every particle field. seed: seeds Taichi's ``ti.random`` and the scenes' jitter.

    A second call with the same settings does nothing; different settings raise RuntimeError,
    because Taichi cannot switch runtimes under live fields.
    """
    if arch not in ARCHS:
        raise ValueError(f"arch={arch!r}: expected one of {', '.join(ARCHS)}")
    if precision not in PRECISIONS:
        raise ValueError(f"precision={precision!r}: expected one of {', '.join(PRECISIONS)}")
    if seed is not None and (not isinstance(seed, (int, np.integer)) or seed < 0):
        raise ValueError(f"seed={seed!r}: expected a non-negative integer")
    if _state["arch"] is not None:
        same = (arch, precision) == (_state["arch"], _state["precision"])
        if same and seed in (None, _state["seed"]):
            return
        raise RuntimeError(
            f"unified.init was already called with arch={_state['arch']!r}, "
            f"precision={_state['precision']!r}, seed={_state['seed']!r}; a process has one "
            f"runtime")
    ti_arch = getattr(ti, ARCHS[arch])
    frontend_cache.install()    # half of a first frame's compile (frontend_cache.py)
    ti.init(arch=ti_arch, default_fp=PRECISIONS[precision][0], random_seed=seed or 0,
            debug=debug, log_level=os.environ.get("UNIFIED_TI_LOG", "warn"),
            offline_cache=True)
    got = ti.lang.impl.current_cfg().arch
    if arch in ("cuda", "vulkan") and got != ti_arch:
        raise ArchUnavailable(f"arch={arch!r} is not available on this machine (Taichi fell back "
                           f"to {got}); use arch='cpu' or 'gpu'")
    _state.update(arch=arch, precision=precision, seed=seed)


def ensure_init():
    """Initialise with the defaults if the user has not called :func:`init` yet."""
    if _state["arch"] is None:
        init()


def real():
    """The Taichi float type of this runtime."""
    ensure_init()
    return PRECISIONS[_state["precision"]][0]


def np_real():
    """The numpy float type matching :func:`real`."""
    ensure_init()
    return PRECISIONS[_state["precision"]][1]


def seed():
    return _state["seed"]


def settings():
    return dict(_state)


# On a CPU with few cores a parallel loop's launch costs more than a serial one (waking the
# thread pool; benchmarks/bench_launch.py measures both), so loops over fewer items than
# this run serially; GPUs always run in parallel.
PARALLEL_MIN = 50_000
# Loops over neighbour lists do tens to hundreds of pair checks per item: two cores pay off
# from a few thousand items (benchmarks/bench_fluid.py's kernel table).
NEIGHBOR_PARALLEL_MIN = 4_000


def on_cpu():
    ensure_init()
    return _state["arch"] == "cpu"


def serial(n, limit=None):
    """Whether a loop over n items should run serially on this runtime (a kernel template
    flag, so each kernel compiles at most twice); limit: PARALLEL_MIN unless given."""
    return on_cpu() and n < (PARALLEL_MIN if limit is None else limit)
