"""Benchmark of `mmc localize` modes on the paper scene at press 0.45 mm (issue 13).  Not a test.

    python -m bench.localize [--dir results/paper] [--repeat 3]
                             [--json bench/out/localize.json]

Needs ``nft-rz20.h5`` and ``fem-rz20-p0.45.h5`` in ``--dir`` (``make results/paper/fem-rz20-
p0.45.h5``).  In one run on the same machine, each variant a whole ``mmc localize`` process
(start-up, reading, numerics, writing), repeated ``--repeat`` times in alternation; the median
wall time is reported with its ratio to ``points``:

``points``     the three-point localization, points (i)-(iii) at x = 0, 1.0, 1.8 mm;
``points+all`` the same with ``--all-nodes`` (the Makefile's loc-...-points rule);
``zone``       ``localize.mode = zone`` (one point (i) besides): the surface tiled over the
               whole contact zone, every asperity driven at every FE step;
``patch``      ``localize.mode = patch`` at the three points.

Target (issue 13): zone <= 3 x points.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench import harness

ROOT = harness.ROOT
CONFIG = ROOT / "configs" / "paper-rz20.yaml"
POINTS = ["--point", "i=0,0", "--point", "ii=1.0,0", "--point", "iii=1.8,0"]
VARIANTS = {"points": POINTS, "points+all": POINTS + ["--all-nodes"],
            "zone": ["--point", "i=0,0", "--set", "localize.mode=zone"],
            "patch": POINTS + ["--set", "localize.mode=patch"]}


def _run(d, name, args, out):
    cmd = [str(Path(sys.executable).with_name("mmc")), "localize", str(CONFIG), "--fem",
           str(d / "fem-rz20-p0.45.h5"), "--nft", str(d / "nft-rz20.h5"), *args, "-o",
           str(out / f"{name}.h5"), "-q"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ))
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{name}: {r.stderr.strip()}")
    return wall, r.stdout.strip()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dir", default=str(ROOT / "results" / "paper"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=str(harness.OUT / "localize.json"))
    a = ap.parse_args(argv)
    d = Path(a.dir)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        for name, args in VARIANTS.items():          # warm the numba caches once
            _run(d, name, args, out)
        ab = harness.ab({name: (lambda n=name, v=args: _run(d, n, v, out))
                         for name, args in VARIANTS.items()}, repeat=a.repeat)
        import h5py
        with h5py.File(out / "zone.h5") as f:
            g = f["zone"]
            zone = {"n_asperities": int(g.attrs["n_asperities"]),
                    "n_cells": int(g.attrs["n_cells"]), "steps": int(f["time"].shape[0]),
                    "force_meso": g["force_meso"][()].tolist(),
                    "force_fem": g["force_fem"][()].tolist()}
    med = {k: v["median_s"] for k, v in ab.items()}
    times = {k: v["times_s"] for k, v in ab.items()}
    rows = [f"| {k} | {med[k]:.2f} | {med[k] / med['points']:.2f} |" for k in VARIANTS]
    machine = harness.machine()
    print(f"machine: {machine['host']}, {machine['nproc']} cores, Python "
          f"{machine['python']}, load {machine['loadavg']}; median of {a.repeat}")
    print(f"zone: {zone['n_asperities']} asperities in {zone['n_cells']} cells x "
          f"{zone['steps']} FE steps")
    print("| variant | wall (s) | / points |\n|---|---|---|")
    print("\n".join(rows))
    harness.write_json(a.json, {"median_s": med, "all_s": times, "zone": zone,
                                "machine": machine})
    return 0


if __name__ == "__main__":
    sys.exit(main())
