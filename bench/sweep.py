"""Benchmark of ``mmc sweep``: 4 FE variants with --cores 2 vs one after another.

    python -m bench.sweep [--json bench/out/sweep.json]

Scene: configs/quick.yaml's surface and law with the paper's FE mesh (h_contact 0.2 mm within
3 mm of the pole, h_far 1.5 mm: 13k nodes), dt 0.1 s, 0.5 mm of sliding, no field output;
one evaluation point.  Sweep: ``fem.press`` in 0.25, 0.3, 0.35, 0.4 mm.  The shared NFT and
fit are made first (by Snakemake, on the same plan) and are not timed; then, on the same
machine in one run, alternating:

* ``sequential``: ``mmc fem`` + ``mmc localize`` of each variant one after another, as a user
  types them, with the libraries' default threads (OpenBLAS, numba: every core);
* ``sequential-1t``: the same with ``OPENBLAS_NUM_THREADS=NUMBA_NUM_THREADS=1`` (what a sweep
  job gets);
* ``sweep``: ``mmc sweep --cores 2`` on fresh FE/localize outputs: 2 jobs at a time, each of 1
  thread (the rules' ``threads: 1``, passed to BLAS/OpenMP/numba through the environment).

Reported: wall time, CPU time of the children (user + sys), cores used = CPU / wall, and the
ratio sweep / sequential.  Target: ratio <= 0.6.  The machine is shared: compare ratios.
"""
from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from bench import harness

ROOT = harness.ROOT
PRESSES = [0.25, 0.3, 0.35, 0.4]
SLIDE = 0.5
ONE_THREAD = {k: "1" for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                               "NUMBA_NUM_THREADS", "MMC_THREADS")}


def write_inputs(tmp: Path, slide: float) -> Path:
    """The scene and the sweep file in ``tmp``; returns the sweep file."""
    scene = yaml.safe_load((ROOT / "configs" / "quick.yaml").read_text())
    scene["fem"].update({"slide": slide, "dt": 0.1, "field_every": 0, "xdmf": False,
                         "mesh": {"h_contact": 0.2, "r_refine": 3.0, "h_far": 1.5}})
    scene["localize"]["points"] = {"center": [0.0, 0.0]}
    (tmp / "scene.yaml").write_text(yaml.safe_dump(scene))
    sweep = tmp / "sweep.yaml"
    sweep.write_text(yaml.safe_dump({"scene": "scene.yaml", "grid": {"fem.press": PRESSES}}))
    return sweep


def timed(cmds, env=None) -> dict:
    """Run the commands one after another; wall and children's CPU time (s)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    for c in cmds:
        subprocess.run(c, check=True, env=env, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu, "cores_used": cpu / wall}


def mmc_argv():
    return [sys.executable, "-m", "meso_macro.cli"]


def prepare(tmp: Path, sweep: Path) -> Path:
    """The plan and the shared NFT + fit (by Snakemake on that plan); returns the sweep dir."""
    from meso_macro.sweep.run import SNAKEFILE

    out = tmp / "out"
    subprocess.run([*mmc_argv(), "sweep", str(sweep), "-d", str(out), "-n"], check=True,
                   stdout=subprocess.DEVNULL)
    subprocess.run([sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE), "-d", str(out),
                    "--config", "plan=plan.json", "--cores", "2", "fit/base.h5"], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return out


def sequential_cmds(tmp: Path, out: Path) -> list:
    seq = tmp / "seq"
    shutil.rmtree(seq, ignore_errors=True)
    seq.mkdir()
    scene, cmds = str(tmp / "scene.yaml"), []
    for p in PRESSES:
        fem, loc = seq / f"fem-{p}.h5", seq / f"loc-{p}.h5"
        cmds.append([*mmc_argv(), "fem", scene, "--fit", str(out / "fit/base.h5"), "--set",
                     f"fem.press={p}", "-q", "--resume", "-o", str(fem)])
        cmds.append([*mmc_argv(), "localize", scene, "--fem", str(fem), "--nft",
                     str(out / "nft/base.h5"), "--set", f"fem.press={p}", "-q", "-o", str(loc)])
    return cmds


def sweep_cmds(sweep: Path, out: Path) -> list:
    for d in ("fem", "loc", "logs/fem", "logs/localize"):
        shutil.rmtree(out / d, ignore_errors=True)
    return [[*mmc_argv(), "sweep", str(sweep), "-d", str(out), "--cores", "2"]]


def run() -> dict:
    with tempfile.TemporaryDirectory(prefix="mmc-bench-sweep-") as t:
        tmp = Path(t)
        sweep = write_inputs(tmp, SLIDE)
        out = prepare(tmp, sweep)
        rows = {"sequential": timed(sequential_cmds(tmp, out)),
                "sweep": timed(sweep_cmds(sweep, out)),
                "sequential-1t": timed(sequential_cmds(tmp, out),
                                       env=dict(os.environ, **ONE_THREAD))}
        if len(list((out / "fem").glob("*.h5"))) != len(PRESSES):
            raise SystemExit("bench/sweep.py: the sweep did not make every FE artifact")
    return rows


def main(argv=None):
    a = harness.parser(__doc__, "sweep").parse_args(argv)
    rows = run()
    print(f"{'arm':<15} {'wall (s)':>9} {'CPU (s)':>8} {'cores used':>11}")
    for k, r in rows.items():
        print(f"{k:<15} {r['wall_s']:9.1f} {r['cpu_s']:8.1f} {r['cores_used']:11.2f}")
    ratio = rows["sweep"]["wall_s"] / rows["sequential"]["wall_s"]
    ratio1 = rows["sweep"]["wall_s"] / rows["sequential-1t"]["wall_s"]
    print(f"sweep / sequential = {ratio:.2f} (target <= 0.6: {'met' if ratio <= 0.6 else 'NOT met'})"
          f"; sweep / sequential-1t = {ratio1:.2f}")
    try:
        autogroup = Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip()
    except OSError:
        autogroup = "unknown"
    res = {"rows": rows, "ratio": ratio, "ratio_1thread": ratio1,
           "presses": PRESSES, "slide_mm": SLIDE, "machine": harness.machine(),
           "sched_autogroup_enabled": autogroup}
    harness.write_json(a.json, res)
    print(f"{os.cpu_count()} cores; sched_autogroup_enabled = {autogroup} (1: the kernel "
          f"shares CPU between sessions, so on a loaded machine two jobs of one session get "
          f"no more CPU than one); wrote {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
