"""The accuracy studies of docs/accuracy.md, one module per study, in document order.

A study ``bench/studies/<name>.py`` has

* ``run(quick: bool = False) -> dict``: measures, returns JSON-able data, writes nothing;
* ``render(data: dict) -> str``: its Markdown section, starting with ``## Title``, every
  number taken from ``data``;
* optionally ``figures(data, figs: Path) -> list`` drawing its ``docs/accuracy/*.png`` and
  ``NEEDS``, the studies whose committed results its ``run`` reads.

Its data is committed as ``bench/results/<name>.json``.  Adding a study is one line here.

    python -m bench.studies [NAME ...] [--quick]    # run them, write bench/results/*.json
"""

from __future__ import annotations

import argparse
import importlib
import shlex
import sys
import time
import traceback

#: The studies in the order of their sections in docs/accuracy.md.
STUDIES = (
    "presets",
    "meso",
    "fit",
    "fem",
    "localize",
    "representative_area",
    "law_forms",
    "gw_vs_bem",
    "bem",
    "bem_grid",
    "protocols",
    "bem_protocols",
)


def module(name: str):
    """The module of study ``name``."""
    return importlib.import_module(f"bench.studies.{name}")


def run_order(names) -> list:
    """``names`` with every study after the studies its ``NEEDS`` names (when selected)."""
    names, done, out = list(names), set(), []

    def visit(n):
        if n in done:
            return
        done.add(n)
        for m in getattr(module(n), "NEEDS", ()):
            if m in names:
                visit(m)
        out.append(n)

    for n in names:
        visit(n)
    return out


def main(argv=None) -> int:
    from bench import harness

    ap = argparse.ArgumentParser(prog="python -m bench.studies",
                                 description="Run accuracy studies; write bench/results/*.json.")
    ap.add_argument("names", nargs="*", help="studies to run (default: all): "
                    + ", ".join(STUDIES))
    ap.add_argument("--quick", action="store_true", help="smaller sweeps")
    a = ap.parse_args(sys.argv[1:] if argv is None else argv)
    bad = [n for n in a.names if n not in STUDIES]
    if bad:
        ap.error(f"unknown study {', '.join(bad)}; choose from {', '.join(STUDIES)}")
    failed = []
    for name in run_order(a.names or STUDIES):
        print(f"[{name}]", flush=True)
        t0 = time.perf_counter()
        try:
            data = module(name).run(quick=a.quick)
        except Exception:                 # keep the other studies; report at the end
            traceback.print_exc()
            failed.append(name)
            continue
        wall = time.perf_counter() - t0
        cmd = "python -m bench.studies " + shlex.join([name] + (["--quick"] if a.quick else []))
        path = harness.save_result(name, data, a.quick, wall, cmd)
        print(f"[{name}] {wall:.1f} s -> {path.relative_to(harness.ROOT)}", flush=True)
    if failed:
        print(f"failed: {', '.join(failed)} (their results are unchanged)", file=sys.stderr)
    return 1 if failed else 0


def run_module(path: str) -> int:
    """``python -m bench.studies.<name> [--quick]`` (the study of file ``path``)."""
    from pathlib import Path

    return main([Path(path).stem, *sys.argv[1:]])
