"""Run the test suite repeatedly while busy loops load every core (the CI must not depend on
timing or load).

    .venv/bin/python tools/suite_under_load.py [--runs 5] [--hogs N] [-- PYTEST ARGS]

Starts ``--hogs`` (default: the number of cores) Python processes spinning ``while True``
(each bounded by ``--hog-limit`` seconds, and killed by pid when the runs end), then runs
``python -m pytest -q -p no:cacheprovider`` ``--runs`` times in a row and prints one line per
run (exit status, the pytest summary line) and a total.  Exit status 0 only if every run
passed.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HOG = "import time\nt = time.monotonic() + {limit}\nwhile time.monotonic() < t:\n    pass\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--hogs", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--hog-limit", type=float, default=3600.0,
                    help="each busy loop ends by itself after this many seconds")
    ap.add_argument("pytest_args", nargs=argparse.REMAINDER)
    a = ap.parse_args(argv)
    extra = a.pytest_args[1:] if a.pytest_args[:1] == ["--"] else a.pytest_args
    hogs = [subprocess.Popen([sys.executable, "-c", HOG.format(limit=a.hog_limit)])
            for _ in range(a.hogs)]
    failed = 0
    try:
        for k in range(1, a.runs + 1):
            t0 = time.monotonic()
            r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                                *extra], cwd=ROOT, capture_output=True, text=True)
            last = (r.stdout.strip().splitlines() or [""])[-1]
            failed += r.returncode != 0
            print(f"run {k}/{a.runs} with {a.hogs} hogs: exit {r.returncode} "
                  f"({time.monotonic() - t0:.0f} s): {last}", flush=True)
            if r.returncode != 0:
                sys.stdout.write(r.stdout[-4000:])
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    print(f"{a.runs - failed}/{a.runs} runs passed under load")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
