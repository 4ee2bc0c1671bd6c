"""The test suite on every core (make test): N pytest processes at once, each running its
share of the tests (conftest's --shard, balanced by the slowest tests' seconds in
tests/durations.txt), each with its own Taichi runtime. Most of the suite's kernels
run on one thread (loops under 50k items stay serial), so two shards keep 2 cores busy
(docs/PERFORMANCE.md, "Test suite", has what it saves). Arguments are passed to each
pytest; the exit status is the worst of theirs, and each shard's report is printed when it
ends.

    python tests/run_shards.py [-j N] [--record] [pytest arguments...]

-j defaults to the machine's cores, at most 2 (UNIFIED_TEST_JOBS overrides); -j 1 runs
plain pytest. --record rewrites tests/durations.txt from this run's 40 slowest tests of
each shard (setup and call added up)."""
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv):
    jobs = int(os.environ.get("UNIFIED_TEST_JOBS", min(2, os.cpu_count() or 1)))
    if argv[:1] == ["-j"]:
        jobs, argv = int(argv[1]), argv[2:]
    record = "--record" in argv
    argv = [a for a in argv if a != "--record"] + (["--durations=40"] if record else [])
    base = [sys.executable, "-m", "pytest", *argv]
    if jobs <= 1:
        return subprocess.call(base, cwd=ROOT)
    t0 = time.perf_counter()
    logs = [tempfile.TemporaryFile(mode="w+") for _ in range(jobs)]
    procs = [subprocess.Popen(base + ["--shard", f"{k}/{jobs}", "-p", "no:cacheprovider"],
                              cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
             for k, log in enumerate(logs)]
    print(f"running the tests in {jobs} shards at once (tests/run_shards.py)", flush=True)
    codes, seconds = [None] * jobs, {}
    try:
        while None in codes:
            for k, p in enumerate(procs):
                if codes[k] is None and p.poll() is not None:
                    codes[k] = p.returncode
                    logs[k].seek(0)
                    text = logs[k].read()
                    print(f"\n===== shard {k + 1} of {jobs} (exit {p.returncode}, "
                          f"{time.perf_counter() - t0:.0f} s) =====", flush=True)
                    sys.stdout.write(text)
                    sys.stdout.flush()
                    for sec, node in re.findall(r"^([0-9.]+)s (?:setup|call|teardown) +(\S+)",
                                                text, re.M):
                        seconds[node] = seconds.get(node, 0.0) + float(sec)
            time.sleep(0.5)
    except KeyboardInterrupt:
        for p in procs:
            p.terminate()
        return 130
    # 5: a shard that collected no test (fewer tests than shards) is not a failure
    worst = max((c for c in codes if c != 5), default=0)
    if record and worst == 0:
        rows = sorted(seconds.items(), key=lambda kv: -kv[1])
        (ROOT / "tests" / "durations.txt").write_text(
            "# The slowest tests' seconds (tests/run_shards.py --record), for --shard's split\n" +
            "".join(f"{sec:.1f} {node}\n" for node, sec in rows))
    print(f"\nall {jobs} shards done in {time.perf_counter() - t0:.0f} s: "
          f"{'passed' if worst == 0 else f'FAILED (exit {worst})'}")
    return worst


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
