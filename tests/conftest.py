import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session", autouse=True)
def runtime():
    """One Taichi runtime (CPU, f32) for the whole session; other settings use subprocesses."""
    import unified
    unified.init(arch="cpu", precision="f32", seed=0)
    return unified


def run_python(code, timeout=600, env=None):
    """Run Python code in a fresh process (another arch/precision, or import checks)."""
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT, env={**os.environ, **(env or {})})


def run_cli(*args, timeout=600, cwd=None):
    return subprocess.run([sys.executable, "-m", "unified", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, cwd=cwd or ROOT)


def min_pair_distance(x):
    """Smallest distance between two particles (brute force in chunks)."""
    best = np.inf
    for s in range(0, len(x), 512):
        d = np.linalg.norm(x[s:s + 512, None, :] - x[None, :, :], axis=-1)
        idx = np.arange(s, min(s + 512, len(x)))
        d[np.arange(len(idx)), idx] = np.inf
        best = min(best, d.min())
    return best


def pytest_addoption(parser):
    parser.addoption("--shard", default=None, metavar="K/N",
                     help="run only every N-th test from the K-th (0-based), in collection "
                          "order: tests/run_shards.py runs N of them at once")


def pytest_collection_modifyitems(config, items):
    shard = config.getoption("--shard")
    if not shard:
        return
    try:
        k, n = (int(v) for v in shard.split("/"))
        assert 0 <= k < n
    except (ValueError, AssertionError):
        raise pytest.UsageError(f"--shard {shard!r}: expected K/N with 0 <= K < N") from None
    # Alternate, so that a file's heavy neighbours (one case at two settings) split up.
    keep = [item for j, item in enumerate(items) if j % n == k]
    config.hook.pytest_deselected(items=[item for j, item in enumerate(items) if j % n != k])
    items[:] = keep
