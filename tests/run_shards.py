"""The test suite on every core (make test): N pytest processes at once, each running every
N-th test (conftest's --shard), each with its own Taichi runtime. Most of the suite's kernels
run on one thread (loops under 50k items stay serial), so on 2 cores two shards take about
half the time of one process. Arguments are passed to each pytest; the exit status is the
worst of theirs, and each shard's report is printed when it ends.

    python tests/run_shards.py [-j N] [pytest arguments...]

-j defaults to the machine's cores, at most 2 (UNIFIED_TEST_JOBS overrides); -j 1 runs
plain pytest."""
import os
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
    base = [sys.executable, "-m", "pytest", *argv]
    if jobs <= 1:
        return subprocess.call(base, cwd=ROOT)
    t0 = time.perf_counter()
    logs = [tempfile.TemporaryFile(mode="w+") for _ in range(jobs)]
    procs = [subprocess.Popen(base + ["--shard", f"{k}/{jobs}", "-p", "no:cacheprovider"],
                              cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
             for k, log in enumerate(logs)]
    print(f"running the tests in {jobs} shards at once (tests/run_shards.py)", flush=True)
    codes = [None] * jobs
    try:
        while None in codes:
            for k, p in enumerate(procs):
                if codes[k] is None and p.poll() is not None:
                    codes[k] = p.returncode
                    logs[k].seek(0)
                    print(f"\n===== shard {k + 1} of {jobs} (exit {p.returncode}, "
                          f"{time.perf_counter() - t0:.0f} s) =====", flush=True)
                    sys.stdout.write(logs[k].read())
                    sys.stdout.flush()
            time.sleep(0.5)
    except KeyboardInterrupt:
        for p in procs:
            p.terminate()
        return 130
    # 5: a shard that collected no test (fewer tests than shards) is not a failure
    worst = max((c for c in codes if c != 5), default=0)
    print(f"\nall {jobs} shards done in {time.perf_counter() - t0:.0f} s: "
          f"{'passed' if worst == 0 else f'FAILED (exit {worst})'}")
    return worst


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
