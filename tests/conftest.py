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
                     help="run the K-th (0-based) of N shares of the tests, balanced by "
                          "tests/durations.txt: tests/run_shards.py runs N of them at once")


WEIGHTS = ROOT / "tests" / "durations.txt"     # "seconds nodeid": the slowest tests


def shard_weights():
    """{nodeid: seconds} of the slowest tests (tests/run_shards.py --record writes them)."""
    out = {}
    if WEIGHTS.exists():
        for line in WEIGHTS.read_text().splitlines():
            if line.strip() and not line.startswith("#"):
                seconds, node = line.split(None, 1)
                out[node.strip()] = float(seconds)
    return out


def pytest_collection_modifyitems(config, items):
    shard = config.getoption("--shard")
    if not shard:
        return
    try:
        k, n = (int(v) for v in shard.split("/"))
        assert 0 <= k < n
    except (ValueError, AssertionError):
        raise pytest.UsageError(f"--shard {shard!r}: expected K/N with 0 <= K < N") from None
    # Tests sharing a module-scoped fixture (test_cli's captures) stay together, or each
    # shard would build it. Then the longest first, each to the least loaded shard (the
    # slowest tests' recorded seconds, about a second for the rest): every shard computes
    # the same split, and keeps its tests in collection order.
    weights = shard_weights()
    groups = {}
    for item in items:
        defs = getattr(item, "_fixtureinfo", None)
        shared = defs is not None and any(
            d[-1].scope == "module" for d in defs.name2fixturedefs.values() if d)
        key = item.nodeid.split("::")[0] if shared else item.nodeid
        groups.setdefault(key, []).append(item)
    cost = {key: sum(weights.get(it.nodeid, 1.0) for it in group)
            for key, group in groups.items()}
    load, owner = [0.0] * n, {}
    for key in sorted(groups, key=lambda key: -cost[key]):
        owner[key] = min(range(n), key=load.__getitem__)
        load[owner[key]] += cost[key]
    mine = {id(it) for key, group in groups.items() if owner[key] == k for it in group}
    config.hook.pytest_deselected(items=[it for it in items if id(it) not in mine])
    items[:] = [it for it in items if id(it) in mine]
